//! Criterion benchmark of the rapier coupling (feature `rapier`): one frame (4 substeps) of
//! a settled pool with 1, 10 and 100 floating boxes, against the same frame without
//! bodies, at 16k and 64k particles, one thread. The difference is the coupling's cost;
//! `StepStats::time(Stage::Obstacles)` measures it inside the step too and is printed.
//!
//! A second group, `sensors`, times one substep of the 16k pool with 10 floating boxes and
//! 10 sensor balls, the sensor reports off and on (`RapierCoupling::track_sensors`): off
//! must cost nothing.
//!
//! `cargo bench --features rapier --bench coupling`

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rapier2d::prelude::*;
use sph2d::coupling::{CouplingParams, RapierCoupling};
use sph2d::glam::Vec2;
use sph2d::{FluidParams, FluidWorld, Stage};

mod common;
use common::{settled_pool, POOL_DEPTH};

const DT: f32 = 1.0 / 60.0;

/// `count` boxes 0.2 m wide floating half-submerged, spread evenly over the pool.
fn bodies(world: &FluidWorld, count: usize) -> (RigidBodySet, ColliderSet) {
    let (mut bodies, mut colliders) = (RigidBodySet::new(), ColliderSet::new());
    let width = world
        .particles()
        .positions()
        .iter()
        .map(|p| p.x)
        .fold(0.0, f32::max);
    for k in 0..count {
        let x = width * (k as f32 + 0.5) / count as f32;
        let b = bodies.insert(RigidBodyBuilder::dynamic().translation(Vec2::new(x, POOL_DEPTH)));
        colliders.insert_with_parent(
            ColliderBuilder::cuboid(0.1, 0.1).density(500.0),
            b,
            &mut bodies,
        );
    }
    (bodies, colliders)
}

fn coupling(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("coupling");
    group.sample_size(10).warm_up_time(Duration::from_secs(1));
    for (n, label) in [(16_000, "16k"), (64_000, "64k")] {
        let mut world = pool.install(|| settled_pool(n));
        // Frames of the default substeps, as in a game.
        world
            .set_params(FluidParams {
                substeps: FluidParams::default().substeps,
                ..world.params().clone()
            })
            .unwrap();
        group.throughput(Throughput::Elements(world.particles().len() as u64));
        let mut w = world.clone();
        group.bench_function(BenchmarkId::new(label, "no bodies"), |b| {
            pool.install(|| b.iter(|| w.step(DT).map(|_| ()).unwrap()))
        });
        for count in [1, 10, 100] {
            let (mut bodies, colliders) = bodies(&world, count);
            let mut coupling = RapierCoupling::new(CouplingParams::default()).unwrap();
            let mut w = world.clone();
            // Settle the contacts first (bodies stay where they are: rapier is not stepped).
            for _ in 0..10 {
                coupling.step(&mut w, DT, &mut bodies, &colliders).unwrap();
            }
            let r = coupling.report();
            eprintln!(
                "  {label}, {count} bodies: {} pieces, {} candidate pairs, {} contacts per frame, obstacles stage {:?}",
                r.pieces,
                r.candidates,
                r.contacts,
                w.stats().time(Stage::Obstacles)
            );
            group.bench_function(BenchmarkId::new(label, format!("{count} bodies")), |b| {
                pool.install(|| {
                    b.iter(|| {
                        coupling
                            .step(&mut w, DT, &mut bodies, &colliders)
                            .map(|_| ())
                            .unwrap()
                    })
                })
            });
        }
    }
    group.finish();
}

/// 10 floating boxes plus 10 sensor balls in the pool, with sensor tracking off and on.
fn sensors(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("sensors");
    group.sample_size(10).warm_up_time(Duration::from_secs(1));
    let world = pool.install(|| settled_pool(16_000));
    let (mut bodies, mut colliders) = bodies(&world, 10);
    let width = world
        .particles()
        .positions()
        .iter()
        .map(|p| p.x)
        .fold(0.0, f32::max);
    for k in 0..10 {
        let x = width * (k as f32 + 0.25) / 10.0;
        colliders.insert(
            ColliderBuilder::ball(0.15)
                .translation(Vec2::new(x, 0.5 * POOL_DEPTH))
                .sensor(true),
        );
    }
    for (label, on) in [("off", false), ("on", true)] {
        let mut coupling = RapierCoupling::new(CouplingParams::default()).unwrap();
        coupling.track_sensors(on, false);
        let mut w = world.clone();
        for _ in 0..3 {
            coupling.step(&mut w, DT, &mut bodies, &colliders).unwrap();
        }
        let inside: usize = coupling.sensors().iter().map(|s| s.inside).sum();
        eprintln!("  sensors {label}: {inside} particles inside the 10 sensors");
        group.bench_function(BenchmarkId::new("16k, 10 bodies, 10 sensors", label), |b| {
            pool.install(|| {
                b.iter(|| {
                    coupling
                        .step(&mut w, DT, &mut bodies, &colliders)
                        .map(|_| ())
                        .unwrap()
                })
            })
        });
    }
    group.finish();
}

criterion_group!(benches, coupling, sensors);
criterion_main!(benches);
