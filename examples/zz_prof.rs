#[path = "../benches/scenes.rs"]
mod scenes;
use sph2d::*;
fn main() {
    let n: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let interval: u32 = std::env::args().nth(2).unwrap().parse().unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    pool.install(|| {
        let mut world = scenes::settled_pool(n);
        let mut p = world.params().clone();
        p.reorder_interval = interval;
        world.set_params(p).unwrap();
        let mut best = f64::MAX;
        let mut sums = [0f64; 8];
        for _ in 0..5 {
            let t = std::time::Instant::now();
            for _ in 0..40 { world.step(1.0 / 240.0).unwrap(); for (k, s) in Stage::ALL.iter().enumerate() { sums[k] += world.stats().time(*s).as_secs_f64(); } }
            best = best.min(t.elapsed().as_secs_f64() / 40.0);
        }
        let np = world.particles().len() as f64;
        print!("n {np} interval {interval}: best {:.1} ns/particle/substep | ", best * 1e9 / np);
        for (k, s) in Stage::ALL.iter().enumerate() { print!("{} {:.0} ", s.name(), sums[k] * 1e9 / 200.0 / np); }
        println!();
    });
}
