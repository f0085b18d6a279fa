//! Hard cases: each runs for thousands of steps and asserts, after every step, that no
//! value is NaN or infinite, that no particle is lost or outside the container, and that
//! the kinetic energy stays below what the scene can supply; then its own expectation.

mod common;

use common::{assert_valid, kinetic_energy, Rng};
use sph2d::glam::Vec2;
use sph2d::{Container, Error, FluidParams, FluidWorld, HalfPlane, Relaxation};

const DT: f32 = 1.0 / 60.0;

fn tank(params: FluidParams, min: Vec2, max: Vec2) -> FluidWorld {
    FluidWorld::new(
        params,
        Container::aabb(min, max)
            .unwrap()
            .with_friction(0.1)
            .unwrap(),
    )
    .unwrap()
}

/// Steps `frames` frames of `dt`, checking the invariants after each; `max_ke` bounds the
/// mean kinetic energy per mass (J/kg). Returns the peak energy.
fn run(world: &mut FluidWorld, frames: usize, dt: f32, max_ke: f32) -> f32 {
    let n = world.particles().len();
    let mut peak = 0.0f32;
    for step in 0..frames {
        world.step(dt).unwrap();
        assert_eq!(world.particles().len(), n, "step {step}: particles lost");
        assert_valid(world, step);
        let ke = kinetic_energy(world);
        assert!(
            ke <= max_ke,
            "step {step}: kinetic energy {ke} J/kg > bound {max_ke}"
        );
        peak = peak.max(ke);
    }
    peak
}

/// Energy per mass a fall of `height` metres gives, with a safety margin of 50%.
fn fall_energy(height: f32) -> f32 {
    1.5 * 9.81 * height.max(0.1)
}

fn block(world: &mut FluidWorld, min: Vec2, max: Vec2) -> usize {
    let s = world.params().rest_spacing();
    world
        .particles_mut()
        .spawn_block(min, max, s)
        .unwrap()
        .len()
}

fn mean_y(world: &FluidWorld) -> f32 {
    let p = world.particles().positions();
    p.iter().map(|x| x.y).sum::<f32>() / p.len().max(1) as f32
}

#[test]
fn all_particles_spawned_at_one_point() {
    let mut w = tank(FluidParams::default(), Vec2::ZERO, Vec2::splat(2.0));
    for _ in 0..400 {
        w.particles_mut()
            .spawn(Vec2::new(1.0, 1.0), Vec2::ZERO)
            .unwrap();
    }
    // The clump holds enormous pressure: it opens over a few substeps (relaxation moves a
    // particle at most MAX_DISPLACEMENT·h = 0.02 m per substep, 4.8 m/s at the default 4
    // substeps, 7.2 at 6) into a burst of spray (measured at 6 substeps: about 23 m/s rms,
    // 260 J/kg); bounded by 28 m/s here, then it must come to rest as a puddle.
    let peak = run(&mut w, 2000, DT, 400.0);
    assert!(peak > 1.0, "the clump never opened");
    // The clump spread out into a puddle: no two particles share a position any more.
    let mut p: Vec<(u32, u32)> = w
        .particles()
        .positions()
        .iter()
        .map(|v| (v.x.to_bits(), v.y.to_bits()))
        .collect();
    p.sort_unstable();
    p.dedup();
    assert_eq!(p.len(), 400);
    assert!(
        kinetic_energy(&w) < 0.01,
        "not at rest: {}",
        kinetic_energy(&w)
    );
}

#[test]
fn two_coincident_particles() {
    let mut w = tank(FluidParams::default(), Vec2::ZERO, Vec2::splat(1.0));
    w.particles_mut()
        .spawn(Vec2::splat(0.5), Vec2::ZERO)
        .unwrap();
    w.particles_mut()
        .spawn(Vec2::splat(0.5), Vec2::ZERO)
        .unwrap();
    // The pair falls bound as a dimer a hundredth of `h` apart (Clavet's rest tension
    // holds an isolated pair nearly together); where it lands, the floor's density turns
    // that tension into pressure and the two spring apart. The frame of the landing holds
    // that released energy on top of the fall's: 7.8 J/kg at the defaults (4.9 from the
    // fall), gone within six frames. Twice the fall energy still catches an explosion.
    run(&mut w, 2000, DT, 2.0 * 9.81 * 0.5);
    let p = w.particles().positions();
    assert_ne!(p[0], p[1]);
    assert!(
        kinetic_energy(&w) < 1e-3,
        "the pair buzzes: {}",
        kinetic_energy(&w)
    );
}

#[test]
fn a_column_200_particles_deep_at_default_settings() {
    let params = FluidParams::default();
    let s = params.rest_spacing();
    let (width, height) = (10.0 * s, 200.0 * s);
    let mut w = tank(params, Vec2::ZERO, Vec2::new(width, 1.5 * height));
    block(&mut w, Vec2::ZERO, Vec2::new(width, height));
    run(&mut w, 2000, DT, fall_energy(height));
    let top = w
        .particles()
        .positions()
        .iter()
        .map(|p| p.y)
        .fold(0.0, f32::max);
    assert!(
        top < 1.2 * height,
        "the column erupted to {top} (was {height})"
    );
}

#[test]
fn a_tenth_of_a_second_per_frame() {
    let mut w = tank(FluidParams::default(), Vec2::ZERO, Vec2::new(2.0, 1.5));
    block(&mut w, Vec2::ZERO, Vec2::new(0.5, 1.0));
    run(&mut w, 2000, 0.1, fall_energy(1.0));
    assert!(
        mean_y(&w) < 0.4,
        "did not settle: mean height {}",
        mean_y(&w)
    );
}

#[test]
fn very_high_stiffness() {
    let params = FluidParams {
        stiffness: 1e6,
        near_stiffness: 2e6,
        ..FluidParams::default()
    };
    let mut w = tank(params, Vec2::ZERO, Vec2::new(2.0, 1.5));
    block(&mut w, Vec2::ZERO, Vec2::new(0.5, 1.0));
    run(&mut w, 2000, DT, fall_energy(1.0));
}

#[test]
fn very_high_viscosity() {
    let params = FluidParams {
        viscosity_linear: 1e4,
        viscosity_quadratic: 1e4,
        ..FluidParams::default()
    };
    let mut w = tank(params, Vec2::ZERO, Vec2::new(2.0, 1.5));
    block(&mut w, Vec2::ZERO, Vec2::new(0.5, 1.0));
    run(&mut w, 2000, DT, fall_energy(1.0));
    let max_speed = w
        .particles()
        .velocities()
        .iter()
        .map(|v| v.length())
        .fold(0.0, f32::max);
    assert!(
        max_speed < 0.5,
        "a very viscous liquid still moves at {max_speed} m/s"
    );
}

#[test]
fn thrown_at_100_h_per_second_into_a_wall() {
    let params = FluidParams::default();
    let speed = 100.0 * params.interaction_radius;
    let mut w = tank(params, Vec2::ZERO, Vec2::new(2.0, 1.0));
    let n = block(&mut w, Vec2::new(0.5, 0.2), Vec2::new(1.0, 0.7));
    for v in w.particles_mut().velocities_mut() {
        *v = Vec2::new(speed, 0.0);
    }
    run(&mut w, 2000, DT, 0.5 * speed * speed + fall_energy(1.0));
    assert_eq!(w.particles().len(), n);
}

#[test]
fn one_particle() {
    let mut w = tank(FluidParams::default(), Vec2::ZERO, Vec2::splat(1.0));
    w.particles_mut()
        .spawn(Vec2::new(0.3, 0.8), Vec2::new(0.5, 0.0))
        .unwrap();
    run(&mut w, 2000, DT, fall_energy(0.8));
    // It rests on the floor, held a twentieth of a spacing off it by the floor's boundary
    // density (its near-pressure; see `step::WallSamples`).
    let p = w.particles().positions()[0];
    let s = w.params().rest_spacing();
    assert!(
        p.y >= 0.0 && p.y < 0.1 * s,
        "a lone particle should rest on the floor, is at {p}"
    );
}

#[test]
fn zero_particles() {
    let mut w = tank(FluidParams::default(), Vec2::ZERO, Vec2::splat(1.0));
    run(&mut w, 2000, DT, 0.0);
    assert!(w.particles().is_empty());
    assert_eq!(w.stats().neighbor_pairs, 0);
}

fn far_away(origin: Vec2) {
    let mut w = tank(FluidParams::default(), origin, origin + Vec2::new(2.0, 2.0));
    block(&mut w, origin, origin + Vec2::new(0.5, 1.0));
    run(&mut w, 2000, DT, fall_energy(1.0));
}

#[test]
fn far_from_the_origin_positive() {
    far_away(Vec2::splat(1e6 * FluidParams::default().interaction_radius));
}

#[test]
fn far_from_the_origin_negative() {
    far_away(Vec2::splat(
        -1e6 * FluidParams::default().interaction_radius,
    ));
}

#[test]
fn a_drop_from_great_height() {
    let height = 200.0;
    let mut w = tank(
        FluidParams::default(),
        Vec2::ZERO,
        Vec2::new(2.0, height + 1.0),
    );
    block(&mut w, Vec2::new(0.7, height), Vec2::new(1.3, height + 0.5));
    // ~6.4 s of free fall to 63 m/s, then the splash.
    run(&mut w, 2000, DT, fall_energy(height + 0.5));
    assert!(
        mean_y(&w) < 0.5,
        "the liquid did not land: mean height {}",
        mean_y(&w)
    );
}

#[test]
fn near_zero_gravity() {
    let params = FluidParams {
        gravity: Vec2::new(0.0, -1e-6),
        ..FluidParams::default()
    };
    let mut w = tank(params, Vec2::splat(-2.0), Vec2::splat(2.0));
    let s = w.params().rest_spacing();
    w.particles_mut().spawn_disc(Vec2::ZERO, 0.4, s).unwrap();
    run(&mut w, 2000, DT, 1.0);
    // Cohesion keeps it one drop near where it started.
    let far = w
        .particles()
        .positions()
        .iter()
        .filter(|p| p.length() > 0.8)
        .count();
    assert_eq!(far, 0, "{far} particles drifted away from the drop");
}

#[test]
fn a_sudden_gravity_flip() {
    let mut w = tank(FluidParams::default(), Vec2::ZERO, Vec2::new(1.5, 1.5));
    block(&mut w, Vec2::ZERO, Vec2::new(1.5, 0.4));
    run(&mut w, 600, DT, fall_energy(0.4));
    let mut params = w.params().clone();
    params.gravity = -params.gravity;
    w.set_params(params).unwrap();
    run(&mut w, 1400, DT, fall_energy(1.5));
    assert!(
        mean_y(&w) > 1.1,
        "the liquid did not move to the ceiling: {}",
        mean_y(&w)
    );
}

#[test]
fn removing_half_the_particles_mid_run() {
    let mut w = tank(FluidParams::default(), Vec2::ZERO, Vec2::new(2.0, 1.5));
    let n = block(&mut w, Vec2::ZERO, Vec2::new(0.6, 1.2));
    run(&mut w, 300, DT, fall_energy(1.2));
    let removed = w.particles_mut().remove_where(|i, _, _| i % 2 == 0);
    assert_eq!(removed, n.div_ceil(2));
    assert_eq!(w.particles().len(), n - removed);
    run(&mut w, 1700, DT, fall_energy(1.5));
}

#[test]
fn spawning_into_an_already_compressed_region() {
    let mut w = tank(FluidParams::default(), Vec2::ZERO, Vec2::new(1.0, 1.5));
    block(&mut w, Vec2::ZERO, Vec2::new(1.0, 0.5));
    run(&mut w, 300, DT, fall_energy(0.5));
    // 200 more particles right inside the settled bulk, on top of the others.
    let mut rng = Rng::new(11);
    for _ in 0..200 {
        let p = Vec2::new(rng.range(0.3, 0.7), rng.range(0.1, 0.3));
        w.particles_mut().spawn(p, Vec2::ZERO).unwrap();
    }
    // The overlap pushes the liquid up by about its extra volume, and the relaxation
    // expels the overlapping particles at up to its speed cap (MAX_DISPLACEMENT·h per
    // substep: 4.8 m/s at the default 4 substeps, 7.2 at 6; measured at 6, up to about
    // 49 J/kg over the pool in the first frames):
    // bounded, no explosion.
    run(&mut w, 1700, DT, fall_energy(1.5) + 0.5 * 8.0 * 8.0);
    assert!(
        kinetic_energy(&w) < 0.05,
        "still churning: {}",
        kinetic_energy(&w)
    );
}

#[test]
fn a_non_finite_value_injected() {
    let mut w = tank(FluidParams::default(), Vec2::ZERO, Vec2::new(2.0, 1.5));
    block(&mut w, Vec2::ZERO, Vec2::new(0.5, 1.0));
    run(&mut w, 100, DT, fall_energy(1.0));
    let before = w.particles().clone();
    w.particles_mut().positions_mut()[17].x = f32::NAN;
    let err = w.step(DT).unwrap_err();
    assert_eq!(
        err,
        Error::NonFiniteState {
            particle: 17,
            field: "position"
        }
    );
    w.particles_mut().positions_mut()[17] = before.positions()[17];
    assert_eq!(
        w.particles().positions(),
        before.positions(),
        "a failed step changed state"
    );
    assert_eq!(w.particles().velocities(), before.velocities());
    run(&mut w, 1900, DT, fall_energy(1.0));
}

#[test]
fn pixel_units() {
    // 100 px per metre: the same scene in pixels stays as stable.
    let params = FluidParams::default().scaled(100.0);
    let mut w = tank(params, Vec2::ZERO, Vec2::new(200.0, 150.0));
    block(&mut w, Vec2::ZERO, Vec2::new(50.0, 100.0));
    run(&mut w, 2000, DT, 100.0 * 100.0 * fall_energy(1.0));
}

#[test]
fn gauss_seidel_at_high_stiffness() {
    let params = FluidParams {
        relaxation: Relaxation::GaussSeidel,
        stiffness: 3000.0,
        near_stiffness: 6000.0,
        ..FluidParams::default()
    };
    let mut w = tank(params, Vec2::ZERO, Vec2::new(2.0, 1.5));
    block(&mut w, Vec2::ZERO, Vec2::new(0.5, 1.0));
    run(&mut w, 2000, DT, fall_energy(1.0) + 20.0);
}

#[test]
fn most_substeps_and_iterations() {
    let params = FluidParams {
        substeps: sph2d::MAX_SUBSTEPS,
        relaxation_iterations: 8,
        ..FluidParams::default()
    };
    let mut w = tank(params, Vec2::ZERO, Vec2::new(1.0, 1.0));
    block(&mut w, Vec2::ZERO, Vec2::new(0.3, 0.6));
    run(&mut w, 1000, DT, fall_energy(0.6));
}

#[test]
fn zero_stiffness_is_a_gas_of_points() {
    let params = FluidParams {
        stiffness: 0.0,
        near_stiffness: 0.0,
        viscosity_linear: 0.0,
        viscosity_quadratic: 0.0,
        ..FluidParams::default()
    };
    let mut w = tank(params, Vec2::ZERO, Vec2::new(1.0, 1.0));
    block(&mut w, Vec2::new(0.2, 0.2), Vec2::new(0.6, 0.8));
    run(&mut w, 2000, DT, fall_energy(0.8));
}

#[test]
fn a_sharp_wedge_does_not_leak() {
    // A 20° wedge opening upwards: both walls meet at the origin.
    let (s, c) = 10f32.to_radians().sin_cos();
    let walls = Container::aabb(Vec2::new(-2.0, -1.0), Vec2::new(2.0, 4.0))
        .unwrap()
        .with_half_plane(HalfPlane::new(Vec2::ZERO, Vec2::new(c, s)).unwrap())
        .with_half_plane(HalfPlane::new(Vec2::ZERO, Vec2::new(-c, s)).unwrap());
    let mut w = FluidWorld::new(FluidParams::default(), walls).unwrap();
    let sp = w.params().rest_spacing();
    w.particles_mut()
        .spawn_block(Vec2::new(-0.15, 1.0), Vec2::new(0.15, 2.5), sp)
        .unwrap();
    run(&mut w, 2000, DT, fall_energy(2.5));
    assert!(w.particles().positions().iter().all(|p| p.y >= -1e-4));
}

/// Regression (octet passes): a list entry that has moved far beyond `h` (here 1e12 away,
/// with a huge relative velocity) is outside the kernel and must add nothing. Before its
/// offset was zeroed, `(v·d/h)²` overflowed and `0·∞` made the viscosity NaN.
#[test]
fn far_stale_list_entry_adds_nothing_to_viscosity() {
    use sph2d::{step, Neighbors, SpatialHash};
    let h = 0.1;
    let mut pos = vec![Vec2::ZERO, Vec2::new(0.05, 0.0)];
    let mut grid = SpatialHash::new();
    grid.build(&pos, h);
    let mut lists = Neighbors::new();
    lists.build(&grid, &pos, h).unwrap();
    assert_eq!(lists.of(0).to_vec(), [1]);
    pos[1] = Vec2::new(1e12, 0.0);
    let vel = vec![Vec2::new(1e10, 0.0), Vec2::ZERO];
    let mut out = vec![Vec2::ZERO; 2];
    let mut scratch = step::PairScratch::new();
    let ctx = step::PairContext {
        neighbors: &lists,
        h,
        dt: 0.01,
    };
    step::apply_viscosity(&ctx, &pos, &vel, &mut out, 0.5, 0.5, &mut scratch);
    assert_eq!(out, vel, "an entry beyond h changed the velocities");
}
