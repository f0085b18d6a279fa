//! Reference scenes for measuring accuracy and what it costs, used by
//! `examples/accuracy.rs` (which sweeps the knobs and writes `docs/accuracy.md`).
//!
//! Two scenes, each run with given parameters and timed:
//! - a **hydrostatic pool** at rest, whose effective pressure should grow linearly with
//!   depth (`p = ρ·g·(H − y)`), whose surface should stay put and whose residual velocity
//!   should vanish;
//! - a **dam break** (Martin & Moyce 1952): a column `a` wide and `2a` high released in a
//!   tank `4a` wide. The surge front `Z = x/a` is recorded against `T = t·√(2g/a)` and the
//!   residual column height `H/(2a)` against `t·√(g/a)`.
//!
//! # References
//! - J. C. Martin, W. J. Moyce. *An experimental study of the collapse of liquid columns on
//!   a rigid horizontal plane*. Phil. Trans. R. Soc. A 244, 1952.

use std::time::Instant;

use glam::Vec2;

use crate::{Container, Error, FluidParams, FluidWorld};

/// What the hydrostatic pool measured.
#[derive(Debug, Clone, PartialEq)]
pub struct HydrostaticReport {
    /// Particles.
    pub particles: usize,
    /// Mean bulk density (particles more than `h` from walls and surface) over `ρ₀`.
    pub bulk_density: f32,
    /// Spread of density over depth: `(ρ_bottom − ρ_top) / ρ_mean` of the bulk, in %.
    /// 0 would be incompressible.
    pub density_spread_percent: f32,
    /// Coefficient of determination of a straight-line fit of the effective pressure
    /// `k(ρ − ρ₀) + kₙ·ρⁿ` against depth, over the bulk (1 = exactly hydrostatic).
    pub pressure_linearity: f32,
    /// Change of the surface height over the measured interval, as % of the depth.
    pub surface_drift_percent: f32,
    /// Root-mean-square speed at the end. Unit: m/s.
    pub residual_speed: f32,
    /// Wall-clock seconds per simulated second.
    pub cost: f64,
}

/// What the dam break measured, sampled every frame.
#[derive(Debug, Clone, PartialEq)]
pub struct DamBreakReport {
    /// Particles.
    pub particles: usize,
    /// Dimensionless time `T = t·√(2g/a)` of each sample.
    pub time: Vec<f32>,
    /// Surge front `Z = x_front / a`.
    pub front: Vec<f32>,
    /// Residual column height `H / (2a)` (against `t·√(g/a)` = `T/√2`).
    pub height: Vec<f32>,
    /// Mean density over `ρ₀` at each sample.
    pub density: Vec<f32>,
    /// Wall-clock seconds per simulated second.
    pub cost: f64,
}

/// The `q`-quantile (0..=1) of `values` (sorted in place).
fn quantile(values: &mut [f32], q: f32) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f32::total_cmp);
    values[((values.len() - 1) as f32 * q).round() as usize]
}

/// Runs the hydrostatic pool: `width × depth` metres at rest spacing, `settle` seconds to
/// settle, then `measure` more seconds over which drift and the final state are measured.
///
/// # Errors
/// Invalid parameters or geometry.
pub fn hydrostatic(
    params: &FluidParams,
    width: f32,
    depth: f32,
    settle: f32,
    measure: f32,
) -> Result<HydrostaticReport, Error> {
    let h = params.interaction_radius;
    let walls = Container::aabb(Vec2::ZERO, Vec2::new(width, 3.0 * depth))?;
    let mut world = FluidWorld::new(params.clone(), walls)?;
    world.particles_mut().spawn_block(
        Vec2::ZERO,
        Vec2::new(width, depth),
        params.rest_spacing(),
    )?;
    let frame = 1.0 / 60.0;
    let start = Instant::now();
    let surface = |w: &FluidWorld| {
        let mut y: Vec<f32> = w.particles().positions().iter().map(|p| p.y).collect();
        quantile(&mut y, 0.98)
    };
    for _ in 0..(settle / frame).round() as usize {
        world.step(frame)?;
    }
    let surface_before = surface(&world);
    for _ in 0..(measure / frame).round() as usize {
        world.step(frame)?;
    }
    let cost = start.elapsed().as_secs_f64() / (settle + measure) as f64;
    let surface_after = surface(&world);

    let p = world.particles();
    let n = p.len();
    let bulk: Vec<(f32, f32, f32)> = (0..n)
        .filter(|&i| {
            let x = p.positions()[i];
            x.x > h && x.x < width - h && x.y > h && x.y < surface_after - h
        })
        .map(|i| {
            (
                surface_after - p.positions()[i].y,
                p.densities()[i],
                p.near_densities()[i],
            )
        })
        .collect();
    let mean_rho = bulk.iter().map(|b| b.1).sum::<f32>() / bulk.len().max(1) as f32;
    // Density of the deepest and shallowest fifth of the bulk.
    let mut by_depth = bulk.clone();
    by_depth.sort_by(|a, b| a.0.total_cmp(&b.0));
    let fifth = (by_depth.len() / 5).max(1);
    let avg = |s: &[(f32, f32, f32)]| s.iter().map(|b| b.1).sum::<f32>() / s.len().max(1) as f32;
    let top = avg(&by_depth[..fifth.min(by_depth.len())]);
    let bottom = avg(&by_depth[by_depth.len().saturating_sub(fifth)..]);
    // Least-squares line of effective pressure against depth.
    let pressure = |b: &(f32, f32, f32)| {
        params.stiffness * (b.1 - params.rest_density) + params.near_stiffness * b.2
    };
    let m = bulk.len().max(1) as f64;
    let (sx, sy) = bulk.iter().fold((0.0f64, 0.0f64), |(sx, sy), b| {
        (sx + b.0 as f64, sy + pressure(b) as f64)
    });
    let (mx, my) = (sx / m, sy / m);
    let (mut sxx, mut sxy, mut syy) = (0.0f64, 0.0f64, 0.0f64);
    for b in &bulk {
        let (dx, dy) = (b.0 as f64 - mx, pressure(b) as f64 - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let r2 = if sxx > 0.0 && syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        0.0
    };
    let speed2 = p
        .velocities()
        .iter()
        .map(|v| v.length_squared())
        .sum::<f32>()
        / n.max(1) as f32;
    Ok(HydrostaticReport {
        particles: n,
        bulk_density: mean_rho / params.rest_density,
        density_spread_percent: 100.0 * (bottom - top) / mean_rho.max(f32::MIN_POSITIVE),
        pressure_linearity: r2 as f32,
        surface_drift_percent: 100.0 * (surface_after - surface_before) / depth,
        residual_speed: speed2.sqrt(),
        cost,
    })
}

/// Runs the dam break with column width `a` metres for `seconds`, sampling every frame.
///
/// # Errors
/// Invalid parameters or geometry.
pub fn dam_break(params: &FluidParams, a: f32, seconds: f32) -> Result<DamBreakReport, Error> {
    let walls = Container::aabb(Vec2::ZERO, Vec2::new(4.0 * a, 3.0 * a))?.with_friction(0.1)?;
    let mut world = FluidWorld::new(params.clone(), walls)?;
    world
        .particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(a, 2.0 * a), params.rest_spacing())?;
    let g = params.gravity.length().max(f32::MIN_POSITIVE);
    let frame = 1.0 / 60.0;
    let frames = (seconds / frame).round() as usize;
    let mut report = DamBreakReport {
        particles: world.particles().len(),
        time: Vec::with_capacity(frames),
        front: Vec::with_capacity(frames),
        height: Vec::with_capacity(frames),
        density: Vec::with_capacity(frames),
        cost: 0.0,
    };
    let s = params.rest_spacing();
    let mut elapsed = 0.0f64;
    for f in 1..=frames {
        let start = Instant::now();
        world.step(frame)?;
        elapsed += start.elapsed().as_secs_f64();
        let p = world.particles();
        let mut x: Vec<f32> = p.positions().iter().map(|q| q.x).collect();
        let mut y: Vec<f32> = p
            .positions()
            .iter()
            .filter(|q| q.x < 2.0 * s)
            .map(|q| q.y)
            .collect();
        let t = f as f32 * frame;
        report.time.push(t * (2.0 * g / a).sqrt());
        report.front.push(quantile(&mut x, 0.995) / a);
        report.height.push(quantile(&mut y, 0.995) / (2.0 * a));
        let n = p.len().max(1) as f32;
        report
            .density
            .push(p.densities().iter().sum::<f32>() / n / params.rest_density);
    }
    report.cost = elapsed / seconds as f64;
    Ok(report)
}

/// Mean absolute difference of two curves over their common length.
pub fn curve_error(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    if n == 0 {
        return 0.0;
    }
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f32>() / n as f32
}
