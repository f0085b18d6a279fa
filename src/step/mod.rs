//! The stages of one substep, in the order of Clavet, Beaudoin & Poulin 2005, Algorithm 1.
//! [`FluidWorld::step`](crate::FluidWorld::step) calls them in this order; each is a plain
//! function over the state it reads and writes, so a custom pipeline can call them too.
//!
//! Every stage that reads neighbours is a gather (see [`Relaxation`](crate::Relaxation)),
//! except the paper's sequential Gauss–Seidel relaxation, which is named as such.

mod boundary;
mod collide;
mod gravity;
mod predict;
mod relax;
mod velocity;
mod viscosity;

pub use boundary::{Boundary, BoundarySample, BoundaryTable, WallSample, WallSamples};
pub use collide::collide_container;
pub use gravity::apply_gravity;
pub use predict::predict_positions;
pub use relax::{
    relax_gauss_seidel, relax_jacobi, relax_jacobi_with_boundary, RelaxCoeffs,
    BODY_INCOMPRESSIBILITY, BOUNDARY_STIFF_MIRROR, MAX_DISPLACEMENT, WALL_TENSION_FLOOR,
};
pub(crate) use relax::{relax_gauss_seidel_general, relax_jacobi_general, RestStiffness};
pub use velocity::update_velocities;
pub use viscosity::apply_viscosity;

use glam::Vec2;

use crate::lanes::Lanes;

/// Squared distance, relative to `h²`, below which two particles count as coincident
/// (`r < 1e-6·h`): `r̂ = d/r` would lose all precision or divide by zero, so the pair gets a
/// deterministic direction from [`coincident_direction`] instead.
pub const COINCIDENT_EPS2: f32 = 1e-12;

/// Eight unit directions, 45° apart.
const DIRECTIONS: [Vec2; 8] = {
    const S: f32 = std::f32::consts::FRAC_1_SQRT_2;
    [
        Vec2::new(1.0, 0.0),
        Vec2::new(S, S),
        Vec2::new(0.0, 1.0),
        Vec2::new(-S, S),
        Vec2::new(-1.0, 0.0),
        Vec2::new(-S, -S),
        Vec2::new(0.0, -1.0),
        Vec2::new(S, -S),
    ]
};

/// The direction from `i` to `j` used when the two particles coincide: picked by a hash of
/// the unordered pair and negated for `(j, i)`, so the pair forces stay equal and opposite
/// and the result is the same on every run and thread count.
#[inline]
pub fn coincident_direction(i: usize, j: usize) -> Vec2 {
    let (a, b) = if i < j { (i, j) } else { (j, i) };
    let hash = (a as u32).wrapping_mul(0x9E37_79B1) ^ (b as u32).wrapping_mul(0x85EB_CA6B);
    let d = DIRECTIONS[(hash >> 29) as usize];
    if i < j {
        d
    } else {
        -d
    }
}

/// For a pair at offset `d = xⱼ − xᵢ` with `|d|² = r2 < h²`: returns `(1 − q, r̂ᵢⱼ)` with
/// `q = r/h`. Safe when the particles coincide.
#[inline]
pub(crate) fn pair_terms(d: Vec2, r2: f32, h2: f32, inv_h: f32, i: usize, j: usize) -> (f32, Vec2) {
    if r2 > h2 * COINCIDENT_EPS2 {
        let r = r2.sqrt();
        (1.0 - r * inv_h, d * (1.0 / r))
    } else {
        (1.0, coincident_direction(i, j))
    }
}

/// The constants every SIMD pair body needs, splatted into lanes of `L` once per row:
/// `0`, `1`, `h²`, `1/h` and the coincidence threshold `h²·COINCIDENT_EPS2`.
#[derive(Clone, Copy)]
pub(crate) struct PairLanes<F> {
    pub zero: F,
    pub one: F,
    pub h2: F,
    pub inv_h: F,
    pub coincident: F,
}

impl<F> PairLanes<F> {
    /// The constants for `h²` and `1/h`.
    #[inline(always)]
    pub fn new<L: Lanes<F = F>>(l: L, h2: f32, inv_h: f32) -> Self {
        PairLanes {
            zero: l.splat(0.0),
            one: l.splat(1.0),
            h2: l.splat(h2),
            inv_h: l.splat(inv_h),
            coincident: l.splat(h2 * COINCIDENT_EPS2),
        }
    }
}
