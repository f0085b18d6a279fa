//! Heap memory per particle at 256k particles.

use sph2d::glam::Vec2;
use sph2d::{Container, FluidParams, FluidWorld};

#[test]
fn at_most_200_bytes_per_particle_at_256k() {
    let params = FluidParams::default();
    let spacing = params.rest_spacing();
    // A pool 1 m deep at rest spacing: 20 neighbours each, more than a settled liquid has.
    let layers = (1.0 / spacing).floor();
    let width = ((256_000.0 / layers).ceil() + 1.0) * spacing;
    let tank = Container::aabb(Vec2::ZERO, Vec2::new(width, 3.0)).unwrap();
    let mut world = FluidWorld::new(params, tank).unwrap();
    world
        .particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(width, layers * spacing), spacing)
        .unwrap();
    let n = world.particles().len();
    assert!(n >= 256_000, "{n}");
    for _ in 0..2 {
        world.step(1.0 / 60.0).unwrap();
    }
    let per_particle = world.heap_bytes() as f64 / n as f64;
    let neighbours = world.neighbors().pair_count() as f64 / n as f64;
    println!("{n} particles, {neighbours:.1} neighbours each: {per_particle:.1} bytes/particle");
    assert!(
        per_particle <= 200.0,
        "{per_particle:.1} bytes per particle"
    );
}

#[test]
fn a_settled_world_allocates_nothing_per_step() {
    let params = FluidParams::default();
    let spacing = params.rest_spacing();
    let tank = Container::aabb(Vec2::ZERO, Vec2::new(2.0, 2.0)).unwrap();
    let mut world = FluidWorld::new(params, tank).unwrap();
    world
        .particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(2.0, 0.5), spacing)
        .unwrap();
    for _ in 0..300 {
        world.step(1.0 / 60.0).unwrap();
    }
    let warm = world.heap_bytes();
    for step in 0..300 {
        world.step(1.0 / 60.0).unwrap();
        assert_eq!(world.heap_bytes(), warm, "buffers grew at step {step}");
    }
}
