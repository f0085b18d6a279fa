use glam::Vec2;

use crate::container::Container;
use crate::exec;

/// Resolves collisions with the container walls (Clavet et al. 2005, §6).
///
/// For each wall a particle's predicted position has crossed, with `v = (x − xᵖʳᵉᵛ)/Δt`
/// split into the wall-normal part `vₙ` and tangential part `vₜ`: the impulse
/// `I = min(vₙ, 0)·n̂ + μ·vₜ` removes the inward normal velocity (zero restitution) and the
/// fraction `μ` of the tangential one (friction), applied as `x ← x − Δt·I`; a particle
/// still inside is then extracted onto the wall. The paper prints the friction term as
/// `−μ·vₜ`; with `vₜ` defined as here that would speed sliding up, so the dissipative sign
/// is used.
pub fn collide_container(pos: &mut [Vec2], prev: &[Vec2], container: &Container, dt: f32) {
    let planes = container.planes();
    if planes.is_empty() {
        return;
    }
    let mu = container.friction();
    let inv_dt = 1.0 / dt;
    exec::update(pos, |i, x| {
        for wall in planes {
            let s = wall.distance(*x);
            if s < 0.0 {
                let n = wall.normal;
                let v = (*x - prev[i]) * inv_dt;
                let vn = v.dot(n);
                let impulse = vn.min(0.0) * n + mu * (v - vn * n);
                *x -= impulse * dt;
                let s = wall.distance(*x);
                if s < 0.0 {
                    *x -= s * n;
                }
            }
        }
    });
}
