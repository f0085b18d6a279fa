//! One test per fixed bug, named after it.

use sph2d::glam::Vec2;
use sph2d::{Container, Error, FluidParams, FluidWorld};

/// cargo-fuzz crash d75c748d: a disc spawned around y = 6e34 and a linear viscosity of
/// 8e34 were accepted; the viscosity impulse overflowed f32 and the next step produced NaN.
/// Now both are rejected (positions beyond MAX_STATE_MAGNITUDE, viscosity beyond 1e9) and
/// the step stays finite.
#[test]
fn fuzz_d75c748d_huge_coordinates_and_viscosity_gave_nan() {
    let walls = Container::aabb(Vec2::splat(-1.0), Vec2::splat(1.0))
        .unwrap()
        .with_friction(0.3)
        .unwrap();
    let mut world = FluidWorld::new(FluidParams::default(), walls).unwrap();
    let p = world.particles_mut();
    p.spawn_disc(Vec2::new(0.9736213, 0.7470588), 0.7470588, 0.7783088)
        .unwrap();
    assert!(p.spawn_disc(Vec2::splat(f32::NAN), 0.747, 0.747).is_err());
    assert!(matches!(
        p.spawn_disc(
            Vec2::new(0.7470588, 6.206322e34),
            8.0959105e34,
            8.0959105e34
        ),
        Err(Error::InvalidParameter { name: "center", .. })
    ));
    let mut params = world.params().clone();
    params.viscosity_linear = 8.0959105e34;
    assert!(matches!(
        world.set_params(params),
        Err(Error::InvalidParameter {
            name: "viscosity_linear",
            ..
        })
    ));
    world.step(0.8568627).unwrap();
    assert!(world.particles().positions().iter().all(|x| x.is_finite()));
    // Huge values written directly are caught by the step, which then changes nothing.
    world.particles_mut().velocities_mut()[0] = Vec2::new(3e30, 0.0);
    assert!(matches!(
        world.step(1.0 / 60.0),
        Err(Error::StateOutOfRange {
            particle: 0,
            field: "velocity",
            ..
        })
    ));
}
