use glam::Vec2;

use super::{pair_terms, RelaxCoeffs, COINCIDENT_EPS2};
use crate::exec;
use crate::lanes::{octets, Lanes, F8};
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
/// `scratch` is the pair passes' shared per-particle buffer (see [`RelaxCoeffs`]): each
/// particle's position and velocity are copied into it first, so that a neighbour's are one
/// 16-byte load.
///
/// # Panics
/// If `vel` or `out` is not as long as `pos`, or `neighbors` was built for a different
/// number of particles.
#[allow(clippy::too_many_arguments)]
pub fn apply_viscosity(
    pos: &[Vec2],
    vel: &[Vec2],
    out: &mut [Vec2],
    neighbors: &Neighbors,
    scratch: &mut RelaxCoeffs,
    h: f32,
    sigma: f32,
    beta: f32,
    dt: f32,
) {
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
                let u = u_raw.max(0.0);
                let g = a * (sigma + beta * u) * (u_raw > 0.0) as u32 as f32;
                (-(a * (sigma * u + beta * u * u)) * rhat, g)
            } else {
                (Vec2::ZERO, 0.0)
            }
        };
        // Eight neighbours at a time in SIMD lanes (the same per-pair arithmetic as
        // `pair`). Lanes outside `h` (and the padding of the last octet) get `r = h` and
        // `u = 0`, so nothing divides by zero or overflows (a stale entry far away with a
        // large relative velocity would square to ∞), and add exact zeros. An octet with a
        // coincident pair takes the scalar path for its safe direction.
        let l = lanes;
        let (zero, one) = (l.splat(0.0), l.splat(1.0));
        let (h2v, inv_hv) = (l.splat(h2), l.splat(inv_h));
        let coincident = l.splat(h2 * COINCIDENT_EPS2);
        let (sigmav, betav) = (l.splat(sigma), l.splat(beta));
        let (xs, ys) = (l.splat(xi.x), l.splat(xi.y));
        let (vxs, vys) = (l.splat(vi.x), l.splat(vi.y));
        let (mut sx, mut sy, mut sg) = (zero, zero, zero);
        let (mut dv, mut gain) = (Vec2::ZERO, 0.0f32);
        for o in octets(l, neighbors.of(i), i) {
            // SAFETY: row indices are below `neighbors.len()`, and the padding is `i`, a row;
            // `apply_viscosity` checked that `packed` (as long as `pos`) is at least as long.
            let [xj, yj, vxj, vyj] = unsafe { l.packed(packed, &o.j) };
            let (dx, dy) = (xj - xs, yj - ys);
            let r2 = dx * dx + dy * dy;
            let inside = r2.lt(h2v) & l.first(o.len);
            if L::F::any(r2.le(coincident) & inside) {
                for &j in &o.j[..o.len] {
                    let (d, g) = pair(j as usize);
                    dv += d;
                    gain += g;
                }
                continue;
            }
            let r = L::F::select(inside, r2, h2v).sqrt();
            let inv_r = one / r;
            let (rx, ry) = (dx * inv_r, dy * inv_r);
            let (wx, wy) = (vxs - vxj, vys - vyj);
            let u_raw = wx * rx + wy * ry;
            let u = L::F::select(inside, u_raw.max(zero), zero);
            let a = L::F::select(inside, one - r * inv_hv, zero);
            let m = a * (sigmav * u + betav * u * u);
            sx = sx - m * rx;
            sy = sy - m * ry;
            sg = sg + L::F::select(u_raw.gt(zero), a * (sigmav + betav * u), zero);
        }
        dv += Vec2::new(sx.sum(), sy.sum());
        gain += sg.sum();
        // Stability limiter (ours): `Δt·Σ(1−q)(σ + βu)` is the fraction of the approach
        // speeds the impulses remove; above 1 the explicit impulses would overshoot and
        // reverse them, so the change is scaled back to at most that.
        // A branch, not `max`: the limiter is rarely active, and this keeps a division off
        // the common path (the result is the same either way).
        let g = dt * gain;
        vi + (if g > 1.0 { half_dt / g } else { half_dt }) * dv
    }
}
