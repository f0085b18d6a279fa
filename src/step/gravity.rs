use glam::Vec2;

use crate::exec;

/// Applies gravity: `vᵢ ← vᵢ + Δt·g` (Clavet et al. 2005, Algorithm 1, first loop).
pub fn apply_gravity(vel: &mut [Vec2], gravity: Vec2, dt: f32) {
    let dv = gravity * dt;
    exec::update_cheap(vel, |_, v| *v += dv);
}
