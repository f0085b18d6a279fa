use glam::Vec2;

use crate::exec;

/// Velocity from positions: `v ← (x − xᵖʳᵉᵛ)/Δt` (Clavet et al. 2005, Algorithm 1, last
/// loop), then the optional speed cap [`max_speed`](crate::FluidParams::max_speed).
pub fn update_velocities(vel: &mut [Vec2], pos: &[Vec2], prev: &[Vec2], dt: f32, max_speed: f32) {
    let inv_dt = 1.0 / dt;
    if max_speed.is_finite() {
        exec::map_cheap(vel, |i| {
            ((pos[i] - prev[i]) * inv_dt).clamp_length_max(max_speed)
        });
    } else {
        exec::map_cheap(vel, |i| (pos[i] - prev[i]) * inv_dt);
    }
}
