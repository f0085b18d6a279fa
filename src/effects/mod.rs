//! Opt-in effects a scene enables: several liquids, temperature, elastic and plastic
//! springs, stickiness to walls, colour mixing. Each is an `Option` in [`Effects`] (a field of
//! [`FluidParams`](crate::FluidParams)): `None` means no pass, no memory and no branch in
//! the core's hot loops; the step picks the code path once per stage.
//!
//! Per-particle attributes games expect (colour, age and lifetime, a tag, the liquid kind,
//! the temperature) live in [`Particles`](crate::Particles) as optional columns, allocated
//! the first time they are used; [`Emitter`]s and [`Drain`]s add and remove particles each
//! frame and report what they did in [`StepStats`](crate::StepStats).
//!
//! # References
//! - S. Clavet, P. Beaudoin, P. Poulin. *Particle-based Viscoelastic Fluid Simulation*.
//!   SCA 2005. §5.1 (elasticity, Algorithm 3), §5.2 (plasticity, Algorithm 4), §6
//!   (stickiness).

mod color_mixing;
mod emitters;
mod liquids;
mod springs;
mod stickiness;
mod temperature;

pub use color_mixing::ColorMixing;
pub(crate) use emitters::BurstCells;
pub use emitters::{Drain, Emitter, EmitterShape};
pub use liquids::Liquid;
pub(crate) use liquids::{apply_viscosity_per_particle, Materials};
pub(crate) use springs::{adjust_springs, apply_springs, SpringSet};
pub use springs::{SpringRest, Springs, MAX_SPRINGS_PER_PARTICLE};
pub use stickiness::{stick_to_container, Stickiness};
pub use temperature::{diffuse_temperature, Temperature};

use crate::error::Error;

/// Most liquid kinds one scene may define (kinds are stored as `u8`).
pub const MAX_LIQUIDS: usize = 256;

/// The effects a scene enables; every one is off by default.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Effects {
    /// Several liquids in one world: a particle of kind `k` (see
    /// [`Particles::kinds`](crate::Particles::kinds)) uses `liquids[k]` for its rest
    /// density, stiffnesses and viscosity. `None`: every particle uses the
    /// [`FluidParams`](crate::FluidParams) values. Default `None`. Several liquids and
    /// temperature set each particle's pressure law in either
    /// [`Relaxation`](crate::Relaxation) mode.
    pub liquids: Option<Vec<Liquid>>,
    /// Heat: per-particle temperature that diffuses between neighbours and expands the
    /// liquid (lowers its rest density), so heated liquid rises. Default `None`.
    pub temperature: Option<Temperature>,
    /// Elastic and plastic springs between neighbours (Clavet et al. 2005, Algorithms 3
    /// and 4): jelly, dough. Default `None`.
    pub springs: Option<Springs>,
    /// Stickiness to the container walls (Clavet et al. 2005, §6); for rapier bodies see
    /// `CouplingParams::stickiness`. Default `None`.
    pub stickiness: Option<Stickiness>,
    /// Touching particles of different colours blend over time ([`ColorMixing`]; the
    /// colour column). Default `None`.
    pub color_mixing: Option<ColorMixing>,
}

impl Effects {
    /// Checks every enabled effect against its documented ranges.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        if let Some(liquids) = &self.liquids {
            if liquids.is_empty() || liquids.len() > MAX_LIQUIDS {
                return Err(Error::InvalidParameter {
                    name: "effects.liquids",
                    value: liquids.len() as f64,
                    expected: "between 1 and 256 liquid kinds",
                });
            }
            for l in liquids {
                l.validate()?;
            }
        }
        if let Some(t) = &self.temperature {
            t.validate()?;
        }
        if let Some(s) = &self.springs {
            s.validate()?;
        }
        if let Some(s) = &self.stickiness {
            s.validate()?;
        }
        if let Some(m) = &self.color_mixing {
            m.validate()?;
        }
        Ok(())
    }

    /// The effects for lengths `factor` times larger (see
    /// [`FluidParams::scaled`](crate::FluidParams::scaled)): liquid stiffnesses and the
    /// stickiness reach scale with it, the quadratic viscosity inversely.
    #[must_use]
    pub fn scaled(&self, factor: f32) -> Self {
        let mut e = self.clone();
        if let Some(liquids) = &mut e.liquids {
            for l in liquids {
                l.stiffness *= factor;
                l.near_stiffness *= factor;
                l.viscosity_quadratic /= factor;
            }
        }
        if let Some(s) = &mut e.stickiness {
            s.distance *= factor;
        }
        e
    }

    /// The effects at `factor` times the interaction radius (see
    /// [`FluidParams::with_resolution`](crate::FluidParams::with_resolution)): each liquid's
    /// stiffnesses divided by `factor` and its viscosities by `factor²`, as the base
    /// liquid's; the stickiness reach scales with `factor`.
    #[must_use]
    pub fn at_resolution(&self, factor: f32) -> Self {
        let mut e = self.clone();
        if let Some(liquids) = &mut e.liquids {
            for l in liquids {
                l.stiffness /= factor;
                l.near_stiffness /= factor;
                l.viscosity_linear /= factor * factor;
                l.viscosity_quadratic /= factor * factor;
            }
        }
        if let Some(s) = &mut e.stickiness {
            s.distance *= factor;
        }
        e
    }

    /// One linear RGBA8 colour per particle for the renderer's per-particle colour mode:
    /// the particle's own colour where the colour column exists, else its liquid's colour
    /// (several liquids), else white. `out` is cleared and refilled (no allocation once
    /// warmed up).
    pub fn particle_colors(&self, particles: &crate::Particles, out: &mut Vec<[u8; 4]>) {
        out.clear();
        if let Some(c) = particles.colors() {
            out.extend_from_slice(c);
            return;
        }
        let to8 = |c: [f32; 4]| c.map(|v| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8);
        match &self.liquids {
            // An empty list (which `validate` refuses) falls back to white, not a panic.
            Some(liquids) if !liquids.is_empty() => {
                let palette: Vec<[u8; 4]> = liquids.iter().map(|l| to8(l.color)).collect();
                match particles.kinds() {
                    Some(kinds) => out.extend(
                        kinds
                            .iter()
                            .map(|&k| palette[(k as usize).min(palette.len() - 1)]),
                    ),
                    None => out.resize(particles.len(), palette[0]),
                }
            }
            _ => out.resize(particles.len(), [255; 4]),
        }
    }

    /// Whether any effect changes the per-particle rest density or stiffness (several
    /// liquids or temperature).
    pub(crate) fn per_particle_pressure(&self) -> bool {
        self.liquids.is_some() || self.temperature.is_some()
    }
}
