//! Criterion benchmarks of the world's spatial queries on a settled pool of 16k and 64k
//! particles: a box and a circle of about 300 particles, the nearest particle to a point
//! inside and far outside the liquid, ray casts onto the surface from above (rendered
//! surface and particle discs), and the hash rebuild the first query after a step pays.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use sph2d::glam::Vec2;

mod common;
use common::settled_pool;

fn queries(c: &mut Criterion) {
    let mut group = c.benchmark_group("query");
    group.sample_size(20).warm_up_time(Duration::from_secs(1));
    for (n, label) in [(16_000, "16k"), (64_000, "64k")] {
        let mut world = settled_pool(n);
        let s = world.params().rest_spacing();
        // A box and a circle of about 300 particles, in the middle of the pool's bottom half.
        let side = 17.0 * s;
        // The pool is 1 m deep, as wide as `n` particles need.
        let width = n as f32 / (1.0 / s).floor() * s;
        let centre = Vec2::new(0.5 * width, 0.3);
        let (min, max) = (
            centre - Vec2::splat(side / 2.0),
            centre + Vec2::splat(side / 2.0),
        );
        let mut out = Vec::with_capacity(1024);
        world.particles_in_aabb(min, max, &mut out);
        eprintln!("  {label}: the box holds {} particles", out.len());
        group.bench_function(BenchmarkId::new("aabb", label), |b| {
            b.iter(|| world.particles_in_aabb(min, max, &mut out))
        });
        group.bench_function(BenchmarkId::new("circle", label), |b| {
            b.iter(|| world.particles_in_circle(centre, side / 2.0, &mut out))
        });
        group.bench_function(BenchmarkId::new("nearest-inside", label), |b| {
            b.iter(|| world.nearest_particle(centre, f32::INFINITY))
        });
        let far = centre + Vec2::new(0.0, 5.0);
        group.bench_function(BenchmarkId::new("nearest-5m-above", label), |b| {
            b.iter(|| world.nearest_particle(far, f32::INFINITY))
        });
        // Straight down onto the surface from 1 m above it, and along it just below.
        let above = Vec2::new(centre.x, 2.0);
        let surface = sph2d::Isosurface::default();
        group.bench_function(BenchmarkId::new("ray-surface-down", label), |b| {
            b.iter(|| world.ray_cast_surface(above, Vec2::NEG_Y, 5.0, surface))
        });
        group.bench_function(BenchmarkId::new("ray-particles-down", label), |b| {
            b.iter(|| world.ray_cast_particles(above, Vec2::NEG_Y, 5.0, 0.5 * s))
        });
        // The first query after the positions changed rebuilds the hash.
        group.bench_function(BenchmarkId::new("first-after-change", label), |b| {
            b.iter(|| {
                world.particles_mut();
                world.particles_in_aabb(min, max, &mut out)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, queries);
criterion_main!(benches);
