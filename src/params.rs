//! Simulation parameters: every field with its meaning, unit and default.
//!
//! Units are whatever length unit the game uses, called *m* below because the defaults are
//! for a metre-scale scene (interaction radius 0.1 m, gravity 9.81 m/s²). For a pixel-based
//! game, build the defaults in metres and scale them once with
//! [`FluidParams::scaled`] (`FluidParams::default().scaled(100.0)` for 100 px per metre):
//! that multiplies every length-carrying field consistently, so the liquid behaves the same.

use glam::Vec2;

use crate::effects::Effects;
use crate::error::{check_finite_vec, check_range, Error};

/// How the double density relaxation (Clavet et al. 2005, Algorithm 2) is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Relaxation {
    /// Parallel gather form (Jacobi). Each iteration first computes every particle's density
    /// and near-density, then every particle sums its *own* displacement from the symmetric
    /// pair term `-Δt²/2 · ((Pᵢ+Pⱼ)(1−q) + (Pⁿᵢ+Pⁿⱼ)(1−q)²) · r̂ᵢⱼ` (the total the paper's
    /// sweep applies to `i` over both visits of the pair). Runs on all threads, conserves
    /// momentum exactly, and is the default.
    #[default]
    Jacobi,
    /// The paper's in-place sequential sweep (Gauss–Seidel): particle `i` computes its
    /// density from the already-moved neighbours and immediately pushes each neighbour by
    /// `D/2` and itself by `−D/2`. Converges a little faster per iteration but runs on one
    /// thread only.
    GaussSeidel,
}

/// Parameters of the prediction–relaxation step (Clavet, Beaudoin & Poulin 2005).
///
/// Build with [`FluidParams::default`] and change what you need;
/// [`FluidWorld`](crate::FluidWorld) validates on construction and on
/// [`set_params`](crate::FluidWorld::set_params).
#[derive(Debug, Clone, PartialEq)]
pub struct FluidParams {
    /// Interaction radius `h`: particles closer than this interact. Also the spatial-hash
    /// cell size. Unit: m. Default `0.1`. Must be finite and > 0.
    pub interaction_radius: f32,
    /// Rest density `ρ₀` in the paper's kernel units (`Σ (1−q)²` over neighbours,
    /// dimensionless). Default [`DEFAULT_REST_DENSITY`]: the density of a square lattice at
    /// spacing `0.39·h` (20 neighbours each). The near-pressure is always repulsive, so a
    /// liquid at rest settles below `ρ₀`: with the defaults at about `0.8·ρ₀`, 15–17
    /// neighbours per particle (measured by the `settled_density` test). Must be finite and
    /// > 0.
    pub rest_density: f32,
    /// Pressure stiffness `k` in `P = k(ρ − ρ₀)` (Algorithm 2). Unit: m/s² (the displacement
    /// is `Δt²·P`). Default `800`. Range `[0, 1e12]`. The relaxation's stability limiter
    /// caps the effective stiffness at what the substep length allows; at the default step
    /// the default is already at that cap, so raise `substeps` or
    /// `relaxation_iterations` (not `k`) for a stiffer liquid.
    pub stiffness: f32,
    /// Near-pressure stiffness `k_near` in `P_near = k_near·ρ_near` (Algorithm 2); keeps
    /// particles from clustering. Unit: m/s². Default `1400`. Range `[0, 1e12]`. Keep it above
    /// `k·(ρ₀ − 1)`: below that an isolated pair of particles attracts even when the two
    /// coincide, and droplets buzz instead of coming to rest.
    pub near_stiffness: f32,
    /// Linear viscosity `σ` (Algorithm 5). Unit: 1/s. Default `1.0`. Raise for honey-like
    /// liquids. Range `[0, 1e9]`.
    pub viscosity_linear: f32,
    /// Quadratic viscosity `β` (Algorithm 5); damps fast approaches, which keeps
    /// low-viscosity liquids stable. Unit: 1/m. Default `5.0`. Range `[0, 1e6]`.
    pub viscosity_quadratic: f32,
    /// Gravity acceleration. Unit: m/s². Default `(0, -9.81)`. Components within `±1e12`.
    pub gravity: Vec2,
    /// Substeps per [`step`](crate::FluidWorld::step): each frame is split into this many
    /// steps of `frame_dt / substeps`. Default `4` (240 Hz at 60 fps). Range `1..=64`.
    pub substeps: u32,
    /// How the density relaxation is solved. Default [`Relaxation::Jacobi`].
    pub relaxation: Relaxation,
    /// Relaxation iterations per substep. The paper uses one. Default `1`. Range `1..=32`.
    pub relaxation_iterations: u32,
    /// Cap on particle speed after each substep, or `f32::INFINITY` for none (the paper
    /// has none). Unit: m/s. Default `f32::INFINITY`. Must be > 0 (∞ allowed).
    pub max_speed: f32,
    /// Substeps between reorders of the particle arrays by spatial-hash cell, which keeps
    /// neighbours close in memory. Particle indices change at a reorder (see
    /// [`Particles`](crate::Particles)). `0` never reorders. Default `8`. A reorder waits
    /// for the next neighbour-list rebuild (see [`neighbor_skin`](Self::neighbor_skin)).
    pub reorder_interval: u32,
    /// Skin of the neighbour lists (Verlet lists), as a fraction of
    /// [`interaction_radius`](Self::interaction_radius). Default `0.1`. Range `[0, 1]`.
    ///
    /// The lists hold every pair within `h·(1 + skin)` of the positions at their last
    /// rebuild, and are rebuilt only once some particle has moved more than `skin·h/2`
    /// since then. Until that, every pair within `h` is still in them (triangle inequality),
    /// and each stage keeps only the pairs within `h`. A calm liquid then rebuilds every few
    /// to few dozen substeps, at the price of `(1 + skin)²` more pairs to test; a violent
    /// flow rebuilds every substep and pays that price for nothing (measured at 16k
    /// particles: a settled pool steps about 35% faster with `0.1` than with `0`, a dam
    /// break in full flow 11–19% slower; `cargo bench --bench step -- skin`). `0` rebuilds
    /// every substep.
    ///
    /// The skin also changes the motion slightly: the relaxation runs at the predicted
    /// positions, so a pair that closes to within `h` during a substep is seen at once if
    /// it was in the lists, and one substep later otherwise.
    pub neighbor_skin: f32,
    /// Adaptive substepping: `Some(c)` lets each [`step`](crate::FluidWorld::step) use more
    /// than [`substeps`](Self::substeps) substeps when the fastest particle would otherwise
    /// move more than `c·h` in one (a CFL-like bound), up to [`MAX_SUBSTEPS`]. `None` always
    /// uses `substeps`. Default `None`. `c` must be in `(0, 1]`; `0.1` is a good start.
    ///
    /// The relaxation's stiffness depends on the substep length, so a different count also
    /// makes the liquid more or less compressible. A count that keeps switching — a pool at
    /// rest hovering at the bound — pumps energy into the liquid (measured in
    /// `docs/accuracy.md`: with a base of 2 substeps, a resting pool sloshes at 0.35 m/s).
    /// Use it as a safety net for fast flows on top of a base count that is right at rest.
    pub adaptive_substeps: Option<f32>,
    /// The opt-in effects (several liquids, temperature, springs, stickiness); all off by
    /// default, and an effect that is off costs nothing. See [`Effects`].
    pub effects: Effects,
}

/// Speed/accuracy presets, chosen from the measured Pareto front of `examples/accuracy.rs`
/// (figures in `docs/accuracy.md`). Each changes only the substep and iteration counts of
/// the parameters it is applied to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quality {
    /// 2 substeps, 1 iteration: about half the cost of `Balanced`; 26% bulk-density error
    /// against the converged reference and a resting pool that never quite settles
    /// (0.2 m/s residual speed). For crowds of small splashes.
    Fast,
    /// 4 substeps, 1 iteration: the defaults. 7% bulk-density error, comes to rest.
    Balanced,
    /// 8 substeps, 2 iterations: about 2.7× the cost of `Balanced`; 1.5% bulk-density
    /// error and the closest surge front to the reference.
    Accurate,
}

/// Default rest density: the kernel density `Σ(1−q)²` of a square lattice at spacing
/// `0.39·h`, 20 neighbours per particle (see [`lattice_density`]).
pub const DEFAULT_REST_DENSITY: f32 = 2.6;

/// Largest accepted substep count; beyond it a frame costs more than any game can afford.
pub const MAX_SUBSTEPS: u32 = 64;
/// Largest accepted relaxation iteration count.
pub const MAX_RELAXATION_ITERATIONS: u32 = 32;

impl Default for FluidParams {
    fn default() -> Self {
        Self {
            interaction_radius: 0.1,
            rest_density: DEFAULT_REST_DENSITY,
            stiffness: 800.0,
            near_stiffness: 1400.0,
            viscosity_linear: 1.0,
            viscosity_quadratic: 5.0,
            gravity: Vec2::new(0.0, -9.81),
            substeps: 4,
            relaxation: Relaxation::Jacobi,
            relaxation_iterations: 1,
            max_speed: f32::INFINITY,
            reorder_interval: 8,
            neighbor_skin: 0.1,
            adaptive_substeps: None,
            effects: Effects::default(),
        }
    }
}

impl FluidParams {
    /// Checks every field against its documented range.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        check_range(
            "interaction_radius",
            self.interaction_radius,
            0.0,
            false,
            f32::MAX,
            "a finite radius > 0 (world units, e.g. 0.1 for metres)",
        )?;
        // h² must stay a normal, finite float for the neighbour test.
        let h2 = self.interaction_radius * self.interaction_radius;
        if !(h2.is_finite() && h2 > f32::MIN_POSITIVE * 1e6) {
            return Err(Error::InvalidParameter {
                name: "interaction_radius",
                value: self.interaction_radius as f64,
                expected: "a radius whose square is a normal finite f32 (about 1e-16..1e19)",
            });
        }
        check_range(
            "rest_density",
            self.rest_density,
            0.0,
            false,
            1e6,
            "a finite density > 0 in kernel units (default 2.6; see FluidParams::rest_spacing)",
        )?;
        check_range(
            "stiffness",
            self.stiffness,
            0.0,
            true,
            1e12,
            "a stiffness in [0, 1e12]",
        )?;
        check_range(
            "near_stiffness",
            self.near_stiffness,
            0.0,
            true,
            1e12,
            "a near stiffness in [0, 1e12]",
        )?;
        check_range(
            "viscosity_linear",
            self.viscosity_linear,
            0.0,
            true,
            1e9,
            "a linear viscosity in [0, 1e9]",
        )?;
        check_range(
            "viscosity_quadratic",
            self.viscosity_quadratic,
            0.0,
            true,
            1e6,
            "a quadratic viscosity in [0, 1e6]",
        )?;
        check_finite_vec("gravity", self.gravity)?;
        if self.gravity.abs().max_element() > 1e12 {
            return Err(Error::InvalidParameter {
                name: "gravity",
                value: self.gravity.abs().max_element() as f64,
                expected: "a gravity with components within ±1e12",
            });
        }
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return Err(Error::InvalidParameter {
                name: "substeps",
                value: self.substeps as f64,
                expected: "an integer in 1..=64",
            });
        }
        if !(1..=MAX_RELAXATION_ITERATIONS).contains(&self.relaxation_iterations) {
            return Err(Error::InvalidParameter {
                name: "relaxation_iterations",
                value: self.relaxation_iterations as f64,
                expected: "an integer in 1..=32",
            });
        }
        if let Some(c) = self.adaptive_substeps {
            check_range(
                "adaptive_substeps",
                c,
                0.0,
                false,
                1.0,
                "a fraction of h in (0, 1], e.g. Some(0.1)",
            )?;
        }
        if self.max_speed.is_nan() || self.max_speed <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "max_speed",
                value: self.max_speed as f64,
                expected: "a speed > 0, or f32::INFINITY for no cap",
            });
        }
        check_range(
            "neighbor_skin",
            self.neighbor_skin,
            0.0,
            true,
            1.0,
            "a fraction of the interaction radius in [0, 1] (0.1 is a good start)",
        )?;
        self.effects.validate()
    }

    /// These parameters with the substep and iteration counts of a [`Quality`] preset.
    #[must_use]
    pub fn with_quality(&self, quality: Quality) -> Self {
        let (substeps, relaxation_iterations) = match quality {
            Quality::Fast => (2, 1),
            Quality::Balanced => (4, 1),
            Quality::Accurate => (8, 2),
        };
        Self {
            substeps,
            relaxation_iterations,
            ..self.clone()
        }
    }

    /// The number of substeps for a frame of `frame_dt` seconds whose fastest particle moves
    /// at `max_speed` m/s: [`substeps`](Self::substeps), or more under
    /// [`adaptive_substeps`](Self::adaptive_substeps).
    pub fn substeps_for(&self, frame_dt: f32, max_speed: f32) -> u32 {
        match self.adaptive_substeps {
            Some(c) => {
                let needed = (max_speed * frame_dt / (c * self.interaction_radius)).ceil();
                // NaN and ∞ compare false: fall back to the most substeps.
                let needed = if needed < MAX_SUBSTEPS as f32 {
                    needed as u32
                } else {
                    MAX_SUBSTEPS
                };
                needed.clamp(self.substeps, MAX_SUBSTEPS)
            }
            None => self.substeps,
        }
    }

    /// Returns these parameters for a scene whose length unit is `scale` times smaller
    /// (`scale = 100.0`: 100 pixels per metre). Lengths, accelerations and stiffnesses are
    /// multiplied by `scale`, the quadratic viscosity (1/m) is divided by it; dimensionless
    /// and per-time fields stay. A scaled scene moves like the original, `scale` times larger.
    #[must_use]
    pub fn scaled(&self, scale: f32) -> Self {
        Self {
            interaction_radius: self.interaction_radius * scale,
            stiffness: self.stiffness * scale,
            near_stiffness: self.near_stiffness * scale,
            viscosity_quadratic: self.viscosity_quadratic / scale,
            gravity: self.gravity * scale,
            max_speed: self.max_speed * scale,
            effects: self.effects.scaled(scale),
            ..self.clone()
        }
    }

    /// Returns these parameters at `factor` times the interaction radius, in the same length
    /// unit: a finer (`factor < 1`) or coarser liquid in the same scene. Lengths and
    /// stiffnesses (whose displacements scale with `h`) are multiplied by `factor`, the
    /// quadratic viscosity divided by it; gravity and the unit stay. Particle count for a
    /// given volume goes as `1/factor²`, and so does the cost. A factor that is not finite
    /// and positive gives parameters that [`validate`](Self::validate) rejects.
    #[must_use]
    pub fn with_resolution(&self, factor: f32) -> Self {
        Self {
            interaction_radius: self.interaction_radius * factor,
            stiffness: self.stiffness * factor,
            near_stiffness: self.near_stiffness * factor,
            viscosity_quadratic: self.viscosity_quadratic / factor,
            effects: self.effects.scaled(factor),
            ..self.clone()
        }
    }

    /// The square-lattice spacing at which particles start at
    /// [`rest_density`](Self::rest_density): spawn blocks at this spacing for a liquid that starts at rest.
    /// Unit: m. About `0.39·h` with the defaults.
    pub fn rest_spacing(&self) -> f32 {
        // lattice_density decreases monotonically in the spacing; bisect on s/h in (0.05, 1).
        let (mut lo, mut hi) = (0.05f32, 1.0f32);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if lattice_density(mid) > self.rest_density {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi) * self.interaction_radius
    }
}

/// The kernel density `Σⱼ (1 − rⱼ/h)²` (Clavet et al. 2005, Algorithm 2) that a particle
/// sees inside an infinite square lattice of spacing `spacing_over_h · h` (itself excluded).
pub fn lattice_density(spacing_over_h: f32) -> f32 {
    let s = spacing_over_h as f64;
    if s.is_nan() || s <= 0.0 {
        return f32::INFINITY;
    }
    let n = (1.0 / s).ceil() as i64;
    let mut rho = 0.0f64;
    for y in -n..=n {
        for x in -n..=n {
            if x == 0 && y == 0 {
                continue;
            }
            let q = s * ((x * x + y * y) as f64).sqrt();
            if q < 1.0 {
                rho += (1.0 - q) * (1.0 - q);
            }
        }
    }
    rho as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rest_spacing_inverts_lattice_density() {
        let p = FluidParams::default();
        let s = p.rest_spacing() / p.interaction_radius;
        assert!((lattice_density(s) - p.rest_density).abs() < 1e-3);
        assert!((0.38..0.40).contains(&s), "default rest spacing {s}·h");
        let scaled = p.scaled(50.0);
        assert!((scaled.rest_spacing() - 50.0 * p.rest_spacing()).abs() < 1e-3);
    }

    #[test]
    fn adaptive_substeps_follow_the_fastest_particle() {
        let p = FluidParams {
            adaptive_substeps: Some(0.1),
            ..FluidParams::default()
        };
        // 0.1·h = 0.01 m per substep: 6 m/s over 1/60 s moves 0.1 m, 10 substeps.
        assert_eq!(p.substeps_for(1.0 / 60.0, 6.0), 10);
        assert_eq!(p.substeps_for(1.0 / 60.0, 0.0), p.substeps);
        assert_eq!(p.substeps_for(1.0 / 60.0, 1e9), MAX_SUBSTEPS);
        assert_eq!(p.substeps_for(1.0 / 60.0, f32::INFINITY), MAX_SUBSTEPS);
        let fixed = FluidParams::default();
        assert_eq!(fixed.substeps_for(1.0 / 60.0, 1e9), fixed.substeps);
    }

    #[test]
    fn defaults_validate_and_keep_isolated_pairs_apart() {
        let p = FluidParams::default();
        p.validate().unwrap();
        // See `near_stiffness`: a coincident pair must repel.
        assert!(p.near_stiffness > p.stiffness * (p.rest_density - 1.0));
    }
}
