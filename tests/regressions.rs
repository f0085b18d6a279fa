//! One test per fixed bug, named after it.

mod common;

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

/// Review of the Verlet lists: a NaN written by an obstacle hook passed the reuse check
/// (`f32::max` drops NaN), so the lists kept pointing at the NaN particle (NaN spread to
/// its neighbours within the step) and, once the user repaired the position, the repaired
/// particle was missing from the reused lists.
#[test]
fn nan_from_a_hook_forces_a_list_rebuild() {
    struct Poison(bool);
    impl sph2d::Obstacles for Poison {
        fn collide(&mut self, s: sph2d::SubstepView<'_>) {
            if self.0 && s.index == 1 {
                s.positions[0] = Vec2::NAN;
                self.0 = false;
            }
        }
    }
    let params = FluidParams::default();
    let h = params.interaction_radius;
    let mut world = common::still_pool(params, 1.0, 0.3, 1.0);
    for _ in 0..120 {
        world.step(1.0 / 60.0).unwrap();
    }
    let safe = world.particles().positions()[0];
    world.step_with(1.0 / 60.0, &mut Poison(true)).unwrap();
    let bad = |w: &FluidWorld| {
        w.particles()
            .positions()
            .iter()
            .filter(|p| !p.is_finite())
            .count()
    };
    assert_eq!(bad(&world), 1, "NaN spread within the step");
    assert!(world.step(1.0 / 60.0).is_err());
    world.particles_mut().positions_mut()[0] = safe;
    world.particles_mut().velocities_mut()[0] = Vec2::ZERO;
    for _ in 0..10 {
        world.step(1.0 / 60.0).unwrap();
        assert_eq!(bad(&world), 0);
        let start = world.particles().previous_positions();
        for (i, &p) in start.iter().enumerate() {
            for (j, &q) in start.iter().enumerate() {
                if i != j && p.distance(q) < h {
                    assert!(
                        world.neighbors().of(i).contains(&(j as u32)),
                        "pair ({i}, {j}) missing after the repair"
                    );
                }
            }
        }
    }
}
