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

/// The walls' shear on the liquid flowing along them: the quadratic bed-friction law of
/// open-channel hydraulics, `τ = ρ·c·|vₜ|·vₜ` (Manning's or Chézy's resistance written as
/// a friction coefficient `c`, see [`Container::with_drag`]), acting on the layer of liquid
/// against each wall. A particle at distance `d` from a wall carries the share
/// `w = clamp(1.5 − d/s, 0, 1)` of that layer (`s` the rest spacing: the first row, whose
/// centres rest about half a spacing from the wall, carries all of it, the row above
/// none), and a layer of thickness `s` decelerates by `τ/(ρ·s)`, so the shear is the same
/// stress at any resolution. Applied implicitly to the velocity along the wall,
/// `vₜ ← vₜ / (1 + w·c·|vₜ|·Δt/s)`: it slows the liquid and never reverses it, whatever the
/// substep. Ours; Clavet et al. 2005's walls only collide.
pub fn apply_wall_drag(
    vel: &mut [Vec2],
    pos: &[Vec2],
    container: &Container,
    spacing: f32,
    dt: f32,
) {
    let c = container.drag();
    let planes = container.planes();
    // A drag, spacing or step that is not positive (or NaN) gives nothing to act on.
    let positive = |x: f32| x.partial_cmp(&0.0) == Some(std::cmp::Ordering::Greater);
    if planes.is_empty() || !(positive(c) && positive(spacing) && positive(dt)) {
        return;
    }
    let rate = c * dt / spacing;
    let inv_s = 1.0 / spacing;
    exec::update_cheap(vel, |i, v| {
        for wall in planes {
            let w = (1.5 - wall.distance(pos[i]) * inv_s).clamp(0.0, 1.0);
            // `clamp` maps NaN to NaN; `>` is false for it: no drag on a NaN position.
            if w > 0.0 {
                let n = wall.normal;
                let vn = v.dot(n) * n;
                let vt = *v - vn;
                // At least 1 for any finite velocity; NaN (an underflowed rate times an
                // infinite speed) leaves the velocity as it was.
                let slow = 1.0 + w * rate * vt.length();
                if slow > 1.0 {
                    *v = vn + vt / slow;
                }
            }
        }
    });
}

/// Extra projection passes for particles caught between walls (acute corners).
const EXTRACTION_PASSES: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;

    fn floor(drag: f32) -> Container {
        Container::aabb(Vec2::ZERO, Vec2::splat(10.0))
            .unwrap()
            .with_drag(drag)
            .unwrap()
    }

    #[test]
    fn the_drag_slows_the_first_row_along_the_wall_and_spares_the_rest() {
        let (s, dt, c) = (0.05f32, 0.004f32, 0.02f32);
        // The first row (all of the layer), a particle carrying a quarter of it, one beyond
        // the layer, and one mid-box.
        let pos = [
            Vec2::new(5.0, 0.5 * s),
            Vec2::new(5.0, 1.25 * s),
            Vec2::new(5.0, 1.6 * s),
            Vec2::new(5.0, 5.0),
        ];
        let v0 = Vec2::new(3.0, -0.5);
        let mut vel = [v0; 4];
        apply_wall_drag(&mut vel, &pos, &floor(c), s, dt);
        let expect = |w: f32| 3.0 / (1.0 + w * c * 3.0 * dt / s);
        assert!((vel[0].x - expect(1.0)).abs() < 1e-6, "{:?}", vel[0]);
        assert!((vel[1].x - expect(0.25)).abs() < 1e-6, "{:?}", vel[1]);
        assert_eq!(vel[2], v0);
        assert_eq!(vel[3], v0);
        // Only the motion along the wall is slowed.
        assert!(vel.iter().all(|v| v.y == v0.y));
        // No drag, no change (bitwise).
        let mut same = [v0; 4];
        apply_wall_drag(&mut same, &pos, &floor(0.0), s, dt);
        assert_eq!(same, [v0; 4]);
    }

    #[test]
    fn the_drag_never_reverses_the_flow_and_ignores_a_nan_position() {
        let s = 0.05f32;
        // The largest drag at a huge step and speed: slowed to at most `s/(c·Δt)`, never
        // beyond rest.
        let pos = [Vec2::new(1.0, 0.0), Vec2::new(0.0, 0.0), Vec2::NAN];
        let mut vel = [
            Vec2::new(1e6, 0.0),
            Vec2::new(-40.0, 40.0),
            Vec2::new(1.0, 0.0),
        ];
        apply_wall_drag(&mut vel, &pos, &floor(1.0), s, 1.0);
        assert!(vel[0].x > 0.0 && vel[0].x <= 1.001 * s, "{:?}", vel[0]);
        // In the corner both walls slow their own tangential motion; neither flips it.
        assert!(vel[1].x < 0.0 && vel[1].y > 0.0, "{:?}", vel[1]);
        assert!(vel[1].length() < 1.0, "{:?}", vel[1]);
        assert_eq!(vel[2], Vec2::new(1.0, 0.0));
        // A step that is not positive slows nothing (it would reverse the flow).
        let mut back = [Vec2::new(1.0, 0.0)];
        apply_wall_drag(&mut back, &[Vec2::new(1.0, 0.0)], &floor(0.5), s, -1.0);
        assert_eq!(back[0], Vec2::new(1.0, 0.0));
    }
}
