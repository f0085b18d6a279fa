//! Which colliders take part in a step: the box the liquid can reach this frame
//! ([`liquid_box`], widened by the bodies moving through it), the colliders rapier's broad
//! phase may hold out of place ([`fast_colliders`]), the filters and motions of the
//! candidates, and the entries and pieces built from those near the liquid.

use glam::Vec2;
use parry2d::bounding_volume::{Aabb, BoundingVolume};
use parry2d::math::Pose;
use rapier2d::dynamics::RigidBodySet;
use rapier2d::geometry::{Collider, ColliderHandle, ColliderSet};

use super::hook::Entry;
use super::motion::{radius_about, swept_aabb, Motion};
use super::pieces::{add_pieces, is_degenerate};
use super::rapier::RapierCoupling;
use super::report::{SkipReason, SkippedCollider};
use super::response::Response;

use crate::effects::EmitterShape;
use crate::step::MAX_DISPLACEMENT;
use crate::world::FluidWorld;

/// A collider that passed the filters, with its motion over the frame.
#[derive(Debug, Clone)]
pub(super) struct Candidate {
    pub(super) handle: ColliderHandle,
    pub(super) motion: Motion,
    /// Its world box over the frame.
    pub(super) swept: Aabb,
    /// The farthest point of its shape from the pivot.
    pub(super) radius: f32,
}

impl RapierCoupling {
    /// Filters `colliders` (sensors, groups, bad poses and shapes, reported) and, with
    /// `sweep`, records each one's motion over the frame and its swept box.
    pub(super) fn gather<'c>(
        &mut self,
        bodies: &RigidBodySet,
        colliders: impl Iterator<Item = (ColliderHandle, &'c Collider)>,
        sweep: bool,
        frame_dt: f32,
    ) {
        let groups = self.state.params.groups;
        let substeps = self.state.params.rapier_substeps;
        for (handle, collider) in colliders {
            if collider.is_sensor()
                || !collider.is_enabled()
                || !groups.test_and(collider.collision_groups())
            {
                continue;
            }
            if !collider.position().is_finite() {
                self.report.skipped.push(SkippedCollider {
                    handle,
                    reason: SkipReason::NonFinitePose,
                });
                continue;
            }
            let shape = collider.shape();
            if is_degenerate(shape) {
                self.report.skipped.push(SkippedCollider {
                    handle,
                    reason: SkipReason::DegenerateShape,
                });
                continue;
            }
            if !sweep {
                continue;
            }
            let last = self.last_pose.get(&handle).copied();
            let motion = Motion::of(collider, bodies, last, frame_dt, substeps);
            if !(motion.start.is_finite() && motion.turn.is_finite()) {
                // A body with a NaN or infinite velocity.
                self.report.skipped.push(SkippedCollider {
                    handle,
                    reason: SkipReason::NonFinitePose,
                });
                continue;
            }
            self.cands.push(Candidate {
                handle,
                swept: swept_aabb(shape, &Pose::IDENTITY, &motion),
                // Only moving colliders widen the liquid's reach (see `reach`).
                radius: if motion.still() {
                    0.0
                } else {
                    radius_about(shape, &Pose::IDENTITY, motion.pivot)
                },
                motion,
            });
        }
    }

    /// The box the liquid can reach this frame: its own box, and where the bodies moving
    /// through it can push it (their swept boxes, within twice their travel of the liquid),
    /// grown as the liquid's own box is (`spread`: gravity, the relaxation and `h`, see
    /// [`liquid_box`]) and by the skin, since a pushed particle moves on from there.
    pub(super) fn reach(&self, fluid_box: &Aabb, spread: f32) -> Aabb {
        let margin = spread + self.state.params.skin * self.state.h;
        let mut reach = *fluid_box;
        for c in &self.cands {
            if c.motion.still() || !c.swept.intersects(fluid_box) {
                continue;
            }
            let travel = c.motion.travel(c.radius);
            if !travel.is_finite() {
                continue;
            }
            let near = fluid_box.loosened(2.0 * travel);
            let pushed = Aabb::new(c.swept.mins.max(near.mins), c.swept.maxs.min(near.maxs));
            if pushed.mins.x <= pushed.maxs.x && pushed.mins.y <= pushed.maxs.y {
                reach.merge(&pushed.loosened(margin));
            }
        }
        reach
    }

    /// Builds this step's entries and pieces from the gathered colliders whose swept box
    /// meets `reach`, and remembers their poses for the next step.
    pub(super) fn select(&mut self, colliders: &ColliderSet, bodies: &RigidBodySet, reach: &Aabb) {
        let state = &mut self.state;
        for c in &self.cands {
            if !c.swept.intersects(reach) {
                continue;
            }
            let Some(collider) = colliders.get(c.handle) else {
                continue;
            };
            self.seen.push((c.handle, c.motion.end));
            let body = collider
                .parent()
                .and_then(|b| bodies.get(b).map(|rb| (b, rb)))
                .filter(|(_, rb)| rb.is_dynamic() && rb.is_enabled());
            let entry = state.entries.len() as u32;
            let before = state.pieces.len();
            add_pieces(&mut state.pieces, entry, collider.shape(), &c.motion, reach);
            if state.pieces.len() == before {
                continue;
            }
            let com = body.map_or(c.motion.end.translation, |(_, rb)| rb.center_of_mass());
            let response = match body {
                Some((b, rb)) if state.params.two_way && state.params.respond_in_frame => {
                    let next = state.responses.len() as u32;
                    let k = *state.response_of.entry(b).or_insert(next);
                    if k == next {
                        state.responses.push(Response::new(b, rb));
                    }
                    let r = &mut state.responses[k as usize];
                    for p in &state.pieces[before..] {
                        let far = (p.aabb.center() - com).abs() + p.aabb.half_extents();
                        r.radius = r.radius.max(far.length());
                    }
                    Some(k)
                }
                _ => None,
            };
            state.entries.push(Entry {
                handle: c.handle,
                body: body.map(|(b, _)| b),
                motion: c.motion,
                com,
                impulse: Vec2::ZERO,
                torque: 0.0,
                response,
                contacts: 0,
            });
        }
        self.report.colliders = state.entries.len();
        self.report.pieces = state.pieces.len();
    }
}

/// The box the liquid can reach this frame: its particles' bounds, grown by the fastest
/// particle's travel, gravity, the relaxation and one radius; and, for every emitter that
/// spawns this frame, the path of its new particles (their spots, moved by the emitter's
/// velocity over the frame, grown the same way), so a jet or a first emission into an
/// empty world meets the colliders in its way. `None` without particles or emission. With
/// the box, the margin it was grown by besides the particles' own travel (gravity, the
/// relaxation, one radius).
pub(super) fn liquid_box(fluid: &FluidWorld, frame_dt: f32) -> Option<(Aabb, f32)> {
    let p = fluid.particles();
    let params = fluid.params();
    let t = frame_dt.abs().min(1.0);
    let v2 = p
        .velocities()
        .iter()
        .map(|v| v.length_squared())
        .fold(0.0f32, f32::max);
    // Emitters spawn this frame (before the substeps, with their velocity).
    let spacing = params.rest_spacing();
    let mut paths: Option<Aabb> = None;
    let mut jet = 0.0f32;
    for e in fluid.emitters() {
        if !e.enabled || e.rate.is_nan() || e.rate <= 0.0 || e.validate().is_err() {
            continue;
        }
        let count = (e.carry + e.rate * frame_dt).max(0.0).floor();
        if count < 1.0 {
            continue;
        }
        let (a, b) = match e.shape {
            // A burst lines up behind the point, against the velocity.
            EmitterShape::Point(p) => {
                let dir = e.velocity.try_normalize().unwrap_or(Vec2::NEG_Y);
                (p, p - dir * (spacing * (count - 1.0)))
            }
            EmitterShape::Segment(a, b) => (a, b),
        };
        let spots = Aabb::new(a.min(b), a.max(b));
        let moved = e.velocity * t;
        let path = spots.merged(&Aabb::new(spots.mins + moved, spots.maxs + moved));
        paths = Some(paths.map_or(path, |q| q.merged(&path)));
        jet = jet.max(e.velocity.length());
    }
    let speed = v2.sqrt().max(jet);
    // How far a particle can get this frame besides its own velocity: gravity, and the
    // relaxation's largest displacement in every substep.
    let substeps = fluid
        .substeps_for(frame_dt)
        .max(params.substeps_for(frame_dt, speed)) as f32;
    let relax = MAX_DISPLACEMENT * params.interaction_radius * substeps;
    let spread = 0.5 * params.gravity.length() * t * t + relax + params.interaction_radius;
    let liquid = (!p.is_empty()).then(|| {
        let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for &x in p.positions() {
            lo = lo.min(x);
            hi = hi.max(x);
        }
        Aabb::new(lo, hi).loosened(v2.sqrt() * t + spread)
    });
    let b = match (liquid, paths.map(|q| q.loosened(spread))) {
        (Some(l), Some(q)) => l.merged(&q),
        (l, q) => l.or(q)?,
    };
    (b.mins.is_finite() && b.maxs.is_finite()).then_some((b, spread))
}

/// Adds to `out` the colliders of the bodies whose motion over a frame of `dt` may take
/// them farther than `margin` from where rapier's BVH holds them: `|v|·dt + r·min(|ω|·dt,
/// 2)` for a collider reaching `r` from its body's centre of mass.
pub(super) fn fast_colliders(
    bodies: &RigidBodySet,
    colliders: &ColliderSet,
    dt: f32,
    margin: f32,
    out: &mut Vec<ColliderHandle>,
) {
    for (_, rb) in bodies.iter() {
        if rb.is_fixed() || !rb.is_enabled() {
            continue;
        }
        let shift = rb.linvel().length() * dt;
        let turn = (rb.angvel() * dt).abs().min(2.0);
        if shift == 0.0 && turn == 0.0 {
            continue;
        }
        let com = rb.center_of_mass();
        for &h in rb.colliders() {
            // NaN compares false: a body with a NaN velocity is visited (and skipped).
            let near = shift <= margin
                && (turn == 0.0
                    || colliders.get(h).is_some_and(|c| {
                        let b = c.compute_aabb();
                        let far = (b.mins - com).abs().max((b.maxs - com).abs());
                        shift + far.length() * turn <= margin
                    }));
            if !near {
                out.push(h);
            }
        }
    }
}
