//! The pair terms every neighbour pass shares, written once: the kernel weight `1 − r/h`,
//! the pair direction and its safe fallback when two particles coincide, Clavet's pressure
//! and viscosity pair terms, and the lane constants of the SIMD pair bodies. The stages
//! ([`step`](crate::step)), the effects and the coupling call these; nothing here depends
//! on anything above [`lanes`](crate::lanes).
//!
//! The pair formulas are generic over [`Floats`], so the SIMD bodies (eight or four lanes)
//! and the scalar paths (`f32`, one lane) run the same IEEE operations in the same order:
//! that is what keeps a row's scalar fallback (a coincident pair) and its lanes in step,
//! and every build bitwise equal (see [`lanes`](crate::lanes)).
//!
//! # References
//! - S. Clavet, P. Beaudoin, P. Poulin. *Particle-based Viscoelastic Fluid Simulation*.
//!   SCA 2005: the kernel `1 − q` (§4), the relaxation's pair term (eq. 6), the viscosity
//!   impulse (§5.3, Algorithm 5).

use glam::Vec2;

use crate::lanes::{Floats, Lanes};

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

/// Whether a pair at squared distance `r2` counts as coincident for radius² `h2` (see
/// [`COINCIDENT_EPS2`]); so does a NaN distance, which then gets a finite direction.
#[inline(always)]
pub(crate) fn coincides(r2: f32, h2: f32) -> bool {
    r2.is_nan() || r2 <= h2 * COINCIDENT_EPS2
}

/// For a pair at offset `d = xⱼ − xᵢ` with `|d|² = r2 < h²`: returns `(1 − q, r̂ᵢⱼ)` with
/// `q = r/h`, the direction as `d·(1/r)` (as the SIMD bodies compute it). Safe when the
/// particles coincide: `(1, coincident_direction(i, j))`.
#[inline]
pub(crate) fn pair_terms(d: Vec2, r2: f32, h2: f32, inv_h: f32, i: usize, j: usize) -> (f32, Vec2) {
    if coincides(r2, h2) {
        (1.0, coincident_direction(i, j))
    } else {
        let r = r2.sqrt();
        (1.0 - r * inv_h, d * (1.0 / r))
    }
}

/// For a pair at offset `d = xⱼ − xᵢ` with `|d|² = r2`: returns `(r, r̂ᵢⱼ)`, the direction
/// as `d/r` (the springs' rounding). Safe when the particles coincide (`r2` at or below
/// `h2·COINCIDENT_EPS2`): `(0, coincident_direction(i, j))`.
#[inline]
pub(crate) fn pair_separation(d: Vec2, r2: f32, h2: f32, i: usize, j: usize) -> (f32, Vec2) {
    if coincides(r2, h2) {
        (0.0, coincident_direction(i, j))
    } else {
        let r = r2.sqrt();
        (r, d / r)
    }
}

/// The kernel weight `1 − r/h` of a pair at squared distance `r2`, 0 at or beyond `h`
/// (Clavet et al. 2005, §4; the heat and colour exchanges weigh pairs with it too).
#[inline(always)]
pub(crate) fn weight(r2: f32, h2: f32, inv_h: f32) -> f32 {
    if r2 < h2 {
        1.0 - r2.sqrt() * inv_h
    } else {
        0.0
    }
}

/// The magnitude of the relaxation's pair displacement per `Δt²/2`, for kernel weight `a`,
/// the pair's summed pressures `P = Pᵢ + Pⱼ` and near-pressures `Pⁿ = Pⁿᵢ + Pⁿⱼ`:
/// `a·(P + Pⁿ·a)` (Clavet et al. 2005, eq. 6, with both particles' pressures as in the
/// gather form of [`relax_jacobi`](crate::step::relax_jacobi)).
#[inline(always)]
pub(crate) fn pressure_pair<F: Floats>(a: F, p: F, pn: F) -> F {
    a * (p + pn * a)
}

/// Clavet's viscosity impulse of a pair per `Δt` (§5.3, Algorithm 5), for kernel weight `a`,
/// inward relative speed `u_raw = (vᵢ − vⱼ)·r̂ᵢⱼ` and `u`, that speed where the pair
/// approaches and 0 elsewhere: `(m, g)` with the impulse `m = a·(σu + βu²)` and the
/// limiter's gain `g = a·(σ + βu)` where `u_raw > 0`, else 0 (see
/// [`apply_viscosity`](crate::step::apply_viscosity)).
#[inline(always)]
pub(crate) fn viscosity_pair<F: Floats>(
    a: F,
    u_raw: F,
    u: F,
    sigma: F,
    beta: F,
    zero: F,
) -> (F, F) {
    let m = a * (sigma * u + beta * u * u);
    let g = F::select(u_raw.gt(zero), a * (sigma + beta * u), zero);
    (m, g)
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

impl<F: Floats> PairLanes<F> {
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

    /// The lanes holding a real pair (the first `len`) within `h` (`r² < h²`).
    #[inline(always)]
    pub fn inside<L: Lanes<F = F>>(&self, l: L, r2: F, len: usize) -> F::M {
        r2.lt(self.h2) & l.first(len)
    }

    /// The distance `r` and kernel weight `1 − r/h` of the lanes in `inside`, and `(h, 0)`
    /// in the others (so nothing divides by zero, and they add exact zeros).
    #[inline(always)]
    pub fn distance_weight(&self, inside: F::M, r2: F) -> (F, F) {
        let r = F::select(inside, r2, self.h2).sqrt();
        (r, F::select(inside, self.one - r * self.inv_h, self.zero))
    }
}

/// One lane: the scalar paths run the pair formulas above on plain `f32`, with the same
/// operations as a lane of the SIMD builds (`max` is [`f32::max`], as the scalar code has
/// always used; no pair formula feeds it a NaN).
impl Floats for f32 {
    type M = bool;

    #[inline(always)]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }

    #[inline(always)]
    fn min(self, other: Self) -> Self {
        f32::min(self, other)
    }

    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f32::max(self, other)
    }

    #[inline(always)]
    fn lt(self, other: Self) -> bool {
        self < other
    }

    #[inline(always)]
    fn le(self, other: Self) -> bool {
        self <= other
    }

    #[inline(always)]
    fn gt(self, other: Self) -> bool {
        self > other
    }

    #[inline(always)]
    fn select(mask: bool, if_true: Self, if_false: Self) -> Self {
        if mask {
            if_true
        } else {
            if_false
        }
    }

    #[inline(always)]
    fn any(mask: bool) -> bool {
        mask
    }

    #[inline(always)]
    fn bits(mask: bool) -> u32 {
        mask as u32
    }

    #[inline(always)]
    fn sum(self) -> f32 {
        self
    }

    #[inline(always)]
    fn store(self, out: &mut [f32]) {
        out[0] = self;
    }

    #[cfg(test)]
    fn to_vec(self) -> Vec<f32> {
        vec![self]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coincident_pairs_get_opposite_unit_directions() {
        for (i, j) in [(0, 1), (5, 3), (1000, 7), (42, 43)] {
            let (a, d) = pair_terms(Vec2::ZERO, 0.0, 0.01, 10.0, i, j);
            let (_, e) = pair_terms(Vec2::ZERO, 0.0, 0.01, 10.0, j, i);
            assert_eq!(a, 1.0);
            assert!((d.length() - 1.0).abs() < 1e-6);
            assert_eq!(d, -e);
            let (r, s) = pair_separation(Vec2::ZERO, 0.0, 0.01, i, j);
            assert_eq!((r, s), (0.0, d));
        }
    }

    #[test]
    fn pair_terms_and_separation_agree_apart() {
        let d = Vec2::new(0.03, -0.04);
        let (a, rhat) = pair_terms(d, d.length_squared(), 0.01, 10.0, 0, 1);
        let (r, shat) = pair_separation(d, d.length_squared(), 0.01, 0, 1);
        assert!((a - 0.5).abs() < 1e-6, "q = 0.05/0.1");
        assert!((r - 0.05).abs() < 1e-7);
        assert!((rhat - shat).length() < 1e-6);
        assert_eq!(weight(d.length_squared(), 0.01, 10.0), a);
        assert_eq!(weight(0.01, 0.01, 10.0), 0.0, "zero at h");
    }

    #[test]
    fn viscosity_acts_only_on_approaching_pairs() {
        let (m, g) = viscosity_pair(0.5f32, 2.0, 2.0, 0.1, 0.2, 0.0);
        assert!((m - 0.5 * (0.1 * 2.0 + 0.2 * 4.0)).abs() < 1e-6);
        assert!((g - 0.5 * (0.1 + 0.2 * 2.0)).abs() < 1e-6);
        let (m, g) = viscosity_pair(0.5f32, -2.0, 0.0, 0.1, 0.2, 0.0);
        assert_eq!((m, g), (0.0, 0.0));
    }
}
