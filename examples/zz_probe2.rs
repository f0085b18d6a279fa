#[path = "../benches/scenes.rs"]
mod scenes;
use sph2d::*;
fn main() {
    let world = scenes::settled_pool(16000);
    let pos = world.particles().positions().to_vec();
    let h = world.params().interaction_radius;
    let mut g = SpatialHash::new();
    g.build(&pos, h);
    let mut cand = 0usize;
    for &x in &pos { g.for_each_candidate(x, |_, _| cand += 1); }
    let mut nb = Neighbors::new();
    nb.build(&g, &pos, h);
    println!("n {} cand/particle {:.1} nbrs/particle {:.1} capped {}", pos.len(), cand as f64 / pos.len() as f64, nb.pair_count() as f64 / pos.len() as f64, nb.capped());
    let maxrow = (0..pos.len()).map(|i| nb.of(i).len()).max().unwrap();
    let ke: f32 = world.particles().velocities().iter().map(|v| v.length_squared()).sum::<f32>() / pos.len() as f32;
    println!("max row {maxrow} ke {ke}");
    let t = std::time::Instant::now();
    for _ in 0..50 { nb.build(&g, &pos, h); }
    println!("build {:.1} ns/particle", t.elapsed().as_secs_f64() * 1e9 / 50.0 / pos.len() as f64);
}
