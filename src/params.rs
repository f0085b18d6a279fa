//! Simulation parameters: every field with its meaning, unit and default.
//!
//! Units are whatever length unit the game uses, called *m* below because the defaults are
//! for a metre-scale scene (interaction radius 0.1 m, gravity 9.81 m/s²). For a pixel-based
//! game, build the defaults in metres and scale them once with
//! [`FluidParams::scaled`] (`FluidParams::default().scaled(100.0)` for 100 px per metre):
//! that multiplies every length-carrying field consistently, so the liquid behaves the same.

use glam::Vec2;

use crate::effects::Effects;
use crate::error::{check_finite_vec, range, Error, Range};

/// How the double density relaxation (Clavet et al. 2005, Algorithm 2) is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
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
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FluidParams {
    /// Interaction radius `h`: particles closer than this interact. Also the spatial-hash
    /// cell size. Unit: m. Default `0.1`. Must be finite and > 0.
    pub interaction_radius: f32,
    /// Rest density `ρ₀` in the paper's kernel units (`Σ (1−q)²` over neighbours,
    /// dimensionless): the density a liquid at rest has. Default [`DEFAULT_REST_DENSITY`]:
    /// the density of a square lattice at spacing `0.43·h` (20 neighbours each; the settled
    /// liquid packs hexagonally at the same density, with about 16), which is
    /// [`rest_spacing`](Self::rest_spacing). Clavet's near-pressure is always repulsive, and
    /// with `P = k(ρ − ρ₀)` alone a liquid would settle about 20% below `ρ₀`; the rest
    /// tension of [`pressure_law`] cancels the near-pressure's stress at `ρ₀`, so a block
    /// spawned at `rest_spacing` stays at rest (the `validation` tests). Must be finite and
    /// > 0.
    pub rest_density: f32,
    /// Pressure stiffness `k` in Clavet's `P = k(ρ − ρ₀)` (Algorithm 2; here minus the rest
    /// tension of [`pressure_law`]). Unit: m/s²: the displacement it gives in a substep is
    /// `Δt²·P`, shared evenly by the substep's
    /// [`relaxation_iterations`](Self::relaxation_iterations) (each applies `P/n`; ours,
    /// the paper has one iteration), so `P` acts as a force per unit mass at any substep
    /// and iteration count. Default `300`. Range `[0, 1e12]`.
    ///
    /// With [`incompressibility`](Self::incompressibility) on, `k` and `near_stiffness` no
    /// longer decide how much a deep pool compresses: they set the liquid's cohesion, its
    /// surface and its droplets. The defaults stay below the relaxation's stability bound
    /// at every preset (an eigenvalue estimate of 0.65 per iteration at `Fast`'s 4 substeps
    /// of 2, against the limiter's 1.5), so
    /// these forces are the same at any substep and iteration count: a stiffness above the
    /// bound is cut to it, and then a preset with more substeps gets a stronger surface
    /// tension (measured before this split: a dam-break front that fell 15% behind
    /// experiment at 12 substeps). Before the share among iterations, each iteration applied
    /// the whole `P`: the defaults `150` and `270` at 2 iterations are exactly `300` and
    /// `540` now. [`with_resolution`](Self::with_resolution) divides it by the factor.
    pub stiffness: f32,
    /// How incompressible the liquid is, from `0` (Clavet's pressures alone, whose
    /// compression grows with depth as `g/(k·h)`) to `1` (the default: wherever the density
    /// exceeds `ρ₀`, an extra pressure as stiff as the relaxation's stability allows, the
    /// same for every particle: Macklin & Müller 2013's density constraint as a stiff
    /// pressure; see the README's Numerics).
    /// Dimensionless. Range `[0, 1]`. Each particle carries half of this pressure into
    /// the next substep as a warm start ([`step::PRESSURE_CARRY`](crate::step::PRESSURE_CARRY)),
    /// so only the other half must be rebuilt from compression: with `1`, a pool at rest
    /// compresses by about `g·Δt²/h²` times its depth, half what a pressure rebuilt from
    /// zero needs, and more substeps (or iterations) make it stiffer, while `stiffness` and
    /// `near_stiffness` set the tension and droplets at any substep. Measured at the
    /// defaults on pools 1 m wide released at rest (`accuracy::hydrostatic`): 0.5, 1, 2
    /// and 4 m deep settle at 0.995, 0.986, 0.976 and 0.957 of their height (0.992, 0.981,
    /// 0.967 and 0.938 without the carry).
    ///
    /// With more substeps this pressure would take more of the stability budget (Clavet's
    /// share falls with `Δt²`); it is bounded at
    /// [`step::INCOMPRESSIBILITY_GAIN_MAX`](crate::step::INCOMPRESSIBILITY_GAIN_MAX), and
    /// with that bound a pool 2 m deep comes to rest at 8 and 12 substeps of 3 iterations
    /// (0.0029 and 0.0075 m/s rms 15 s after release; 0.073 and 0.116 without it). At 32
    /// substeps it still kept 0.027 m/s: lower `incompressibility` for that many.
    pub incompressibility: f32,
    /// Near-pressure stiffness `k_near` in `P_near = k_near·ρ_near` (Algorithm 2); keeps
    /// particles from clustering. Unit: m/s², shared by the iterations as
    /// [`stiffness`](Self::stiffness) is. Default `540`. Range `[0, 1e12]`. Keep
    /// `k_near·(1 − c·ρ₀)` above `k·(ρ₀ − 1)`, with `c` the
    /// [`rest_tension_ratio`](Self::rest_tension_ratio): below that an isolated pair of
    /// particles attracts even when the two coincide, and droplets buzz instead of coming to
    /// rest.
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
    /// steps of `frame_dt / substeps`. Default `4` (240 Hz at 60 fps; every preset at the
    /// default radius: see [`with_quality`](Self::with_quality)). Range `1..=64`.
    pub substeps: u32,
    /// How the density relaxation is solved. Default [`Relaxation::Jacobi`].
    pub relaxation: Relaxation,
    /// Relaxation iterations per substep. The paper uses one. Default `3` (the Balanced
    /// preset). Clavet's pressures are shared among them (see [`stiffness`](Self::stiffness)),
    /// so more iterations make the relaxation converge further (a denser, more exactly
    /// incompressible liquid) without making it more cohesive. Range `1..=32`.
    pub relaxation_iterations: u32,
    /// Cap on particle speed after each substep, or `f32::INFINITY` for none (the paper
    /// has none). Unit: m/s. Default `f32::INFINITY`. Must be > 0 (∞ allowed).
    #[cfg_attr(feature = "serde", serde(with = "crate::world::snapshot::or_infinity"))]
    pub max_speed: f32,
    /// Substeps between reorders of the particle arrays by spatial-hash cell, which keeps
    /// neighbours close in memory. Particle indices change at a reorder (see
    /// [`Particles`](crate::Particles)). `0` never reorders. Default `1`: every rebuild of
    /// the neighbour lists reorders (a reorder waits for the next rebuild, see
    /// [`neighbor_skin`](Self::neighbor_skin)). The list build copies a cell's candidates
    /// once for the run of particles in that cell, and the pair passes take eight
    /// consecutive particles at once, so both are cheapest in cell order: in a flow, where
    /// the lists are rebuilt every substep, reordering every 8 substeps made the build
    /// about twice as costly as reordering at each, for a permutation of a few ns per
    /// particle.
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
/// (figures in `docs/accuracy.md`). Each sets only the substep and iteration counts, for the
/// interaction radius of the parameters it is applied to: the counts below are those at the
/// reference radius (0.1 m, see [`FluidParams::reference_radius`]), and the substep count
/// grows as the radius shrinks, so that a preset gives the same liquid at any resolution
/// (see [`FluidParams::with_resolution`]).
///
/// At the reference radius, from `Fast` to `Accurate` the error against experiment falls:
/// the dam-break front's mean RMS error against Martin & Moyce 1952 over the ensemble of
/// [`accuracy::dam_break_ensemble`](crate::accuracy::dam_break_ensemble) is 4.16%, 4.08%
/// and 3.72% (against Koshizuka & Oka 1996: 3.93%, 3.77%, 3.49%), and a released block
/// keeps its height better. Iterations buy rest density; substeps buy the front: at 4
/// substeps a 4th iteration leaves the front where it was, 6 substeps move it 0.36 of a
/// point closer to the experiments. At half the radius the order is not kept (4.57%,
/// 4.75%, 4.96%: the finer liquid's thinner surge tip runs further ahead with each step
/// of convergence).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quality {
    /// 4 substeps, 2 iterations at the reference radius: about 0.8 of the cost of
    /// `Balanced` (`docs/accuracy.md`). A resting pool 0.5 m deep settles 0.9% below its
    /// spawned height (0.991; the bar is 1%).
    Fast,
    /// 4 substeps, 3 iterations at the reference radius: the defaults. A resting pool
    /// 0.5 m deep keeps its height within 0.5%, and its pressure grows with depth within
    /// 4.3% of the hydrostatic slope (a 0.8 m pool).
    Balanced,
    /// 6 substeps, 3 iterations at the reference radius: about 1.5× the cost of
    /// `Balanced` (`docs/accuracy.md`); a 0.5 m pool within 0.2% of its height, a 4 m pool
    /// within 2% (the defaults: 4.3%).
    Accurate,
}

impl Quality {
    /// `(substeps, relaxation iterations)` at the reference radius.
    pub fn counts(self) -> (u32, u32) {
        match self {
            Quality::Fast => (4, 2),
            Quality::Balanced => (4, 3),
            Quality::Accurate => (6, 3),
        }
    }
}

/// Default rest density: the kernel density `Σ(1−q)²` of a square lattice at spacing
/// `0.43·h`, 20 neighbours per particle (see [`lattice_density`]; about 16 once the liquid
/// has settled into its hexagonal packing).
pub const DEFAULT_REST_DENSITY: f32 = 2.0;

/// The interaction radius at which the [`Quality`] presets' substep counts apply, in metres
/// (see [`FluidParams::reference_radius`]).
pub const REFERENCE_RADIUS_M: f32 = 0.1;

/// Standard gravity, by which [`FluidParams::reference_radius`] infers the length unit.
/// Unit: m/s².
const STANDARD_GRAVITY: f32 = 9.81;

/// Largest accepted substep count; beyond it a frame costs more than any game can afford.
pub const MAX_SUBSTEPS: u32 = 64;
/// Largest accepted relaxation iteration count.
pub const MAX_RELAXATION_ITERATIONS: u32 = 32;

impl Default for FluidParams {
    fn default() -> Self {
        Self {
            interaction_radius: 0.1,
            rest_density: DEFAULT_REST_DENSITY,
            stiffness: 300.0,
            incompressibility: 1.0,
            near_stiffness: 540.0,
            viscosity_linear: 1.0,
            viscosity_quadratic: 5.0,
            gravity: Vec2::new(0.0, -9.81),
            substeps: 4,
            relaxation: Relaxation::Jacobi,
            relaxation_iterations: 3,
            max_speed: f32::INFINITY,
            reorder_interval: 1,
            neighbor_skin: 0.1,
            adaptive_substeps: None,
            effects: Effects::default(),
        }
    }
}

/// The ranges of the material parameters, shared by [`FluidParams::validate`] and each
/// [`Liquid`](crate::effects::Liquid)'s: one descriptor gives the check and the message.
pub(crate) mod ranges {
    use crate::error::{range, Range};

    /// Rest density `ρ₀`.
    pub(crate) const REST_DENSITY: Range =
        range!("a density" in left_open(0, 1e6), "kernel units; see FluidParams::rest_spacing");
    /// Stiffness `k`.
    pub(crate) const STIFFNESS: Range = range!("a stiffness" in closed(0, 1e12));
    /// Near stiffness `k_near`.
    pub(crate) const NEAR_STIFFNESS: Range = range!("a near stiffness" in closed(0, 1e12));
    /// Linear viscosity `σ`.
    pub(crate) const VISCOSITY_LINEAR: Range = range!("a linear viscosity" in closed(0, 1e9));
    /// Quadratic viscosity `β`.
    pub(crate) const VISCOSITY_QUADRATIC: Range = range!("a quadratic viscosity" in closed(0, 1e6));
}

impl FluidParams {
    /// Checks every field against its documented range.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        use ranges::{NEAR_STIFFNESS, REST_DENSITY, STIFFNESS};
        use ranges::{VISCOSITY_LINEAR, VISCOSITY_QUADRATIC};
        const RADIUS: Range =
            range!("a finite radius" in above(0), "world units, e.g. 0.1 for metres");
        const INCOMPRESSIBILITY: Range = range!(
            "a fraction" in closed(0, 1),
            "1: as incompressible as stability allows"
        );
        const ADAPTIVE_SUBSTEPS: Range =
            range!("a fraction of h" in left_open(0, 1), "e.g. Some(0.1)");
        const NEIGHBOR_SKIN: Range = range!(
            "a fraction of the interaction radius" in closed(0, 1),
            "0.1 is a good start"
        );

        RADIUS.check("interaction_radius", self.interaction_radius)?;
        // h² must stay a normal, finite float for the neighbour test.
        let h2 = self.interaction_radius * self.interaction_radius;
        if !(h2.is_finite() && h2 > f32::MIN_POSITIVE * 1e6) {
            return Err(Error::InvalidParameter {
                name: "interaction_radius",
                value: self.interaction_radius as f64,
                expected: "a radius whose square is a normal finite f32 (about 1e-16..1e19)",
            });
        }
        REST_DENSITY.check("rest_density", self.rest_density)?;
        STIFFNESS.check("stiffness", self.stiffness)?;
        INCOMPRESSIBILITY.check("incompressibility", self.incompressibility)?;
        NEAR_STIFFNESS.check("near_stiffness", self.near_stiffness)?;
        VISCOSITY_LINEAR.check("viscosity_linear", self.viscosity_linear)?;
        VISCOSITY_QUADRATIC.check("viscosity_quadratic", self.viscosity_quadratic)?;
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
            ADAPTIVE_SUBSTEPS.check("adaptive_substeps", c)?;
        }
        if self.max_speed.is_nan() || self.max_speed <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "max_speed",
                value: self.max_speed as f64,
                expected: "a speed > 0, or f32::INFINITY for no cap",
            });
        }
        NEIGHBOR_SKIN.check("neighbor_skin", self.neighbor_skin)?;
        self.effects.validate()
    }

    /// These parameters with the substep and iteration counts of a [`Quality`] preset, for
    /// their interaction radius: the preset's [`counts`](Quality::counts) hold at the
    /// [`reference_radius`](Self::reference_radius); at a radius `f` times that, the
    /// substep count is divided by `f` (rounded up, within `1..=64`), which keeps the substep
    /// length proportional to `h` (see [`with_resolution`](Self::with_resolution)). So
    /// `with_quality` and `with_resolution` can be applied in either order (with gravity:
    /// without it the reference is the radius itself, see
    /// [`reference_radius`](Self::reference_radius)).
    #[must_use]
    pub fn with_quality(&self, quality: Quality) -> Self {
        let (substeps, relaxation_iterations) = quality.counts();
        let factor = self.interaction_radius / self.reference_radius();
        Self {
            substeps: scaled_substeps(substeps, factor),
            relaxation_iterations,
            ..self.clone()
        }
    }

    /// The interaction radius at which the [`Quality`] presets' counts apply: 0.1 m, in the
    /// length unit of these parameters. The unit is inferred from gravity (9.81 units/s² is
    /// one metre per unit, 981 is a centimetre or a pixel at 100 px/m), so
    /// [`scaled`](Self::scaled) parameters keep their presets. Without gravity the unit is
    /// unknown, and the reference is the interaction radius itself.
    pub fn reference_radius(&self) -> f32 {
        let g = self.gravity.length();
        let r = REFERENCE_RADIUS_M * g / STANDARD_GRAVITY;
        if r.is_finite() && r > 0.0 {
            r
        } else {
            self.interaction_radius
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
                // `max`/`min`, not `clamp`: `clamp` panics for a `substeps` field beyond
                // the limit (public, and only refused by `validate`).
                needed.max(self.substeps).min(MAX_SUBSTEPS)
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
    /// unit: a finer (`factor < 1`) or coarser liquid **that behaves the same** in the same
    /// scene. Particle count for a given volume goes as `1/factor²`.
    ///
    /// What keeps the liquid the same:
    /// - the substep length is kept proportional to `h` (substeps divided by `factor`,
    ///   rounded up, within `1..=64`), so the cost goes as `1/factor³`. The relaxation's
    ///   stiffness is capped by stability at about `h/Δt²`, and a resting column compresses
    ///   by about `g·Δt²/h²` times its depth: at a fixed substep a finer liquid is softer, and
    ///   at 16k particles in a 1 m pool it collapsed;
    /// - the stiffnesses are divided by `factor` (the compression of the uncapped pressure
    ///   goes as `g/(k·h)`);
    /// - the viscosities are divided by `factor²` (the viscous diffusion of the pair impulses
    ///   goes as `σ·h²`);
    /// - lengths of the effects scale with `h`; gravity and the unit stay.
    ///
    /// A factor that is not finite and positive gives parameters that
    /// [`validate`](Self::validate) rejects.
    #[must_use]
    pub fn with_resolution(&self, factor: f32) -> Self {
        Self {
            interaction_radius: self.interaction_radius * factor,
            stiffness: self.stiffness / factor,
            near_stiffness: self.near_stiffness / factor,
            viscosity_linear: self.viscosity_linear / (factor * factor),
            viscosity_quadratic: self.viscosity_quadratic / (factor * factor),
            substeps: scaled_substeps(self.substeps, factor),
            effects: self.effects.at_resolution(factor),
            ..self.clone()
        }
    }

    /// The uniform pressure law of these parameters for rest tension ratio `c` (their
    /// [`rest_tension_ratio`](Self::rest_tension_ratio), which callers keep: it takes a
    /// few microseconds): [`pressure_law`] of their rest density and stiffnesses.
    pub(crate) fn uniform_pressure_law(&self, c: f32) -> [f32; 4] {
        pressure_law(self.rest_density, self.stiffness, self.near_stiffness, c)
    }

    /// The near-pressure's share `c` of the stress of the rest lattice (the square lattice at
    /// [`rest_spacing`](Self::rest_spacing)):
    /// `c = ρⁿ·Σq(1−q)² / (ρ₀·Σq(1−q))` over its [`lattice_sums`]. About `0.186` with the
    /// default rest density; it depends on the rest density only. See [`pressure_law`].
    pub fn rest_tension_ratio(&self) -> f32 {
        let l = lattice_sums(self.rest_spacing() / self.interaction_radius);
        let c = l.near_density * l.near_stress / (l.stress * l.density);
        if c.is_finite() {
            c
        } else {
            0.0
        }
    }

    /// The square-lattice spacing at which particles start at
    /// [`rest_density`](Self::rest_density): spawn blocks at this spacing for a liquid that starts at rest.
    /// Unit: m. About `0.43·h` with the defaults.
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

/// `substeps / factor`, rounded up, within `1..=MAX_SUBSTEPS` (a factor that is not finite
/// and positive leaves the count as it is; validation rejects such parameters anyway).
fn scaled_substeps(substeps: u32, factor: f32) -> u32 {
    let n = (substeps as f32 / factor).ceil();
    if n.is_finite() && n >= 1.0 {
        (n as u32).min(MAX_SUBSTEPS)
    } else if n.is_finite() {
        1
    } else {
        substeps
    }
}

/// The pressure law of the relaxation for rest density `rest_density`, stiffness `k` and
/// near stiffness `k_near`, as `[k·ρ₀ + Pₜ, k, k_near, ρ₀]`: the relaxation takes
/// `P = k·ρ − (k·ρ₀ + Pₜ) = k(ρ − ρ₀) − Pₜ` and `Pⁿ = k_near·ρⁿ`.
///
/// `Pₜ = k_near·c·ρ₀` is the rest tension, with `c` the near-pressure's share of the rest
/// lattice's stress ([`FluidParams::rest_tension_ratio`]). Clavet et al.'s near-pressure is
/// always repulsive, so with `P = k(ρ − ρ₀)` alone the lattice at `ρ₀` is not at rest:
/// its stress `Σⱼ rⱼ·(P(1−qⱼ) + Pⁿ(1−qⱼ)²)` (the virial of the pair displacements, which
/// is what a free surface must bring to zero) is positive, and a spawned block expands by
/// about 25% in area until its density has fallen to about `0.8·ρ₀`. The tension `Pₜ`
/// cancels the near-pressure's stress exactly at `ρ = ρ₀`, so a liquid spawned at
/// [`FluidParams::rest_spacing`] is at rest, and `ρ₀` is the density a resting liquid
/// really has. Over- and under-pressure still act through `k(ρ − ρ₀)` and the
/// near-pressure's growth with density.
#[inline]
pub fn pressure_law(rest_density: f32, k: f32, k_near: f32, tension_ratio: f32) -> [f32; 4] {
    [
        k * rest_density + k_near * tension_ratio * rest_density,
        k,
        k_near,
        rest_density,
    ]
}

/// Kernel sums of a particle inside an infinite square lattice (itself excluded), with
/// `q = r/h`: density `Σ(1−q)²`, near-density `Σ(1−q)³`, and the stress moments
/// `Σ q(1−q)` and `Σ q(1−q)²` of the pressure and near-pressure pair terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatticeSums {
    /// `Σ(1−q)²`.
    pub density: f32,
    /// `Σ(1−q)³`.
    pub near_density: f32,
    /// `Σ q(1−q)`.
    pub stress: f32,
    /// `Σ q(1−q)²`.
    pub near_stress: f32,
    /// `Σ(1−q)`.
    pub sum_a: f32,
    /// `Σ(1−q)⁴`.
    pub sum_a4: f32,
    /// Neighbours within `h`.
    pub count: f32,
}

/// The [`LatticeSums`] of a square lattice of spacing `spacing_over_h · h` (all zero for a
/// spacing of `h` or more; a spacing that is not finite and > 0 gives infinities).
pub fn lattice_sums(spacing_over_h: f32) -> LatticeSums {
    let s = spacing_over_h as f64;
    if s.is_nan() || s <= 1e-3 {
        return LatticeSums {
            density: f32::INFINITY,
            near_density: f32::INFINITY,
            stress: f32::INFINITY,
            near_stress: f32::INFINITY,
            sum_a: f32::INFINITY,
            sum_a4: f32::INFINITY,
            count: f32::INFINITY,
        };
    }
    let n = (1.0 / s).ceil() as i64;
    let (mut d, mut nd, mut m1, mut m2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut sa, mut sa4, mut count) = (0.0f64, 0.0f64, 0.0f64);
    for y in -n..=n {
        for x in -n..=n {
            if x == 0 && y == 0 {
                continue;
            }
            let q = s * ((x * x + y * y) as f64).sqrt();
            if q < 1.0 {
                let a = 1.0 - q;
                d += a * a;
                nd += a * a * a;
                m1 += q * a;
                m2 += q * a * a;
                sa += a;
                sa4 += a * a * a * a;
                count += 1.0;
            }
        }
    }
    LatticeSums {
        density: d as f32,
        near_density: nd as f32,
        stress: m1 as f32,
        near_stress: m2 as f32,
        sum_a: sa as f32,
        sum_a4: sa4 as f32,
        count: count as f32,
    }
}

/// The kernel density `Σⱼ (1 − rⱼ/h)²` (Clavet et al. 2005, Algorithm 2) that a particle
/// sees inside an infinite square lattice of spacing `spacing_over_h · h` (itself excluded).
pub fn lattice_density(spacing_over_h: f32) -> f32 {
    lattice_sums(spacing_over_h).density
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rest_spacing_inverts_lattice_density() {
        let p = FluidParams::default();
        let s = p.rest_spacing() / p.interaction_radius;
        assert!((lattice_density(s) - p.rest_density).abs() < 1e-3);
        assert!((0.42..0.44).contains(&s), "default rest spacing {s}·h");
        let scaled = p.scaled(50.0);
        assert!((scaled.rest_spacing() - 50.0 * p.rest_spacing()).abs() < 1e-3);
    }

    #[test]
    fn ranges_give_the_check_and_its_message() {
        let refused = |edit: fn(&mut FluidParams)| {
            let mut p = FluidParams::default();
            edit(&mut p);
            match p.validate() {
                Err(Error::InvalidParameter {
                    name,
                    value,
                    expected,
                }) => (name, value, expected),
                other => panic!("expected InvalidParameter, got {other:?}"),
            }
        };
        assert_eq!(
            refused(|p| p.stiffness = -1.0),
            ("stiffness", -1.0, "a stiffness in [0, 1e12]")
        );
        assert_eq!(
            refused(|p| p.rest_density = 0.0),
            (
                "rest_density",
                0.0,
                "a density in (0, 1e6] (kernel units; see FluidParams::rest_spacing)"
            )
        );
        assert_eq!(
            refused(|p| p.interaction_radius = f32::INFINITY),
            (
                "interaction_radius",
                f64::INFINITY,
                "a finite radius > 0 (world units, e.g. 0.1 for metres)"
            )
        );
        assert_eq!(
            refused(|p| p.adaptive_substeps = Some(1.5)),
            (
                "adaptive_substeps",
                1.5,
                "a fraction of h in (0, 1] (e.g. Some(0.1))"
            )
        );
        // The bounds themselves: closed ends accepted, open ends refused.
        let mut p = FluidParams {
            stiffness: 0.0,
            viscosity_quadratic: 1e6,
            neighbor_skin: 1.0,
            adaptive_substeps: Some(1.0),
            ..FluidParams::default()
        };
        p.validate().unwrap();
        p.adaptive_substeps = Some(0.0);
        assert!(p.validate().is_err());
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
        // See `near_stiffness`: a coincident pair must repel, rest tension included.
        let c = p.rest_tension_ratio();
        assert!(
            p.near_stiffness * (1.0 - c * p.rest_density) > p.stiffness * (p.rest_density - 1.0)
        );
        let law = p.uniform_pressure_law(c);
        // Two coincident particles each see the other at q = 0: ρ = ρⁿ = 1.
        let pair = p.stiffness * 1.0 - law[0] + p.near_stiffness * 1.0;
        assert!(pair > 0.0, "coincident pair pressure {pair}");
    }

    #[test]
    fn rest_lattice_is_stress_free_under_the_pressure_law() {
        for rho0 in [1.5f32, 2.0, 2.6] {
            let p = FluidParams {
                rest_density: rho0,
                ..FluidParams::default()
            };
            let l = lattice_sums(p.rest_spacing() / p.interaction_radius);
            assert!((l.density - rho0).abs() < 1e-3);
            let [base, k, k_near, _] =
                pressure_law(rho0, p.stiffness, p.near_stiffness, p.rest_tension_ratio());
            let pressure = k * l.density - base;
            let stress = pressure * l.stress + k_near * l.near_density * l.near_stress;
            let scale = k_near * l.near_density * l.near_stress;
            assert!(stress.abs() < 1e-4 * scale, "ρ₀ {rho0}: stress {stress}");
            // Without the rest tension the lattice pushes outwards (it would expand).
            assert!(k * (l.density - rho0) * l.stress + scale > 0.1 * scale);
        }
    }

    #[test]
    fn resolution_and_quality_commute_and_keep_the_substep_per_radius() {
        let d = FluidParams::default();
        for f in [2.0f32, 1.0, 0.5, 0.25, 0.125] {
            for q in [Quality::Fast, Quality::Balanced, Quality::Accurate] {
                let a = d.with_resolution(f).with_quality(q);
                let b = d.with_quality(q).with_resolution(f);
                assert_eq!(a, b, "h×{f} {q:?}");
                let (base, iterations) = q.counts();
                assert_eq!(
                    a.substeps,
                    ((base as f32 / f).ceil() as u32).min(MAX_SUBSTEPS)
                );
                assert_eq!(a.relaxation_iterations, iterations);
                a.validate().unwrap();
            }
            let r = d.with_resolution(f);
            assert!((r.stiffness * f - d.stiffness).abs() < 1e-3 * d.stiffness);
            assert!((r.viscosity_linear * f * f - d.viscosity_linear).abs() < 1e-5);
        }
        // The reference radius follows the length unit given by gravity.
        let px = d.scaled(100.0);
        assert!((px.reference_radius() - 10.0).abs() < 1e-4);
        assert_eq!(px.with_quality(Quality::Balanced).substeps, d.substeps);
        let weightless = FluidParams {
            gravity: Vec2::ZERO,
            ..d.clone()
        };
        assert_eq!(weightless.reference_radius(), weightless.interaction_radius);
        // A bad factor leaves parameters that fail validation, never a panic.
        for bad in [0.0f32, -1.0, f32::NAN, f32::INFINITY] {
            assert!(d.with_resolution(bad).validate().is_err());
        }
    }
}
