use glam::Vec2;

use super::pair_terms;
use crate::exec;
use crate::neighbors::Neighbors;

/// Viscosity impulses (Clavet et al. 2005, §5.3, Algorithm 5), in gather form.
///
/// For each neighbour pair with `q = r/h < 1` that approaches (`u = (vᵢ − vⱼ)·r̂ᵢⱼ > 0`),
/// the paper applies `I = Δt(1 − q)(σu + βu²)r̂ᵢⱼ` as `vᵢ −= I/2`, `vⱼ += I/2`. Here
/// particle `i` sums `−I/2` over its own row from the velocities at the start of the stage
/// and writes `out[i]`; the pair term is antisymmetric, so momentum is conserved exactly and
/// the result does not depend on visiting order (the paper's sweep updates in place).
#[allow(clippy::too_many_arguments)]
pub fn apply_viscosity(
    pos: &[Vec2],
    vel: &[Vec2],
    out: &mut [Vec2],
    neighbors: &Neighbors,
    h: f32,
    sigma: f32,
    beta: f32,
    dt: f32,
) {
    let h2 = h * h;
    let inv_h = 1.0 / h;
    let half_dt = 0.5 * dt;
    exec::map_into(out, |i| {
        let (xi, vi) = (pos[i], vel[i]);
        let mut dv = Vec2::ZERO;
        for &j in neighbors.of(i) {
            let j = j as usize;
            let d = pos[j] - xi;
            let r2 = d.dot(d);
            if r2 < h2 {
                let (a, rhat) = pair_terms(d, r2, h2, inv_h, i, j);
                // Only approaching pairs; `max` instead of a branch the predictor would miss
                // half the time.
                let u = (vi - vel[j]).dot(rhat).max(0.0);
                dv -= (a * (sigma * u + beta * u * u)) * rhat;
            }
        }
        vi + half_dt * dv
    });
}
