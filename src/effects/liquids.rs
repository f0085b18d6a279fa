//! Several liquids in one world: per-kind rest density, stiffness, viscosity and colour.

use glam::Vec2;

use super::Temperature;
use crate::error::{check_color, Error};
use crate::exec;
use crate::kernel::{pair_terms, viscosity_pair};
use crate::params::ranges;
use crate::params::FluidParams;
use crate::step::PairContext;

/// One liquid of a multi-liquid scene ([`Effects::liquids`](super::Effects::liquids)).
///
/// A lighter liquid is one with a lower rest density: its particles settle farther apart,
/// so a column of it weighs less and it rises through a denser one (oil on water). Every
/// particle has the same mass in Clavet's method; density differences come from spacing.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Liquid {
    /// Rest density `ρ₀` of this liquid, kernel units (see
    /// [`FluidParams::rest_density`]). Default: the params' value.
    pub rest_density: f32,
    /// Pressure stiffness `k`. Unit: m/s², shared by a substep's relaxation iterations as
    /// [`FluidParams::stiffness`](crate::FluidParams::stiffness) is. Range `[0, 1e12]`.
    pub stiffness: f32,
    /// Near-pressure stiffness `k_near`. Unit: m/s², shared likewise. Range `[0, 1e12]`.
    pub near_stiffness: f32,
    /// Linear viscosity `σ`. Unit: 1/s. Range `[0, 1e9]`. A pair of particles of two
    /// liquids uses the mean of their values.
    pub viscosity_linear: f32,
    /// Quadratic viscosity `β`. Unit: 1/m. Range `[0, 1e6]`.
    pub viscosity_quadratic: f32,
    /// Colour for the renderer, linear RGBA in `[0, 1]`.
    pub color: [f32; 4],
}

impl Liquid {
    /// The liquid `params` describe, coloured `color`.
    pub fn from_params(params: &FluidParams, color: [f32; 4]) -> Self {
        Self {
            rest_density: params.rest_density,
            stiffness: params.stiffness,
            near_stiffness: params.near_stiffness,
            viscosity_linear: params.viscosity_linear,
            viscosity_quadratic: params.viscosity_quadratic,
            color,
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        ranges::REST_DENSITY.check("liquid.rest_density", self.rest_density)?;
        ranges::STIFFNESS.check("liquid.stiffness", self.stiffness)?;
        ranges::NEAR_STIFFNESS.check("liquid.near_stiffness", self.near_stiffness)?;
        ranges::VISCOSITY_LINEAR.check("liquid.viscosity_linear", self.viscosity_linear)?;
        ranges::VISCOSITY_QUADRATIC
            .check("liquid.viscosity_quadratic", self.viscosity_quadratic)?;
        check_color("liquid.color", self.color)
    }
}

/// Per-particle material lookups for the stages that need them: the liquid of each
/// particle's kind and the thermal expansion of its temperature.
pub(crate) struct Materials<'a> {
    pub base: [f32; 3],
    pub base_viscosity: [f32; 2],
    pub liquids: Option<&'a [Liquid]>,
    pub kinds: Option<&'a [u8]>,
    pub temperature: Option<(&'a Temperature, &'a [f32])>,
}

impl<'a> Materials<'a> {
    /// The lookups for `params` over a particle set's kind and temperature columns.
    pub fn new(params: &'a FluidParams, kinds: Option<&'a [u8]>, temps: Option<&'a [f32]>) -> Self {
        let e = &params.effects;
        Self {
            base: [params.rest_density, params.stiffness, params.near_stiffness],
            base_viscosity: [params.viscosity_linear, params.viscosity_quadratic],
            liquids: e.liquids.as_deref(),
            kinds,
            temperature: e.temperature.as_ref().zip(temps),
        }
    }

    /// Fills `out` with every particle's pressure law `[k·ρ₀ + Pₜ, k, k_near, ρ₀]` (see
    /// [`pressure_law`](crate::pressure_law)), for the near-pressure's share
    /// `tension_ratio` of the rest lattice's stress
    /// ([`FluidParams::rest_tension_ratio`]).
    pub fn pressures(&self, n: usize, tension_ratio: f32, out: &mut Vec<[f32; 4]>) {
        out.clear();
        out.extend((0..n).map(|i| {
            let [rho0, k, k_near] = self.pressure(i);
            crate::pressure_law(rho0, k, k_near, tension_ratio)
        }));
    }

    /// Fills `out` with every particle's `[σ, β]`.
    pub fn viscosities(&self, n: usize, out: &mut Vec<[f32; 2]>) {
        out.clear();
        out.extend((0..n).map(|i| self.viscosity(i)));
    }

    #[inline]
    fn liquid(&self, i: usize) -> Option<&Liquid> {
        let liquids = self.liquids?;
        // Kinds beyond the list use the last liquid (documented on `Particles::kinds_mut`).
        let k = self
            .kinds
            .map_or(0, |k| k[i] as usize)
            .min(liquids.len() - 1);
        Some(&liquids[k])
    }

    /// `[ρ₀, k, k_near]` of particle `i`.
    #[inline]
    pub fn pressure(&self, i: usize) -> [f32; 3] {
        let mut m = match self.liquid(i) {
            Some(l) => [l.rest_density, l.stiffness, l.near_stiffness],
            None => self.base,
        };
        if let Some((t, temps)) = self.temperature {
            m[0] *= t.density_factor(temps[i]);
        }
        m
    }

    /// `[σ, β]` of particle `i`.
    #[inline]
    pub fn viscosity(&self, i: usize) -> [f32; 2] {
        match self.liquid(i) {
            Some(l) => [l.viscosity_linear, l.viscosity_quadratic],
            None => self.base_viscosity,
        }
    }
}

/// The viscosity impulses of [`apply_viscosity`](crate::step::apply_viscosity) with
/// per-particle `[σ, β]` (from [`Materials::viscosity`]); a pair uses the mean of its two particles'
/// values, so the pair term stays antisymmetric and momentum is conserved. Scalar loop:
/// used only with several liquids.
pub(crate) fn apply_viscosity_per_particle(
    ctx: &PairContext<'_>,
    pos: &[Vec2],
    vel: &[Vec2],
    out: &mut [Vec2],
    viscosity: &[[f32; 2]],
) {
    let PairContext { neighbors, h, dt } = *ctx;
    let (h2, inv_h, half_dt) = (h * h, 1.0 / h, 0.5 * dt);
    exec::map_into(out, |i| {
        let (xi, vi) = (pos[i], vel[i]);
        let [si, bi] = viscosity[i];
        let (mut dv, mut gain) = (Vec2::ZERO, 0.0f32);
        for &j in neighbors.of(i) {
            let j = j as usize;
            let d = pos[j] - xi;
            let r2 = d.dot(d);
            if r2 >= h2 {
                continue;
            }
            let [sj, bj] = viscosity[j];
            let (sigma, beta) = (0.5 * (si + sj), 0.5 * (bi + bj));
            let (a, rhat) = pair_terms(d, r2, h2, inv_h, i, j);
            let u = (vi - vel[j]).dot(rhat);
            if u > 0.0 {
                let (m, g) = viscosity_pair(a, u, u, sigma, beta, 0.0);
                dv -= m * rhat;
                gain += g;
            }
        }
        // The same stability limiter as the single-liquid stage.
        vi + (half_dt / (dt * gain).max(1.0)) * dv
    });
}
