//! Criterion benchmarks of the scenes games run: a dam break in full flow, a pour and a
//! slosh (see `common::Scene`), at the default (Balanced) parameters, by frames of 1/60 s,
//! on one and two threads.
//!
//! Each sample steps a window of [`WINDOW`] frames from the same snapshot of the scene
//! (taken where the flow is violent), so the flow does not calm down over the run.
//! Throughput is in particle-frames per second: `1e9 / throughput` is nanoseconds per
//! particle per frame, the unit a game budgets; divide by the substeps per frame (printed,
//! with the rebuilds of the neighbour lists per frame and the step's own per-stage split)
//! for the cost per substep.
//!
//! `cargo bench --bench scenes` runs 1k, 4k and 16k particles;
//! `SPH2D_BENCH_SIZES=1k,4k,16k,64k,256k cargo bench --bench scenes` runs more.
//! `cargo bench --bench scenes -- 'dam-break/16k'` runs one group.
//!
//! A second group, `resolution`, times the same 1 m × 2 m dam break at `h`, `h/2` and `h/4`
//! (`FluidParams::with_resolution`, so the substeps grow as `h` shrinks): what a quality
//! setting that raises the particle count costs a game.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion, Throughput};
use sph2d::{FluidParams, FluidWorld, Stage};

mod common;
use common::Scene;

/// Frames per timed sample.
const WINDOW: usize = 6;

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

/// The sizes to run, from `SPH2D_BENCH_SIZES` (`1k,4k,...`) or 1k, 4k and 16k.
fn sizes() -> Vec<(usize, String)> {
    let spec = std::env::var("SPH2D_BENCH_SIZES").unwrap_or_else(|_| "1k,4k,16k".into());
    spec.split(',')
        .filter_map(|s| {
            let s = s.trim();
            let n = match s.strip_suffix('k') {
                Some(k) => k.parse::<usize>().ok()? * 1000,
                None => s.parse().ok()?,
            };
            Some((n, s.to_string()))
        })
        .collect()
}

/// Prints what one window of `scene` from `world` (at frame `start`) does per frame: the
/// substeps, the list rebuilds, the neighbours, and the step's per-stage split in ns per
/// particle per substep (one thread).
fn report(label: &str, scene: Scene, world: &FluidWorld, start: usize) {
    let mut w = world.clone();
    let g = FluidParams::default().gravity;
    let mut total = [Duration::ZERO; Stage::ALL.len()];
    let (mut substeps, mut rebuilds, mut pairs, mut count) = (0u32, 0u32, 0usize, 0usize);
    pool(1).install(|| {
        for f in 0..WINDOW {
            let stats = scene.frame(&mut w, g, start + f);
            substeps += stats.substeps;
            rebuilds += stats.neighbor_rebuilds;
            pairs += stats.neighbor_pairs;
            count += w.particles().len();
            for (t, s) in total.iter_mut().zip(stats.stage_time) {
                *t += s;
            }
        }
    });
    let n = count as f64 / WINDOW as f64;
    let per = |t: Duration| t.as_nanos() as f64 / (substeps as f64 * n);
    let split: Vec<String> = Stage::ALL
        .iter()
        .zip(total)
        .filter(|(_, t)| !t.is_zero())
        .map(|(s, t)| format!("{} {:.0}", s.name(), per(t)))
        .collect();
    eprintln!(
        "  {label}: {n:.0} particles, {:.1} substeps and {:.2} list rebuilds per frame, {:.1} \
         list entries/particle; ns/particle/substep (1 thread): {} (total {:.0})",
        substeps as f64 / WINDOW as f64,
        rebuilds as f64 / WINDOW as f64,
        pairs as f64 / (WINDOW as f64 * n),
        split.join(", "),
        per(total.iter().sum()),
    );
}

/// Times `WINDOW` frames of `scene` from `world` at `threads` threads.
fn time_window(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: BenchmarkId,
    scene: Scene,
    world: &FluidWorld,
    start: usize,
    threads: usize,
) {
    let pool = pool(threads);
    let g = FluidParams::default().gravity;
    group.bench_function(id, |b| {
        pool.install(|| {
            b.iter_batched_ref(
                || world.clone(),
                |w| {
                    for f in 0..WINDOW {
                        scene.frame(w, g, start + f);
                    }
                },
                BatchSize::PerIteration,
            )
        })
    });
}

/// Every scene at every size, one and two threads.
fn scenes(c: &mut Criterion) {
    for scene in Scene::ALL {
        let mut group = c.benchmark_group(scene.name());
        group
            .sample_size(10)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(3));
        for (n, label) in sizes() {
            let (world, start) = pool(2).install(|| scene.build(n, FluidParams::default()));
            report(&format!("{}/{label}", scene.name()), scene, &world, start);
            let count = world.particles().len();
            group.throughput(Throughput::Elements((count * WINDOW) as u64));
            for threads in [1, 2] {
                let id = BenchmarkId::new(&label, format!("{threads}t"));
                time_window(&mut group, id, scene, &world, start, threads);
            }
        }
        group.finish();
    }
}

/// The same 1 m × 2 m dam break at `h`, `h/2` and `h/4`, one thread.
fn resolution(c: &mut Criterion) {
    let mut group = c.benchmark_group("resolution");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    for f in [1.0f32, 0.5, 0.25] {
        let params = FluidParams::default().with_resolution(f);
        // About 1k particles at `h`: the scene is the 1 m column whatever `f`.
        let n = (1000.0 / (f * f)) as usize;
        let (world, start) = pool(2).install(|| Scene::DamBreak.build(n, params));
        let label = format!("dam-break-1m/h{}", 1.0 / f);
        report(&label, Scene::DamBreak, &world, start);
        group.throughput(Throughput::Elements(
            (world.particles().len() * WINDOW) as u64,
        ));
        let id = BenchmarkId::new("dam-break-1m", format!("h{}", 1.0 / f));
        time_window(&mut group, id, Scene::DamBreak, &world, start, 1);
    }
    group.finish();
}

criterion_group!(benches, scenes, resolution);
criterion_main!(benches);
