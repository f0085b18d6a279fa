//! The pieces a collider is cut into for the liquid ([`Piece`]): its own shape, the parts
//! of a compound, the segments of a polyline or heightfield, each with its swept box; which
//! shapes are too degenerate to take part ([`is_degenerate`]); and a piece's shape
//! ([`piece_shape`]).

use parry2d::bounding_volume::Aabb;
use parry2d::math::Pose;
use parry2d::shape::{Segment, Shape, TypedShape};
use rapier2d::geometry::ColliderSet;

use super::hook::Entry;
use super::motion::{swept_aabb, Motion};

#[derive(Debug, Clone, Copy)]
pub(super) enum PieceKind {
    /// The collider's own shape.
    Whole,
    /// Part `k` of a compound.
    Part(u32),
    /// One segment of a polyline or heightfield.
    Segment(Segment),
}

/// A convex-or-simple part of a collider, with its pose in the collider's frame and its
/// world bounding box swept over the frame.
#[derive(Debug, Clone)]
pub(super) struct Piece {
    pub(super) entry: u32,
    pub(super) kind: PieceKind,
    pub(super) local: Pose,
    /// Whether the shape has an inside (a ball, a box) or is a curve (a segment).
    pub(super) solid: bool,
    pub(super) aabb: Aabb,
}

/// Whether a shape is too degenerate to collide with (and might give NaN in queries).
pub(super) fn is_degenerate(shape: &dyn Shape) -> bool {
    let ok = |v: f32| v.is_finite() && v >= 0.0;
    let bad = match shape.as_typed_shape() {
        TypedShape::Ball(b) => !(b.radius.is_finite() && b.radius > 0.0),
        TypedShape::Cuboid(c) => {
            let e = c.half_extents;
            !(ok(e.x) && ok(e.y)) || e.max_element() <= 0.0
        }
        TypedShape::Capsule(c) => {
            !(c.radius.is_finite()
                && c.radius > 0.0
                && c.segment.a.is_finite()
                && c.segment.b.is_finite())
        }
        TypedShape::Segment(s) => !(s.a.is_finite() && s.b.is_finite()) || s.a == s.b,
        // Unbounded: its box is infinite by nature.
        TypedShape::HalfSpace(hs) => return !hs.normal.is_finite(),
        _ => false,
    };
    if bad {
        return true;
    }
    let b = shape.compute_local_aabb();
    !(b.mins.is_finite() && b.maxs.is_finite())
}

/// Adds the pieces of `shape` (of collider `entry`) whose swept box meets `reach` (the box
/// the liquid can reach this frame), with that box clipped to `reach`.
pub(super) fn add_pieces(
    pieces: &mut Vec<Piece>,
    entry: u32,
    shape: &dyn Shape,
    motion: &Motion,
    reach: &Aabb,
) {
    let mut push = |kind: PieceKind, part: &dyn Shape, local: Pose, solid: bool| {
        let swept = swept_aabb(part, &local, motion);
        // Half-spaces and other unbounded shapes: only the part the liquid reaches matters.
        let aabb = Aabb::new(swept.mins.max(reach.mins), swept.maxs.min(reach.maxs));
        if aabb.mins.x <= aabb.maxs.x && aabb.mins.y <= aabb.maxs.y {
            pieces.push(Piece {
                entry,
                kind,
                local,
                solid,
                aabb,
            });
        }
    };
    match shape.as_typed_shape() {
        TypedShape::Compound(c) => {
            for (k, (local, part)) in c.shapes().iter().enumerate() {
                // Curves inside a compound are split into segments too (they have no
                // inside, whatever side a point-projection reports).
                match part.as_typed_shape() {
                    TypedShape::Polyline(p) => {
                        for s in p.segments() {
                            push(PieceKind::Segment(s), &s, *local, false);
                        }
                    }
                    TypedShape::HeightField(hf) => {
                        for s in hf.segments() {
                            push(PieceKind::Segment(s), &s, *local, false);
                        }
                    }
                    TypedShape::Segment(_) => {
                        push(PieceKind::Part(k as u32), part.as_ref(), *local, false)
                    }
                    _ => push(PieceKind::Part(k as u32), part.as_ref(), *local, true),
                }
            }
        }
        TypedShape::Polyline(p) => {
            for s in p.segments() {
                push(PieceKind::Segment(s), &s, Pose::IDENTITY, false);
            }
        }
        TypedShape::HeightField(hf) => {
            for s in hf.segments() {
                push(PieceKind::Segment(s), &s, Pose::IDENTITY, false);
            }
        }
        TypedShape::Segment(_) => push(PieceKind::Whole, shape, Pose::IDENTITY, false),
        _ => push(PieceKind::Whole, shape, Pose::IDENTITY, true),
    }
}

/// The shape of a piece, looked up in this step's colliders.
pub(super) fn piece_shape<'a>(
    piece: &'a Piece,
    entries: &[Entry],
    colliders: &'a ColliderSet,
) -> Option<&'a dyn Shape> {
    match &piece.kind {
        PieceKind::Segment(s) => Some(s as &dyn Shape),
        PieceKind::Whole => colliders
            .get(entries[piece.entry as usize].handle)
            .map(|c| c.shape()),
        PieceKind::Part(k) => colliders
            .get(entries[piece.entry as usize].handle)
            .and_then(|c| c.shape().as_compound())
            .and_then(|c| c.shapes().get(*k as usize))
            .map(|(_, s)| s.as_ref()),
    }
}
