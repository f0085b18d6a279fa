use glam::Vec2;

use super::{PairContext, PairScratch};
use crate::exec;
use crate::kernel::{pair_terms, viscosity_pair, PairLanes};
use crate::lanes::{group_sums, Floats, GroupBody, Lanes};
use crate::neighbors::{Neighbors, GROUP};

/// Viscosity impulses (Clavet et al. 2005, §5.3, Algorithm 5), in gather form.
///
/// For each neighbour pair with `q = r/h < 1` that approaches (`u = (vᵢ − vⱼ)·r̂ᵢⱼ > 0`),
/// the paper applies `I = Δt(1 − q)(σu + βu²)r̂ᵢⱼ` as `vᵢ −= I/2`, `vⱼ += I/2`. Here
/// particle `i` sums `−I/2` over its own row from the velocities at the start of the stage
/// and writes `out[i]`; the pair term is antisymmetric, so momentum is conserved exactly and
/// the result does not depend on visiting order (the paper's sweep updates in place).
///
/// Stability limiter (ours, not the paper's): when `Δt·Σⱼ(1−q)(σ + βu)` exceeds 1 — very
/// viscous liquids, large steps, violent impacts — the explicit impulses would overshoot
/// and reverse the approach (and blow up); particle `i`'s change is then divided by that
/// sum. Inactive (and momentum exact) below it, which covers water at the default step up
/// to relative speeds of several m/s.
///
/// `scratch` is the pair passes' shared per-particle buffer (see [`PairScratch`]): each
/// particle's position and velocity are copied into it first, so that a neighbour's are one
/// 16-byte load.
///
/// # Panics
/// If `vel` or `out` is not as long as `pos`, or `ctx.neighbors` was built for a different
/// number of particles.
pub fn apply_viscosity(
    ctx: &PairContext<'_>,
    pos: &[Vec2],
    vel: &[Vec2],
    out: &mut [Vec2],
    sigma: f32,
    beta: f32,
    scratch: &mut PairScratch,
) {
    let PairContext { neighbors, h, dt } = *ctx;
    assert!(
        neighbors.len() == pos.len() && vel.len() == pos.len() && out.len() == pos.len(),
        "apply_viscosity: the lists and the velocity and output arrays must match the positions"
    );
    let packed = scratch.packed_for(pos.len());
    exec::map_cheap(packed, |i| [pos[i].x, pos[i].y, vel[i].x, vel[i].y]);
    let kernel = Viscosity {
        packed,
        neighbors,
        h2: h * h,
        inv_h: 1.0 / h,
        sigma,
        beta,
        dt,
    };
    exec::map_groups(out, &kernel);
}

/// The inputs of [`apply_viscosity`], with `h²` and `1/h`; `packed[i]` is `[x, y, vx, vy]`.
struct Viscosity<'a> {
    packed: &'a [[f32; 4]],
    neighbors: &'a Neighbors,
    h2: f32,
    inv_h: f32,
    sigma: f32,
    beta: f32,
    dt: f32,
}

impl exec::GroupKernel for Viscosity<'_> {
    type Out = Vec2;

    #[inline(always)]
    fn run<L: Lanes>(&self, lanes: L, head: usize, out: &mut [Vec2]) {
        let Viscosity {
            packed,
            neighbors,
            h2,
            inv_h,
            sigma,
            beta,
            dt,
        } = *self;
        let half_dt = 0.5 * dt;
        // A coincident pair, declined by the lanes: its safe direction, in scalar code.
        let pair = |i: usize, j: usize| -> (Vec2, f32) {
            let [xix, xiy, vix, viy] = packed[i];
            let (xi, vi) = (Vec2::new(xix, xiy), Vec2::new(vix, viy));
            let [xjx, xjy, vjx, vjy] = packed[j];
            let d = Vec2::new(xjx, xjy) - xi;
            let r2 = d.dot(d);
            if r2 < h2 {
                let (a, rhat) = pair_terms(d, r2, h2, inv_h, i, j);
                // Only approaching pairs; `max` instead of a branch the predictor would
                // miss half the time.
                let u_raw = (vi - Vec2::new(vjx, vjy)).dot(rhat);
                let (m, g) = viscosity_pair(a, u_raw, u_raw.max(0.0), sigma, beta, 0.0);
                (-m * rhat, g)
            } else {
                (Vec2::ZERO, 0.0)
            }
        };
        // The group's particles one per SIMD lane, see `ViscosityGroup`.
        let l = lanes;
        let body = ViscosityGroup {
            packed,
            k: PairLanes::new(l, h2, inv_h),
            sigma: l.splat(sigma),
            beta: l.splat(beta),
        };
        let mut scalar = [(Vec2::ZERO, 0.0f32); GROUP];
        // SAFETY: row indices are below `neighbors.len()`, as are the group's particles;
        // `apply_viscosity` checked that `packed` (as long as `pos`) is at least as long.
        let [sx, sy, sg] = unsafe {
            group_sums(l, neighbors.group(head), head, &body, |m, j| {
                let (d, g) = pair(head + m, j as usize);
                scalar[m].0 += d;
                scalar[m].1 += g;
            })
        };
        for (m, out) in out.iter_mut().enumerate() {
            let [_, _, vix, viy] = packed[head + m];
            let (mut dv, mut gain) = scalar[m];
            dv += Vec2::new(sx[m], sy[m]);
            gain += sg[m];
            // Stability limiter (ours): `Δt·Σ(1−q)(σ + βu)` is the fraction of the approach
            // speeds the impulses remove; above 1 the explicit impulses would overshoot and
            // reverse them, so the change is scaled back to at most that.
            // A branch, not `max`: the limiter is rarely active, and this keeps a division
            // off the common path (the result is the same either way).
            let g = dt * gain;
            *out = Vec2::new(vix, viy) + (if g > 1.0 { half_dt / g } else { half_dt }) * dv;
        }
    }
}

/// The pair terms of [`Viscosity`] of a group of particles, one per lane (see
/// [`group_sums`]; the same per-pair arithmetic as its scalar `pair`), summed as
/// `[Σ −m·r̂ₓ, Σ −m·r̂ᵧ, Σ gain]`. Lanes outside `h` (and the padding) get `r = h` and
/// `u = 0`, so nothing divides by zero or overflows (a stale entry far away with a large
/// relative velocity would square to ∞), and add exact zeros. A coincident pair is
/// declined, for its safe direction.
struct ViscosityGroup<'a, F> {
    packed: &'a [[f32; 4]],
    k: PairLanes<F>,
    sigma: F,
    beta: F,
}

impl<L: Lanes> GroupBody<L, 3> for ViscosityGroup<'_, L::F> {
    /// Position and velocity.
    type Own = [L::F; 4];

    #[inline(always)]
    unsafe fn own(&self, l: L, i: &[u32]) -> [L::F; 4] {
        // SAFETY: the caller's guarantee.
        unsafe { l.packed(self.packed, i) }
    }

    #[inline(always)]
    unsafe fn pairs(
        &self,
        l: L,
        own: &[L::F; 4],
        j: &[u32],
        valid: <L::F as Floats>::M,
        acc: [L::F; 3],
    ) -> ([L::F; 3], <L::F as Floats>::M) {
        let Self {
            packed,
            k,
            sigma,
            beta,
        } = *self;
        let [xs, ys, vxs, vys] = *own;
        let zero = k.zero;
        // SAFETY: the caller's guarantee.
        let [xj, yj, vxj, vyj] = unsafe { l.packed(packed, j) };
        let (dx, dy) = (xj - xs, yj - ys);
        let r2 = dx * dx + dy * dy;
        let mut inside = r2.lt(k.h2) & valid;
        let declined = r2.le(k.coincident) & inside;
        if L::F::any(declined) {
            inside = inside & r2.gt(k.coincident);
        }
        let (r, a) = k.distance_weight(inside, r2);
        let inv_r = k.one / r;
        let (rx, ry) = (dx * inv_r, dy * inv_r);
        let (wx, wy) = (vxs - vxj, vys - vyj);
        let u_raw = wx * rx + wy * ry;
        let u = L::F::select(inside, u_raw.max(zero), zero);
        let (m, g) = viscosity_pair(a, u_raw, u, sigma, beta, zero);
        let [sx, sy, sg] = acc;
        ([sx - m * rx, sy - m * ry, sg + g], declined)
    }
}
