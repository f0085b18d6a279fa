//! rapier coupling: colliders as geometry, impulses back to bodies, the hard cases.
#![cfg(feature = "rapier")]

use rapier2d::prelude::*;
use sph2d::coupling::{CouplingParams, RapierCoupling, SkipReason};
use sph2d::glam::Vec2;
use sph2d::{Container, FluidParams, FluidWorld, Quality};

mod common;
use common::rapier_scene::{Scene, DT};

fn params() -> FluidParams {
    FluidParams::default()
}

/// A pool of water `depth` deep in a tank `width` wide (walls from the container).
fn pool(width: f32, depth: f32) -> FluidWorld {
    let p = params();
    let s = p.rest_spacing();
    let tank = Container::aabb(Vec2::ZERO, Vec2::new(width, 4.0))
        .unwrap()
        .with_friction(0.1)
        .unwrap();
    let mut w = FluidWorld::new(p, tank).unwrap();
    w.particles_mut()
        .spawn_block(Vec2::splat(0.5 * s), Vec2::new(width - 0.5 * s, depth), s)
        .unwrap();
    w
}

/// Mean height of the free surface away from `x_avoid ± half`: the top particle of each
/// column of width `h`, plus half a spacing.
fn surface_height(fluid: &FluidWorld, x_avoid: f32, half: f32) -> f32 {
    let h = fluid.params().interaction_radius;
    let mut tops: std::collections::BTreeMap<i32, f32> = Default::default();
    for &x in fluid.particles().positions() {
        if (x.x - x_avoid).abs() < half + 2.0 * h {
            continue;
        }
        let k = (x.x / h).floor() as i32;
        let t = tops.entry(k).or_insert(f32::MIN);
        *t = t.max(x.y);
    }
    let mean = tops.values().sum::<f32>() / tops.len() as f32;
    mean + 0.5 * fluid.params().rest_spacing()
}

/// Archimedes: a box of density `ratio·ρ` floats with `ratio` of its height under the
/// free surface. Measured at the defaults (4 substeps, 3 iterations), with the bodies
/// answering the liquid within the frame: 0.23, 0.50 and 0.72 for ratios 0.3, 0.5 and 0.7
/// (before that response, when the impulses reached a body once per frame: 0.24, 0.52 and
/// 0.75 with half the incompressibility pressure next to bodies, and 0.84–0.89 for the deep
/// box with the solver of 4 × 1). The light box sits a little high because a settled
/// Clavet liquid packs into a lattice that carries some shear, so its pressure under a body
/// is not quite hydrostatic; which lattice the pool settles into is decided by round-off.
/// The tolerance is 0.1 of the height for every box (it was 0.22 for the deep one), and the
/// boxes must sink in order of density.
#[test]
fn floating_box_submerges_by_its_density_ratio() {
    let mut results = Vec::new();
    for ratio in [0.3f32, 0.5, 0.7] {
        let mut scene = Scene::new(pool(3.0, 0.6));
        for _ in 0..60 {
            scene.step();
        }
        let (hx, hy) = (0.25, 0.15);
        let b = scene.body(
            RigidBodyBuilder::dynamic()
                .translation(Vec2::new(1.5, 0.6 + hy + 0.05))
                .lock_rotations(),
            ColliderBuilder::cuboid(hx, hy).density(1000.0 * ratio),
        );
        let (mut y, mut surface) = (0.0, 0.0);
        for f in 0..480 {
            scene.step();
            if f >= 360 {
                y += scene.physics.bodies[b].translation().y / 120.0;
                surface += surface_height(&scene.fluid, 1.5, hx) / 120.0;
            }
        }
        let submerged = ((surface - (y - hy)) / (2.0 * hy)).clamp(0.0, 1.0);
        eprintln!("density ratio {ratio}: submerged fraction {submerged:.3}, surface {surface:.3}, box centre {y:.3}");
        results.push((ratio, submerged));
        assert!(
            scene.physics.bodies[b].linvel().length() < 0.2,
            "box still moving: {:?}",
            scene.physics.bodies[b].linvel()
        );
    }
    for &(ratio, submerged) in &results {
        assert!(
            (submerged - ratio).abs() < 0.1,
            "density ratio {ratio}: submerged fraction {submerged}"
        );
    }
    assert!(
        results.windows(2).all(|w| w[0].1 < w[1].1),
        "denser boxes must sink deeper: {results:?}"
    );
}

#[test]
fn heavy_box_sinks_and_light_box_floats() {
    let mut scene = Scene::new(pool(2.0, 0.6));
    for _ in 0..60 {
        scene.step();
    }
    let heavy = scene.body(
        RigidBodyBuilder::dynamic().translation(Vec2::new(0.6, 0.9)),
        ColliderBuilder::cuboid(0.1, 0.1).density(3000.0),
    );
    let light = scene.body(
        RigidBodyBuilder::dynamic().translation(Vec2::new(1.4, 0.9)),
        ColliderBuilder::ball(0.1).density(300.0),
    );
    for _ in 0..300 {
        scene.step();
    }
    let yh = scene.physics.bodies[heavy].translation().y;
    let yl = scene.physics.bodies[light].translation().y;
    assert!(yh < 0.2, "heavy box should rest on the floor, at {yh}");
    assert!(yl > 0.5, "light ball should float, at {yl}");
    assert!(scene.max_penetration() < 0.05 * params().interaction_radius);
}

#[test]
fn impulses_have_the_right_sign() {
    // A jet moving +x hits a free box: the box is pushed +x; the liquid loses x-momentum.
    let p = FluidParams {
        gravity: Vec2::ZERO,
        ..params()
    };
    let s = p.rest_spacing();
    let mut fluid = FluidWorld::new(p, Container::unbounded()).unwrap();
    let ids = fluid
        .particles_mut()
        .spawn_block(Vec2::new(-0.5, -0.1), Vec2::new(-0.2, 0.1), s)
        .unwrap();
    for i in ids {
        fluid.particles_mut().velocities_mut()[i] = Vec2::new(3.0, 0.0);
    }
    let mut scene = Scene::new(fluid);
    scene.physics.gravity = Vec2::ZERO;
    let b = scene.body(
        RigidBodyBuilder::dynamic().translation(Vec2::new(0.2, 0.0)),
        ColliderBuilder::cuboid(0.1, 0.2).density(500.0),
    );
    let momentum = |f: &FluidWorld| f.particles().velocities().iter().map(|v| v.x).sum::<f32>();
    let before = momentum(&scene.fluid);
    let mut total = Vec2::ZERO;
    for _ in 0..30 {
        scene.step();
        total += scene.coupling.report().impulse;
    }
    let v = scene.physics.bodies[b].linvel();
    assert!(v.x > 0.1, "box should be pushed +x, has {v:?}");
    assert!(total.x > 0.0);
    assert!(
        momentum(&scene.fluid) < before,
        "the liquid must lose x-momentum"
    );
}

/// A weightless block `min..max` thrown at `speed` along +x in a closed box (so a splash
/// cannot go round the ends of the walls), with the walls `colliders`.
fn jet(min: Vec2, max: Vec2, speed: f32, colliders: Vec<ColliderBuilder>) -> Scene {
    let p = FluidParams {
        gravity: Vec2::ZERO,
        ..params()
    };
    let s = p.rest_spacing();
    let tank = Container::aabb(Vec2::new(-0.8, -0.5), Vec2::new(0.8, 0.5)).unwrap();
    let mut fluid = FluidWorld::new(p, tank).unwrap();
    let ids = fluid.particles_mut().spawn_block(min, max, s).unwrap();
    for i in ids {
        fluid.particles_mut().velocities_mut()[i] = Vec2::new(speed, 0.0);
    }
    let mut scene = Scene::new(fluid);
    scene.physics.gravity = Vec2::ZERO;
    for c in colliders {
        scene.fixed(c);
    }
    scene
}

/// Steps `scene` 60 frames, asserting after each that no particle is right of `x`.
fn assert_never_right_of(mut scene: Scene, x: f32, what: &str) {
    for _ in 0..60 {
        scene.step();
        let p = scene.fluid.particles().positions();
        let crossed = p.iter().filter(|p| p.x > x).count();
        assert_eq!(crossed, 0, "{crossed} particles crossed the {what}");
    }
}

#[test]
fn thin_walls_stop_particles_faster_than_h_per_substep() {
    let h = params().interaction_radius;
    let thickness = 0.05 * h;
    let speed = 3.0 * h * 240.0; // three radii per substep (1/240 s)
    let polyline =
        || ColliderBuilder::polyline(vec![Vec2::new(0.3, -1.0), Vec2::new(0.3, 1.0)], None);
    // A thin box wall at x = 0 and, behind it, a polyline wall at x = 0.3 (a curve: no inside).
    let scene = jet(
        Vec2::new(-0.6, -0.3),
        Vec2::new(-0.3, 0.3),
        speed,
        vec![ColliderBuilder::cuboid(0.5 * thickness, 1.0), polyline()],
    );
    assert_never_right_of(scene, -0.5 * thickness, "thin wall");
    // Now from the other side: particles between the walls thrown at the polyline.
    let scene = jet(
        Vec2::new(0.05, -0.3),
        Vec2::new(0.2, 0.3),
        speed,
        vec![polyline()],
    );
    assert_never_right_of(scene, 0.3, "polyline");
}

#[test]
fn fast_kinematic_paddle_sweeps_through_liquid() {
    let mut scene = Scene::new(pool(2.0, 0.5));
    let h = params().interaction_radius;
    let paddle = scene.body(
        RigidBodyBuilder::kinematic_position_based().translation(Vec2::new(0.2, 0.3)),
        ColliderBuilder::cuboid(0.05 * h, 0.25),
    );
    let n = scene.fluid.particles().len();
    // 6 m/s: 0.1 m per frame, more than h per frame and a quarter of h per substep.
    for frame in 0..120 {
        let t = frame as f32 * DT;
        let x = 1.0 + 0.8 * (t * 7.5).sin();
        scene.physics.bodies[paddle].set_next_kinematic_translation(Vec2::new(x, 0.3));
        scene.step();
        assert!(scene.max_penetration() < 0.05 * h, "frame {frame}");
    }
    assert_eq!(scene.fluid.particles().len(), n);
    let vmax = scene.max_speed();
    assert!(vmax < 30.0, "paddle blew the liquid apart: {vmax} m/s");
}

#[test]
fn particles_spawned_inside_a_body_are_pushed_out_gently() {
    let mut scene = Scene::new(pool(2.0, 0.4));
    scene.fixed(ColliderBuilder::cuboid(0.3, 0.15).translation(Vec2::new(1.0, 0.2)));
    let h = params().interaction_radius;
    assert!(
        scene.max_penetration() > h,
        "the scene should start with particles inside"
    );
    for _ in 0..30 {
        scene.step();
    }
    assert!(scene.max_penetration() < 0.05 * h);
    let vmax = scene.max_speed();
    assert!(vmax < 10.0, "extraction exploded: {vmax} m/s");
}

#[test]
fn a_body_removed_mid_simulation_is_tolerated() {
    let mut scene = Scene::new(pool(2.0, 0.5));
    let b = scene.body(
        RigidBodyBuilder::dynamic().translation(Vec2::new(1.0, 0.7)),
        ColliderBuilder::ball(0.15).density(400.0),
    );
    for _ in 0..60 {
        scene.step();
    }
    assert!(scene.coupling.report().colliders >= 1);
    scene.physics.remove_body_with_colliders(b, true);
    for _ in 0..60 {
        scene.step();
    }
    assert_eq!(scene.coupling.report().colliders, 0);
}

/// Every particle above the floor curve `floor(x)`, allowing `tol`.
fn all_above(fluid: &FluidWorld, floor: impl Fn(f32) -> f32, tol: f32) -> Result<(), String> {
    for (i, x) in fluid.particles().positions().iter().enumerate() {
        if x.y < floor(x.x) - tol {
            return Err(format!(
                "particle {i} at {x} is below the floor {}",
                floor(x.x)
            ));
        }
    }
    Ok(())
}

#[test]
fn liquid_rests_on_heightfield_and_polyline_floors() {
    for kind in ["heightfield", "polyline"] {
        let p = params();
        let s = p.rest_spacing();
        // No container floor: only the rapier floor holds the liquid (side walls keep it).
        let walls = Container::unbounded()
            .with_half_plane(sph2d::HalfPlane::new(Vec2::new(-1.0, 0.0), Vec2::X).unwrap())
            .with_half_plane(sph2d::HalfPlane::new(Vec2::new(1.0, 0.0), -Vec2::X).unwrap());
        let mut fluid = FluidWorld::new(p, walls).unwrap();
        fluid
            .particles_mut()
            .spawn_block(Vec2::new(-0.9, 0.4), Vec2::new(0.9, 0.8), s)
            .unwrap();
        let mut scene = Scene::new(fluid);
        // A wavy floor y = 0.1·sin(3x) over [-1, 1].
        let floor = |x: f32| 0.1 * (3.0 * x.clamp(-1.0, 1.0)).sin();
        // The floor reaches under the side walls, as a level's floor would.
        let xs: Vec<f32> = (0..=48).map(|k| -1.2 + k as f32 * 0.05).collect();
        match kind {
            "heightfield" => {
                let heights: Vec<f32> = xs.iter().map(|&x| floor(x)).collect();
                scene.fixed(ColliderBuilder::heightfield(heights, Vec2::new(2.4, 1.0)));
            }
            _ => {
                let pts = xs.iter().map(|&x| Vec2::new(x, floor(x))).collect();
                scene.fixed(ColliderBuilder::polyline(pts, None));
            }
        }
        // Piecewise-linear floor as the colliders see it.
        let lin = |x: f32| {
            let k = (((x + 1.2) / 0.05).floor() as usize).min(47);
            let (x0, x1) = (xs[k], xs[k + 1]);
            let t = (x - x0) / (x1 - x0);
            floor(x0) * (1.0 - t) + floor(x1) * t
        };
        for frame in 0..240 {
            scene.step();
            if let Err(e) = all_above(&scene.fluid, lin, 1e-3) {
                panic!("{kind}, frame {frame}: {e}");
            }
        }
    }
}

#[test]
fn sharp_corner_of_a_segment_container_does_not_leak() {
    // A V of two segments at 20° to each other: the container is only the polyline.
    let p = params();
    let s = p.rest_spacing();
    let half = 10f32.to_radians();
    let (l, r) = (
        Vec2::new(-half.sin(), half.cos()) * 1.5,
        Vec2::new(half.sin(), half.cos()) * 1.5,
    );
    let mut fluid = FluidWorld::new(p, Container::unbounded()).unwrap();
    fluid
        .particles_mut()
        .spawn_block(Vec2::new(-0.12, 0.9), Vec2::new(0.12, 1.3), s)
        .unwrap();
    let n = fluid.particles().len();
    let mut scene = Scene::new(fluid);
    scene.fixed(ColliderBuilder::polyline(vec![l, Vec2::ZERO, r], None));
    let inside_v = |x: Vec2| x.x.abs() <= x.y * half.tan() + 1e-3;
    for frame in 0..300 {
        scene.step();
        let out = scene
            .fluid
            .particles()
            .positions()
            .iter()
            .filter(|x| !inside_v(**x))
            .count();
        let bad: Vec<_> = scene
            .fluid
            .particles()
            .positions()
            .iter()
            .filter(|x| !inside_v(**x))
            .collect();
        assert_eq!(
            out, 0,
            "frame {frame}: {out} particles leaked out of the V: {bad:?}"
        );
    }
    assert_eq!(scene.fluid.particles().len(), n);
}

#[test]
fn concave_compound_container_holds_liquid() {
    // A U of three boxes in one compound collider on a fixed body.
    let p = params();
    let s = p.rest_spacing();
    let mut fluid = FluidWorld::new(p, Container::unbounded()).unwrap();
    fluid
        .particles_mut()
        .spawn_block(Vec2::new(-0.4, 0.1), Vec2::new(0.4, 0.6), s)
        .unwrap();
    let mut scene = Scene::new(fluid);
    let wall = SharedShape::cuboid(0.05, 0.5);
    let floor = SharedShape::cuboid(0.55, 0.05);
    scene.fixed(ColliderBuilder::compound(vec![
        (Pose::translation(-0.5, 0.5), wall.clone()),
        (Pose::translation(0.5, 0.5), wall),
        (Pose::translation(0.0, 0.0), floor),
    ]));
    for _ in 0..240 {
        scene.step();
    }
    let pos = scene.fluid.particles().positions();
    assert!(pos.iter().all(|x| x.x.abs() < 0.45 + 0.01 && x.y > 0.04));
    assert!(scene.max_penetration() < 0.05 * params().interaction_radius);
}

#[test]
fn a_floating_body_at_rest_stays_at_rest() {
    let mut scene = Scene::new(pool(2.0, 0.6));
    for _ in 0..60 {
        scene.step();
    }
    let b = scene.body(
        RigidBodyBuilder::dynamic()
            .translation(Vec2::new(1.0, 0.65))
            .lock_rotations(),
        ColliderBuilder::cuboid(0.2, 0.1).density(500.0),
    );
    for _ in 0..300 {
        scene.step();
    }
    // Over the next 5 s: no drift, and the jitter of the contacts does not grow (no energy
    // gain): mean squared speed of the second half no more than that of the first.
    // The contacts make the body jitter (0.014 m/s rms for this 40 kg/m box, a tenth of
    // what it was when the impulses reached it once per frame), but it must stay put.
    let y0 = scene.physics.bodies[b].translation();
    let mut energy = [0.0f32; 2];
    let (mut lo, mut hi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
    for frame in 0..300 {
        scene.step();
        let body = &scene.physics.bodies[b];
        energy[frame / 150] += body.linvel().length_squared() / 150.0;
        lo = lo.min(body.translation());
        hi = hi.max(body.translation());
    }
    let y1 = scene.physics.bodies[b].translation();
    let rms = [energy[0].sqrt(), energy[1].sqrt()];
    eprintln!(
        "drift over 5 s: {:?}, range {:?}, rms speed {rms:?}",
        y1 - y0,
        hi - lo
    );
    assert!((y1 - y0).length() < 0.005, "drifted by {:?}", y1 - y0);
    assert!(
        (hi - lo).max_element() < 0.01,
        "wandered over {:?}",
        hi - lo
    );
    assert!(rms[1] < 0.05, "body not at rest: rms speed {} m/s", rms[1]);
    assert!(rms[1] <= 1.2 * rms[0] + 0.005, "jitter grows: {rms:?}");
}

/// The rms speed of body `b` over 2 s, after 4 s for it to settle.
fn settled_rms_speed(scene: &mut Scene, b: RigidBodyHandle) -> f32 {
    for _ in 0..240 {
        scene.step();
    }
    let mut energy = 0.0f32;
    for _ in 0..120 {
        scene.step();
        energy += scene.physics.bodies[b].linvel().length_squared() / 120.0;
    }
    energy.sqrt()
}

/// A body of two colliders answers the liquid as one (its colliders' impulses summed into
/// one response), with the relaxation's boundary density or without it (then only the
/// collisions push it, and the response is advanced in the collision pass).
#[test]
fn a_compound_floating_body_rests_with_and_without_boundary_density() {
    for boundary_density in [true, false] {
        let mut scene = Scene::new(pool(2.0, 0.6));
        scene.coupling = RapierCoupling::new(CouplingParams {
            boundary_density,
            ..CouplingParams::default()
        })
        .unwrap();
        for _ in 0..60 {
            scene.step();
        }
        let b = scene.physics.bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vec2::new(1.0, 0.7))
                .lock_rotations(),
        );
        for dx in [-0.15f32, 0.15] {
            let p = &mut scene.physics;
            p.colliders.insert_with_parent(
                ColliderBuilder::cuboid(0.14, 0.12)
                    .translation(Vec2::new(dx, 0.0))
                    .density(400.0),
                b,
                &mut p.bodies,
            );
        }
        let rms = settled_rms_speed(&mut scene, b);
        let y = scene.physics.bodies[b].translation().y;
        eprintln!("boundary density {boundary_density}: rms speed {rms:.4} m/s, centre {y:.3}");
        assert!(
            rms < 0.06,
            "boundary density {boundary_density}: buzzes at {rms} m/s"
        );
        assert!(
            y > 0.45 && y < 0.75,
            "boundary density {boundary_density}: centre at {y}"
        );
    }
}

/// Regression: with the impulses handed to bodies once per frame, the coupling was explicit
/// at the frame rate, and a light floating box buzzed there at every preset but the one its
/// constants were tuned at: 0.29 m/s rms at `Fast`, 0.12 at `Balanced`, 0.62 at `Accurate`
/// (and a 0.3-density box never came to rest at 4 × 3 or 8 × 2). With each body answering
/// the liquid within the frame (`CouplingParams::respond_in_frame`) it rests at all three.
#[test]
fn light_floating_box_rests_at_every_preset() {
    for q in [Quality::Fast, Quality::Balanced, Quality::Accurate] {
        let p = FluidParams::default().with_quality(q);
        let s = p.rest_spacing();
        let tank = Container::aabb(Vec2::ZERO, Vec2::new(2.0, 4.0)).unwrap();
        let mut fluid = FluidWorld::new(p, tank).unwrap();
        fluid
            .particles_mut()
            .spawn_block(Vec2::splat(0.5 * s), Vec2::new(2.0 - 0.5 * s, 0.6), s)
            .unwrap();
        let mut scene = Scene::new(fluid);
        for _ in 0..60 {
            scene.step();
        }
        let b = scene.body(
            RigidBodyBuilder::dynamic()
                .translation(Vec2::new(1.0, 0.7))
                .lock_rotations(),
            ColliderBuilder::cuboid(0.25, 0.15).density(300.0),
        );
        let rms = settled_rms_speed(&mut scene, b);
        eprintln!("{q:?}: rms speed of the floating box {rms:.4} m/s");
        assert!(rms < 0.06, "{q:?}: the box buzzes at {rms} m/s rms");
    }
}

#[test]
fn bad_colliders_are_skipped_and_reported() {
    let mut scene = Scene::new(pool(1.0, 0.3));
    let nan = scene.fixed(ColliderBuilder::ball(0.1).translation(Vec2::new(f32::NAN, 0.1)));
    let zero = scene.fixed(ColliderBuilder::ball(0.0).translation(Vec2::new(0.5, 0.1)));
    let sensor = scene.fixed(
        ColliderBuilder::cuboid(0.2, 0.2)
            .translation(Vec2::new(0.5, 0.1))
            .sensor(true),
    );
    // Filtered out by collision groups.
    let params = CouplingParams {
        groups: InteractionGroups::new(Group::GROUP_1, Group::GROUP_1, InteractionTestMode::And),
        ..Default::default()
    };
    scene.coupling.set_params(params).unwrap();
    scene.fixed(
        ColliderBuilder::cuboid(0.2, 0.2)
            .translation(Vec2::new(0.5, 0.1))
            .collision_groups(InteractionGroups::new(
                Group::GROUP_2,
                Group::GROUP_2,
                InteractionTestMode::And,
            )),
    );
    let _ = sensor;
    // rapier itself may reject a NaN pose in its own step; the coupling is called alone.
    let p = &mut scene.physics;
    let report = scene
        .coupling
        .step(&mut scene.fluid, DT, &mut p.bodies, &p.colliders)
        .unwrap()
        .clone();
    let reasons: Vec<_> = report
        .skipped
        .iter()
        .map(|s| (s.handle, s.reason))
        .collect();
    assert!(
        reasons.contains(&(nan, SkipReason::NonFinitePose)),
        "{reasons:?}"
    );
    assert!(
        reasons.contains(&(zero, SkipReason::DegenerateShape)),
        "{reasons:?}"
    );
    assert_eq!(
        report.colliders, 0,
        "sensor and filtered colliders must not collide"
    );
    assert!(scene
        .fluid
        .particles()
        .positions()
        .iter()
        .all(|x| x.is_finite()));
}

#[test]
fn bad_coupling_params_are_rejected() {
    for bad in [
        CouplingParams {
            liquid_density: 0.0,
            ..Default::default()
        },
        CouplingParams {
            liquid_density: f32::NAN,
            ..Default::default()
        },
        CouplingParams {
            friction: 1.5,
            ..Default::default()
        },
        CouplingParams {
            skin: 0.0,
            ..Default::default()
        },
    ] {
        assert!(RapierCoupling::new(bad).is_err(), "{bad:?}");
    }
}

#[test]
fn broad_phase_path_matches_the_full_scan() {
    let run = |broad: bool| {
        let mut scene = Scene::new(pool(2.0, 0.5));
        scene.body(
            RigidBodyBuilder::dynamic().translation(Vec2::new(1.0, 0.7)),
            ColliderBuilder::cuboid(0.15, 0.1).density(500.0),
        );
        // Far away: must not be visited by the broad-phase path.
        for k in 0..20 {
            scene.fixed(ColliderBuilder::ball(0.1).translation(Vec2::new(50.0 + k as f32, 50.0)));
        }
        for _ in 0..60 {
            scene.physics.step();
            let p = &mut scene.physics;
            if broad {
                scene
                    .coupling
                    .step_with_broad_phase(
                        &mut scene.fluid,
                        DT,
                        &mut p.bodies,
                        &p.colliders,
                        &p.broad_phase,
                    )
                    .unwrap();
            } else {
                scene
                    .coupling
                    .step(&mut scene.fluid, DT, &mut p.bodies, &p.colliders)
                    .unwrap();
            }
        }
        scene.fluid.particles().positions().to_vec()
    };
    assert_eq!(run(false), run(true));
}

/// Mean height above `y = 0` of the particles in the lowest layer of a pool resting on a
/// fixed box floor, with or without boundary density.
fn bottom_layer_height(boundary_density: bool) -> f32 {
    let p = params();
    let s = p.rest_spacing();
    let walls = Container::unbounded()
        .with_half_plane(sph2d::HalfPlane::new(Vec2::new(0.0, 0.0), Vec2::X).unwrap())
        .with_half_plane(sph2d::HalfPlane::new(Vec2::new(1.0, 0.0), -Vec2::X).unwrap());
    let mut fluid = FluidWorld::new(p, walls).unwrap();
    fluid
        .particles_mut()
        .spawn_block(Vec2::new(0.5 * s, 0.5 * s), Vec2::new(1.0, 0.3), s)
        .unwrap();
    let mut scene = Scene::new(fluid);
    scene
        .coupling
        .set_params(CouplingParams {
            boundary_density,
            ..Default::default()
        })
        .unwrap();
    scene.fixed(ColliderBuilder::cuboid(1.0, 0.1).translation(Vec2::new(0.5, -0.1)));
    for _ in 0..240 {
        scene.step();
    }
    let pos = scene.fluid.particles().positions();
    let lowest: Vec<f32> = pos.iter().map(|x| x.y).filter(|&y| y < 0.5 * s).collect();
    lowest.iter().sum::<f32>() / lowest.len() as f32
}

#[test]
fn boundary_density_keeps_particles_half_a_spacing_off_a_body() {
    let s = params().rest_spacing();
    let with = bottom_layer_height(true);
    let without = bottom_layer_height(false);
    eprintln!(
        "bottom layer at {:.3}·s with boundary density, {:.3}·s without",
        with / s,
        without / s
    );
    // The virtual particles' first row is s/2 inside the solid: the liquid's first layer
    // rests above the surface as it would above another layer of liquid, a little closer
    // (a body pushes with the particle's pressure once, not mirrored: see
    // `relax_jacobi_with_boundary`). Measured 0.296·s with the carried incompressibility
    // pressure (`step::PRESSURE_CARRY`), which holds the weight of the pool above
    // with less compression higher up and so a little more at the body.
    assert!((with / s - 0.5).abs() < 0.25, "{}·s", with / s);
    assert!(without < 0.5 * with, "{without} vs {with}");
}

#[test]
fn every_shape_kind_keeps_liquid_out() {
    let shapes: Vec<(&str, ColliderBuilder)> = vec![
        ("ball", ColliderBuilder::ball(0.15)),
        ("cuboid", ColliderBuilder::cuboid(0.2, 0.1).rotation(0.3)),
        ("capsule", ColliderBuilder::capsule_x(0.15, 0.08)),
        (
            "convex polygon",
            ColliderBuilder::convex_hull(&[
                Vec2::new(-0.2, -0.1),
                Vec2::new(0.2, -0.12),
                Vec2::new(0.1, 0.15),
                Vec2::new(-0.15, 0.1),
            ])
            .unwrap(),
        ),
        (
            "triangle",
            ColliderBuilder::triangle(
                Vec2::new(-0.2, -0.1),
                Vec2::new(0.2, -0.1),
                Vec2::new(0.0, 0.2),
            ),
        ),
        (
            "round cuboid",
            ColliderBuilder::round_cuboid(0.15, 0.08, 0.03),
        ),
    ];
    for (name, shape) in shapes {
        // Rain a block of liquid onto the shape standing on the tank floor.
        let p = params();
        let s = p.rest_spacing();
        let tank = Container::aabb(Vec2::new(-0.6, 0.0), Vec2::new(0.6, 2.0)).unwrap();
        let mut fluid = FluidWorld::new(p, tank).unwrap();
        fluid
            .particles_mut()
            .spawn_block(Vec2::new(-0.3, 0.6), Vec2::new(0.3, 0.9), s)
            .unwrap();
        let mut scene = Scene::new(fluid);
        scene.fixed(shape.translation(Vec2::new(0.0, 0.3)));
        let h = params().interaction_radius;
        // The rain hits the shape and flows off it, so whether any liquid is left on it at
        // the end is chaotic: count what the shape saw over the whole run.
        let (mut worst, mut candidates, mut near) = (0.0f32, 0usize, 0usize);
        for _ in 0..120 {
            scene.step();
            worst = worst.max(scene.max_penetration());
            let r = scene.coupling.report();
            assert!(r.colliders <= 1, "{name}: {r:?}");
            candidates = candidates.max(r.candidates);
            let (_, c) = scene.physics.colliders.iter().next().unwrap();
            let close = scene
                .fluid
                .particles()
                .positions()
                .iter()
                .filter(|&&x| c.shape().distance_to_point(c.position(), x, true) < 0.5 * h)
                .count();
            near = near.max(close);
        }
        eprintln!("{name}: deepest penetration {:.4}·h", worst / h);
        assert!(worst < 0.05 * h, "{name}: {worst}");
        assert!(
            candidates > 0,
            "{name}: no particle was ever tested against it"
        );
        // The liquid reached the shape (particles rest on or flow around it).
        assert!(near > 5, "{name}: only {near} particles near the shape");
    }
}

#[test]
fn coupled_steps_are_identical_on_any_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut scene = Scene::new(pool_world());
            scene.body(
                RigidBodyBuilder::dynamic().translation(Vec2::new(1.0, 0.8)),
                ColliderBuilder::cuboid(0.15, 0.1).density(500.0),
            );
            for _ in 0..90 {
                scene.step();
            }
            let b = scene.physics.bodies.iter().next().unwrap().1.translation();
            (scene.fluid.particles().positions().to_vec(), b)
        })
    };
    let one = run(1);
    assert!(
        run(2) == one && run(8) == one,
        "thread count changed the result"
    );
}

fn pool_world() -> FluidWorld {
    pool(2.0, 0.5)
}

#[test]
fn sticky_liquid_hangs_under_a_body() {
    let hanging = |stickiness: Option<sph2d::effects::Stickiness>| {
        let p = params();
        let s = p.rest_spacing();
        let mut fluid = FluidWorld::new(p, Container::unbounded()).unwrap();
        // A film two particles thick under a fixed slab whose bottom is at y = 1.
        fluid
            .particles_mut()
            .spawn_block(Vec2::new(-0.3, 1.0 - 2.0 * s), Vec2::new(0.3, 1.0), s)
            .unwrap();
        let mut scene = Scene::new(fluid);
        scene
            .coupling
            .set_params(CouplingParams {
                stickiness,
                ..Default::default()
            })
            .unwrap();
        scene.fixed(ColliderBuilder::cuboid(0.5, 0.1).translation(Vec2::new(0.0, 1.1)));
        for _ in 0..60 {
            scene.step();
        }
        scene
            .fluid
            .particles()
            .positions()
            .iter()
            .filter(|x| x.y > 0.9)
            .count()
    };
    let free = hanging(None);
    let sticky = hanging(Some(sph2d::effects::Stickiness::default()));
    eprintln!("under the slab after 1 s: {free} without stickiness, {sticky} with");
    // Without stickiness a few particles cling by the liquid's own tension (wetting).
    assert!(free < 10, "{free}");
    assert!(sticky >= free + 15, "{sticky} vs {free}");
}

/// Regression (review): the liquid's box ignored gravity and the relaxation, so with long
/// frames a floor more than `h` below resting liquid was never considered and the liquid
/// fell through it.
#[test]
fn long_frames_do_not_miss_a_floor_below_the_liquid() {
    let p = params();
    let s = p.rest_spacing();
    let mut fluid = FluidWorld::new(p, Container::unbounded()).unwrap();
    fluid
        .particles_mut()
        .spawn_block(Vec2::new(-0.3, 0.3), Vec2::new(0.3, 0.5), s)
        .unwrap();
    let mut scene = Scene::new(fluid);
    // Floor top at y = 0.1: 0.2 m (2·h) below the liquid.
    scene.fixed(ColliderBuilder::cuboid(2.0, 0.1));
    let h = params().interaction_radius;
    for _ in 0..40 {
        scene.physics.step();
        let ph = &mut scene.physics;
        scene
            .coupling
            .step(&mut scene.fluid, 0.25, &mut ph.bodies, &ph.colliders)
            .unwrap();
        let lowest = scene
            .fluid
            .particles()
            .positions()
            .iter()
            .map(|x| x.y)
            .fold(f32::MAX, f32::min);
        assert!(lowest > 0.1 - 0.05 * h, "fell through the floor: {lowest}");
    }
}

/// Moves a fixed collider to `(x, y)`.
fn move_collider(scene: &mut Scene, h: ColliderHandle, x: f32, y: f32) {
    let c = scene.physics.colliders.get_mut(h).unwrap();
    c.set_position(Pose::translation(x, y));
}

#[test]
fn contact_events_begin_and_end_with_contact() {
    let mut scene = Scene::new(pool(1.0, 0.3));
    for _ in 0..30 {
        scene.step();
    }
    // A fixed box above the liquid touches nothing.
    let block = scene.fixed(ColliderBuilder::cuboid(0.1, 0.1).translation(Vec2::new(0.5, 1.5)));
    scene.step();
    let r = scene.coupling.report();
    assert!(r.touched.is_empty() && r.contact_began.is_empty() && r.contact_ended.is_empty());
    // Pushed into the pool: contact begins, with contacts and an impulse on it.
    move_collider(&mut scene, block, 0.5, 0.15);
    scene.step();
    let r = scene.coupling.report().clone();
    assert_eq!(r.contact_began, [block], "{r:?}");
    let touched = r.touched.iter().find(|c| c.collider == block).unwrap();
    assert!(
        touched.contacts > 0 && touched.impulse.length() > 0.0,
        "{touched:?}"
    );
    // Held there: still touched, no new event.
    scene.step();
    let r = scene.coupling.report();
    assert!(r.contact_began.is_empty() && r.touched.iter().any(|c| c.collider == block));
    // Taken out: contact ends, once. A teleport: without `reset_poses` the coupling sweeps
    // the block from its last pose up through the liquid, which it touches on the way.
    move_collider(&mut scene, block, 0.5, 2.5);
    scene.coupling.reset_poses();
    scene.step();
    let r = scene.coupling.report();
    assert_eq!(r.contact_ended, [block]);
    assert!(!r.touched.iter().any(|c| c.collider == block));
    scene.step();
    assert!(scene.coupling.report().contact_ended.is_empty());
}

#[test]
fn sensors_count_the_particles_inside_and_those_that_enter_and_leave() {
    let mut scene = Scene::new(pool(1.0, 0.3));
    for _ in 0..30 {
        scene.step();
    }
    let sensor = scene.fixed(
        ColliderBuilder::ball(0.12)
            .translation(Vec2::new(0.5, 0.15))
            .sensor(true),
    );
    // Off by default: nothing is reported.
    scene.step();
    assert!(scene.coupling.sensors().is_empty());
    scene.coupling.track_sensors(true, true);
    scene.step();
    let r = scene.coupling.sensors()[0].clone();
    assert_eq!(r.collider, sensor);
    assert!(
        r.inside > 10 && r.entered == r.inside && r.exited == 0,
        "{r:?}"
    );
    // The indices are the particles in the ball, as the world's own query finds them.
    let c = scene.physics.colliders.get(sensor).unwrap();
    let mut expect = Vec::new();
    scene
        .fluid
        .particles_in_shape(c.shape(), c.position(), &mut expect);
    expect.sort_unstable();
    assert_eq!(r.particles, expect);
    // The sensor does not push the liquid: no contact with it.
    let report = scene.coupling.report();
    assert!(!report.touched.iter().any(|c| c.collider == sensor));
    // Out of the liquid: all of them left.
    move_collider(&mut scene, sensor, 0.5, 2.0);
    scene.step();
    let out = scene.coupling.sensors()[0].clone();
    assert_eq!((out.inside, out.entered, out.exited), (0, 0, r.inside));
    // Back in: they enter again; a slight move later, few enter or leave.
    move_collider(&mut scene, sensor, 0.5, 0.15);
    scene.step();
    let back = scene.coupling.sensors()[0].clone();
    assert_eq!(back.entered, back.inside);
    scene.step();
    let still = scene.coupling.sensors()[0].clone();
    assert!(still.entered + still.exited < still.inside / 2, "{still:?}");
    // Off again: the reports go.
    scene.coupling.track_sensors(false, false);
    scene.step();
    assert!(scene.coupling.sensors().is_empty());
}
