//! The stages of one substep, in the order of Clavet, Beaudoin & Poulin 2005, Algorithm 1.
//! [`FluidWorld::step`](crate::FluidWorld::step) calls them in this order; each is a plain
//! function over the state it reads and writes, so a custom pipeline can call them too.
//!
//! Every stage that reads neighbours is a gather (see [`Relaxation`](crate::Relaxation)),
//! except the paper's sequential Gauss–Seidel relaxation, which is named as such.

mod collide;
mod gravity;
mod predict;
mod relax;
mod velocity;
mod viscosity;

pub use collide::collide_container;
pub use gravity::apply_gravity;
pub use predict::predict_positions;
pub(crate) use relax::relax_jacobi_general;
pub use relax::{
    relax_gauss_seidel, relax_jacobi, relax_jacobi_with_boundary, Boundary, BoundarySample,
    RelaxCoeffs, MAX_DISPLACEMENT,
};
pub use velocity::update_velocities;
pub use viscosity::apply_viscosity;

use glam::{Mat4, Vec2, Vec4};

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

/// Four neighbours of one particle read from a per-particle `[x, y, a, b]` array (one
/// 16-byte load each) and transposed into SIMD lanes.
pub(crate) struct PackedQuad {
    /// The neighbours' indices.
    pub j: [usize; 4],
    /// Offsets `xⱼ − xᵢ` per axis.
    pub dx: Vec4,
    pub dy: Vec4,
    /// Squared distances.
    pub r2: Vec4,
    /// The neighbours' third and fourth fields.
    pub a: Vec4,
    pub b: Vec4,
}

/// Reads the neighbours `q` (four indices) of the particle at `(xs, ys)` (splatted) from
/// `packed`.
#[inline(always)]
pub(crate) fn packed_quad(packed: &[[f32; 4]], q: &[u32], xs: Vec4, ys: Vec4) -> PackedQuad {
    let j = [q[0] as usize, q[1] as usize, q[2] as usize, q[3] as usize];
    let t = Mat4::from_cols_array_2d(&[packed[j[0]], packed[j[1]], packed[j[2]], packed[j[3]]])
        .transpose();
    let (dx, dy) = (t.x_axis - xs, t.y_axis - ys);
    PackedQuad {
        j,
        dx,
        dy,
        r2: dx * dx + dy * dy,
        a: t.z_axis,
        b: t.w_axis,
    }
}

/// The squared distances, in SIMD lanes, from the particle at `(xs, ys)` (splatted) to its
/// four neighbours `q`.
#[inline]
pub(crate) fn quad_distances2(pos: &[Vec2], q: &[u32], xs: Vec4, ys: Vec4) -> Vec4 {
    let p = [
        pos[q[0] as usize],
        pos[q[1] as usize],
        pos[q[2] as usize],
        pos[q[3] as usize],
    ];
    let dx = Vec4::new(p[0].x, p[1].x, p[2].x, p[3].x) - xs;
    let dy = Vec4::new(p[0].y, p[1].y, p[2].y, p[3].y) - ys;
    dx * dx + dy * dy
}
