//! Property tests: random particle sets with random valid parameters never produce NaN, a
//! panic, a lost particle or an escape; random invalid parameters give an error.

use proptest::prelude::*;
use sph2d::glam::Vec2;
use sph2d::{Container, Error, FluidParams, FluidWorld, Relaxation};

/// Valid parameters, spread over the documented ranges (and well beyond the defaults).
fn valid_params() -> impl Strategy<Value = FluidParams> {
    (
        (0.02f32..0.5, 0.3f32..10.0, 0.0f32..1e5, 0.0f32..1e5),
        (0.0f32..100.0, 0.0f32..100.0, -50.0f32..50.0, -50.0f32..50.0),
        (
            1u32..8,
            1u32..5,
            any::<bool>(),
            prop_oneof![Just(f32::INFINITY), 0.1f32..100.0],
        ),
        (0u32..16, 0u32..5),
    )
        .prop_map(
            |((h, rho0, k, kn), (sigma, beta, gx, gy), (sub, it, gs, vmax), (reorder, skin))| {
                FluidParams {
                    interaction_radius: h,
                    rest_density: rho0,
                    stiffness: k,
                    // 0, 0.5 and 1: without, half and full incompressibility pressure.
                    incompressibility: (reorder % 3) as f32 * 0.5,
                    near_stiffness: kn,
                    viscosity_linear: sigma,
                    viscosity_quadratic: beta,
                    gravity: Vec2::new(gx, gy),
                    substeps: sub,
                    relaxation: if gs {
                        Relaxation::GaussSeidel
                    } else {
                        Relaxation::Jacobi
                    },
                    relaxation_iterations: it,
                    max_speed: vmax,
                    reorder_interval: reorder,
                    // 0, 0.25, ..., 1: the whole documented range of the skin.
                    neighbor_skin: skin as f32 * 0.25,
                    adaptive_substeps: if sub % 2 == 0 {
                        Some(0.1 + 0.1 * it as f32)
                    } else {
                        None
                    },
                    effects: Default::default(),
                }
            },
        )
}

/// Up to 150 particles in the unit-2 box; about a fifth snapped to a coarse grid so that
/// coincident particles are common.
fn particle_set() -> impl Strategy<Value = Vec<(Vec2, Vec2)>> {
    prop::collection::vec(
        (0.0f32..2.0, 0.0f32..2.0, -5.0f32..5.0, -5.0f32..5.0, 0u8..5),
        0..150,
    )
    .prop_map(|v| {
        v.into_iter()
            .map(|(x, y, vx, vy, snap)| {
                let p = if snap == 0 {
                    (Vec2::new(x, y) * 4.0).round() / 4.0
                } else {
                    Vec2::new(x, y)
                };
                (p.clamp(Vec2::ZERO, Vec2::splat(2.0)), Vec2::new(vx, vy))
            })
            .collect()
    })
}

/// 48 cases by default (what CI runs); `PROPTEST_CASES=5000 cargo test --release --test
/// properties` runs more (the README's robustness section).
fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(48);
    ProptestConfig {
        cases,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn random_scenes_stay_finite_inside_and_complete(
        params in valid_params(),
        particles in particle_set(),
        frame_dt in 1e-3f32..0.2,
    ) {
        prop_assert!(params.validate().is_ok());
        let walls = Container::aabb(Vec2::ZERO, Vec2::splat(2.0)).unwrap().with_friction(0.2).unwrap();
        let mut world = FluidWorld::new(params, walls).unwrap();
        for &(p, v) in &particles {
            world.particles_mut().spawn(p, v).unwrap();
        }
        let tol = 1e-4 * world.params().interaction_radius;
        for _ in 0..20 {
            world.step(frame_dt).unwrap();
            let p = world.particles();
            prop_assert_eq!(p.len(), particles.len());
            for (x, v) in p.positions().iter().zip(p.velocities()) {
                prop_assert!(x.is_finite() && v.is_finite(), "non-finite: {} {}", x, v);
                prop_assert!(world.container().contains(*x, tol), "escaped: {}", x);
            }
        }
    }

    #[test]
    fn random_invalid_parameters_are_errors(
        params in valid_params(),
        field in 0usize..10,
        bad in prop_oneof![
            Just(f32::NAN), Just(f32::INFINITY), Just(f32::NEG_INFINITY),
            Just(-1.0f32), Just(0.0f32), Just(-1e30f32)
        ],
    ) {
        let mut p = params;
        // Zero is valid for the stiffnesses and viscosities; use -1 there instead.
        let nonzero = |v: f32| if v == 0.0 { -1.0 } else { v };
        match field {
            0 => p.interaction_radius = bad,
            1 => p.rest_density = bad,
            2 => p.stiffness = nonzero(bad),
            3 => p.near_stiffness = nonzero(bad),
            4 => p.viscosity_linear = nonzero(bad),
            5 => p.viscosity_quadratic = nonzero(bad),
            6 => p.gravity.x = if bad.is_finite() { f32::NAN } else { bad },
            7 => p.max_speed = if bad == f32::INFINITY { f32::NAN } else { bad },
            8 => p.substeps = 0,
            _ => p.relaxation_iterations = 0,
        }
        let invalid = |r: Result<(), Error>| matches!(r, Err(Error::InvalidParameter { .. }));
        prop_assert!(invalid(p.validate()), "accepted {:?}", p);
        prop_assert!(FluidWorld::new(p.clone(), Container::unbounded()).is_err());
        let mut world = FluidWorld::new(FluidParams::default(), Container::unbounded()).unwrap();
        prop_assert!(invalid(world.set_params(p)));
    }

    #[test]
    fn random_frame_times_are_checked(dt in prop_oneof![
        Just(f32::NAN), Just(-1.0f32), Just(0.0f32), Just(5.0f32), -1e3f32..0.0, 1.0001f32..1e6
    ]) {
        let mut world = FluidWorld::new(FluidParams::default(), Container::unbounded()).unwrap();
        world.particles_mut().spawn(Vec2::ZERO, Vec2::ZERO).unwrap();
        let before = world.particles().positions().to_vec();
        prop_assert!(world.step(dt).is_err());
        prop_assert_eq!(world.particles().positions(), &before[..]);
    }
}
