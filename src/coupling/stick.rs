//! Stickiness of the liquid to bodies (Clavet et al. 2005, §6): the pass that pulls
//! particles toward the pieces' surfaces and gives the bodies the opposite impulse.

use glam::Vec2;
use parry2d::bounding_volume::BoundingVolume;
use rapier2d::geometry::ColliderSet;

use super::hook::State;
use super::pieces::piece_shape;

use crate::effects::Stickiness;
use crate::obstacles::SubstepView;

/// Pulls particles within reach of a piece's surface toward it ([`Stickiness`]) and gives
/// the body the opposite impulse. Particles near several pieces are pulled by each.
pub(super) fn stick_to_pieces(
    state: &mut State,
    colliders: &ColliderSet,
    view: &mut SubstepView<'_>,
    stick: &Stickiness,
) {
    let mut pulls = std::mem::take(&mut state.pulls);
    let reach = Vec2::splat(stick.distance);
    let impulse_per_dx = state.mass / view.dt;
    for (k, piece) in state.pieces.iter().enumerate() {
        let Some(shape) = piece_shape(piece, &state.entries, colliders) else {
            continue;
        };
        let (_, p1) = &state.poses[k];
        // Rapier's swept box, grown by how far the body's response may move the piece.
        let b = piece.aabb.loosened(state.slack);
        let entry = &mut state.entries[piece.entry as usize];
        let pos = &mut *view.positions;
        pulls.clear();
        view.grid
            .for_each_in_rect(b.mins - 2.0 * reach, b.maxs + 2.0 * reach, |i| {
                let x = pos[i];
                let l = p1.inverse_transform_point(x);
                let proj = shape.project_local_point(l, false);
                if piece.solid && proj.is_inside {
                    return;
                }
                let off = l - proj.point;
                let d = off.length();
                if let Some(n) = off.try_normalize() {
                    let pull = stick.pull(d, p1.transform_vector(n), view.dt);
                    if pull != Vec2::ZERO {
                        pulls.push((i, pull));
                    }
                }
            });
        for &(i, pull) in &pulls {
            pos[i] += pull;
            let j = -impulse_per_dx * pull;
            entry.impulse += j;
            entry.torque += (pos[i] - entry.com).perp_dot(j);
        }
    }
    state.pulls = pulls;
}
