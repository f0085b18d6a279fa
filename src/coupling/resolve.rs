//! Resolving one particle against one piece over a substep: the sweep test of its motion
//! relative to the piece ([`sweep`], [`segment_crossing`]), extraction and touching
//! ([`resolve`]), sweep by sweep for a turning piece ([`Turning`]).

use glam::Vec2;
use parry2d::math::Pose;
use parry2d::query::Ray;
use parry2d::shape::{Segment, Shape};

/// Passes over the shapes a particle touches. Extraction from one shape can push a particle
/// into another where shapes meet (a corner of segments, a body against a floor); repeated
/// passes converge to the corner, as the container's alternating projections do.
pub(super) const PASSES: usize = 4;

/// One piece as a particle is resolved against it: its shape (and the shape as a
/// segment, when it is one), whether it is solid (particles inside are extracted), and
/// the contact's skin (m) and friction `μ`.
#[derive(Clone, Copy)]
pub(super) struct Contact<'a> {
    pub(super) shape: &'a dyn Shape,
    pub(super) segment: Option<&'a Segment>,
    pub(super) solid: bool,
    pub(super) skin: f32,
    pub(super) mu: f32,
}

/// The motion `prev → x` in the frame of a piece moving from `p0` to `p1`: its ends
/// `l0`, `l1` and `d = l1 − l0`.
fn relative_motion(p0: &Pose, p1: &Pose, prev: Vec2, x: Vec2) -> (Vec2, Vec2, Vec2) {
    let l0 = p0.inverse_transform_point(prev);
    let l1 = p1.inverse_transform_point(x);
    (l0, l1, l1 - l0)
}

/// The part of the relative motion `d` along the surface with normal `n`.
fn tangential(d: Vec2, n: Vec2) -> Vec2 {
    d - d.dot(n) * n
}

/// A piece turning by more than [`SWEEP_TURN`] in the substep: its motion cut into
/// sweeps of equal angle, by its world poses at the inner sweep boundaries.
///
/// [`SWEEP_TURN`]: super::motion::SWEEP_TURN
pub(super) struct Turning<'a> {
    pub(super) inner: &'a [Pose],
}

impl Turning<'_> {
    /// [`resolve`], sweep by sweep along the piece's rotation: the particle's motion
    /// `prev → x` is cut in the same fractions. A particle hit in a sweep is put outside
    /// the piece there and carried with it to the end of the substep (`poses.1`); one clear
    /// in every sweep gets the end-of-substep tests of [`resolve`] (extraction, touching).
    pub(super) fn resolve(
        &self,
        c: &Contact<'_>,
        poses: (&Pose, &Pose),
        prev: Vec2,
        x: Vec2,
    ) -> Option<(Vec2, Vec2)> {
        let (p0, p1) = poses;
        let n = self.inner.len() as u32 + 1;
        let (mut q0, mut a) = (*p0, prev);
        for (j, &q1) in (1..n).zip(self.inner) {
            let f = j as f32 / n as f32;
            let b = prev.lerp(x, f);
            if let Some((new_b, contact)) = sweep(c, &q0, &q1, a, b) {
                let carry = |w: Vec2| p1.transform_point(q1.inverse_transform_point(w));
                return Some((carry(new_b), carry(contact)));
            }
            (q0, a) = (q1, b);
        }
        resolve(c, &q0, p1, a, x)
    }
}

/// The sweep test of [`resolve`]: where the motion `prev → x` relative to the piece moving
/// from `p0` to `p1` crosses its surface, the corrected position and the contact point
/// (world, at `p1`); `None` without a crossing.
fn sweep(c: &Contact<'_>, p0: &Pose, p1: &Pose, prev: Vec2, x: Vec2) -> Option<(Vec2, Vec2)> {
    let Contact {
        shape,
        segment,
        skin,
        mu,
        ..
    } = *c;
    let (l0, l1, d) = relative_motion(p0, p1, prev, x);
    let tiny = skin * 1e-3;
    // A crossing of the surface between the two ends (the sweep): a ray that starts
    // outside hits at a positive time. Starting inside a solid shape gives time 0.
    let crossing = if let Some(seg) = segment {
        segment_crossing(seg, l0, l1, skin)
    } else if d.length_squared() > tiny * tiny {
        shape
            .cast_local_ray_and_get_normal(&Ray::new(l0, d), 1.0, true)
            .filter(|hit| hit.time_of_impact > 0.0 && hit.normal.is_finite())
            .map(|hit| {
                // Take the normal on the side the particle came from.
                let n = if hit.normal.dot(d) > 0.0 {
                    -hit.normal
                } else {
                    hit.normal
                };
                (hit.time_of_impact, n)
            })
    } else {
        None
    };
    let (toi, n) = crossing?;
    let at = l0 + d * toi;
    let slide = tangential(l1 - at, n);
    let out = at + n * skin + slide - mu * tangential(d, n);
    Some((p1.transform_point(out), p1.transform_point(at)))
}

/// Resolves one particle against one piece moving from pose `p0` to `p1` over the substep,
/// for the particle's motion `prev → x`. Returns the corrected position and the contact
/// point (world), or `None` when the particle is clear.
pub(super) fn resolve(
    c: &Contact<'_>,
    p0: &Pose,
    p1: &Pose,
    prev: Vec2,
    x: Vec2,
) -> Option<(Vec2, Vec2)> {
    if let Some(hit) = sweep(c, p0, p1, prev, x) {
        return Some(hit);
    }
    let Contact {
        shape,
        solid,
        skin,
        mu,
        ..
    } = *c;
    // Work in the piece's frame: `l0 → l1` is the motion relative to the piece.
    let (l0, l1, d) = relative_motion(p0, p1, prev, x);
    let tiny = skin * 1e-3;
    let proj = shape.project_local_point(l1, false);
    let to_surface = proj.point - l1;
    let dist = to_surface.length();
    if !dist.is_finite() {
        return None;
    }
    if solid && proj.is_inside {
        // Extraction: to the nearest surface point, `skin` outside.
        let n = if dist > tiny {
            to_surface / dist
        } else {
            (l1 - shape.compute_local_aabb().center())
                .try_normalize()
                .unwrap_or(Vec2::Y)
        };
        let out = proj.point + n * skin - mu * tangential(d, n);
        return Some((p1.transform_point(out), p1.transform_point(proj.point)));
    }
    if dist < 0.5 * skin {
        // Touching: keep the particle `skin` off the surface, on the side it came from.
        let n = if dist > tiny {
            -to_surface / dist
        } else {
            (l0 - proj.point).try_normalize().unwrap_or(Vec2::Y)
        };
        let friction = if d.dot(n) < 0.0 {
            mu * tangential(d, n)
        } else {
            Vec2::ZERO
        };
        let out = proj.point + n * skin - friction;
        return Some((p1.transform_point(out), p1.transform_point(proj.point)));
    }
    None
}

/// Where the motion `l0 → l1` crosses the segment: `(t, n)` with the crossing at
/// `l0 + t·(l1 − l0)` and `n` the segment's normal on the side of `l0`.
///
/// A side-change test rather than a ray cast, with the segment extended by `skin` at both
/// ends: a motion through the shared vertex of two segments of a polyline then counts as
/// crossing both instead of slipping between them through round-off.
fn segment_crossing(seg: &Segment, l0: Vec2, l1: Vec2, skin: f32) -> Option<(f32, Vec2)> {
    let e = seg.b - seg.a;
    let len2 = e.length_squared();
    if len2 <= 0.0 {
        return None;
    }
    let n = e.perp() / len2.sqrt();
    let (s0, s1) = ((l0 - seg.a).dot(n), (l1 - seg.a).dot(n));
    // Strictly from one side to the other (or onto the segment).
    if s0 == 0.0 || (s0 > 0.0) == (s1 > 0.0) && s1 != 0.0 {
        return None;
    }
    let t = (s0 / (s0 - s1)).clamp(0.0, 1.0);
    let c = l0 + (l1 - l0) * t;
    let u = (c - seg.a).dot(e) / len2;
    let margin = skin / len2.sqrt();
    if u < -margin || u > 1.0 + margin {
        return None;
    }
    Some((t, if s0 > 0.0 { n } else { -n }))
}
