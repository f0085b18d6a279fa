//! Temperature: diffusion between neighbours and thermal expansion of the rest density.

use glam::Vec2;

use crate::error::{range, Error};
use crate::exec;
use crate::kernel;
use crate::step::PairContext;

/// Heat: per-particle temperature that diffuses between neighbours and lowers the rest
/// density of warm liquid, so it rises (convection, a lava lamp). The thesis lists
/// temperature among a liquid's properties because it changes density and so pressure.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Temperature {
    /// Diffusion rate `κ` in `ΔTᵢ = Δt·κ·Σⱼ (1 − q)·(Tⱼ − Tᵢ)`. Unit: 1/s. Default `1.0`.
    /// Range `[0, 1e6]`; a pair-symmetric limiter keeps large values stable.
    pub diffusivity: f32,
    /// Thermal expansion: the rest density is multiplied by `1 − expansion·(T − reference)`,
    /// clamped to `[0.5, 1.5]`. Unit: 1/K. Default `0.002`. Range `[0, 1]`.
    pub expansion: f32,
    /// Temperature at which a liquid has its own rest density. Unit: K. Default `293`.
    pub reference: f32,
}

impl Default for Temperature {
    fn default() -> Self {
        Self {
            diffusivity: 1.0,
            expansion: 0.002,
            reference: 293.0,
        }
    }
}

impl Temperature {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        range!("a diffusion rate" in closed(0, 1e6), "1/s")
            .check("temperature.diffusivity", self.diffusivity)?;
        range!("an expansion coefficient" in closed(0, 1), "1/K")
            .check("temperature.expansion", self.expansion)?;
        range!("a reference temperature" in closed(-1e6, 1e6), "K")
            .check("temperature.reference", self.reference)
    }

    /// The factor on the rest density at temperature `t`.
    #[inline]
    pub fn density_factor(&self, t: f32) -> f32 {
        (1.0 - self.expansion * (t - self.reference)).clamp(0.5, 1.5)
    }
}

/// One explicit diffusion step: `Tᵢ += Δt·κ·Σⱼ sᵢⱼ·(1 − q)·(Tⱼ − Tᵢ)`, a gather over each
/// particle's row. `sᵢⱼ = min(sᵢ, sⱼ)` with `sᵢ = 1/max(1, 2·Δt·κ·Σⱼ(1 − q))` is a
/// stability limiter (ours): symmetric, so every pair moves heat `i → j` exactly as much
/// as `j → i` and the total is conserved to round-off. `scale` and `out` are scratch.
pub fn diffuse_temperature(
    ctx: &PairContext<'_>,
    temps: &mut Vec<f32>,
    pos: &[Vec2],
    config: &Temperature,
    scale: &mut Vec<f32>,
    out: &mut Vec<f32>,
) {
    let PairContext { neighbors, h, dt } = *ctx;
    let n = temps.len();
    let (h2, inv_h) = (h * h, 1.0 / h);
    let c = dt * config.diffusivity;
    let weight = |i: usize, j: usize| kernel::weight((pos[j] - pos[i]).length_squared(), h2, inv_h);
    scale.resize(n, 1.0);
    exec::map_into(scale, |i| {
        let sum: f32 = neighbors.of(i).iter().map(|&j| weight(i, j as usize)).sum();
        1.0 / (2.0 * c * sum).max(1.0)
    });
    out.resize(n, 0.0);
    let (t, s) = (&*temps, &*scale);
    exec::map_into(out, |i| {
        let mut dt_i = 0.0f32;
        for &j in neighbors.of(i) {
            let j = j as usize;
            dt_i += s[i].min(s[j]) * weight(i, j) * (t[j] - t[i]);
        }
        t[i] + c * dt_i
    });
    std::mem::swap(temps, out);
}
