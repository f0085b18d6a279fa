//! A settled column's density with the default parameters.

mod common;

use common::{assert_valid, kinetic_energy};
use sph2d::glam::Vec2;
use sph2d::{Container, FluidParams, FluidWorld};

/// A pool 1.2 m wide and 0.6 m deep (about 15 particle layers), settled for 20 s.
///
/// The pressure law's rest tension puts the lattice at `ρ₀` at rest and the
/// incompressibility pressure holds the pool up, so the bulk (particles more than `h` from
/// the walls and the free surface) sits within 1% of `ρ₀` with the defaults, as stated in
/// `FluidParams::rest_density` (before both it settled at 0.80 ρ₀). It must also be at rest
/// and stay at the same density (no slow collapse or drift).
#[test]
fn settled_density() {
    let params = FluidParams::default();
    let (h, rho0, spacing) = (
        params.interaction_radius,
        params.rest_density,
        params.rest_spacing(),
    );
    let (w, depth) = (1.2, 0.6);
    let walls = Container::aabb(Vec2::ZERO, Vec2::new(w, 2.0)).unwrap();
    let mut world = FluidWorld::new(params, walls).unwrap();
    world
        .particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(w, depth), spacing)
        .unwrap();
    let bulk_density = |world: &FluidWorld| {
        let p = world.particles();
        let surface = p.positions().iter().map(|x| x.y).fold(0.0, f32::max);
        let bulk: Vec<f32> = p
            .positions()
            .iter()
            .zip(p.densities())
            .filter(|(x, _)| x.x > h && x.x < w - h && x.y > h && x.y < surface - h)
            .map(|(_, &d)| d)
            .collect();
        assert!(bulk.len() > 100, "bulk too small: {}", bulk.len());
        bulk.iter().sum::<f32>() / bulk.len() as f32 / rho0
    };
    for step in 0..1200 {
        world.step(1.0 / 60.0).unwrap();
        assert_valid(&world, step);
    }
    let at_20s = bulk_density(&world);
    for _ in 0..600 {
        world.step(1.0 / 60.0).unwrap();
    }
    let at_30s = bulk_density(&world);
    println!("bulk density: {at_20s:.4} rho0 at 20 s, {at_30s:.4} rho0 at 30 s");
    assert!(
        (at_20s - 1.0).abs() < 0.01,
        "settled bulk density {at_20s} rho0"
    );
    assert!(
        (at_30s - at_20s).abs() < 0.01,
        "density drifts: {at_20s} -> {at_30s}"
    );
    assert!(
        kinetic_energy(&world) < 1e-4,
        "not at rest: {}",
        kinetic_energy(&world)
    );
    // Pairs within h (the lists also hold the skin's), at the positions they refer to.
    let p = world.particles();
    let h = world.params().interaction_radius;
    let neighbours =
        world.neighbors().count_within(p.previous_positions(), h) as f32 / p.len() as f32;
    assert!(
        (13.0..20.0).contains(&neighbours),
        "{neighbours} neighbours per particle"
    );
}
