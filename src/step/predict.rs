use glam::Vec2;

use crate::exec;

/// Saves previous positions and predicts new ones: `xᵖʳᵉᵛ ← x`, `x ← x + Δt·v`
/// (Clavet et al. 2005, Algorithm 1). The swap makes saving free.
pub fn predict_positions(pos: &mut Vec<Vec2>, prev: &mut Vec<Vec2>, vel: &[Vec2], dt: f32) {
    std::mem::swap(pos, prev);
    let prev = &*prev;
    exec::map_cheap(pos, |i| prev[i] + dt * vel[i]);
}
