//! Bad input gives a documented error value, never a panic, and leaves the state untouched.

mod common;

use common::dam_break;
use sph2d::glam::Vec2;
use sph2d::{Container, Error, FluidParams, FluidWorld, HalfPlane, Particles, MAX_PARTICLES};

fn invalid(result: Result<impl std::fmt::Debug, Error>) -> &'static str {
    match result {
        Err(Error::InvalidParameter { name, .. }) => name,
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

#[test]
fn each_invalid_parameter_is_named() {
    type Edit = fn(&mut FluidParams);
    let cases: &[(&str, Edit)] = &[
        ("interaction_radius", |p| p.interaction_radius = f32::NAN),
        ("interaction_radius", |p| p.interaction_radius = 0.0),
        ("interaction_radius", |p| p.interaction_radius = -0.1),
        ("interaction_radius", |p| {
            p.interaction_radius = f32::INFINITY
        }),
        ("interaction_radius", |p| p.interaction_radius = 1e-30),
        ("interaction_radius", |p| p.interaction_radius = 1e30),
        ("rest_density", |p| p.rest_density = 0.0),
        ("rest_density", |p| p.rest_density = f32::NAN),
        ("stiffness", |p| p.stiffness = -1.0),
        ("stiffness", |p| p.stiffness = f32::INFINITY),
        ("near_stiffness", |p| p.near_stiffness = f32::NAN),
        ("viscosity_linear", |p| p.viscosity_linear = -0.5),
        ("viscosity_quadratic", |p| {
            p.viscosity_quadratic = f32::NEG_INFINITY
        }),
        ("gravity", |p| p.gravity = Vec2::new(0.0, f32::NAN)),
        ("substeps", |p| p.substeps = 0),
        ("substeps", |p| p.substeps = 65),
        ("relaxation_iterations", |p| p.relaxation_iterations = 0),
        ("relaxation_iterations", |p| p.relaxation_iterations = 1000),
        ("max_speed", |p| p.max_speed = 0.0),
        ("max_speed", |p| p.max_speed = f32::NAN),
        ("adaptive_substeps", |p| p.adaptive_substeps = Some(0.0)),
        ("adaptive_substeps", |p| p.adaptive_substeps = Some(1.5)),
        ("adaptive_substeps", |p| {
            p.adaptive_substeps = Some(f32::NAN)
        }),
    ];
    for (name, edit) in cases {
        let mut p = FluidParams::default();
        edit(&mut p);
        assert_eq!(invalid(p.validate()), *name, "{p:?}");
        assert_eq!(
            invalid(FluidWorld::new(p.clone(), Container::unbounded())),
            *name
        );
        let mut world = FluidWorld::new(FluidParams::default(), Container::unbounded()).unwrap();
        assert_eq!(invalid(world.set_params(p)), *name);
        assert_eq!(
            world.params(),
            &FluidParams::default(),
            "a rejected set_params changed params"
        );
    }
}

#[test]
fn error_messages_say_what_to_do() {
    let p = FluidParams {
        interaction_radius: -1.0,
        ..FluidParams::default()
    };
    let msg = p.validate().unwrap_err().to_string();
    assert!(
        msg.contains("interaction_radius") && msg.contains("> 0"),
        "{msg}"
    );
    let msg = Error::NonFiniteState {
        particle: 7,
        field: "velocity",
    }
    .to_string();
    assert!(
        msg.contains("particle 7") && msg.contains("remove_indices"),
        "{msg}"
    );
}

#[test]
fn bad_frame_times_are_rejected() {
    let mut world = dam_break(FluidParams::default(), 0.2);
    for dt in [0.0, -1.0 / 60.0, f32::NAN, f32::INFINITY, 1e-9, 2.0] {
        assert_eq!(invalid(world.step(dt)), "frame_dt", "dt = {dt}");
    }
}

#[test]
fn a_non_finite_particle_is_named_and_the_state_is_untouched() {
    let mut world = dam_break(FluidParams::default(), 0.2);
    world.step(1.0 / 60.0).unwrap();
    world.particles_mut().velocities_mut()[5] = Vec2::new(f32::NAN, 0.0);
    let before = world.particles().clone();
    assert_eq!(
        world.step(1.0 / 60.0).unwrap_err(),
        Error::NonFiniteState {
            particle: 5,
            field: "velocity"
        }
    );
    assert_eq!(world.particles().positions(), before.positions());
    world.particles_mut().velocities_mut()[5] = Vec2::ZERO;
    world.particles_mut().positions_mut()[9] = Vec2::new(0.1, f32::INFINITY);
    assert_eq!(
        world.step(1.0 / 60.0).unwrap_err(),
        Error::NonFiniteState {
            particle: 9,
            field: "position"
        }
    );
    // Removing the particle, as the message suggests, lets the simulation go on.
    assert_eq!(world.particles_mut().remove_indices(&[9]).unwrap(), 1);
    world.step(1.0 / 60.0).unwrap();
}

#[test]
fn spawning_rejects_bad_input_and_overflow_before_allocating() {
    let mut p = Particles::new();
    assert_eq!(
        invalid(p.spawn(Vec2::new(f32::NAN, 0.0), Vec2::ZERO)),
        "position"
    );
    assert_eq!(
        invalid(p.spawn(Vec2::ZERO, Vec2::splat(f32::INFINITY))),
        "velocity"
    );
    assert_eq!(
        invalid(p.spawn_block(Vec2::ZERO, Vec2::ONE, 0.0)),
        "spacing"
    );
    assert_eq!(
        invalid(p.spawn_block(Vec2::ZERO, Vec2::ONE, f32::NAN)),
        "spacing"
    );
    assert_eq!(invalid(p.spawn_block(Vec2::ONE, Vec2::ZERO, 0.1)), "max");
    assert_eq!(invalid(p.spawn_disc(Vec2::ZERO, -1.0, 0.1)), "radius");
    assert_eq!(invalid(p.spawn_disc(Vec2::ZERO, 1.0, -0.1)), "spacing");
    // A block of 1e18 particles: an error, not an abort.
    match p.spawn_block(Vec2::ZERO, Vec2::splat(1e9), 1.0) {
        Err(Error::TooManyParticles { max, .. }) => assert_eq!(max, MAX_PARTICLES),
        other => panic!("expected TooManyParticles, got {other:?}"),
    }
    assert!(matches!(
        p.spawn_disc(Vec2::ZERO, 1e9, 1e-3),
        Err(Error::TooManyParticles { .. })
    ));
    assert!(p.is_empty(), "a failed spawn must not add particles");
    // A box smaller than one spacing is empty, not an error.
    assert!(p
        .spawn_block(Vec2::ZERO, Vec2::splat(0.01), 0.1)
        .unwrap()
        .is_empty());
}

#[test]
fn every_removal_reports_its_count() {
    let mut p = Particles::new();
    let block = p.spawn_block(Vec2::ZERO, Vec2::new(1.0, 1.0), 0.1).unwrap();
    assert_eq!(block.len(), 100);
    assert_eq!(p.remove_indices(&[3, 3, 7, 0]).unwrap(), 3);
    assert_eq!(p.len(), 97);
    assert_eq!(
        p.remove_indices(&[97]),
        Err(Error::IndexOutOfRange { index: 97, len: 97 })
    );
    assert_eq!(p.len(), 97, "a failed removal must not remove anything");
    let left = p.remove_in_region(Vec2::new(0.0, 0.0), Vec2::new(0.5, 1.0));
    assert!(left > 0);
    assert!(p.positions().iter().all(|x| x.x > 0.5));
    let fast = p.remove_where(|i, _, _| i % 2 == 0);
    assert_eq!(fast + p.len(), 97 - left);
    let n = p.len();
    assert_eq!(p.clear(), n);
}

#[test]
fn bad_walls_are_rejected() {
    assert_eq!(invalid(HalfPlane::new(Vec2::ZERO, Vec2::ZERO)), "normal");
    assert_eq!(
        invalid(HalfPlane::new(Vec2::splat(f32::NAN), Vec2::Y)),
        "point"
    );
    assert_eq!(invalid(Container::aabb(Vec2::ONE, Vec2::ZERO)), "max");
    assert_eq!(
        invalid(Container::aabb(Vec2::ZERO, Vec2::new(1.0, f32::NAN))),
        "max"
    );
    assert_eq!(
        invalid(Container::unbounded().with_friction(1.5)),
        "friction"
    );
    assert_eq!(
        invalid(Container::unbounded().with_friction(-0.1)),
        "friction"
    );
    for bad in [-0.01, 1.5, f32::NAN, f32::INFINITY] {
        assert_eq!(invalid(Container::unbounded().with_drag(bad)), "drag");
    }
    for ok in [0.0, 0.004, 1.0] {
        assert_eq!(Container::unbounded().with_drag(ok).unwrap().drag(), ok);
    }
}

#[test]
fn with_resolution_scales_lengths_keeps_gravity_and_bad_factors_fail_validation() {
    let d = FluidParams::default();
    let fine = d.with_resolution(0.5);
    assert_eq!(fine.interaction_radius, 0.5 * d.interaction_radius);
    // Stiffnesses go as 1/h and viscosities as 1/h² (the same liquid at any resolution),
    // and the substep with h.
    assert_eq!(fine.stiffness, 2.0 * d.stiffness);
    assert_eq!(fine.viscosity_quadratic, 4.0 * d.viscosity_quadratic);
    assert_eq!(fine.substeps, 2 * d.substeps);
    assert_eq!(fine.gravity, d.gravity);
    assert!(fine.validate().is_ok());
    assert!((fine.rest_spacing() / d.rest_spacing() - 0.5).abs() < 1e-5);
    for bad in [0.0, -1.0, f32::NAN] {
        assert!(matches!(
            d.with_resolution(bad).validate(),
            Err(sph2d::Error::InvalidParameter { .. })
        ));
    }
}
