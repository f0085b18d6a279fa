//! The accuracy harness measures what it claims, and the presets and adaptive substepping
//! do what they say.

use sph2d::accuracy::{curve_error, dam_break, hydrostatic};
use sph2d::glam::Vec2;
use sph2d::{Container, FluidParams, FluidWorld, Quality};

#[test]
fn hydrostatic_pool_is_at_rest_with_pressure_growing_with_depth() {
    let r = hydrostatic(&FluidParams::default(), 1.0, 0.6, 8.0, 1.0).unwrap();
    assert!((0.99..1.02).contains(&r.bulk_density), "{r:?}");
    assert!(
        r.pressure_linearity > 0.95,
        "pressure does not follow depth: {r:?}"
    );
    assert!(
        r.density_spread_percent > 0.0,
        "deeper liquid must be denser: {r:?}"
    );
    assert!(r.surface_drift_percent.abs() < 1.0, "{r:?}");
    assert!(r.residual_speed < 0.05, "{r:?}");
}

#[test]
fn dam_break_front_advances_and_column_falls() {
    let r = dam_break(&FluidParams::default(), 0.4, 1.0).unwrap();
    let (first, last) = (r.front[0], *r.front.last().unwrap());
    assert!(first < 1.1 && last > 2.0, "front {first} -> {last}");
    assert!(
        *r.height.last().unwrap() < 0.6 * r.height[0],
        "column did not fall"
    );
    // Shallow-water theory bounds the front speed by 2√(g·2a): dZ/dT ≤ 2.
    let t_half = r.time.iter().position(|&t| t > 2.0).unwrap();
    assert!(
        r.front[t_half] < 1.0 + 2.0 * r.time[t_half],
        "front faster than theory"
    );
    assert_eq!(curve_error(&r.front, &r.front), 0.0);
}

#[test]
fn presets_set_substeps_and_iterations() {
    let d = FluidParams::default();
    assert_eq!(d.with_quality(Quality::Balanced), d);
    let fast = d.with_quality(Quality::Fast);
    let accurate = d.with_quality(Quality::Accurate);
    // Fast spends fewer iterations than the defaults (iterations buy rest density), and
    // Accurate more substeps (substeps buy the front's agreement with experiment; see
    // `docs/accuracy.md`).
    assert_eq!(fast.substeps, d.substeps);
    assert!(fast.relaxation_iterations < d.relaxation_iterations);
    assert!(accurate.substeps > d.substeps);
    assert!(accurate.relaxation_iterations >= d.relaxation_iterations);
    fast.validate().unwrap();
    accurate.validate().unwrap();
}

#[test]
fn adaptive_substeps_add_substeps_for_fast_particles() {
    let params = FluidParams {
        adaptive_substeps: Some(0.1),
        ..FluidParams::default()
    };
    let walls = Container::aabb(Vec2::splat(-5.0), Vec2::splat(5.0)).unwrap();
    let mut world = FluidWorld::new(params, walls).unwrap();
    world.particles_mut().spawn(Vec2::ZERO, Vec2::ZERO).unwrap();
    assert_eq!(world.step(1.0 / 60.0).unwrap().substeps, 4);
    // 12 m/s over 1/60 s is 0.2 m = 2·h: 20 substeps of 0.1·h.
    world.particles_mut().velocities_mut()[0] = Vec2::new(12.0, 0.0);
    assert_eq!(world.step(1.0 / 60.0).unwrap().substeps, 20);
}
