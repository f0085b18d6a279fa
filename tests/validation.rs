//! The liquid against experiment and analytic solutions, at every preset and resolution:
//! a released block stays at its rest density, a resting pool touches its walls with a
//! hydrostatic pressure, the dam break follows Martin & Moyce 1952 and Koshizuka & Oka
//! 1996 (`tests/data/`), and the same scene at `h`, `h/2`, `h/4` (and, with `--ignored`, `h/8`) is the same liquid.

use sph2d::accuracy::{
    dam_break, dam_break_ensemble, hydrostatic, mean_error, parse_series, ritter_front,
    rms_relative_error,
};
use sph2d::{FluidParams, Quality};

const PRESETS: [Quality; 3] = [Quality::Fast, Quality::Balanced, Quality::Accurate];

fn data(name: &str) -> Vec<[f32; 2]> {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    parse_series(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// Mean front error of the dam-break ensemble (21 columns of width 0.9–1.1 m, the
/// experiments' 1 × 2 m column in the middle, see `accuracy::dam_break_ensemble`) against
/// both data sets, up to T = 3 (before the surge reaches the far wall): `[[mean, sd]; 2]`.
fn front_errors(params: &FluidParams) -> [[f32; 2]; 2] {
    let runs = dam_break_ensemble(params, 1.0, 0.75, 21).unwrap();
    let curves: Vec<Vec<[f32; 2]>> = runs.iter().map(|r| r.front_curve()).collect();
    for sim in &curves {
        for [t, z] in sim {
            assert!(
                *z <= ritter_front(*t) + 0.05,
                "front {z} ahead of Ritter at T = {t}"
            );
        }
    }
    let mm = mean_error(&curves, &data("martin_moyce_1952_front.csv"), 3.0).unwrap();
    let ko = mean_error(&curves, &data("koshizuka_oka_1996_front.csv"), 3.0).unwrap();
    [mm, ko]
}

#[test]
fn released_block_stays_at_rest_density_at_every_preset() {
    for q in PRESETS {
        let p = FluidParams::default().with_quality(q);
        // The spawned square lattice recrystallises as it settles, and the energy that
        // frees takes several seconds to damp out (measured at the old Accurate, 4 × 4:
        // 0.11 m/s after 7 s, 0.009 after 14 s).
        let r = hydrostatic(&p, 1.0, 0.5, 12.0, 1.0).unwrap();
        eprintln!("{q:?}: {r:?}");
        assert!(r.max_height_ratio <= 1.01, "{q:?}: the block rose: {r:?}");
        // Measured: Fast 0.9906 of its spawned height, Balanced 0.9952, Accurate (6 × 3)
        // 0.9982 (before the carried pressure, `step::PRESSURE_CARRY`: 0.984, 0.992, and
        // 0.995 at the old Accurate, 4 × 4).
        let tolerance = 0.01;
        assert!(
            (r.height_ratio - 1.0).abs() <= tolerance,
            "{q:?}: settled at {} of its spawned height",
            r.height_ratio
        );
        assert!(
            (r.bulk_density - 1.0).abs() <= tolerance,
            "{q:?}: bulk density {} ρ₀",
            r.bulk_density
        );
        assert!(r.residual_speed < 0.05, "{q:?}: not at rest: {r:?}");
    }
}

/// A pool four times the test block's depth (2 m, 46 rows) comes to rest at the default
/// preset, compressed by about 2.4% (deep pools compress in proportion to their depth at a
/// given substep); and with twice the substeps at the default `incompressibility` it comes
/// to rest too, and compresses less. Regression: before the incompressibility's gain was
/// bounded (`step::INCOMPRESSIBILITY_GAIN_MAX`) the pool at 8 substeps kept 0.073 m/s rms
/// (measured 0.0029 now).
#[test]
fn deep_pool_comes_to_rest_at_the_defaults_and_with_more_substeps() {
    let r = hydrostatic(&FluidParams::default(), 1.0, 2.0, 15.0, 1.0).unwrap();
    eprintln!("defaults: {r:?}");
    assert!(r.residual_speed < 0.01, "not at rest: {r:?}");
    assert!(
        (r.height_ratio - 1.0).abs() <= 0.04,
        "settled at {}",
        r.height_ratio
    );
    let p = FluidParams {
        substeps: 8,
        ..FluidParams::default()
    };
    let r = hydrostatic(&p, 1.0, 2.0, 15.0, 1.0).unwrap();
    eprintln!("8 substeps: {r:?}");
    assert!(r.residual_speed < 0.01, "not at rest: {r:?}");
    assert!(
        (r.height_ratio - 1.0).abs() <= 0.02,
        "settled at {}",
        r.height_ratio
    );
}

#[test]
fn resting_pool_touches_its_walls_with_hydrostatic_pressure() {
    let p = FluidParams::default();
    let r = hydrostatic(&p, 1.0, 0.8, 12.0, 1.0).unwrap();
    eprintln!("{r:?}");
    assert!(
        r.wall_gap <= 0.5,
        "gap of {} spacings at a wall",
        r.wall_gap
    );
    // The bar: within 5% (1.8% at the defaults of 4 × 3; it was 6.5% at 6 × 2).
    assert!(
        (r.pressure_slope_ratio - 1.0).abs() <= 0.05,
        "pressure slope {} of ρg",
        r.pressure_slope_ratio
    );
    assert!(r.pressure_linearity >= 0.99, "R² {}", r.pressure_linearity);
}

#[test]
fn dam_break_front_follows_experiment_and_more_time_buys_accuracy() {
    let errors: Vec<[[f32; 2]; 2]> = PRESETS
        .iter()
        .map(|q| front_errors(&FluidParams::default().with_quality(*q)))
        .collect();
    eprintln!("front RMS error [mean, sd] against [Martin & Moyce, Koshizuka & Oka]: {errors:?}");
    let [[balanced_mm, _], [balanced_ko, _]] = errors[1];
    assert!(
        balanced_mm <= 0.10,
        "Balanced: {balanced_mm} against Martin & Moyce"
    );
    assert!(
        balanced_ko <= 0.10,
        "Balanced: {balanced_ko} against Koshizuka & Oka"
    );
    // The bar: the error does not grow from Fast to Balanced to Accurate. Measured
    // (means over the ensemble, against Martin & Moyce / Koshizuka & Oka): Fast 4.16 /
    // 3.93%, Balanced 4.08 / 3.77%, Accurate 3.72 / 3.49%; a single run scatters by 0.2–0.35
    // of a point (the standard deviation over the ensemble), more than Fast and Balanced
    // differ by, which is why the test compares ensembles. The margin of that first step
    // (0.08 of a point against Martin & Moyce) is within the scatter of the mean (about
    // 0.07), so a solver change may flip it: look at the per-setting table of
    // `docs/accuracy.md` before loosening it. Without the walls' shear
    // (`accuracy::DAM_BREAK_DRAG`) Balanced was 0.04 of a point behind Fast. Not met at
    // h/2 (4.57%, 4.75%, 4.96% over 21 columns), see `docs/accuracy.md`.
    for k in 1..errors.len() {
        for d in 0..2 {
            assert!(
                errors[k][d][0] <= errors[k - 1][d][0],
                "{:?} is further from experiment than {:?}: {errors:?}",
                PRESETS[k],
                PRESETS[k - 1]
            );
        }
    }
    // And every preset is within 5% of both experiments.
    for (k, e) in errors.iter().enumerate() {
        assert!(
            e[0][0] <= 0.05 && e[1][0] <= 0.05,
            "{:?}: {e:?}",
            PRESETS[k]
        );
    }
}

#[test]
fn residual_column_height_follows_experiment() {
    let r = dam_break(&FluidParams::default(), 1.0, 0.75).unwrap();
    let e = rms_relative_error(
        &r.height_curve(),
        &data("martin_moyce_1952_height.csv"),
        3.0,
    )
    .unwrap();
    eprintln!("residual height RMS error against Martin & Moyce: {e}");
    assert!(e <= 0.10, "residual height {e} from Martin & Moyce");
}

#[test]
fn same_scene_at_h_h2_h4_is_the_same_liquid() {
    same_scene_at(&[1.0, 0.5, 0.25]);
}

/// The same at `h/8` (68,635 particles in the dam break, 32 substeps; about a minute on
/// two cores, so not in the default run): `cargo test --release --test validation --
/// --ignored`. Measured: settled height 1.0006 against 0.9951 at `h` (0.9984 against 0.9921
/// before the carried pressure), front within 3% RMS.
#[test]
#[ignore = "about a minute in release; run with --ignored"]
fn same_scene_at_h8_is_the_same_liquid() {
    same_scene_at(&[1.0, 0.125]);
}

/// The resting pool and the dam break at each resolution factor of `factors` (the first
/// is the reference): settled heights within 2%, fronts within 3% RMS, none capped.
fn same_scene_at(factors: &[f32]) {
    let mut heights = Vec::new();
    let mut fronts = Vec::new();
    for &f in factors {
        let p = FluidParams::default().with_resolution(f);
        let rest = hydrostatic(&p, 1.0, 0.5, 2.0, 0.5).unwrap();
        let dam = dam_break(&p, 1.0, 0.75).unwrap();
        eprintln!(
            "h×{f}: {} particles, settled height {}, {} substeps",
            rest.particles, rest.height_ratio, p.substeps
        );
        assert_eq!(rest.capped_particles + dam.capped_particles, 0, "h×{f}");
        heights.push(rest.height_ratio);
        fronts.push(dam.front_curve());
    }
    for k in 1..factors.len() {
        assert!(
            (heights[k] - heights[0]).abs() <= 0.02,
            "settled heights {heights:?}"
        );
        let d = rms_relative_error(&fronts[k], &fronts[0], 3.0).unwrap();
        assert!(d <= 0.03, "front at h×{} differs by {d} RMS", factors[k]);
    }
}

/// Mean horizontal velocity of a slab `depth` deep and 6 m long, launched at `u0` along a
/// long floor of shear coefficient `drag`, after `seconds`.
fn sliding_slab_speed(params: &FluidParams, depth: f32, u0: f32, drag: f32, seconds: f32) -> f32 {
    use sph2d::glam::Vec2;
    use sph2d::{Container, FluidWorld};
    let floor = Container::aabb(Vec2::new(-1.0, 0.0), Vec2::new(14.0, 2.0))
        .unwrap()
        .with_drag(drag)
        .unwrap();
    let mut world = FluidWorld::new(params.clone(), floor).unwrap();
    let s = params.rest_spacing();
    world
        .particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(6.0, depth), s)
        .unwrap();
    for v in world.particles_mut().velocities_mut() {
        *v = Vec2::new(u0, 0.0);
    }
    for _ in 0..(seconds * 60.0).round() as usize {
        world.step(1.0 / 60.0).unwrap();
    }
    let v = world.particles().velocities();
    v.iter().map(|v| v.x).sum::<f32>() / v.len() as f32
}

/// The walls' drag is the bed friction of open-channel hydraulics, `τ = ρ·c·u²`: a slab of
/// depth `D` sliding at `u` slows as `du/dt = −c·u²/D`, so `u(t) = u₀/(1 + c·u₀·t/D)`, and
/// it is the same stress at any resolution. The loss is measured against the same slab on a
/// frictionless floor. Measured: 0.137 m/s at `h` and 0.133 at `h/2` against the law's
/// 0.125 (the slab's ends slump, and a thinner layer slows faster; a 2 m slab lost 0.18).
#[test]
fn a_slab_on_a_rough_floor_slows_as_the_bed_friction_law_at_any_resolution() {
    let (depth, u0, c, t) = (0.3, 2.0, 0.02, 0.5);
    let analytic = u0 - u0 / (1.0 + c * u0 * t / depth);
    let mut losses = Vec::new();
    for f in [1.0, 0.5] {
        let p = FluidParams::default().with_resolution(f);
        let free = sliding_slab_speed(&p, depth, u0, 0.0, t);
        let rough = sliding_slab_speed(&p, depth, u0, c, t);
        let loss = free - rough;
        eprintln!("h×{f}: free {free:.4} m/s, rough {rough:.4} m/s, loss {loss:.4} (analytic {analytic:.4})");
        losses.push(loss);
    }
    for (k, loss) in losses.iter().enumerate() {
        assert!(
            (loss / analytic - 1.0).abs() <= 0.12,
            "resolution {k}: lost {loss} m/s, the law {analytic}"
        );
    }
    assert!(
        (losses[1] / losses[0] - 1.0).abs() <= 0.1,
        "h and h/2 differ: {losses:?}"
    );
}
