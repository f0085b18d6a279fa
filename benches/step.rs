//! Criterion benchmarks: the full step over particle counts and thread counts, and each
//! stage on its own.
//!
//! `cargo bench --bench step` runs everything; `cargo bench --bench step -- 'step/16k'`
//! one group. Throughput is reported in particles per second: 1e9 / (particles/s) gives
//! nanoseconds per particle per substep.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sph2d::{step, FluidParams, FluidWorld, Neighbors, SpatialHash, Stage};

mod common;
use common::{flowing_dam_break, settled_pool, substep_dt};

const COUNTS: [(usize, &str); 5] = [
    (1_000, "1k"),
    (4_000, "4k"),
    (16_000, "16k"),
    (64_000, "64k"),
    (256_000, "256k"),
];

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

fn report(world: &FluidWorld) {
    let n = world.particles().len();
    // The lists refer to the positions the last substep started from.
    let within_h = world.neighbors().count_within(
        world.particles().previous_positions(),
        world.params().interaction_radius,
    );
    eprintln!(
        "  {n} particles: {:.1} neighbours within h/particle ({:.1} list entries with the \
         skin), {:.0} heap bytes/particle",
        within_h as f64 / n as f64,
        world.neighbors().pair_count() as f64 / n as f64,
        world.heap_bytes() as f64 / n as f64
    );
}

/// One full substep (default parameters) of a settled pool.
fn full_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    group.sample_size(10).warm_up_time(Duration::from_secs(1));
    for (n, label) in COUNTS {
        let world = pool(2).install(|| settled_pool(n));
        report(&world);
        group.throughput(Throughput::Elements(world.particles().len() as u64));
        for threads in [1, 2] {
            let pool = pool(threads);
            let mut w = world.clone();
            // The whole loop inside the pool: what is timed is the step, not the hand-over
            // from the bench thread to the pool (about 25 µs per call on this VM).
            group.bench_function(BenchmarkId::new(label, format!("{threads}t")), |b| {
                pool.install(|| b.iter(|| w.step(substep_dt()).map(|_| ()).unwrap()))
            });
        }
        // As a game calls it: from its main thread, on rayon's global pool (one thread per
        // core), hand-over included.
        let mut w = world.clone();
        group.bench_function(BenchmarkId::new(label, "main-thread"), |b| {
            b.iter(|| w.step(substep_dt()).map(|_| ()).unwrap())
        });
    }
    group.finish();
}

/// Each stage alone on a settled 16k pool, one thread.
fn stages(c: &mut Criterion) {
    let mut group = c.benchmark_group("stage-16k-1t");
    group.sample_size(20);
    let pool = pool(1);
    let world = pool.install(|| settled_pool(16_000));
    let n = world.particles().len();
    in_step_split(&pool, &world);
    group.throughput(Throughput::Elements(n as u64));
    let params = world.params().clone();
    let h = params.interaction_radius;
    let dt = substep_dt();
    let pos = world.particles().positions().to_vec();
    let vel = world.particles().velocities().to_vec();
    // Hash and lists as the step builds them: cells and list radius h·(1 + skin).
    let radius = h * (1.0 + params.neighbor_skin);
    let mut grid = SpatialHash::new();
    grid.build(&pos, radius);
    let mut nb = Neighbors::new();
    nb.build(&grid, &pos, radius).unwrap();

    group.bench_function("hash", |b| {
        let mut g = SpatialHash::new();
        pool.install(|| b.iter(|| g.build(&pos, radius)))
    });
    group.bench_function("neighbors", |b| {
        let mut nb2 = Neighbors::new();
        pool.install(|| b.iter(|| nb2.build(&grid, &pos, radius).unwrap()))
    });
    group.bench_function("viscosity", |b| {
        let (mut out, mut scratch) = (vel.clone(), step::PairScratch::new());
        let ctx = step::PairContext {
            neighbors: &nb,
            h,
            dt,
        };
        pool.install(|| {
            b.iter(|| {
                step::apply_viscosity(
                    &ctx,
                    &pos,
                    &vel,
                    &mut out,
                    params.viscosity_linear,
                    params.viscosity_quadratic,
                    &mut scratch,
                )
            })
        })
    });
    group.bench_function("relax", |b| {
        let mut particles = world.particles().clone();
        let (mut scratch, mut limit) = (Vec::new(), step::PairScratch::new());
        let ctx = step::PairContext {
            neighbors: &nb,
            h,
            dt,
        };
        pool.install(|| {
            b.iter(|| {
                particles.positions_mut().copy_from_slice(&pos);
                step::relax_jacobi(&ctx, &mut particles, &params, &mut scratch, &mut limit)
            })
        })
    });
    group.bench_function("collide", |b| {
        let mut p = pos.clone();
        let prev = world.particles().previous_positions().to_vec();
        pool.install(|| b.iter(|| step::collide_container(&mut p, &prev, world.container(), dt)))
    });
    group.finish();
}

/// Prints each stage's share of the full step as the step's own timers see it (over 480
/// frames of one substep, so rebuilds of the neighbour lists are averaged in), in ns per particle per
/// substep.
fn in_step_split(pool: &rayon::ThreadPool, world: &FluidWorld) {
    let mut w = world.clone();
    let mut total = [Duration::ZERO; Stage::ALL.len()];
    let (mut substeps, mut rebuilds) = (0, 0);
    pool.install(|| {
        for _ in 0..480 {
            let stats = w.step(substep_dt()).unwrap();
            substeps += stats.substeps;
            rebuilds += stats.neighbor_rebuilds;
            for (t, s) in total.iter_mut().zip(stats.stage_time) {
                *t += s;
            }
        }
    });
    let per = |t: Duration| t.as_nanos() as f64 / (substeps as f64 * w.particles().len() as f64);
    let split: Vec<String> = Stage::ALL
        .iter()
        .zip(total)
        .filter(|(_, t)| !t.is_zero())
        .map(|(s, t)| format!("{} {:.1}", s.name(), per(t)))
        .collect();
    eprintln!(
        "  in-step split, ns/particle/substep: {} (total {:.1}; lists rebuilt every {:.1} \
         substeps)",
        split.join(", "),
        per(total.iter().sum()),
        substeps as f64 / rebuilds.max(1) as f64
    );
}

/// What the neighbour-list skin (`FluidParams::neighbor_skin`) costs and saves: 16k
/// particles, one thread, in a settled pool and in a dam break in full flow (eight substeps
/// from the same state per iteration, so the flow does not calm down over the run).
fn skin(c: &mut Criterion) {
    let mut group = c.benchmark_group("skin-16k-1t");
    group.sample_size(10).warm_up_time(Duration::from_secs(1));
    let pool1 = pool(1);
    let settled = pool(2).install(|| settled_pool(16_000));
    for skin in [0.0f32, 0.05, 0.1, 0.2] {
        let mut w = settled.clone();
        w.set_params(FluidParams {
            neighbor_skin: skin,
            ..w.params().clone()
        })
        .unwrap();
        group.throughput(Throughput::Elements(w.particles().len() as u64));
        group.bench_function(BenchmarkId::new("settled", skin), |b| {
            pool1.install(|| b.iter(|| w.step(substep_dt()).map(|_| ()).unwrap()))
        });
        let flowing = pool(2).install(|| flowing_dam_break(16_000, skin));
        let rebuilds: u32 = {
            let mut w = flowing.clone();
            (0..8)
                .map(|_| w.step(substep_dt()).unwrap().neighbor_rebuilds)
                .sum()
        };
        eprintln!(
            "  skin {skin}: flowing dam break rebuilds the lists in {rebuilds} of 8 substeps"
        );
        group.throughput(Throughput::Elements(8 * flowing.particles().len() as u64));
        group.bench_function(BenchmarkId::new("flowing", skin), |b| {
            b.iter_batched(
                || flowing.clone(),
                |mut w| {
                    pool1.install(|| {
                        for _ in 0..8 {
                            w.step(substep_dt()).unwrap();
                        }
                    })
                },
                criterion::BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

/// One frame of an emitter at its documented maximum rate into an empty, unbounded world
/// (1e7 particles per second: 166,666 in a 1/60 s frame), and one at a tenth of it: the
/// emission's crowding check is hashed, so the frame's cost grows linearly with its burst
/// (issue 22: the earlier pass over the whole burst took 19.8 s for the large one).
fn emitter_burst(c: &mut Criterion) {
    use sph2d::effects::{Emitter, EmitterShape};
    use sph2d::glam::Vec2;
    let mut group = c.benchmark_group("emitter-burst");
    group.sample_size(10);
    for rate in [1e6f32, 1e7] {
        let burst = (rate / 60.0) as u64;
        group.throughput(Throughput::Elements(burst));
        group.bench_function(BenchmarkId::from_parameter(burst), |b| {
            b.iter_batched(
                || {
                    let mut world =
                        FluidWorld::new(FluidParams::default(), sph2d::Container::unbounded())
                            .unwrap();
                    let e = Emitter::new(EmitterShape::Point(Vec2::ZERO), Vec2::NEG_Y, rate);
                    world.add_emitter(e.unwrap()).unwrap();
                    world
                },
                |mut world| {
                    world.step(1.0 / 60.0).unwrap();
                    world
                },
                criterion::BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, full_step, stages, skin, emitter_burst);
criterion_main!(benches);
