//! Issue 22 ("Break it on purpose"), the coupling's classes: fast bodies passing through
//! the liquid (3), first-frame emitters tunnelling (4), the broad-phase path differing from
//! the full scan (5), stickiness pushing particles out of their container (6); and a
//! property test over random rapier scenes.
#![cfg(feature = "rapier")]

use std::f32::consts::{PI, TAU};

use proptest::prelude::*;
use rapier2d::prelude::*;
use sph2d::coupling::CouplingParams;
use sph2d::effects::{Emitter, EmitterShape, Stickiness};
use sph2d::glam::Vec2;
use sph2d::{Container, FluidParams, FluidWorld, HalfPlane};

mod common;
use common::rapier_scene::{Scene, DT};

fn h() -> f32 {
    FluidParams::default().interaction_radius
}

/// A weightless liquid in an unbounded world with a block `min..max` of it at rest.
fn weightless_block(min: Vec2, max: Vec2) -> FluidWorld {
    let p = FluidParams {
        gravity: Vec2::ZERO,
        ..FluidParams::default()
    };
    let s = p.rest_spacing();
    let mut fluid = FluidWorld::new(p, Container::unbounded()).unwrap();
    fluid.particles_mut().spawn_block(min, max, s).unwrap();
    fluid
}

/// The paddle shapes: a thin box (0.05·h thick), a thin capsule and a segment (a curve),
/// each 1 m tall.
fn paddles() -> Vec<(&'static str, ColliderBuilder)> {
    let t = 0.05 * h();
    vec![
        ("thin cuboid", ColliderBuilder::cuboid(0.5 * t, 0.5)),
        ("capsule", ColliderBuilder::capsule_y(0.5, 0.5 * t)),
        (
            "segment",
            ColliderBuilder::segment(Vec2::new(0.0, -0.5), Vec2::new(0.0, 0.5)),
        ),
    ]
}

/// A kinematic paddle from `x = 0.2` moves `speed·DT` along +x in one frame through a block
/// of liquid `x ∈ [0.5, 1.5]`: returns how many particles it swept over, and how many of
/// those it left behind it (passed through).
fn paddle_left_behind(paddle: ColliderBuilder, speed: f32) -> (usize, usize) {
    let mut scene = Scene::uncapped(weightless_block(Vec2::new(0.5, 0.0), Vec2::new(1.5, 0.4)));
    let start = Vec2::new(0.2, 0.2);
    let b = scene.body(
        RigidBodyBuilder::kinematic_position_based().translation(start),
        paddle,
    );
    scene.step(); // at rest: the coupling learns the pose
    let end = start + Vec2::new(speed * DT, 0.0);
    scene.physics.bodies[b].set_next_kinematic_translation(end);
    let before = scene.fluid.particles().positions().to_vec();
    scene.step();
    let reached = scene.physics.bodies[b].translation();
    assert!(
        (reached - end).length() < 1e-3,
        "paddle at {reached}, not {end}"
    );
    let swept = before.iter().filter(|p| p.x < end.x).count();
    let behind = scene
        .fluid
        .particles()
        .positions()
        .iter()
        .filter(|p| p.x < end.x && (p.y - start.y).abs() < 0.45)
        .count();
    (swept, behind)
}

/// Issue 22, class 3 (fast bodies pass through the liquid): a paddle at 50, 200 and
/// 1000 m/s — a thin box, a capsule, a segment — pushes every particle it sweeps over
/// ahead of it; none is left behind it.
#[test]
fn fast_paddle_leaves_no_particle_behind() {
    let mut failures = Vec::new();
    for (name, paddle) in paddles() {
        for speed in [50.0f32, 200.0, 1000.0] {
            let (swept, behind) = paddle_left_behind(paddle.clone(), speed);
            eprintln!("{name} at {speed} m/s: swept {swept}, left behind {behind}");
            assert!(swept > 100, "{name} at {speed}: swept only {swept}");
            if behind > 0 {
                failures.push(format!("{name} at {speed} m/s: {behind} of {swept}"));
            }
        }
    }
    assert!(failures.is_empty(), "left behind: {failures:?}");
}

/// Issue 22, class 3: a big ball thrown at 200 and 1000 m/s through a block leaves no
/// particle inside it.
#[test]
fn fast_ball_leaves_no_particle_inside() {
    for speed in [50.0f32, 200.0, 1000.0] {
        let mut scene = Scene::uncapped(weightless_block(Vec2::new(0.5, 0.0), Vec2::new(1.5, 0.4)));
        let start = Vec2::new(0.0, 0.2);
        let b = scene.body(
            RigidBodyBuilder::kinematic_position_based().translation(start),
            ColliderBuilder::ball(0.3),
        );
        scene.step();
        // Move `speed·DT`, at most 1 m: into the middle of the block (50 m/s: 0.83 m), or
        // 1 m, its centre at `x = 1` inside the block (200 and 1000 m/s, capped).
        let end = start + Vec2::new((speed * DT).min(1.0), 0.0);
        scene.physics.bodies[b].set_next_kinematic_translation(end);
        scene.step();
        let depth = scene.max_penetration();
        assert!(depth < 0.05 * h(), "{speed} m/s: a particle {depth} m deep");
    }
}

/// A one-sided blade of length `0.5` m from a pivot at the origin (its body's centre of
/// mass is the pivot), at rest for a frame, then turned by `turn` radians in one frame
/// through a cluster of liquid at polar angles 3°–70°, radii 0.1–0.45 m. Returns how many
/// particles within its reach there are, how many of those are behind the blade at the end
/// (passed through: ahead of it means at a polar angle in `(0, π)` from the blade for a
/// turn counterclockwise, in `(π, 2π)` for one clockwise), and how many particles are left
/// in the cluster's sector (polar angles 3°–70°, radii 0.1–0.42 m), which every turn of
/// the blade sweeps over.
fn blade_left_behind(
    blade: ColliderBuilder,
    turn: f32,
    velocity_based: bool,
) -> (usize, usize, usize) {
    let mut scene = Scene::uncapped(weightless_block(
        Vec2::new(0.1, 0.02),
        Vec2::new(0.42, 0.35),
    ));
    // rapier integrates rotations linearized (`atan(ω·dt/n)` per substep) and caps them
    // at 45° a frame unless allowed: many substeps and fast rotation allowed for the spins.
    let n = 32;
    scene.physics.integration_parameters.num_solver_iterations = n;
    scene
        .coupling
        .set_params(CouplingParams {
            rapier_substeps: n as u32,
            ..Default::default()
        })
        .unwrap();
    let body = if velocity_based {
        RigidBodyBuilder::kinematic_velocity_based().allow_fast_rotation(true)
    } else {
        RigidBodyBuilder::kinematic_position_based()
    };
    let b = scene.body(
        body.additional_mass_properties(MassProperties::new(Vec2::ZERO, 1.0, 1.0)),
        blade.density(0.0),
    );
    scene.step();
    let com = scene.physics.bodies[b].center_of_mass();
    assert!(
        com.length() < 1e-6,
        "the pivot is not the centre of mass: {com}"
    );
    if velocity_based {
        let n = n as f32;
        scene.physics.bodies[b].set_angvel(n / DT * (turn / n).tan(), true);
    } else {
        scene.physics.bodies[b].set_next_kinematic_rotation(Rotation::new(turn));
    }
    scene.step();
    let angle = scene.physics.bodies[b].rotation().angle();
    assert!(
        ((angle - turn).rem_euclid(TAU) + 1e-2).rem_euclid(TAU) < 2e-2,
        "blade at {angle}, expected {turn}"
    );
    let reach = scene
        .fluid
        .particles()
        .positions()
        .iter()
        .filter(|p| p.length() > 0.05 && p.length() < 0.45);
    let (mut n, mut behind) = (0, 0);
    for p in reach {
        n += 1;
        let psi = (p.y.atan2(p.x) - angle).rem_euclid(TAU);
        if (psi > PI) == (turn > 0.0) {
            behind += 1;
        }
    }
    let left = scene
        .fluid
        .particles()
        .positions()
        .iter()
        .filter(|p| {
            let a = p.y.atan2(p.x).to_degrees();
            p.length() > 0.1 && p.length() < 0.42 && a > 3.0 && a < 70.0
        })
        .count();
    (n, behind, left)
}

fn blades() -> Vec<(&'static str, ColliderBuilder)> {
    let t = 0.05 * h();
    vec![
        (
            "thin cuboid",
            ColliderBuilder::cuboid(0.25, 0.5 * t).translation(Vec2::new(0.25, 0.0)),
        ),
        (
            "capsule",
            ColliderBuilder::capsule_x(0.25, 0.5 * t).translation(Vec2::new(0.25, 0.0)),
        ),
        (
            "segment",
            ColliderBuilder::segment(Vec2::ZERO, Vec2::new(0.5, 0.0)),
        ),
    ]
}

/// Issue 22, class 3: a blade turned 90°, 150° and 170° in one frame (a kinematic body
/// given its next rotation) pushes the particles it sweeps over ahead of it.
#[test]
fn blade_turned_up_to_170_degrees_in_a_frame_leaves_no_particle_behind() {
    let mut failures = Vec::new();
    for (name, blade) in blades() {
        for degrees in [90.0f32, 150.0, 170.0] {
            let (n, behind, _) = blade_left_behind(blade.clone(), degrees.to_radians(), false);
            eprintln!("{name} turned {degrees}°: {behind} of {n} behind");
            assert!(n > 20, "{name}: only {n} particles in reach");
            if behind > 0 {
                failures.push(format!("{name} {degrees}°: {behind} of {n}"));
            }
        }
    }
    assert!(failures.is_empty(), "left behind: {failures:?}");
}

/// Issue 22, class 3: a blade spun clockwise by its angular velocity through several turns
/// in one frame (1.3, 2.4 and 3.2 turns; rapier with 32 substeps, the coupling told so by
/// `rapier_substeps`, fast rotation allowed) leaves no particle behind it, and none in the
/// cluster's sector, which it sweeps over in every turn. The shortest arc between the
/// frame's two poses (108°, 144° and 72° clockwise from 0) never
/// reaches the cluster at 3°–70°: a coupling sweeping only that arc leaves the whole
/// cluster in place, and one that sweeps too few turns leaves it where a turn passed
/// through it (the last turn pushes everything it meets out of the sector).
#[test]
fn blade_spun_several_turns_in_a_frame_leaves_no_particle_behind() {
    let mut failures = Vec::new();
    for (name, blade) in blades() {
        for turns in [1.3f32, 2.4, 3.2] {
            let (n, behind, left) = blade_left_behind(blade.clone(), -turns * TAU, true);
            eprintln!(
                "{name} spun {turns} turns: {behind} of {n} behind, {left} left in the sector"
            );
            assert!(n > 20, "{name}: only {n} particles in reach");
            if behind > 0 || left > 0 {
                failures.push(format!(
                    "{name} {turns} turns: {behind} of {n}, {left} left"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "left behind: {failures:?}");
}

/// A segment blade of 0.5 m from its pivot (the centre of mass, a kinematic body with fast
/// rotation allowed), at rest for a frame in rapier with its default 4 substeps, then spun
/// at `ω·dt = w` for a frame, the coupling told `rapier_substeps = substeps`. The liquid is
/// a weightless cluster (radii 0.05–0.48 m) in the sector rapier's blade does not pass over:
/// from 4° past `4·atan(w/4)` to 355°. Returns rapier's real turn over the frame, the
/// cluster's particles, and how many particle–blade contacts the coupling found in the
/// frame (none unless it swept the blade over the cluster), with the fastest particle's
/// speed after the frame.
fn spin_past_a_cluster(w: f32, substeps: u32) -> (f32, usize, usize, f32) {
    let real_expected = 4.0 * (w / 4.0).atan();
    let mut scene = Scene::uncapped(weightless_block(Vec2::splat(-0.45), Vec2::splat(0.45)));
    scene
        .coupling
        .set_params(CouplingParams {
            rapier_substeps: substeps,
            ..Default::default()
        })
        .unwrap();
    let b = scene.body(
        RigidBodyBuilder::kinematic_velocity_based()
            .allow_fast_rotation(true)
            .additional_mass_properties(MassProperties::new(Vec2::ZERO, 1.0, 1.0)),
        ColliderBuilder::segment(Vec2::ZERO, Vec2::new(0.5, 0.0)).density(0.0),
    );
    let (from, to) = (real_expected + 4f32.to_radians(), 355f32.to_radians());
    scene.fluid.particles_mut().remove_where(|_, p, _| {
        let a = p.y.atan2(p.x).rem_euclid(TAU);
        !(p.length() > 0.05 && p.length() < 0.48 && a > from && a < to)
    });
    scene.step();
    scene.physics.bodies[b].set_angvel(w / DT, true);
    scene.step();
    // rapier's real turn: each of its substeps turns less than π/2, so the frame less than
    // 2π, and the end pose tells it.
    let real = scene.physics.bodies[b].rotation().angle().rem_euclid(TAU);
    let fastest = scene
        .fluid
        .particles()
        .velocities()
        .iter()
        .map(|v| v.length())
        .fold(0.0f32, f32::max);
    let contacts = scene.coupling.report().contacts;
    (real, scene.fluid.particles().len(), contacts, fastest)
}

/// Finding 1 of the review of rotation-following sweeps: rapier (default 4 substeps, fast
/// rotation allowed) turns a body spinning at `ω·dt = 12`, `20` and `40` by only
/// `4·atan(ω·dt/4)` = 5.00, 5.49 and 5.88 rad in a frame, less than a whole turn; the
/// coupling (default `rapier_substeps = 4`) must sweep that turn, not the `ω·dt` one
/// (11.28, 18.06 and 37.30 rad, whole turns that did not happen). The blade never meets a
/// cluster of liquid in the sector it did not pass over: no contact. The control: told
/// `rapier_substeps = 1024`, the coupling assumes about `ω·dt` (the old behaviour), sweeps
/// the blade over the cluster, finds contacts and flings particles.
#[test]
fn fast_spin_with_default_rapier_substeps_sweeps_only_the_real_turn() {
    let mut failures = Vec::new();
    for w in [12.0f32, 20.0, 40.0] {
        let real_expected = 4.0 * (w / 4.0).atan();
        let (real, n, contacts, fastest) = spin_past_a_cluster(w, 4);
        let (_, _, control, flung) = spin_past_a_cluster(w, 1024);
        eprintln!(
            "ω·dt = {w}: rapier turned {real:.3} rad (4·atan(ω·dt/4) = {real_expected:.3}); \
             {n} particles, {contacts} contacts, fastest {fastest} m/s \
             (assuming ω·dt: {control} contacts, fastest {flung} m/s)"
        );
        assert!(
            (real - real_expected).abs() < 1e-3,
            "ω·dt = {w}: rapier turned {real}, expected {real_expected}"
        );
        assert!(n > 5, "ω·dt = {w}: only {n} particles in the sector");
        assert!(
            control > 0,
            "ω·dt = {w}: the control did not sweep the cluster"
        );
        if contacts > 0 {
            failures.push(format!("ω·dt = {w}: {contacts} contacts"));
        }
    }
    assert!(
        failures.is_empty(),
        "swept where the blade did not go: {failures:?}"
    );
}

/// Issue 22, class 3: a thick paddle on an arm, off its body's centre of mass (a paddle
/// wheel's blade from 0.2 to 0.5 m off the pivot, 0.08 m thick), swung 90°, 150° and 170° in
/// one frame through a block of liquid: every particle in the part of its path it swept over
/// was pushed ahead, none is left behind, and none is inside it. Liquid that flows into the
/// wake round the blade's ends within the frame is not counted: with 4 substeps a particle
/// carried at the blade's inner end (0.21 m off the pivot) was pushed out to 0.27 m, inside
/// the measured sector, after the blade had passed (the test counted every particle in the
/// sector after the frame until then).
#[test]
fn paddle_on_an_arm_swung_up_to_170_degrees_leaves_no_particle_behind() {
    let mut failures = Vec::new();
    for degrees in [90.0f32, 150.0, 170.0] {
        let mut scene =
            Scene::uncapped(weightless_block(Vec2::new(-0.6, -0.6), Vec2::new(0.6, 0.6)));
        let b = scene.body(
            RigidBodyBuilder::kinematic_position_based()
                .additional_mass_properties(MassProperties::new(Vec2::ZERO, 1.0, 1.0)),
            ColliderBuilder::cuboid(0.15, 0.04)
                .translation(Vec2::new(0.35, 0.0))
                .density(0.0),
        );
        // Clear the paddle's spot.
        let (shape, pose) = {
            let c = scene.physics.colliders.iter().next().unwrap().1;
            (c.shape().clone_dyn(), *c.position())
        };
        scene
            .fluid
            .particles_mut()
            .remove_where(|_, x, _| shape.distance_to_point(&pose, x, true) < 0.02);
        scene.step();
        let theta = degrees.to_radians();
        scene.physics.bodies[b].set_next_kinematic_rotation(Rotation::new(theta));
        // The middle of the swept annulus sector, clear of its edges.
        let in_path = |p: &Vec2| {
            let (r, a) = (p.length(), p.y.atan2(p.x).rem_euclid(TAU));
            r > 0.25 && r < 0.45 && a > 15f32.to_radians() && a < theta - 15f32.to_radians()
        };
        // The particles in the path, by handle (a step may reorder them).
        let particles = scene.fluid.particles_mut();
        particles.enable_handles();
        let inside: Vec<usize> = (0..particles.len())
            .filter(|&i| in_path(&particles.positions()[i]))
            .collect();
        let swept: Vec<_> = inside
            .into_iter()
            .map(|i| particles.handle(i).unwrap())
            .collect();
        let before = swept.len();
        scene.step();
        let particles = scene.fluid.particles();
        let after = swept
            .iter()
            .filter(|&&h| in_path(&particles.positions()[particles.index_of(h).unwrap()]))
            .count();
        let depth = scene.max_penetration();
        eprintln!(
            "arm swung {degrees}°: {after} of {before} left in its path, deepest inside {depth} m"
        );
        assert!(
            before > 20,
            "{degrees}°: only {before} particles in the path"
        );
        if after > 0 || depth >= 0.05 * h() {
            failures.push(format!(
                "{degrees}°: {after} of {before} left, {depth} m deep"
            ));
        }
    }
    assert!(failures.is_empty(), "left behind: {failures:?}");
}

/// Emits into `fluid` for `frames` frames above a thin floor at `y = 0` (`floor`), and
/// returns the lowest particle's height over all frames.
fn lowest_over_frames(fluid: FluidWorld, floor: ColliderBuilder, frames: usize) -> f32 {
    let mut scene = Scene::uncapped(fluid);
    scene.fixed(floor);
    let mut lowest = f32::MAX;
    for _ in 0..frames {
        scene.step();
        for p in scene.fluid.particles().positions() {
            lowest = lowest.min(p.y);
        }
    }
    lowest
}

/// Issue 22, class 4 (first-frame emitters tunnel): point and segment emitters at 50, 200
/// and 1000 m/s into an empty world, 0.3 m above a thin box floor (0.05·h), a segment floor
/// and a polyline floor: no particle gets below the floor, in the first frame or later.
#[test]
fn first_frame_emission_into_an_empty_world_does_not_cross_a_thin_floor() {
    let t = 0.05 * h();
    let floors = || {
        vec![
            (
                "thin cuboid",
                ColliderBuilder::cuboid(5.0, 0.5 * t),
                -0.5 * t,
            ),
            (
                "segment",
                ColliderBuilder::segment(Vec2::new(-5.0, 0.0), Vec2::new(5.0, 0.0)),
                0.0,
            ),
            (
                "polyline",
                ColliderBuilder::polyline(
                    vec![
                        Vec2::new(-5.0, 0.0),
                        Vec2::new(0.0, 0.0),
                        Vec2::new(5.0, 0.0),
                    ],
                    None,
                ),
                0.0,
            ),
        ]
    };
    let mut failures = Vec::new();
    for speed in [50.0f32, 200.0, 1000.0] {
        for segment_emitter in [false, true] {
            for (name, floor, bottom) in floors() {
                let mut fluid =
                    FluidWorld::new(FluidParams::default(), Container::unbounded()).unwrap();
                let shape = if segment_emitter {
                    EmitterShape::Segment(Vec2::new(-0.2, 0.3), Vec2::new(0.2, 0.3))
                } else {
                    EmitterShape::Point(Vec2::new(0.0, 0.3))
                };
                let rate = if segment_emitter { 6000.0 } else { 1200.0 };
                fluid
                    .add_emitter(Emitter::new(shape, Vec2::new(0.3, -speed), rate).unwrap())
                    .unwrap();
                let lowest = lowest_over_frames(fluid, floor, 3);
                if lowest < bottom {
                    failures.push(format!(
                        "{name}, {} emitter at {speed} m/s: lowest {lowest}",
                        if segment_emitter { "segment" } else { "point" }
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "crossed the floor: {failures:?}");
}

/// Issue 22, class 4: a fast jet (50, 200, 1000 m/s) from an emitter far from the liquid
/// there already, at a thin wall beyond the liquid's box: nothing crosses the wall.
#[test]
fn fast_jet_does_not_cross_a_thin_wall_beyond_the_liquid_box() {
    let t = 0.05 * h();
    let mut failures = Vec::new();
    for speed in [50.0f32, 200.0, 1000.0] {
        for (name, wall, face) in [
            (
                "thin cuboid",
                ColliderBuilder::cuboid(0.5 * t, 5.0).translation(Vec2::new(2.0, 0.0)),
                2.0 + 0.5 * t,
            ),
            (
                "segment",
                ColliderBuilder::segment(Vec2::new(2.0, -5.0), Vec2::new(2.0, 5.0)),
                2.0,
            ),
        ] {
            let mut fluid = weightless_block(Vec2::new(-1.4, -0.2), Vec2::new(-1.0, 0.2));
            fluid
                .add_emitter(
                    Emitter::new(
                        EmitterShape::Segment(Vec2::new(0.0, -0.5), Vec2::new(0.0, 0.5)),
                        Vec2::new(speed, 0.0),
                        1200.0,
                    )
                    .unwrap(),
                )
                .unwrap();
            let mut scene = Scene::uncapped(fluid);
            scene.fixed(wall);
            let (mut crossed, mut emitted) = (0, 0);
            for _ in 0..3 {
                scene.step();
                emitted += scene.fluid.stats().emitted;
                crossed += scene
                    .fluid
                    .particles()
                    .positions()
                    .iter()
                    .filter(|p| p.x > face)
                    .count();
            }
            assert!(emitted >= 40, "{name}: only {emitted} emitted");
            if crossed > 0 {
                failures.push(format!("{name} at {speed} m/s: {crossed}"));
            }
        }
    }
    assert!(failures.is_empty(), "crossed the wall: {failures:?}");
}

/// Runs `scene` (built by `build`) through `frames` frames on both paths, with `drive`
/// called before each frame, and returns both final states.
fn both_paths(
    build: impl Fn() -> (Scene, RigidBodyHandle),
    drive: impl Fn(&mut Scene, RigidBodyHandle, usize),
    frames: usize,
) -> [Vec<Vec2>; 2] {
    [false, true].map(|broad| {
        let (mut scene, b) = build();
        for f in 0..frames {
            drive(&mut scene, b, f);
            scene.step_with(broad);
        }
        scene.fluid.particles().positions().to_vec()
    })
}

/// A pool `x ∈ [0, 2]`, 0.4 m deep, resting in a tank, with 20 far fixed balls.
fn pool_scene() -> Scene {
    let p = FluidParams::default();
    let s = p.rest_spacing();
    let tank = Container::aabb(Vec2::new(-10.0, 0.0), Vec2::new(12.0, 10.0)).unwrap();
    let mut fluid = FluidWorld::new(p, tank).unwrap();
    fluid
        .particles_mut()
        .spawn_block(Vec2::new(0.0, 0.0), Vec2::new(2.0, 0.4), s)
        .unwrap();
    let mut scene = Scene::uncapped(fluid);
    for k in 0..20 {
        scene.fixed(ColliderBuilder::ball(0.1).translation(Vec2::new(50.0 + k as f32, 50.0)));
    }
    scene
}

/// The pool of [`pool_scene`] after `frames` frames with no body, by the full scan.
fn still_pool(frames: usize) -> Vec<Vec2> {
    let mut scene = pool_scene();
    for _ in 0..frames {
        scene.step();
    }
    scene.fluid.particles().positions().to_vec()
}

/// Whether the two runs are bitwise the same; and asserts that the body disturbed the
/// liquid (so the comparison means something): some particle of the full scan's run ends
/// more than `disturbed` from every particle of `baseline`, a run without the body's
/// motion (nearest particle, not same index: the liquid reorders its particles by cell).
fn report(name: &str, runs: &[Vec<Vec2>; 2], baseline: &[Vec2], disturbed: f32) -> bool {
    let same = runs[0] == runs[1];
    let differ = runs[0]
        .iter()
        .zip(&runs[1])
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0f32, f32::max);
    let moved = runs[0]
        .iter()
        .map(|a| {
            baseline
                .iter()
                .map(|b| (*a - *b).length())
                .fold(f32::INFINITY, f32::min)
        })
        .fold(0.0f32, f32::max);
    eprintln!(
        "{name}: same {same}, largest difference {differ}, body moved the liquid by up to {moved}"
    );
    assert!(
        moved > disturbed,
        "{name}: the body moved no particle more than {disturbed} ({moved})"
    );
    same
}

/// Issue 22, class 5 (the broad-phase path is not the full scan): a kinematic box and ball
/// crossing the whole pool in one frame, at 300 and 1000 m/s, from far left to far right;
/// `step_with_broad_phase` gives bitwise the state of the full scan, and the body moved the
/// liquid.
#[test]
fn broad_phase_matches_the_scan_for_a_body_crossing_the_liquid_in_one_frame() {
    let t = 0.05 * h();
    let mut failures = Vec::new();
    for speed in [300.0f32, 1000.0] {
        for (name, shape) in [
            ("ball", ColliderBuilder::ball(0.1)),
            ("thin cuboid", ColliderBuilder::cuboid(0.5 * t, 0.3)),
            ("capsule", ColliderBuilder::capsule_x(0.2, 0.05)),
        ] {
            let x0 = 1.0 - 0.5 * speed * DT;
            let build = || {
                let mut scene = pool_scene();
                let b = scene.body(
                    RigidBodyBuilder::kinematic_position_based().translation(Vec2::new(x0, 0.2)),
                    shape.clone(),
                );
                (scene, b)
            };
            let drive = |scene: &mut Scene, b: RigidBodyHandle, f: usize| {
                let x = if f < 3 { x0 } else { x0 + speed * DT };
                scene.physics.bodies[b].set_next_kinematic_translation(Vec2::new(x, 0.2));
            };
            let runs = both_paths(build, drive, 6);
            let still = still_pool(6);
            if !report(&format!("{name} at {speed} m/s"), &runs, &still, h()) {
                failures.push(format!("{name} at {speed} m/s"));
            }
        }
    }
    assert!(failures.is_empty(), "paths differ: {failures:?}");
}

/// Issue 22, class 5: a body inside the pool that leaves it at 100 and 400 m/s (a kinematic
/// box, a dynamic box thrown upward); `step_with_broad_phase` gives bitwise the state of
/// the full scan, and the throw moved the liquid (some particle ends more than `h` from
/// where it is when the body stays).
#[test]
fn broad_phase_matches_the_scan_for_a_body_leaving_the_pool_fast() {
    let mut failures = Vec::new();
    for speed in [100.0f32, 400.0] {
        for dynamic in [false, true] {
            let build = || {
                let mut scene = pool_scene();
                let body = if dynamic {
                    RigidBodyBuilder::dynamic()
                } else {
                    RigidBodyBuilder::kinematic_velocity_based()
                };
                let b = scene.body(
                    body.translation(Vec2::new(1.0, 0.2)),
                    ColliderBuilder::cuboid(0.15, 0.1).density(500.0),
                );
                (scene, b)
            };
            let drive = |scene: &mut Scene, b: RigidBodyHandle, f: usize| {
                if f == 3 {
                    scene.physics.bodies[b].set_linvel(Vec2::new(20.0, speed), true);
                }
            };
            let runs = both_paths(build, drive, 8);
            let stays = both_paths(build, |_, _, _| {}, 8);
            let name = format!(
                "{} at {speed} m/s",
                if dynamic { "dynamic" } else { "kinematic" }
            );
            if !report(&name, &runs, &stays[0], h()) {
                failures.push(name);
            }
        }
    }
    assert!(failures.is_empty(), "paths differ: {failures:?}");
}

/// Issue 22, class 5: the README's claim, on a busy scene: boxes and balls dropped into a
/// pool, a spinning paddle and a fast kinematic ball, 40 frames; both paths give bitwise the
/// same liquid, and the bodies moved it (some particle ends more than `h` from where it is
/// in the pool without them).
#[test]
fn broad_phase_matches_the_scan_on_a_busy_scene() {
    let build = || {
        let mut scene = pool_scene();
        for k in 0..4 {
            scene.body(
                RigidBodyBuilder::dynamic()
                    .translation(Vec2::new(0.3 + 0.45 * k as f32, 0.8))
                    .rotation(0.3 * k as f32),
                ColliderBuilder::cuboid(0.1, 0.06).density(400.0 + 200.0 * k as f32),
            );
        }
        scene.body(
            RigidBodyBuilder::kinematic_velocity_based()
                .translation(Vec2::new(1.0, 0.25))
                .angvel(40.0),
            ColliderBuilder::cuboid(0.3, 0.01),
        );
        let b = scene.body(
            RigidBodyBuilder::kinematic_velocity_based()
                .translation(Vec2::new(-4.0, 0.2))
                .linvel(Vec2::new(150.0, 0.0)),
            ColliderBuilder::ball(0.08),
        );
        (scene, b)
    };
    let runs = both_paths(build, |_, _, _| {}, 40);
    assert!(
        report("busy scene", &runs, &still_pool(40), h()),
        "paths differ"
    );
}

/// Half-planes of a regular polygon of `n` sides around `centre` with inradius `r`.
fn polygon_container(n: usize, centre: Vec2, r: f32) -> Container {
    let mut c = Container::unbounded();
    for k in 0..n {
        let a = TAU * k as f32 / n as f32;
        let out = Vec2::new(a.cos(), a.sin());
        c = c.with_half_plane(HalfPlane::new(centre + out * r, -out).unwrap());
    }
    c
}

/// The deepest any particle is outside `container`'s walls (0 when all are inside).
fn max_escape(fluid: &FluidWorld) -> f32 {
    let walls = fluid.container().planes();
    fluid
        .particles()
        .positions()
        .iter()
        .flat_map(|p| walls.iter().map(move |w| -w.distance(*p)))
        .fold(0.0f32, f32::max)
}

/// Issue 22, class 6 (stickiness pushes particles out of the container): strong stickiness
/// (2·10⁴ to 10⁹ 1/s²) in polygon containers (hexagon, octagon, 12-gon: all corners obtuse)
/// and a 150° corner of two walls; after every frame no particle is outside a wall.
#[test]
fn strong_stickiness_keeps_particles_inside_obtuse_corners_and_polygons() {
    let mut failures = Vec::new();
    let hh = h();
    for strength in [2e4f32, 1e6, 1e9] {
        let mut containers: Vec<(String, Container)> = [6usize, 8, 12]
            .iter()
            .map(|&n| (format!("{n}-gon"), polygon_container(n, Vec2::ZERO, 0.3)))
            .collect();
        let corner = Container::unbounded()
            .with_half_plane(HalfPlane::new(Vec2::new(0.0, -0.3), Vec2::Y).unwrap())
            .with_half_plane(
                HalfPlane::new(
                    Vec2::new(0.0, -0.3),
                    Vec2::new(-(15f32.to_radians().sin()), 15f32.to_radians().cos()),
                )
                .unwrap(),
            );
        containers.push(("150° corner".into(), corner));
        for (name, container) in containers {
            let mut p = FluidParams::default();
            p.effects.stickiness = Some(Stickiness {
                strength,
                distance: 0.5 * hh,
            });
            let s = p.rest_spacing();
            let mut fluid = FluidWorld::new(p, container).unwrap();
            fluid
                .particles_mut()
                .spawn_block(Vec2::splat(-0.28), Vec2::splat(0.28), s)
                .unwrap();
            // Keep only those inside, clear of the walls by a skin.
            let walls = fluid.container().clone();
            fluid
                .particles_mut()
                .remove_where(|_, x, _| !walls.contains(x, -1e-3));
            let mut worst = 0.0f32;
            for _ in 0..30 {
                fluid.step(DT).unwrap();
                worst = worst.max(max_escape(&fluid));
            }
            eprintln!(
                "{name}, strength {strength}: deepest outside {:.2e} h",
                worst / hh
            );
            if worst > 1e-4 * hh {
                failures.push(format!("{name} at {strength}: {} h", worst / hh));
            }
        }
    }
    assert!(failures.is_empty(), "outside the container: {failures:?}");
}

/// Issue 22, class 6, for rapier bodies: strong coupling stickiness in a hexagonal
/// container made of a closed polyline (obtuse corners of two segments): no particle leaks
/// out through a corner. A guard: the rotation-following sweeps, the emitters' and bodies'
/// reach and the broad phase's second query do not touch this fixed polyline's path, and
/// it passed before them too; it pins that they did not break it.
#[test]
fn strong_body_stickiness_keeps_particles_inside_a_polyline_polygon() {
    let hh = h();
    for strength in [2e4f32, 1e6, 1e9] {
        let p = FluidParams::default();
        let s = p.rest_spacing();
        let mut fluid = FluidWorld::new(p, Container::unbounded()).unwrap();
        fluid
            .particles_mut()
            .spawn_block(Vec2::splat(-0.2), Vec2::new(0.2, 0.0), s)
            .unwrap();
        let mut scene = Scene::uncapped(fluid);
        scene
            .coupling
            .set_params(CouplingParams {
                stickiness: Some(Stickiness {
                    strength,
                    distance: 0.5 * hh,
                }),
                ..Default::default()
            })
            .unwrap();
        let r = 0.3f32; // circumradius
        let corners: Vec<Vec2> = (0..=6)
            .map(|k| {
                let a = TAU * k as f32 / 6.0 + PI / 6.0;
                Vec2::new(a.cos(), a.sin()) * r
            })
            .collect();
        scene.fixed(ColliderBuilder::polyline(corners, None));
        let inradius = r * (PI / 6.0).cos();
        let mut worst = 0.0f32;
        for _ in 0..60 {
            scene.step();
            for &x in scene.fluid.particles().positions() {
                // Distance outside the hexagon's nearest edge line.
                for k in 0..6 {
                    let a = TAU * k as f32 / 6.0;
                    let n = Vec2::new(a.cos(), a.sin());
                    worst = worst.max(x.dot(n) - inradius);
                }
            }
        }
        eprintln!("strength {strength}: deepest outside {:.2e} h", worst / hh);
        assert!(
            worst < 1e-4 * hh,
            "strength {strength}: {} h outside",
            worst / hh
        );
    }
}

/// A random kinematic body for the property test.
#[derive(Debug, Clone)]
struct RandomBody {
    shape: u8,
    size: f32,
    pose: (f32, f32, f32),
    linvel: (f32, f32),
    angvel: f32,
}

fn random_body() -> impl Strategy<Value = RandomBody> {
    (
        0u8..5,
        0.05f32..0.3,
        (-0.6f32..0.6, -0.1f32..0.5, -PI..PI),
        (-20.0f32..20.0, -200.0f32..200.0),
        // Up to 5 turns per second either way.
        -31.4f32..31.4,
    )
        .prop_map(|(shape, size, pose, linvel, angvel)| RandomBody {
            shape,
            size,
            pose,
            linvel,
            angvel,
        })
}

impl RandomBody {
    fn collider(&self) -> ColliderBuilder {
        let (s, t) = (self.size, 0.05 * h());
        match self.shape {
            0 => ColliderBuilder::cuboid(s, 0.5 * s),
            1 => ColliderBuilder::ball(s),
            2 => ColliderBuilder::capsule_x(s, 0.3 * s),
            3 => ColliderBuilder::cuboid(2.0 * s, 0.5 * t),
            _ => ColliderBuilder::segment(Vec2::new(-2.0 * s, 0.0), Vec2::new(2.0 * s, 0.0)),
        }
    }
}

/// Whether the particle's motion `a → b` over a frame, relative to a thin body moving
/// uniformly from pose `p0` to `p1` (translation linear, rotation at a constant rate by
/// the shorter way round), crosses the body's midline within `reach` of its centre (the
/// test passes half the half length: the middle half, as for the frame-end test; a
/// particle pushed along the body by its turn and off its tip crosses near the tip in
/// this uniform model, 0.94 of the half length in a case the test found).
///
/// The frame-end test alone (off the body's middle half on one side before, on the other
/// after) flags a particle that went round the body's end when the body also turns: 0.9 m
/// behind a body turned by 0.3 rad, a particle's coordinate along the body shifts by 0.3 m.
/// Found by the property test at 1 case in about 2,500: a thin box at 145 m/s, turning
/// 19.5 rad/s, pushed a particle off its tip (local x 0.12 of a 0.1 half length) in its
/// first substep; the particle passed the tip and ended 0.9 m behind, at local x 0.05.
fn crosses_within(p0: &Pose, p1: &Pose, a: Vec2, b: Vec2, reach: f32) -> bool {
    let angle = |p: &Pose| p.rotation.im.atan2(p.rotation.re);
    let (a0, mut turn) = (angle(p0), angle(p1) - angle(p0));
    if turn > PI {
        turn -= TAU;
    } else if turn < -PI {
        turn += TAU;
    }
    let local = |s: f32| {
        let (c, x) = (p0.translation.lerp(p1.translation, s), a.lerp(b, s));
        let (sin, cos) = (a0 + turn * s).sin_cos();
        let d = x - c;
        Vec2::new(cos * d.x + sin * d.y, -sin * d.x + cos * d.y)
    };
    const SAMPLES: usize = 256;
    let mut last = local(0.0);
    (1..=SAMPLES).any(|k| {
        let l = local(k as f32 / SAMPLES as f32);
        let cross = (last.y > 0.0) != (l.y > 0.0) && {
            let f = last.y / (last.y - l.y);
            (last.x + f * (l.x - last.x)).abs() < reach
        };
        last = l;
        cross
    })
}

/// The checks of the property test below for one random body.
fn run_random_body(body: RandomBody) -> Result<(), TestCaseError> {
    let t = 0.05 * h();
    let mut fluid = weightless_block(Vec2::new(-0.5, -0.3), Vec2::new(0.5, 0.3));
    // Keep particle indices across frames.
    let params = FluidParams {
        reorder_interval: 0,
        ..fluid.params().clone()
    };
    fluid.set_params(params).unwrap();
    let mut scene = Scene::uncapped(fluid);
    scene.fixed(ColliderBuilder::cuboid(0.5 * t, 50.0).translation(Vec2::new(5.0, 0.0)));
    scene.fixed(ColliderBuilder::segment(
        Vec2::new(-5.0, -50.0),
        Vec2::new(-5.0, 50.0),
    ));
    let (x, y, a) = body.pose;
    let b = scene.body(
        RigidBodyBuilder::kinematic_velocity_based()
            .translation(Vec2::new(x, y))
            .rotation(a)
            .linvel(Vec2::new(body.linvel.0, body.linvel.1))
            .angvel(body.angvel),
        body.collider(),
    );
    // The block starts clear of the body: remove the particles near or inside it.
    {
        let (_, c) = scene.physics.colliders.iter().last().unwrap();
        let (shape, pose) = (c.shape(), *c.position());
        scene
            .fluid
            .particles_mut()
            .remove_where(|_, x, _| shape.distance_to_point(&pose, x, true) < 0.5 * h());
    }
    let thin = body.shape >= 3;
    let half = 2.0 * body.size;
    let pose = |scene: &Scene| {
        let c = scene.physics.bodies[b].colliders()[0];
        *scene.physics.colliders[c].position()
    };
    for frame in 0..8 {
        let (p0, x0) = (pose(&scene), scene.fluid.particles().positions().to_vec());
        scene.step();
        if thin {
            let p1 = pose(&scene);
            let x1 = scene.fluid.particles().positions();
            prop_assert_eq!(x0.len(), x1.len());
            let crossed = x0
                .iter()
                .zip(x1)
                .filter(|(a, b)| {
                    let (l0, l1) = (
                        p0.inverse_transform_point(**a),
                        p1.inverse_transform_point(**b),
                    );
                    l0.x.abs() < 0.5 * half
                        && l1.x.abs() < 0.5 * half
                        && l0.y.abs() > 0.5 * t
                        && l1.y.abs() > 0.5 * t
                        && (l0.y > 0.0) != (l1.y > 0.0)
                        && crosses_within(&p0, &p1, **a, **b, 0.5 * half)
                })
                .count();
            prop_assert_eq!(
                crossed,
                0,
                "frame {}: particles crossed the thin body",
                frame
            );
        }
        let depth = scene.max_penetration();
        prop_assert!(
            depth < 0.05 * h(),
            "frame {}: a particle {} m inside",
            frame,
            depth
        );
        let beyond = scene
            .fluid
            .particles()
            .positions()
            .iter()
            .filter(|p| p.x > 5.0 + 0.5 * t || p.x < -5.0)
            .count();
        prop_assert_eq!(beyond, 0, "frame {}: particles beyond a wall", frame);
    }
    Ok(())
}

/// The case the property test found (1 in about 2,500): a thin box at 145 m/s turning
/// 19.5 rad/s pushes a particle off its tip, which then passes round it; the frame-end test
/// alone counted it as crossing (see [`crosses_within`]).
#[test]
fn a_particle_pushed_round_a_spinning_thin_box_is_no_crossing() {
    run_random_body(RandomBody {
        shape: 3,
        size: 0.05,
        pose: (0.0, 0.0, 2.8404508),
        linvel: (-17.827997, -144.26474),
        angvel: 19.48258,
    })
    .unwrap();
}

/// The third case (1 in about 9,000): a thin box at 160 m/s turning 30.5 rad/s slides a
/// particle it hit off its tip (local x 0.444 of a 0.440 half length), which then passes
/// round it.
#[test]
fn a_particle_slid_off_a_spinning_tip_is_no_crossing() {
    run_random_body(RandomBody {
        shape: 3,
        size: 0.2199021,
        pose: (-0.37170032, 0.16752115, -2.7136445),
        linvel: (2.4608095, -160.07483),
        angvel: -30.539915,
    })
    .unwrap();
}

/// The second case the property test found (1 in about 6,000): a thin box at 130 m/s
/// turning 27.5 rad/s. A still particle's chord relative to the box passed 2 mm beyond its
/// tip where the particle's path crossed the box; the substep is now cut into sweeps that
/// keep that chord within half the contact skin (`Motion::sweeps_within`).
#[test]
fn a_fast_spinning_thin_box_sweeps_along_its_curve() {
    run_random_body(RandomBody {
        shape: 3,
        size: 0.12146489,
        pose: (0.36103955, 0.376397, -0.18386734),
        linvel: (11.37932, -129.47592),
        angvel: 27.505154,
    })
    .unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(16),
        ..ProptestConfig::default()
    })]

    /// Random rapier scenes (issue 22, classes 3 and 4): a kinematic body of a random shape
    /// (box, ball, capsule, thin box, segment), pose, velocity up to 200 m/s and angular
    /// velocity up to 5 turns per second moves through a block of liquid, with thin walls
    /// — a thin box at `x = 5` and a segment at `x = −5` — beyond its reach. After every
    /// frame no particle is inside a solid, none is beyond a wall, and none crossed the body
    /// when it is thin (a thin box or a segment: a particle in the middle half of its length,
    /// off it on one side before the frame and on the other side after it, whose motion
    /// relative to the body crosses it within its middle half: see [`crosses_within`]).
    #[test]
    fn no_particle_ends_inside_a_solid_or_beyond_a_thin_wall(body in random_body()) {
        run_random_body(body)?;
    }
}
