//! Colour mixing: particles of different colours that touch blend over time (the effect
//! LiquidFun calls `colorMixing`), on the colour column of
//! [`Particles`](crate::Particles).

use glam::Vec2;

use crate::error::{range, Error};
use crate::exec;
use crate::kernel;
use crate::neighbors::Neighbors;

/// Colour mixing between touching particles: each frame, particle `i`'s colour moves
/// towards its neighbours' by `cᵢ ← cᵢ + min(rate·Δt, 1/Σw)·Σⱼ wᵢⱼ·(cⱼ − cᵢ)`, with the
/// kernel weight `wᵢⱼ = 1 − rᵢⱼ/h` over the neighbours within `h`. Each channel's change is
/// rounded to a whole one of the 256 levels stochastically (up with the probability of its
/// fraction, from a hash of the particle's position bits and the frame's number: the same
/// on any thread count, and different from frame to frame even where the liquid is at
/// rest), so changes of less than a level still happen on average and two touching colours
/// do meet. (With the position alone, a resting particle rounded the same way every frame:
/// two resting blocks of red and blue drifted to a mean red of 110 instead of 127.5.)
/// The pair term is antisymmetric, so the liquid's total colour is kept on average, up to
/// that rounding and where the `1/Σw` cap or a capped neighbour row makes it one-sided. It acts on the colour column only (see
/// [`Particles::colors_mut`](crate::Particles::colors_mut)); without one it does nothing.
///
/// ```
/// use sph2d::effects::ColorMixing;
/// use sph2d::{glam::Vec2, Container, FluidParams, FluidWorld};
///
/// let mut params = FluidParams::default();
/// params.effects.color_mixing = Some(ColorMixing { rate: 4.0 });
/// let s = params.rest_spacing();
/// let mut world = FluidWorld::new(params, Container::aabb(Vec2::ZERO, Vec2::new(1.0, 1.0))?)?;
/// let p = world.particles_mut();
/// p.template.color = [255, 0, 0, 255];
/// p.spawn_block(Vec2::ZERO, Vec2::new(0.5, 0.3), s)?;
/// p.template.color = [0, 0, 255, 255];
/// p.spawn_block(Vec2::new(0.5, 0.0), Vec2::new(1.0, 0.3), s)?;
/// for _ in 0..60 {
///     world.step(1.0 / 60.0)?;
/// }
/// let purple = world.particles().colors().unwrap().iter().any(|c| c[0] > 60 && c[2] > 60);
/// assert!(purple);
/// # Ok::<(), sph2d::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ColorMixing {
    /// How fast touching colours blend: the fraction of the difference to one neighbour at
    /// full weight that is mixed per second. Unit: 1/s. Default `2.0`. Range `[0, 1e4]`.
    pub rate: f32,
}

impl Default for ColorMixing {
    fn default() -> Self {
        Self { rate: 2.0 }
    }
}

impl ColorMixing {
    /// Checks the rate.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless `0 ≤ rate ≤ 1e4`.
    pub fn validate(&self) -> Result<(), Error> {
        range!("a mixing rate" in closed(0, 1e4), "per second")
            .check("color_mixing.rate", self.rate)
    }

    /// One frame of `dt` of mixing of `colors` (one per position in `pos`) over the
    /// neighbour lists `neighbors` (the pairs within `h` count), into `out`; `round`
    /// numbers the frame, for the rounding. Deterministic on any thread count: each
    /// particle gathers from its own row.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn mix(
        &self,
        pos: &[Vec2],
        colors: &[[u8; 4]],
        neighbors: &Neighbors,
        h: f32,
        dt: f32,
        round: u64,
        out: &mut Vec<[u8; 4]>,
    ) {
        let n = pos.len().min(colors.len()).min(neighbors.len());
        out.clear();
        out.resize(n, [0; 4]);
        let (h2, inv_h, k) = (h * h, 1.0 / h, self.rate * dt);
        let salt = unit_hash_bits((round as u32) ^ ((round >> 32) as u32).rotate_left(7));
        exec::map_into(out, |i| {
            let ci = colors[i].map(f32::from);
            let (mut sum, mut wsum) = ([0.0f32; 4], 0.0f32);
            for &j in neighbors.of(i) {
                let j = j as usize;
                if j >= n {
                    continue;
                }
                let r2 = pos[i].distance_squared(pos[j]);
                if r2 >= h2 {
                    continue;
                }
                let w = kernel::weight(r2, h2, inv_h);
                wsum += w;
                let cj = colors[j];
                for c in 0..4 {
                    sum[c] += w * (f32::from(cj[c]) - ci[c]);
                }
            }
            if wsum <= 0.0 {
                return colors[i];
            }
            // No overshoot: at most the full way to the neighbours' weighted mean.
            let f = k.min(1.0 / wsum);
            let seed = pos[i].x.to_bits() ^ pos[i].y.to_bits().rotate_left(16) ^ salt;
            let mut c = [0u8; 4];
            for ch in 0..4 {
                let d = f * sum[ch];
                let u = unit_hash(seed ^ ch as u32);
                c[ch] = (ci[ch] + (d + u).floor()).clamp(0.0, 255.0) as u8;
            }
            c
        });
    }
}

/// A deterministic value in `[0, 1)` from `x` (an integer hash, for stochastic rounding).
#[inline]
fn unit_hash(x: u32) -> f32 {
    (unit_hash_bits(x) >> 8) as f32 / (1u32 << 24) as f32
}

/// The integer hash of [`unit_hash`] (a 32-bit finaliser).
#[inline]
fn unit_hash_bits(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}
