use glam::Vec2;

use super::{PairContext, PairScratch};
use crate::exec;
use crate::kernel::{pair_terms, viscosity_pair, PairLanes};
use crate::lanes::{row_sums, Floats, Lanes, PairBody};
use crate::neighbors::Neighbors;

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
    exec::map_kernel(out, &kernel);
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

impl exec::Kernel for Viscosity<'_> {
    type Out = Vec2;

    #[inline(always)]
    fn run<L: Lanes>(&self, lanes: L, i: usize) -> Vec2 {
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
        let [xix, xiy, vix, viy] = packed[i];
        let (xi, vi) = (Vec2::new(xix, xiy), Vec2::new(vix, viy));
        let pair = |j: usize| -> (Vec2, f32) {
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
        // Eight (or four) neighbours at a time in SIMD lanes, see `ViscosityLanes`.
        let (mut dv, mut gain) = (Vec2::ZERO, 0.0f32);
        let l = lanes;
        let body = ViscosityLanes {
            packed,
            k: PairLanes::new(l, h2, inv_h),
            sigma: l.splat(sigma),
            beta: l.splat(beta),
            xi: [l.splat(xi.x), l.splat(xi.y)],
            vi: [l.splat(vi.x), l.splat(vi.y)],
        };
        // SAFETY: row indices are below `neighbors.len()`, as is `i`; `apply_viscosity`
        // checked that `packed` (as long as `pos`) is at least as long.
        let [sx, sy, sg] = unsafe {
            row_sums(l, neighbors.of(i), i, &body, |j| {
                let (d, g) = pair(j as usize);
                dv += d;
                gain += g;
            })
        };
        dv += Vec2::new(sx, sy);
        gain += sg;
        // Stability limiter (ours): `Δt·Σ(1−q)(σ + βu)` is the fraction of the approach
        // speeds the impulses remove; above 1 the explicit impulses would overshoot and
        // reverse them, so the change is scaled back to at most that.
        // A branch, not `max`: the limiter is rarely active, and this keeps a division off
        // the common path (the result is the same either way).
        let g = dt * gain;
        vi + (if g > 1.0 { half_dt / g } else { half_dt }) * dv
    }
}

/// The pair terms of [`Viscosity`] in SIMD lanes (the same per-pair arithmetic as its scalar
/// `pair`), summed as `[Σ −m·r̂ₓ, Σ −m·r̂ᵧ, Σ gain]`. Lanes outside `h` (and the padding)
/// get `r = h` and `u = 0`, so nothing divides by zero or overflows (a stale entry far away
/// with a large relative velocity would square to ∞), and add exact zeros. An octet with a
/// coincident pair takes the scalar path, for its safe direction.
struct ViscosityLanes<'a, F> {
    packed: &'a [[f32; 4]],
    k: PairLanes<F>,
    sigma: F,
    beta: F,
    /// Particle `i`'s position and velocity.
    xi: [F; 2],
    vi: [F; 2],
}

impl<L: Lanes> PairBody<L, 3> for ViscosityLanes<'_, L::F> {
    #[inline(always)]
    unsafe fn lanes(&self, l: L, j: &[u32], len: usize, acc: [L::F; 3]) -> Option<[L::F; 3]> {
        let Self {
            packed,
            k,
            sigma,
            beta,
            xi: [xs, ys],
            vi: [vxs, vys],
        } = *self;
        let zero = k.zero;
        // SAFETY: the caller's guarantee.
        let [xj, yj, vxj, vyj] = unsafe { l.packed(packed, j) };
        let (dx, dy) = (xj - xs, yj - ys);
        let r2 = dx * dx + dy * dy;
        let inside = k.inside_apart(l, r2, len)?;
        let (r, a) = k.distance_weight(inside, r2);
        let inv_r = k.one / r;
        let (rx, ry) = (dx * inv_r, dy * inv_r);
        let (wx, wy) = (vxs - vxj, vys - vyj);
        let u_raw = wx * rx + wy * ry;
        let u = L::F::select(inside, u_raw.max(zero), zero);
        let (m, g) = viscosity_pair(a, u_raw, u, sigma, beta, zero);
        let [sx, sy, sg] = acc;
        Some([sx - m * rx, sy - m * ry, sg + g])
    }
}
