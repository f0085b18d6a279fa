use glam::Vec2;

use crate::container::Container;
use crate::exec;

/// Resolves collisions with the container walls (Clavet et al. 2005, §6).
///
/// For each wall a particle's predicted position has crossed, with `v = (x − xᵖʳᵉᵛ)/Δt`
/// and `vₜ` its part along the wall: the friction impulse `μ·vₜ` is applied as
/// `x ← x − Δt·μ·vₜ`, then the particle is extracted onto the wall. Extraction ends the
/// inward normal motion exactly at the wall, which is the paper's zero-restitution impulse
/// `vₙ` without its side effect: removing all of `vₙ·Δt` would return the particle to its
/// previous height and leave it hovering up to `g·Δt²` above the floor. The paper prints
/// the friction term as `−μ·vₜ`; with `vₜ` defined as here that would speed sliding up, so
/// the dissipative sign is used. Where walls meet at an acute angle, extraction alternates between them and,
/// failing that, returns the particle to its previous (inside) position: no particle
/// leaves the container.
pub fn collide_container(pos: &mut [Vec2], prev: &[Vec2], container: &Container, dt: f32) {
    let planes = container.planes();
    if planes.is_empty() {
        return;
    }
    let mu = container.friction();
    let inv_dt = 1.0 / dt;
    exec::update(pos, |i, x| {
        let mut touched = false;
        for wall in planes {
            let s = wall.distance(*x);
            if s < 0.0 {
                touched = true;
                let n = wall.normal;
                let v = (*x - prev[i]) * inv_dt;
                let vt = v - v.dot(n) * n;
                *x -= (mu * dt) * vt;
                let s = wall.distance(*x);
                if s < 0.0 {
                    *x -= s * n;
                }
            }
        }
        if !touched {
            return;
        }
        // Extracting from one wall can push a particle into another where walls meet at
        // an acute angle. Alternate projections onto the violated walls converge to their
        // intersection; if they have not within a few passes, fall back to the previous
        // position, which was inside (the particle stops for this substep).
        for _ in 0..EXTRACTION_PASSES {
            let mut inside = true;
            for wall in planes {
                let s = wall.distance(*x);
                if s < 0.0 {
                    *x -= s * wall.normal;
                    inside = false;
                }
            }
            if inside {
                return;
            }
        }
        if !container.contains(*x, 0.0) && container.contains(prev[i], 0.0) {
            *x = prev[i];
        }
    });
}

/// Extra projection passes for particles caught between walls (acute corners).
const EXTRACTION_PASSES: usize = 4;
