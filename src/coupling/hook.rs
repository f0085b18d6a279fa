//! The substep hook ([`Hook`]) through which a step of the liquid meets the colliders, and
//! the state it needs ([`State`], one [`Entry`] per collider): in every substep, the
//! boundary samples of the solids near the particles (from the [`BoundaryTable`]), the
//! particle–piece pairs and their resolution, and the stickiness pass.

use std::collections::HashMap;

use glam::Vec2;
use parry2d::bounding_volume::BoundingVolume;
use parry2d::math::Pose;
use rapier2d::dynamics::RigidBodyHandle;
use rapier2d::geometry::{ColliderHandle, ColliderSet};

use super::motion::Motion;
use super::params::CouplingParams;
use super::pieces::{piece_shape, Piece, PieceKind};
use super::resolve::{resolve, Contact, Turning, PASSES};
use super::response::Response;
use super::stick::stick_to_pieces;

use crate::obstacles::{BoundaryView, Obstacles, SubstepView};
use crate::step::{BoundaryTable, MAX_DISPLACEMENT};

/// One collider taking part in this step.
#[derive(Debug, Clone)]
pub(super) struct Entry {
    pub(super) handle: ColliderHandle,
    /// The dynamic body that receives the impulses, if any.
    pub(super) body: Option<RigidBodyHandle>,
    /// How the collider moves over the frame.
    pub(super) motion: Motion,
    /// The body's world centre of mass (end of frame), for torques.
    pub(super) com: Vec2,
    pub(super) impulse: Vec2,
    pub(super) torque: f32,
    /// Its body's [`Response`] in `State::responses`, if the body answers within the frame.
    pub(super) response: Option<u32>,
    /// Particle–piece contacts, summed over the substeps.
    pub(super) contacts: usize,
}

/// The state the substep hook needs.
#[derive(Debug, Default)]
pub(super) struct State {
    pub(super) entries: Vec<Entry>,
    pub(super) pieces: Vec<Piece>,
    /// Per piece, its world pose at the start and at the end of the current substep.
    pub(super) poses: Vec<(Pose, Pose)>,
    /// Per piece, the sweeps its rotation needs in the current substep (1 unless it turns
    /// by more than [`SWEEP_TURN`]), and where its poses between sweeps start in
    /// `sweep_poses`.
    ///
    /// [`SWEEP_TURN`]: super::motion::SWEEP_TURN
    pub(super) sweeps: Vec<(u32, u32)>,
    /// The world poses of the pieces turning in several sweeps, at the inner sweep
    /// boundaries of the current substep (`sweeps − 1` per piece), computed once per
    /// substep rather than per particle and pass.
    pub(super) sweep_poses: Vec<Pose>,
    pub(super) pairs: Vec<(u32, u32)>,
    pub(super) table: BoundaryTable,
    /// Longest particle motion of this substep before the relaxation, when known.
    pub(super) travel: Option<f32>,
    /// Scratch of the stickiness pass.
    pub(super) pulls: Vec<(usize, Vec2)>,
    pub(super) params: CouplingParams,
    /// The liquid's interaction radius this step.
    pub(super) h: f32,
    pub(super) mass: f32,
    /// The dynamic bodies that answer the liquid within the frame, and which of them
    /// each body handle has.
    pub(super) responses: Vec<Response>,
    pub(super) response_of: HashMap<RigidBodyHandle, u32>,
    /// The frame being stepped. Unit: s.
    pub(super) frame_dt: f32,
    /// How far the responses can move any piece from its box this substep (see
    /// [`Response::slack`]).
    pub(super) slack: f32,
    pub(super) candidates: usize,
    pub(super) contacts: usize,
}

/// The substep hook: borrows the coupling state and the colliders for one fluid step.
pub(super) struct Hook<'a> {
    pub(super) state: &'a mut State,
    pub(super) colliders: &'a ColliderSet,
}

impl State {
    /// World poses of every piece at the start and end of substep `index` of `count`:
    /// rapier's motion, moved by its body's [`Response`] to the impulses so far; a piece
    /// that turns is cut into sweeps whose chords stray at most `tol` from the motion (see
    /// [`Motion::sweeps_within`](super::motion::Motion::sweeps_within)).
    fn substep_poses(&mut self, index: u32, count: u32, tol: f32) {
        let (t0, t1) = (
            index as f32 / count as f32,
            (index + 1) as f32 / count as f32,
        );
        self.advance_responses(self.frame_dt / count.max(1) as f32);
        self.poses.clear();
        self.sweeps.clear();
        self.sweep_poses.clear();
        for piece in &self.pieces {
            let e = &self.entries[piece.entry as usize];
            let m = &e.motion;
            let r = e.response.map(|k| &self.responses[k as usize]);
            let at = |t: f32, f: f32| match r {
                Some(r) => r.apply(m.at(t), m.pivot, f),
                None => m.at(t),
            };
            self.poses
                .push((at(t0, 0.0) * piece.local, at(t1, 1.0) * piece.local));
            let n = m.sweeps_within(t1 - t0, tol);
            self.sweeps.push((n, self.sweep_poses.len() as u32));
            for j in 1..n {
                let f = j as f32 / n as f32;
                self.sweep_poses
                    .push(at(t0 + (t1 - t0) * f, f) * piece.local);
            }
        }
    }

    /// Gives each responding body the impulses of its colliders so far and starts its
    /// substep of `dt` seconds (see [`Response::advance`]).
    fn advance_responses(&mut self, dt: f32) {
        if self.responses.is_empty() {
            self.slack = 0.0;
            return;
        }
        for r in &mut self.responses {
            r.impulse = Vec2::ZERO;
            r.torque = 0.0;
        }
        for e in &self.entries {
            if let Some(k) = e.response {
                let r = &mut self.responses[k as usize];
                r.impulse += e.impulse;
                r.torque += e.torque;
            }
        }
        let mut slack = 0.0f32;
        for r in &mut self.responses {
            r.advance(dt);
            slack = slack.max(r.slack());
        }
        self.slack = if slack.is_finite() { slack } else { 0.0 };
    }
}

/// The longest motion of any particle this substep.
fn max_travel(positions: &[Vec2], previous: &[Vec2]) -> f32 {
    positions
        .iter()
        .zip(previous)
        .map(|(x, p)| (*x - *p).length_squared())
        .fold(0.0f32, f32::max)
        .sqrt()
}

impl Obstacles for Hook<'_> {
    fn wants_boundary(&self) -> bool {
        self.state.params.boundary_density && !self.state.pieces.is_empty()
    }

    fn boundary(&mut self, view: BoundaryView<'_>) {
        let state = &mut *self.state;
        let h = view.params.interaction_radius;
        let spacing = view.params.rest_spacing();
        if !state.table.is_for(h, spacing) {
            state.table = BoundaryTable::new(h, spacing);
        }
        state.substep_poses(view.index, view.count, 0.5 * state.params.skin * h);
        let travel = max_travel(view.positions, view.previous);
        state.travel = Some(travel);
        // A piece's box is rapier's motion; its body's response may move it further.
        let near = h + state.slack;
        let reach = Vec2::splat(near + travel);
        let boundary = view.boundary;
        for (k, piece) in state.pieces.iter().enumerate() {
            let Some(shape) = piece_shape(piece, &state.entries, self.colliders) else {
                continue;
            };
            let (_, p1) = &state.poses[k];
            let b = piece.aabb;
            let (pos, table) = (view.positions, &state.table);
            view.grid
                .for_each_in_rect(b.mins - reach, b.maxs + reach, |i| {
                    let x = pos[i];
                    if x.x < b.mins.x - near
                        || x.x > b.maxs.x + near
                        || x.y < b.mins.y - near
                        || x.y > b.maxs.y + near
                    {
                        return;
                    }
                    let l = p1.inverse_transform_point(x);
                    let proj = shape.project_local_point(l, false);
                    let off = l - proj.point;
                    let inside = piece.solid && proj.is_inside;
                    let d = if inside { 0.0 } else { off.length() };
                    // The nearest surface wins; `d` is finite (NaN poses were skipped).
                    let nearer = boundary.get(i).is_none_or(|s| d < s.distance);
                    if d >= h || !nearer || d.is_nan() {
                        return;
                    }
                    let Some(n_local) = (if inside { -off } else { off }).try_normalize() else {
                        return;
                    };
                    let mut sample = table.sample(d);
                    sample.normal = p1.transform_vector(n_local);
                    sample.distance = d;
                    sample.tag = piece.entry;
                    boundary.set(i, sample);
                });
        }
    }

    fn collide(&mut self, view: SubstepView<'_>) {
        let state = &mut *self.state;
        if state.pieces.is_empty() {
            return;
        }
        let h = view.params.interaction_radius;
        let skin = state.params.skin * h;
        let impulse_per_dx = state.mass / view.dt;
        // The solids' share of the relaxation: the opposite momentum goes to their bodies.
        let travel = match (view.boundary, state.travel.take()) {
            (Some(boundary), Some(before)) => {
                for &(i, sample) in boundary.samples() {
                    let j = -impulse_per_dx * boundary.push(i as usize);
                    let contact = view.positions[i as usize] - sample.distance * sample.normal;
                    let e = &mut state.entries[sample.tag as usize];
                    e.impulse += j;
                    e.torque += (contact - e.com).perp_dot(j);
                }
                // The relaxation moves a particle by at most this much more.
                before + MAX_DISPLACEMENT * h
            }
            _ => {
                state.substep_poses(view.index, view.count, 0.5 * skin);
                max_travel(view.positions, view.previous)
            }
        };
        // Every particle whose motion this substep meets a piece's box, grown by the skin
        // and by the motion's length: resolving a contact moves a particle by at most about
        // that, possibly onto a neighbouring piece (the other side of a corner).
        let reach = Vec2::splat(2.0 * travel + skin);
        state.pairs.clear();
        for (k, piece) in state.pieces.iter().enumerate() {
            // Rapier's swept box, grown by how far the body's response may move the piece.
            let b = if state.slack > 0.0 {
                piece.aabb.loosened(state.slack)
            } else {
                piece.aabb
            };
            let pairs = &mut state.pairs;
            let (pos, prev) = (&*view.positions, view.previous);
            view.grid
                .for_each_in_rect(b.mins - reach, b.maxs + reach, |i| {
                    let grow = (pos[i] - prev[i]).length() + skin;
                    let (lo, hi) = (pos[i].min(prev[i]) - grow, pos[i].max(prev[i]) + grow);
                    if lo.x <= b.maxs.x && hi.x >= b.mins.x && lo.y <= b.maxs.y && hi.y >= b.mins.y
                    {
                        pairs.push((i as u32, k as u32));
                    }
                });
        }
        state.pairs.sort_unstable();
        state.candidates += state.pairs.len();

        let mu = state.params.friction;
        let mut start = 0;
        while start < state.pairs.len() {
            let i = state.pairs[start].0 as usize;
            let mut end = start + 1;
            while end < state.pairs.len() && state.pairs[end].0 as usize == i {
                end += 1;
            }
            let prev = view.previous[i];
            let mut x = view.positions[i];
            let group = &state.pairs[start..end];
            for pass in 0..=PASSES {
                let mut moved = None;
                for &(_, k) in group {
                    let piece = &state.pieces[k as usize];
                    let Some(shape) = piece_shape(piece, &state.entries, self.colliders) else {
                        continue;
                    };
                    let segment = match &piece.kind {
                        PieceKind::Segment(s) => Some(s),
                        _ => shape.as_segment(),
                    };
                    let c = Contact {
                        shape,
                        segment,
                        solid: piece.solid,
                        skin,
                        mu,
                    };
                    let (p0, p1) = &state.poses[k as usize];
                    let (sweeps, first) = state.sweeps[k as usize];
                    let hit = if sweeps <= 1 {
                        resolve(&c, p0, p1, prev, x)
                    } else {
                        let first = first as usize;
                        let turning = Turning {
                            inner: &state.sweep_poses[first..first + sweeps as usize - 1],
                        };
                        turning.resolve(&c, (p0, p1), prev, x)
                    };
                    let Some((mut new_x, mut contact)) = hit else {
                        continue;
                    };
                    if pass == PASSES {
                        // Still in contact after every pass: caught where shapes meet at an
                        // acute angle. Stop the particle where it started, carried along
                        // with this piece (it was clear there).
                        new_x = p1.transform_point(p0.inverse_transform_point(prev));
                        contact = new_x;
                    }
                    let j = -impulse_per_dx * (new_x - x);
                    let e = &mut state.entries[piece.entry as usize];
                    e.impulse += j;
                    e.torque += (contact - e.com).perp_dot(j);
                    e.contacts += 1;
                    x = new_x;
                    moved = Some(k);
                    state.contacts += 1;
                    if pass == PASSES {
                        break;
                    }
                }
                if moved.is_none() {
                    break;
                }
            }
            view.positions[i] = x;
            start = end;
        }
        if let Some(stick) = state.params.stickiness {
            let mut view = view;
            stick_to_pieces(state, self.colliders, &mut view, &stick);
        }
    }
}
