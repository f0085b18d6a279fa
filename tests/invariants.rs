//! Invariants checked after every step: no NaN/∞, no particle outside the container, no
//! particle lost, bounded energy; both relaxation modes.

mod common;

use common::{assert_valid, dam_break, kinetic_energy};
use sph2d::glam::Vec2;
use sph2d::{Container, FluidParams, FluidWorld, Relaxation};

#[test]
fn closed_box_conserves_count_and_stays_finite_and_inside_for_10k_steps() {
    let mut world = dam_break(FluidParams::default(), 0.4);
    let n = world.particles().len();
    assert!(n > 150, "scene too small: {n}");
    for step in 0..10_000 {
        world.step(1.0 / 60.0).unwrap();
        assert_eq!(
            world.particles().len(),
            n,
            "step {step}: particle count changed"
        );
        assert_valid(&world, step);
    }
    // After 10k frames (~167 s) the liquid has come to rest.
    assert!(
        kinetic_energy(&world) < 0.05,
        "still moving: {}",
        kinetic_energy(&world)
    );
}

#[test]
fn both_relaxation_modes_settle_a_dam_break() {
    for relaxation in [Relaxation::Jacobi, Relaxation::GaussSeidel] {
        let params = FluidParams {
            relaxation,
            ..FluidParams::default()
        };
        let mut world = dam_break(params, 0.5);
        let mut peak = 0.0f32;
        for step in 0..900 {
            world.step(1.0 / 60.0).unwrap();
            assert_valid(&world, step);
            peak = peak.max(kinetic_energy(&world));
        }
        // Released from 1 m, a particle's energy per mass is at most g·h = 9.81; the mean
        // must stay well below that (no energy gain) and decay as the liquid settles.
        assert!(peak < 9.81, "{relaxation:?}: energy peaked at {peak}");
        let end = kinetic_energy(&world);
        assert!(
            end < 0.3 * peak,
            "{relaxation:?}: energy {end} did not decay from {peak}"
        );
        // The column has spread over the floor.
        let max_x = world
            .particles()
            .positions()
            .iter()
            .map(|p| p.x)
            .fold(0.0, f32::max);
        assert!(
            max_x > 1.0,
            "{relaxation:?}: liquid did not flow (max x {max_x})"
        );
    }
}

/// Total momentum `Σv` of a world without walls and gravity.
fn momentum(world: &FluidWorld) -> Vec2 {
    world.particles().velocities().iter().copied().sum()
}

#[test]
fn pair_forces_conserve_momentum_in_both_modes() {
    for relaxation in [Relaxation::Jacobi, Relaxation::GaussSeidel] {
        let params = FluidParams {
            relaxation,
            gravity: Vec2::ZERO,
            ..FluidParams::default()
        };
        let spacing = params.rest_spacing();
        let mut world = FluidWorld::new(params, Container::unbounded()).unwrap();
        let p = world.particles_mut();
        // At rest spacing: a compressed start would engage the displacement clamp, which is
        // not antisymmetric (documented on `relax_jacobi`).
        let a = p.spawn_disc(Vec2::new(-0.4, 0.0), 0.3, spacing).unwrap();
        let b = p.spawn_disc(Vec2::new(0.4, 0.05), 0.3, spacing).unwrap();
        for i in a {
            p.velocities_mut()[i] = Vec2::new(2.0, 0.0);
        }
        for i in b {
            p.velocities_mut()[i] = Vec2::new(-2.0, 0.3);
        }
        let start = momentum(&world);
        let n = world.particles().len() as f32;
        for _ in 0..120 {
            world.step(1.0 / 60.0).unwrap();
        }
        let end = momentum(&world);
        // Round-off only: a few ulps of 2 m/s per particle over 480 substeps.
        assert!(
            (end - start).length() < 1e-3 * n,
            "{relaxation:?}: momentum drifted from {start} to {end}"
        );
        assert!(kinetic_energy(&world).is_finite());
    }
}

#[test]
fn coincident_particles_separate_without_nan() {
    for count in [2usize, 50, 500] {
        let mut world = FluidWorld::new(
            FluidParams::default(),
            Container::aabb(Vec2::splat(-1.0), Vec2::splat(1.0)).unwrap(),
        )
        .unwrap();
        for _ in 0..count {
            world
                .particles_mut()
                .spawn(Vec2::new(0.2, -0.5), Vec2::ZERO)
                .unwrap();
        }
        for step in 0..600 {
            world.step(1.0 / 60.0).unwrap();
            assert_valid(&world, step);
        }
        let p = world.particles().positions();
        let distinct = p.iter().filter(|&&x| x != p[0]).count();
        assert_eq!(
            distinct,
            count - 1,
            "{count} coincident particles did not separate"
        );
        assert!(
            kinetic_energy(&world) < 1.0,
            "{count}: energy {}",
            kinetic_energy(&world)
        );
    }
}

#[test]
fn half_planes_hold_liquid_on_a_slope() {
    // A V-shaped valley of two tilted half-planes, plus side walls far away.
    let container = Container::aabb(Vec2::new(-3.0, -1.0), Vec2::new(3.0, 4.0))
        .unwrap()
        .with_half_plane(sph2d::HalfPlane::new(Vec2::ZERO, Vec2::new(1.0, 1.0)).unwrap())
        .with_half_plane(sph2d::HalfPlane::new(Vec2::ZERO, Vec2::new(-1.0, 1.0)).unwrap())
        .with_friction(0.3)
        .unwrap();
    let params = FluidParams::default();
    let spacing = params.rest_spacing();
    let mut world = FluidWorld::new(params, container).unwrap();
    world
        .particles_mut()
        .spawn_block(Vec2::new(-0.5, 1.0), Vec2::new(0.5, 1.8), spacing)
        .unwrap();
    for step in 0..600 {
        world.step(1.0 / 60.0).unwrap();
        assert_valid(&world, step);
    }
    // Everything ends in the valley: above both slopes and near the centre line.
    let p = world.particles().positions();
    assert!(p.iter().all(|x| x.y >= x.x.abs() - 1e-4));
    let mean_y = p.iter().map(|x| x.y).sum::<f32>() / p.len() as f32;
    assert!(
        mean_y < 1.0,
        "liquid did not run down the slopes: mean height {mean_y}"
    );
}

#[test]
fn friction_one_stops_sliding_friction_zero_slides() {
    let run = |mu: f32| {
        let params = FluidParams {
            gravity: Vec2::new(0.0, -9.81),
            ..FluidParams::default()
        };
        let walls = Container::unbounded()
            .with_half_plane(sph2d::HalfPlane::new(Vec2::ZERO, Vec2::Y).unwrap())
            .with_friction(mu)
            .unwrap();
        let mut world = FluidWorld::new(params, walls).unwrap();
        world
            .particles_mut()
            .spawn(Vec2::new(0.0, 0.001), Vec2::new(3.0, 0.0))
            .unwrap();
        for _ in 0..30 {
            world.step(1.0 / 60.0).unwrap();
        }
        world.particles().positions()[0].x
    };
    let slide = run(0.0);
    let stick = run(1.0);
    assert!(
        (slide - 1.5).abs() < 0.01,
        "free slip should travel 3 m/s × 0.5 s, got {slide}"
    );
    // The floor's boundary density holds the particle just off it, so friction acts as
    // Coulomb's law on the floor's push, which carries its weight: it decelerates at
    // least at μ·g and stops within v²/(2μg) = 0.46 m.
    let coulomb = 3.0 * 3.0 / (2.0 * 1.0 * 9.81);
    assert!(
        stick < coulomb + 0.05,
        "full friction should stop the particle within {coulomb} m, got {stick}"
    );
}

#[test]
fn scaled_params_give_a_scaled_simulation() {
    let scale = 100.0;
    let mut metres = dam_break(FluidParams::default(), 0.3);
    let mut pixels = dam_break(FluidParams::default().scaled(scale), 0.3 * scale);
    assert_eq!(metres.particles().len(), pixels.particles().len());
    for _ in 0..12 {
        metres.step(1.0 / 60.0).unwrap();
        pixels.step(1.0 / 60.0).unwrap();
    }
    // Identical up to f32 round-off, which a splashing flow amplifies about fourfold every
    // five frames (1e-5 px after one frame, 3e-4 px after ten): after 12 frames the mean
    // deviation stays below 1e-3·h, while any unscaled term would show up at once.
    let m = metres.particles().positions();
    let p = pixels.particles().positions();
    let mean_err = m
        .iter()
        .zip(p)
        .map(|(a, b)| (*a * scale - *b).length())
        .sum::<f32>()
        / m.len() as f32;
    let h_px = pixels.params().interaction_radius;
    assert!(mean_err < 1e-3 * h_px, "mean deviation {mean_err} px");
}

#[test]
fn large_time_steps_degrade_gracefully() {
    // One substep of 1/10 s: 24 times the default. The limiter and the displacement clamp
    // must keep it bounded: no NaN, nothing escapes, no energy beyond what the fall gives.
    let params = FluidParams {
        substeps: 1,
        ..FluidParams::default()
    };
    let mut world = dam_break(params, 0.5);
    let mut peak = 0.0f32;
    for step in 0..600 {
        world.step(0.1).unwrap();
        assert_valid(&world, step);
        peak = peak.max(kinetic_energy(&world));
    }
    assert!(
        peak < 9.81,
        "energy peaked at {peak} J/kg (the fall gives at most 9.81)"
    );
}

#[test]
fn a_tall_column_stays_bounded() {
    // 150 particles deep, in a box as wide as the column: far deeper than one relaxation
    // iteration at 240 Hz can hold incompressibly. It compresses and rebounds, but the
    // limiter must keep it from exploding.
    let params = FluidParams::default();
    let spacing = params.rest_spacing();
    let (w, hgt) = (12.0 * spacing, 150.0 * spacing);
    let walls = Container::aabb(Vec2::ZERO, Vec2::new(w, 1.5 * hgt)).unwrap();
    let mut world = FluidWorld::new(params, walls).unwrap();
    world
        .particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(w, hgt), spacing)
        .unwrap();
    let fall = 9.81 * hgt; // energy per mass if the whole column fell its own height
    for step in 0..1200 {
        world.step(1.0 / 60.0).unwrap();
        assert_valid(&world, step);
        assert!(
            kinetic_energy(&world) < fall,
            "step {step}: energy {}",
            kinetic_energy(&world)
        );
    }
    let max_speed = world
        .particles()
        .velocities()
        .iter()
        .map(|v| v.length())
        .fold(0.0, f32::max);
    assert!(max_speed < (2.0 * fall).sqrt(), "max speed {max_speed}");
}

#[test]
fn far_from_the_origin_the_step_still_works() {
    // 1e6·h from the origin f32 positions have a resolution of about 0.08·h, coarser than
    // a substep's motion, so the liquid barely moves there (documented on `Particles`:
    // keep the liquid near the origin, e.g. with a floating origin). The step must still
    // stay finite, inside the box and lose nothing.
    let h = FluidParams::default().interaction_radius;
    let origin = Vec2::splat(1e6 * h);
    let params = FluidParams::default();
    let spacing = params.rest_spacing();
    let walls = Container::aabb(origin, origin + Vec2::new(2.0, 2.0)).unwrap();
    let mut world = FluidWorld::new(params, walls).unwrap();
    let n = world
        .particles_mut()
        .spawn_block(origin, origin + Vec2::new(0.5, 1.0), spacing)
        .unwrap()
        .len();
    for step in 0..300 {
        world.step(1.0 / 60.0).unwrap();
        assert_valid(&world, step);
    }
    assert_eq!(world.particles().len(), n);
}
