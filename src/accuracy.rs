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
//! Against experiment: [`parse_series`] reads a measured series (the repository's
//! `tests/data/*.csv`: Martin & Moyce 1952 and Koshizuka & Oka 1996 surge fronts, Martin &
//! Moyce's residual heights), and [`rms_relative_error`] compares a simulated curve with it.
//! [`ritter_front`] is the frictionless shallow-water bound.
//!
//! # References
//! - J. C. Martin, W. J. Moyce. *An experimental study of the collapse of liquid columns on
//!   a rigid horizontal plane*. Phil. Trans. R. Soc. A 244, 1952.
//! - S. Koshizuka, Y. Oka. *Moving-particle semi-implicit method for fragmentation of
//!   incompressible fluid*. Nucl. Sci. Eng. 123, 1996.
//! - A. Ritter. *Die Fortpflanzung der Wasserwellen*. Z. Ver. Deutsch. Ing. 36, 1892.

use glam::Vec2;

use crate::clock::Stopwatch;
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
    /// Height of the settled pool (twice the particles' mean height) over the height of
    /// the block as spawned. 1 is a liquid at its rest density.
    pub height_ratio: f32,
    /// The largest [`height_ratio`](Self::height_ratio) of any frame: above 1, a released
    /// block rose.
    pub max_height_ratio: f32,
    /// Coefficient of determination of a straight-line fit of the relaxation's pressure
    /// ([`FluidWorld::pressures`], as a field: [`smoothed_pressures`]) against depth, over
    /// rows one spacing high from the second above the floor (the first rests on the
    /// floor's own push) to `h` below the surface (where the free surface cuts the kernel
    /// sums off), the particles at the side walls included (1 = exactly linear).
    pub pressure_linearity: f32,
    /// The fitted pressure slope over the hydrostatic one, `4g/(h·Σq(1−q)·n)` (see
    /// [`PairScratch::pressures`](crate::step::PairScratch::pressures)).
    pub pressure_slope_ratio: f32,
    /// The largest gap between a wall and the liquid, in spacings beyond the half
    /// spacing at which the lattice starts: for every band two spacings wide along the
    /// side walls (below the surface) and the floor, the nearest particle's distance.
    pub wall_gap: f32,
    /// Change of the surface height over the measured interval, as % of the depth.
    pub surface_drift_percent: f32,
    /// Root-mean-square speed at the end. Unit: m/s.
    pub residual_speed: f32,
    /// The most particles at the neighbour cap in any frame
    /// ([`StepStats::capped_particles`](crate::StepStats::capped_particles)).
    pub capped_particles: usize,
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
    /// The most particles at the neighbour cap in any frame.
    pub capped_particles: usize,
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
    let spacing = params.rest_spacing();
    if params.gravity == Vec2::ZERO {
        return Err(Error::InvalidParameter {
            name: "gravity",
            value: 0.0,
            expected: "a non-zero gravity: the hydrostatic pool needs one",
        });
    }
    let walls = Container::aabb(Vec2::ZERO, Vec2::new(width, 3.0 * depth))?;
    let mut world = FluidWorld::new(params.clone(), walls)?;
    world
        .particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(width, depth), spacing)?;
    let frame = 1.0 / 60.0;
    let start = Stopwatch::start();
    let surface = |w: &FluidWorld| {
        let mut y: Vec<f32> = w.particles().positions().iter().map(|p| p.y).collect();
        quantile(&mut y, 0.98)
    };
    let height = |w: &FluidWorld| {
        let p = w.particles().positions();
        2.0 * p.iter().map(|x| x.y as f64).sum::<f64>() as f32 / p.len().max(1) as f32
    };
    let spawned = height(&world);
    let mut max_height = spawned;
    let mut wall_gap = 0.0f32;
    let mut capped = 0usize;
    let settle_frames = (settle / frame).round() as usize;
    for _ in 0..settle_frames {
        capped = capped.max(world.step(frame)?.capped_particles);
        max_height = max_height.max(height(&world));
    }
    let surface_before = surface(&world);
    for _ in 0..(measure / frame).round() as usize {
        capped = capped.max(world.step(frame)?.capped_particles);
        max_height = max_height.max(height(&world));
        wall_gap = wall_gap.max(wall_gaps(&world, width));
    }
    let cost = start.elapsed().as_secs_f64() / (settle + measure) as f64;
    let surface_after = surface(&world);

    let p = world.particles();
    let n = p.len();
    let bulk: Vec<(f32, f32)> = (0..n)
        .filter(|&i| {
            let x = p.positions()[i];
            x.x > h && x.x < width - h && x.y > h && x.y < surface_after - h
        })
        .map(|i| (surface_after - p.positions()[i].y, p.densities()[i]))
        .collect();
    let mean_rho = bulk.iter().map(|b| b.1).sum::<f32>() / bulk.len().max(1) as f32;
    // Density of the deepest and shallowest fifth of the bulk.
    let mut by_depth = bulk.clone();
    by_depth.sort_by(|a, b| a.0.total_cmp(&b.0));
    let fifth = (by_depth.len() / 5).max(1);
    let avg = |s: &[(f32, f32)]| s.iter().map(|b| b.1).sum::<f32>() / s.len().max(1) as f32;
    let top = avg(&by_depth[..fifth.min(by_depth.len())]);
    let bottom = avg(&by_depth[by_depth.len().saturating_sub(fifth)..]);
    // Row-averaged pressure against depth, every particle of the row (walls included),
    // from the floor up to `h` below the surface: above, the kernel sums are cut off by
    // the free surface and the pressure is the surface's tension, not the hydrostatic one.
    let pressures = smoothed_pressures(&world);
    let rows = ((surface_after - h) / spacing).floor().max(0.0) as usize;
    let mut line = Vec::with_capacity(rows);
    // The first row is left out: the floor carries it with a push of its own (see
    // `step::BOUNDARY_STIFF_MIRROR`), so its pressure is not the liquid's.
    for r in 1..rows {
        let (y0, y1) = (r as f32 * spacing, (r + 1) as f32 * spacing);
        let (mut sum, mut count) = (0.0f64, 0usize);
        for (x, q) in p.positions().iter().zip(&pressures) {
            if x.y >= y0 && x.y < y1 {
                sum += *q as f64;
                count += 1;
            }
        }
        if count > 0 {
            line.push((
                surface_after as f64 - 0.5 * (y0 + y1) as f64,
                sum / count as f64,
            ));
        }
    }
    let (slope, r2) = fit_line(&line);
    let m1 = crate::lattice_sums(spacing / h).stress;
    let expected =
        4.0 * params.gravity.length() / (h * m1 * params.relaxation_iterations.max(1) as f32);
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
        height_ratio: height(&world) / spawned,
        max_height_ratio: max_height / spawned,
        pressure_linearity: r2 as f32,
        pressure_slope_ratio: slope as f32 / expected,
        wall_gap,
        surface_drift_percent: 100.0 * (surface_after - surface_before) / depth,
        residual_speed: speed2.sqrt(),
        capped_particles: capped,
        cost,
    })
}

/// The relaxation's pressure at each particle as a field: the kernel-weighted mean of
/// [`FluidWorld::pressures`] over the particle and its neighbours within `h`, with the
/// density kernel `(1 − q)²` (an SPH interpolation; the per-particle values of a
/// constraint-like pressure scatter with the local packing).
pub fn smoothed_pressures(world: &FluidWorld) -> Vec<f32> {
    let (p, nb) = (world.particles().positions(), world.neighbors());
    let pressures = world.pressures();
    let h = world.params().interaction_radius;
    if pressures.len() != p.len() || nb.len() != p.len() {
        return vec![0.0; p.len()];
    }
    (0..p.len())
        .map(|i| {
            let (mut sum, mut weight) = (pressures[i][0], 1.0f32);
            for &j in nb.of(i) {
                let q = p[i].distance(p[j as usize]) / h;
                if q < 1.0 {
                    let w = (1.0 - q) * (1.0 - q);
                    sum += w * pressures[j as usize][0];
                    weight += w;
                }
            }
            sum / weight
        })
        .collect()
}

/// Least-squares slope and coefficient of determination of `(x, y)` points.
fn fit_line(points: &[(f64, f64)]) -> (f64, f64) {
    let m = points.len().max(1) as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(sx, sy), p| (sx + p.0, sy + p.1));
    let (mx, my) = (sx / m, sy / m);
    let (mut sxx, mut sxy, mut syy) = (0.0f64, 0.0f64, 0.0f64);
    for p in points {
        let (dx, dy) = (p.0 - mx, p.1 - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if sxx > 0.0 && syy > 0.0 {
        (sxy / sxx, sxy * sxy / (sxx * syy))
    } else {
        (0.0, 0.0)
    }
}

/// The largest gap between the walls of a `width`-wide box with its floor at `y = 0` and
/// the liquid in it, in rest spacings beyond half a spacing: bands two spacings wide along
/// both side walls (from the floor to two spacings below the surface) and along the floor.
pub fn wall_gaps(world: &FluidWorld, width: f32) -> f32 {
    let spacing = world.params().rest_spacing();
    let p = world.particles().positions();
    let mut y: Vec<f32> = p.iter().map(|x| x.y).collect();
    let surface = quantile(&mut y, 0.98);
    let band = 2.0 * spacing;
    let mut worst = 0.0f32;
    let mut scan = |along: &dyn Fn(Vec2) -> f32, dist: &dyn Fn(Vec2) -> f32, len: f32| {
        let bands = (len / band).floor().max(0.0) as usize;
        for b in 0..bands {
            let (lo, hi) = (b as f32 * band, (b + 1) as f32 * band);
            let nearest = p
                .iter()
                .filter(|x| (lo..hi).contains(&along(**x)))
                .map(|x| dist(*x))
                .fold(f32::INFINITY, f32::min);
            if nearest.is_finite() {
                worst = worst.max(nearest / spacing - 0.5);
            }
        }
    };
    let wet = surface - 2.0 * spacing;
    scan(&|x| x.y, &|x| x.x, wet);
    scan(&|x| x.y, &|x| width - x.x, wet);
    scan(&|x| x.x, &|x| x.y, width);
    worst
}

/// Runs the dam break with column width `a` metres for `seconds`, sampling every frame.
///
/// # Errors
/// Invalid parameters or geometry.
pub fn dam_break(params: &FluidParams, a: f32, seconds: f32) -> Result<DamBreakReport, Error> {
    dam_break_with_friction(params, a, seconds, DAM_BREAK_FRICTION)
}

/// The wall friction of [`dam_break`]'s tank (see [`Container::with_friction`]): none, as
/// for water on the experiments' smooth walls (Coulomb friction of 0.1 on the back wall
/// held the collapsing column up, 18% above Martin & Moyce's residual heights, measured
/// before the walls' drag).
pub const DAM_BREAK_FRICTION: f32 = 0.0;

/// The walls' shear coefficient of [`dam_break`]'s tank (see [`Container::with_drag`]; all
/// its walls have it): Manning's law `c = g·n²/d^(1/3)` for the experiments' glass
/// (`n = 0.010 s/m^⅓`, Chow 1959, Table 5-6) under Martin & Moyce's surge, about
/// `d = 1.4 cm` deep (a quarter of their `a = 5.7 cm`): `c = 0.0041`. (Koshizuka & Oka's
/// column, `a = 0.146 m`, gives `c ≈ 0.0030`; one value serves both.) The scene is run at
/// `a = 1 m` and compared in Froude-scaled units, so it takes the experiment's
/// coefficient, not that of a 1 m column. Measured on the ensemble of
/// [`dam_break_ensemble`] at the defaults: the front's mean RMS error against Martin &
/// Moyce 4.33% without it, 4.10% with it; the residual column height's error against
/// Martin & Moyce is 2.2% with it.
pub const DAM_BREAK_DRAG: f32 = 0.004;

/// [`dam_break`] in a tank whose walls have friction `friction` (and the drag
/// [`DAM_BREAK_DRAG`]).
///
/// # Errors
/// Invalid parameters, geometry or friction.
pub fn dam_break_with_friction(
    params: &FluidParams,
    a: f32,
    seconds: f32,
    friction: f32,
) -> Result<DamBreakReport, Error> {
    let walls = Container::aabb(Vec2::ZERO, Vec2::new(4.0 * a, 3.0 * a))?
        .with_friction(friction)?
        .with_drag(DAM_BREAK_DRAG)?;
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
        capped_particles: 0,
        cost: 0.0,
    };
    let s = params.rest_spacing();
    let mut elapsed = 0.0f64;
    for f in 1..=frames {
        let start = Stopwatch::start();
        let capped = world.step(frame)?.capped_particles;
        elapsed += start.elapsed().as_secs_f64();
        report.capped_particles = report.capped_particles.max(capped);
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

/// [`dam_break`] for `members` columns whose widths are spread evenly over `a·[0.9, 1.1]`
/// (one member: `a` itself): each member's whole scene (column, tank) is scaled with its
/// width at the same rest spacing, and run for `seconds·√(width/a)` so that every member
/// reaches the same dimensionless time.
///
/// A single dam break is chaotic at the scale of a particle: columns 1% apart in width,
/// whose lattices meet the walls differently, give fronts whose RMS error against
/// experiment scatter by 0.2–0.35 of a point (the standard deviation over 21 columns at
/// 1k particles), as much as the presets differ by. [`mean_error`] over an ensemble compares settings by their mean.
///
/// # Errors
/// Invalid parameters or geometry; `members` of zero.
pub fn dam_break_ensemble(
    params: &FluidParams,
    a: f32,
    seconds: f32,
    members: usize,
) -> Result<Vec<DamBreakReport>, Error> {
    if members == 0 {
        return Err(Error::InvalidParameter {
            name: "members",
            value: 0.0,
            expected: "at least one member",
        });
    }
    (0..members)
        .map(|k| {
            let f = if members == 1 {
                1.0
            } else {
                0.9 + 0.2 * k as f32 / (members - 1) as f32
            };
            dam_break(params, a * f, seconds * f.sqrt())
        })
        .collect()
}

/// The mean and the (population) standard deviation over `curves` of each one's
/// [`rms_relative_error`] against `reference` up to `x_max`, as `[mean, sd]`. `None` if
/// `curves` is empty or any curve covers no reference point.
pub fn mean_error(
    curves: &[Vec<[f32; 2]>],
    reference: &[[f32; 2]],
    x_max: f32,
) -> Option<[f32; 2]> {
    if curves.is_empty() {
        return None;
    }
    let errors = curves
        .iter()
        .map(|c| rms_relative_error(c, reference, x_max).map(f64::from))
        .collect::<Option<Vec<f64>>>()?;
    let n = errors.len() as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let var = errors.iter().map(|e| (e - mean) * (e - mean)).sum::<f64>() / n;
    Some([mean as f32, var.sqrt() as f32])
}

/// Mean absolute difference of two curves over their common length.
pub fn curve_error(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    if n == 0 {
        return 0.0;
    }
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f32>() / n as f32
}

/// Reads a two-column series `x,y` from CSV text: lines starting with `#` are comments, the
/// first other line is a header (skipped if it does not parse as numbers), and every other
/// non-empty line must hold two finite numbers with `x` increasing.
///
/// # Errors
/// [`Error::InvalidData`] naming the first malformed line, or line 0 for a series with
/// fewer than two points.
pub fn parse_series(text: &str) -> Result<Vec<[f32; 2]>, Error> {
    let mut out: Vec<[f32; 2]> = Vec::new();
    let mut header_seen = false;
    for (k, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut fields = line.split(',').map(|f| f.trim().parse::<f32>());
        let parsed = match (fields.next(), fields.next(), fields.next()) {
            (Some(Ok(x)), Some(Ok(y)), None) if x.is_finite() && y.is_finite() => Some([x, y]),
            _ => None,
        };
        match parsed {
            Some(p) => {
                if out.last().is_some_and(|q| p[0] <= q[0]) {
                    return Err(Error::InvalidData {
                        line: k + 1,
                        expected: "an x value greater than the previous line's",
                    });
                }
                out.push(p);
            }
            None if !header_seen && out.is_empty() => header_seen = true,
            None => {
                return Err(Error::InvalidData {
                    line: k + 1,
                    expected: "two finite numbers separated by a comma",
                })
            }
        }
    }
    if out.len() < 2 {
        return Err(Error::InvalidData {
            line: 0,
            expected: "at least two data points",
        });
    }
    Ok(out)
}

/// `curve` (points `[x, y]` with `x` increasing) at `x`, linearly interpolated; `None`
/// outside its range.
pub fn interpolate(curve: &[[f32; 2]], x: f32) -> Option<f32> {
    let k = curve.partition_point(|p| p[0] < x);
    if k == 0 {
        return (curve.first()?[0] == x).then(|| curve[0][1]);
    }
    let (a, b) = (curve[k - 1], *curve.get(k)?);
    let f = (x - a[0]) / (b[0] - a[0]);
    Some(a[1] + f * (b[1] - a[1]))
}

/// Root-mean-square relative difference `(sim − ref)/ref` of the simulated curve `sim`
/// (interpolated) against the reference points with `x ≤ x_max` inside its range. `None`
/// if no reference point is covered.
pub fn rms_relative_error(sim: &[[f32; 2]], reference: &[[f32; 2]], x_max: f32) -> Option<f32> {
    let mut sum = 0.0f64;
    let mut n = 0usize;
    for r in reference.iter().filter(|r| r[0] <= x_max && r[1] != 0.0) {
        if let Some(y) = interpolate(sim, r[0]) {
            let e = ((y - r[1]) / r[1]) as f64;
            sum += e * e;
            n += 1;
        }
    }
    (n > 0).then(|| (sum / n as f64).sqrt() as f32)
}

/// Ritter's (1892) frictionless shallow-water front for a dam of height `2a`:
/// `z = a + 2√(g·2a)·t`, i.e. `Z = 1 + 2T` in Martin & Moyce's units. Real fronts (and
/// any solver with a resolved wall layer) are slower; it bounds the front from above.
pub fn ritter_front(time: f32) -> f32 {
    1.0 + 2.0 * time
}

impl DamBreakReport {
    /// The surge front as points `[T, Z]`.
    pub fn front_curve(&self) -> Vec<[f32; 2]> {
        self.time
            .iter()
            .zip(&self.front)
            .map(|(t, z)| [*t, *z])
            .collect()
    }

    /// The residual column height as points `[T, H]`.
    pub fn height_curve(&self) -> Vec<[f32; 2]> {
        self.time
            .iter()
            .zip(&self.height)
            .map(|(t, z)| [*t, *z])
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_error_gives_the_mean_and_spread_of_the_members() {
        let reference = [[1.0, 1.0], [2.0, 1.0]];
        let close = vec![[0.0, 1.1], [3.0, 1.1]];
        let far = vec![[0.0, 1.3], [3.0, 1.3]];
        let [mean, sd] = mean_error(&[close, far], &reference, 5.0).unwrap();
        assert!(
            (mean - 0.2).abs() < 1e-6 && (sd - 0.1).abs() < 1e-6,
            "{mean} {sd}"
        );
        assert!(mean_error(&[], &reference, 5.0).is_none());
        assert!(mean_error(&[vec![[5.0, 1.0], [6.0, 1.0]]], &reference, 5.0).is_none());
    }

    #[test]
    fn an_ensemble_spreads_its_columns_around_the_width_asked_for() {
        let p = FluidParams::default();
        assert!(dam_break_ensemble(&p, 1.0, 0.05, 0).is_err());
        let one = dam_break_ensemble(&p, 0.5, 0.05, 1).unwrap();
        assert_eq!(one.len(), 1);
        assert_eq!(one[0].front, dam_break(&p, 0.5, 0.05).unwrap().front);
        let three = dam_break_ensemble(&p, 0.5, 0.05, 3).unwrap();
        let n: Vec<usize> = three.iter().map(|r| r.particles).collect();
        assert!(n[0] < n[1] && n[1] < n[2], "{n:?}");
        assert_eq!(n[1], one[0].particles);
        // Every member reaches the same dimensionless time.
        let end: Vec<f32> = three.iter().map(|r| *r.time.last().unwrap()).collect();
        assert!(end.iter().all(|t| (t - end[1]).abs() < 0.1), "{end:?}");
    }

    #[test]
    fn series_parse_and_bad_data_is_an_error() {
        let s = parse_series("# c\nT,Z\n0,1\n1,3\n").unwrap();
        assert_eq!(s, vec![[0.0, 1.0], [1.0, 3.0]]);
        assert_eq!(interpolate(&s, 0.5), Some(2.0));
        assert_eq!(interpolate(&s, 2.0), None);
        for (bad, line) in [
            ("T,Z\n0,1\nx,2\n", 3),
            ("0,1\n1,NaN\n", 2),
            ("0,1\n0,2\n", 2),
            ("T,Z\n0,1,2\n1,2\n", 2),
            ("T,Z\n0,1\n", 0),
        ] {
            match parse_series(bad) {
                Err(Error::InvalidData { line: l, .. }) => assert_eq!(l, line, "{bad:?}"),
                other => panic!("{bad:?} gave {other:?}"),
            }
        }
    }

    #[test]
    fn relative_error_of_a_scaled_curve() {
        let r = [[0.0, 1.0], [1.0, 2.0], [2.0, 4.0]];
        let sim = [[0.0, 1.1], [1.0, 2.2], [2.0, 4.4]];
        let e = rms_relative_error(&sim, &r, 1.5).unwrap();
        assert!((e - 0.1).abs() < 1e-6, "{e}");
        assert!(rms_relative_error(&sim, &r, -1.0).is_none());
    }
}
