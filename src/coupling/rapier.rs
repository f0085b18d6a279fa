//! rapier2d colliders as the liquid's collision geometry, with the particles' impulses
//! returned to dynamic bodies (Clavet et al. 2005, §6, Algorithm 6).

use std::collections::HashMap;
use std::f32::consts::{PI, TAU};

use glam::Vec2;
use parry2d::bounding_volume::{Aabb, BoundingVolume};
use parry2d::math::{Pose, Rotation};
use parry2d::query::{DefaultQueryDispatcher, Ray};
use parry2d::shape::{Segment, Shape, TypedShape};
use rapier2d::dynamics::{RigidBodyHandle, RigidBodySet};
use rapier2d::geometry::{BroadPhaseBvh, Collider, ColliderHandle, ColliderSet, InteractionGroups};
use rapier2d::pipeline::QueryFilter;

use super::events::{self, ColliderContact, SensorReport, Sensors};

use crate::effects::{EmitterShape, Stickiness};
use crate::error::{check_range, Error};
use crate::obstacles::{BoundaryView, Obstacles, SubstepView};
use crate::step::{BoundaryTable, MAX_DISPLACEMENT};
use crate::world::FluidWorld;

/// Passes over the shapes a particle touches. Extraction from one shape can push a particle
/// into another where shapes meet (a corner of segments, a body against a floor); repeated
/// passes converge to the corner, as the container's alternating projections do.
const PASSES: usize = 4;

/// Largest rotation of one sweep of a turning collider, in radians (22.5°). Over a sweep the
/// particle's motion relative to the collider is taken as a straight line (the chord of its
/// arc about the turning point), and the collider's box as the boxes at the sweep's ends; a
/// frame or substep that turns a collider farther is cut into sweeps of at most this angle,
/// so a blade turned 170° in a frame, or several turns, sweeps along its arc. The chord
/// strays from the arc by at most `r·δ²/8 ≈ 0.019·r` at radius `r`.
const SWEEP_TURN: f32 = PI / 8.0;

/// Most sweeps per substep and piece: beyond `MAX_SWEEPS·SWEEP_TURN` (16 turns) per
/// substep, the sweeps grow longer than [`SWEEP_TURN`] instead of more numerous.
///
/// A frame's turn is within `π` of rapier's `n·atan(ω·dt/n)` (see [`unwrap_turn`]), below
/// `n·π/2 + π` for `n` substeps of rapier ([`CouplingParams::rapier_substeps`] plus the
/// body's `additional_solver_iterations`), so a frame needs at most `4·n + 8` sweeps
/// (24 with rapier's defaults, `n = 4`), and a substep that is a fraction `s` of the frame
/// at most `⌈(4·n + 8)·s⌉`; this cap only binds beyond `n = 62`.
const MAX_SWEEPS: u32 = 256;

/// Largest [`CouplingParams::rapier_substeps`].
const MAX_RAPIER_SUBSTEPS: u32 = 1024;

/// Settings of a [`RapierCoupling`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingParams {
    /// Mass per unit area of the liquid, in the units of rapier's collider density (kg/m²
    /// in 2D). A particle's mass is this times the squared
    /// [`rest_spacing`](crate::FluidParams::rest_spacing). A body floats when its density
    /// is below this. Default: `1000` (water, SI units); with pixel units use kg/px².
    pub liquid_density: f32,
    /// Friction `μ` between liquid and bodies in `[0, 1]`, the `μ` of Clavet's impulse
    /// `I = vₙ − μ·vₜ`: `0` slides freely, `1` stops tangential motion relative to the body.
    /// Default: `0.1`.
    pub friction: f32,
    /// How far outside a surface particles are placed, as a fraction of the interaction
    /// radius `h`. It keeps each particle's next motion segment starting clearly on one side
    /// of thin shapes (segments, polylines, heightfields), so the sweep test always sees a
    /// crossing. Range `(0, 0.5]`. Default: `0.02`.
    pub skin: f32,
    /// Which colliders the liquid sees: a collider takes part when
    /// `groups.test_and(collider.collision_groups())`. Sensors never do. Default: all.
    pub groups: InteractionGroups,
    /// Whether the particles' impulses are applied to dynamic bodies (`false`: bodies move
    /// the liquid but feel nothing). Default: `true`.
    pub two_way: bool,
    /// Whether solids count in the density of the particles near them (boundary density,
    /// see [`BoundarySample`](crate::step::BoundarySample)). Without it a particle at a surface sees half a
    /// neighbourhood and presses on the body with too little pressure, so buoyancy is off
    /// by up to a third and depends on the time step; it costs one point projection per
    /// particle within `h` of a body per substep. Needs
    /// [`Relaxation::Jacobi`](crate::Relaxation::Jacobi) (the default). Default: `true`.
    pub boundary_density: bool,
    /// Stickiness of the liquid to bodies (Clavet et al. 2005, §6): particles within reach
    /// of a surface are pulled toward it, and the body feels the opposite impulse. `None`
    /// (the default): no pass.
    pub stickiness: Option<Stickiness>,
    /// How many substeps rapier integrates a body's rotation in: set it to your
    /// `IntegrationParameters::num_solver_iterations`. rapier turns a body by
    /// `atan(ω·dt/n)` in each of its `n` substeps (linearised), so by `n·atan(ω·dt/n)` in a
    /// frame, less than `ω·dt`; the coupling estimates a body's turn over the frame so, and
    /// takes, of the rotations that lead from the body's last pose to its pose now (the
    /// shortest plus whole turns), the one nearest that estimate. A body's own
    /// `additional_solver_iterations` are added to it. A wrong value misjudges the whole
    /// turns of a body spinning faster than about `n·π/2` per frame (a fast-rotation body);
    /// slower bodies, and kinematic bodies given their next pose, are unaffected. Range
    /// `1..=1024`. Default: `4` (rapier's default).
    pub rapier_substeps: u32,
}

impl Default for CouplingParams {
    fn default() -> Self {
        Self {
            liquid_density: 1000.0,
            friction: 0.1,
            skin: 0.02,
            groups: InteractionGroups::all(),
            two_way: true,
            boundary_density: true,
            stickiness: None,
            rapier_substeps: 4,
        }
    }
}

impl CouplingParams {
    /// Checks every field against its documented range.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        check_range(
            "liquid_density",
            self.liquid_density,
            0.0,
            false,
            1e12,
            "a liquid mass per unit area > 0 (1000 for water in kg/m²)",
        )?;
        check_range(
            "friction",
            self.friction,
            0.0,
            true,
            1.0,
            "a friction coefficient in [0, 1]",
        )?;
        check_range(
            "skin",
            self.skin,
            0.0,
            false,
            0.5,
            "a fraction of the interaction radius in (0, 0.5]",
        )?;
        if let Some(s) = &self.stickiness {
            s.validate()?;
        }
        if !(1..=MAX_RAPIER_SUBSTEPS).contains(&self.rapier_substeps) {
            return Err(Error::InvalidParameter {
                name: "rapier_substeps",
                value: self.rapier_substeps as f64,
                expected: "rapier's num_solver_iterations, in 1..=1024 (default 4)",
            });
        }
        Ok(())
    }
}

/// Why a collider was left out of a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SkipReason {
    /// Its pose has a NaN or infinite component.
    NonFinitePose,
    /// Its shape is degenerate (zero or NaN radius or extents, a non-finite bounding box).
    DegenerateShape,
}

/// A collider left out of a step, and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SkippedCollider {
    /// The collider.
    pub handle: ColliderHandle,
    /// Why.
    pub reason: SkipReason,
}

/// What the last [`RapierCoupling::step`] did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CouplingReport {
    /// Colliders near the liquid: those whose box swept over the frame meets the box the
    /// liquid can reach this frame (its particles', its emitters' jets this frame, and where
    /// the bodies moving through it can push it), and that have a piece there.
    pub colliders: usize,
    /// Collision pieces built from them (a polyline or heightfield gives one per segment
    /// near the liquid, a compound one per part).
    pub pieces: usize,
    /// Particle–piece pairs tested, summed over substeps.
    pub candidates: usize,
    /// Particle–piece pairs that moved a particle, summed over substeps.
    pub contacts: usize,
    /// Colliders left out (NaN pose or velocity, degenerate shape), in the order of the
    /// collider set (by handle); they are skipped, never a panic.
    pub skipped: Vec<SkippedCollider>,
    /// Total impulse given to dynamic bodies this step. Unit: kg·m/s.
    pub impulse: Vec2,
    /// Every collider the liquid touched this step, in the order the colliders were
    /// visited, with its contacts and impulse (bounded by the colliders near the liquid).
    pub touched: Vec<ColliderContact>,
    /// Colliders touched this step that were not touched the step before.
    pub contact_began: Vec<ColliderHandle>,
    /// Colliders touched the step before that were not touched this step.
    pub contact_ended: Vec<ColliderHandle>,
}

/// A collider that passed the filters, with its motion over the frame.
#[derive(Debug, Clone)]
struct Candidate {
    handle: ColliderHandle,
    motion: Motion,
    /// Its world box over the frame.
    swept: Aabb,
    /// The farthest point of its shape from the pivot.
    radius: f32,
}

/// One collider taking part in this step.
#[derive(Debug, Clone)]
struct Entry {
    handle: ColliderHandle,
    /// The dynamic body that receives the impulses, if any.
    body: Option<RigidBodyHandle>,
    /// How the collider moves over the frame.
    motion: Motion,
    /// The body's world centre of mass (end of frame), for torques.
    com: Vec2,
    impulse: Vec2,
    torque: f32,
    /// Particle–piece contacts, summed over the substeps.
    contacts: usize,
}

#[derive(Debug, Clone, Copy)]
enum PieceKind {
    /// The collider's own shape.
    Whole,
    /// Part `k` of a compound.
    Part(u32),
    /// One segment of a polyline or heightfield.
    Segment(Segment),
}

/// How a collider moves over a frame: from `start` to `end`, with the point `pivot` (its
/// body's centre of mass) on a straight line while the collider turns by `turn` about it, as
/// rapier integrates a body (Clavet et al. 2005 interpolate each body between its poses of
/// the frame; a fast-turning body needs the rotation, not the shortest path between poses).
#[derive(Debug, Clone, Copy)]
struct Motion {
    start: Pose,
    end: Pose,
    /// The turning point in the collider's frame (the origin without a moving body).
    pivot: Vec2,
    /// The rotation over the frame in radians: the shortest one from `start` to `end`, plus
    /// the whole turns nearest rapier's turn `n·atan(ω·dt/n)` (see [`unwrap_turn`]).
    turn: f32,
    /// Whether this is the plain interpolation (pivot at the origin, shortest rotation):
    /// then [`Pose::lerp`], as before the rotation-following sweep.
    plain: bool,
}

impl Motion {
    /// The motion of `collider` over a frame of `dt` seconds that ends at its pose now and
    /// starts at `last` (its pose at the last step), or where its body's velocity says it
    /// was (a collider not near the liquid at the last step).
    fn of(
        collider: &Collider,
        bodies: &RigidBodySet,
        last: Option<Pose>,
        dt: f32,
        substeps: u32,
    ) -> Self {
        let end = *collider.position();
        let moving = collider
            .parent()
            .and_then(|b| bodies.get(b))
            .filter(|rb| !rb.is_fixed());
        let Some(rb) = moving else {
            let start = last.unwrap_or(end);
            let turn = start.rotation.angle_between(&end.rotation);
            return Self::new(start, end, Vec2::ZERO, turn);
        };
        let com = rb.center_of_mass();
        let pivot = end.inverse_transform_point(com);
        let n = substeps
            .saturating_add(rb.additional_solver_iterations().min(u32::MAX as usize) as u32);
        let w = rapier_turn(rb.angvel() * dt, n);
        let start = last.unwrap_or_else(|| {
            // Back along rapier's integration: the centre of mass by `v·dt`, the rotation
            // by rapier's turn over the frame, `n·atan(ω·dt/n)`, about it.
            let rotation = end.rotation * Rotation::new(-w);
            let c0 = com - rb.linvel() * dt;
            Pose::from_parts(c0 - rotation.transform_vector(pivot), rotation)
        });
        let short = start.rotation.angle_between(&end.rotation);
        Self::new(start, end, pivot, unwrap_turn(short, w))
    }

    fn new(start: Pose, end: Pose, pivot: Vec2, turn: f32) -> Self {
        let pivot = if pivot.is_finite() { pivot } else { Vec2::ZERO };
        let plain = pivot == Vec2::ZERO && turn == start.rotation.angle_between(&end.rotation);
        Self {
            start,
            end,
            pivot,
            turn,
            plain,
        }
    }

    /// The pose at fraction `t` of the frame (`end` exactly at `t = 1`).
    fn at(&self, t: f32) -> Pose {
        if t == 1.0 {
            return self.end;
        }
        if self.plain {
            return self.start.lerp(&self.end, t);
        }
        let rotation = self.start.rotation * Rotation::new(self.turn * t);
        let c = self
            .start
            .transform_point(self.pivot)
            .lerp(self.end.transform_point(self.pivot), t);
        Pose::from_parts(c - rotation.transform_vector(self.pivot), rotation)
    }

    /// Whether the collider stays put.
    fn still(&self) -> bool {
        self.start == self.end && self.turn == 0.0
    }

    /// How many sweeps of at most [`SWEEP_TURN`] a fraction `span` of the frame needs.
    fn sweeps(&self, span: f32) -> u32 {
        let n = (self.turn.abs() * span / SWEEP_TURN).ceil();
        if n > 1.0 {
            (n as u32).min(MAX_SWEEPS)
        } else {
            1
        }
    }

    /// A bound on how far any point within `radius` of the pivot moves over the frame.
    fn travel(&self, radius: f32) -> f32 {
        let c = self.end.transform_point(self.pivot) - self.start.transform_point(self.pivot);
        if self.turn == 0.0 {
            c.length()
        } else {
            // A point at distance r turned by θ moves 2·r·sin(θ/2) ≤ r·min(θ, 2).
            c.length() + radius * self.turn.abs().min(2.0)
        }
    }
}

/// rapier's turn of a body over a frame of `n` substeps for `w = ω·dt`: each substep
/// turns it by `atan(ω·dt/n)` (its rotation is integrated linearised, then normalised), so
/// the frame by `n·atan(w/n)`, less than `n·π/2` whatever `ω`. `0` for `w = 0`, NaN for a
/// NaN `w`.
fn rapier_turn(w: f32, n: u32) -> f32 {
    let n = n.max(1) as f32;
    n * (w / n).atan()
}

/// The rotation of a body over a frame, from the shortest rotation `short` between its two
/// poses (in `[−π, π]`) and rapier's estimated turn `estimate` ([`rapier_turn`]): of the
/// rotations `short + 2πk` that lead from one pose to the other, the one nearest
/// `estimate` (a tie, `estimate − short` an odd multiple of `π`, rounds away from `short`). A kinematic body given its next pose has
/// `|estimate| ≤ |short| ≤ π` and keeps `short`. NaN for a non-finite `estimate` (the
/// collider is then skipped as [`SkipReason::NonFinitePose`]).
fn unwrap_turn(short: f32, estimate: f32) -> f32 {
    if !estimate.is_finite() {
        return f32::NAN;
    }
    let k = ((estimate - short) / TAU).round();
    if k == 0.0 {
        short
    } else {
        short + TAU * k
    }
}

/// The farthest point of `part` (at pose `local` in its collider's frame) from `pivot`.
fn radius_about(part: &dyn Shape, local: &Pose, pivot: Vec2) -> f32 {
    let b = part.compute_aabb(local);
    let far = (b.mins - pivot).abs().max((b.maxs - pivot).abs());
    far.length()
}

/// The world box `part` (at pose `local` in its collider's frame) covers over the frame:
/// the boxes at poses at most [`SWEEP_TURN`] apart, grown by how far the arc between two
/// of them strays from their chord (`r·δ²/8` for a turn `δ` at radius `r`: a curve of
/// curvature `δ²·r` in the sweep's time strays at most an eighth of that from its chord).
/// A translation alone sweeps exactly the box of its two ends.
fn swept_aabb(part: &dyn Shape, local: &Pose, motion: &Motion) -> Aabb {
    let end = part.compute_aabb(&(motion.end * *local));
    let mut b = if motion.start == motion.end {
        end
    } else {
        part.compute_aabb(&(motion.start * *local)).merged(&end)
    };
    let turn = motion.turn.abs();
    if turn == 0.0 || !(b.mins.is_finite() && b.maxs.is_finite()) {
        return b;
    }
    let r = radius_about(part, local, motion.pivot);
    if !r.is_finite() {
        return b;
    }
    if turn >= TAU {
        // At least a whole turn: the disc of radius `r` about every point of the pivot's
        // path.
        let c0 = motion.start.transform_point(motion.pivot);
        let c1 = motion.end.transform_point(motion.pivot);
        return b.merged(&Aabb::new(c0.min(c1), c0.max(c1)).loosened(r));
    }
    let n = motion.sweeps(1.0);
    for k in 1..n {
        b.merge(&part.compute_aabb(&(motion.at(k as f32 / n as f32) * *local)));
    }
    let delta = turn / n as f32;
    b.loosened(r * delta * delta / 8.0)
}

/// A convex-or-simple part of a collider, with its pose in the collider's frame and its
/// world bounding box swept over the frame.
#[derive(Debug, Clone)]
struct Piece {
    entry: u32,
    kind: PieceKind,
    local: Pose,
    /// Whether the shape has an inside (a ball, a box) or is a curve (a segment).
    solid: bool,
    aabb: Aabb,
}

/// The state the substep hook needs.
#[derive(Debug, Default)]
struct State {
    entries: Vec<Entry>,
    pieces: Vec<Piece>,
    /// Per piece, its world pose at the start and at the end of the current substep.
    poses: Vec<(Pose, Pose)>,
    /// Per piece, the sweeps its rotation needs in the current substep (1 unless it turns
    /// by more than [`SWEEP_TURN`]), and where its poses between sweeps start in
    /// `sweep_poses`.
    sweeps: Vec<(u32, u32)>,
    /// The world poses of the pieces turning in several sweeps, at the inner sweep
    /// boundaries of the current substep (`sweeps − 1` per piece), computed once per
    /// substep rather than per particle and pass.
    sweep_poses: Vec<Pose>,
    pairs: Vec<(u32, u32)>,
    table: BoundaryTable,
    /// Longest particle motion of this substep before the relaxation, when known.
    travel: Option<f32>,
    /// Scratch of the stickiness pass.
    pulls: Vec<(usize, Vec2)>,
    params: CouplingParams,
    /// The liquid's interaction radius this step.
    h: f32,
    mass: f32,
    candidates: usize,
    contacts: usize,
}

/// Makes every rapier collider — ball, cuboid, capsule, convex polygon, triangle, segment,
/// polyline, heightfield, compound, half-space — collision geometry for a [`FluidWorld`],
/// and applies the particles' impulses to dynamic bodies (two-way coupling).
///
/// # Order of calls per frame (Clavet et al. 2005, Algorithm 6)
/// 1. advance the bodies: rapier's own step, unchanged;
/// 2. step the liquid against the bodies' new poses with [`step`](Self::step): in every
///    substep, particles that hit a collider get the zero-restitution friction impulse and
///    are extracted; the impulses are summed per body and applied to the dynamic ones at the
///    end, so rapier's next step feels them.
///
/// ```
/// use rapier2d::prelude::*;
/// use sph2d::coupling::{CouplingParams, RapierCoupling};
/// use sph2d::glam::Vec2;
/// use sph2d::{Container, FluidParams, FluidWorld};
///
/// let params = FluidParams::default();
/// let s = params.rest_spacing();
/// let mut fluid = FluidWorld::new(params, Container::aabb(Vec2::ZERO, Vec2::new(2.0, 2.0))?)?;
/// fluid.particles_mut().spawn_block(Vec2::ZERO, Vec2::new(2.0, 0.4), s)?;
///
/// let mut physics = PhysicsWorld::new(); // gravity −9.81 m/s², as the liquid's
/// let dt = physics.integration_parameters.dt;
/// let crate_box = physics.insert_body(RigidBodyBuilder::dynamic().translation(Vec2::new(1.0, 0.8)));
/// physics.insert_collider(ColliderBuilder::cuboid(0.1, 0.1).density(500.0), Some(crate_box));
///
/// let mut coupling = RapierCoupling::new(CouplingParams::default())?;
/// for _frame in 0..60 {
///     physics.step(); // 1. bodies
///     coupling.step(&mut fluid, dt, &mut physics.bodies, &physics.colliders)?; // 2. liquid
/// }
/// assert!(physics.bodies[crate_box].translation().y > 0.3, "a wooden box floats");
/// # Ok::<(), sph2d::Error>(())
/// ```
/// Use the same gravity in rapier and in [`FluidParams`](crate::FluidParams).
///
/// # Method
/// A collider moves from its pose at the previous call to its pose now, as rapier moves a
/// body: its body's centre of mass on a straight line while it turns about it, by the
/// rotation between the two poses plus the whole turns nearest rapier's own turn over the
/// frame, `n·atan(ω·dt/n)` for `n` =
/// [`rapier_substeps`](CouplingParams::rapier_substeps). A collider that was not near the liquid at the previous call (new, or arriving)
/// starts where its body's velocity says it was, turned back by that same estimate (a
/// collider without a moving body: where it is; a teleported one that was near the
/// liquid: swept from its old pose unless [`reset_poses`](RapierCoupling::reset_poses)
/// is called). Each substep sees it interpolated along that motion; a substep that turns it by
/// more than 22.5° is cut into sweeps of at most that angle, and its bounding box covers the
/// whole arc, so a blade turned 170° in a frame pushes what it passes over instead of
/// jumping over it. Every particle near a piece of it is tested with its
/// motion *relative to the piece* over the substep (a ray from the start to the end of the
/// motion, in the piece's frame), so a fast particle cannot cross a thin shape and a fast
/// body cannot pass through particles between substeps. On a crossing the particle is put
/// at the contact point, `skin·h` outside, with its remaining tangential motion kept and
/// `μ` times its tangential relative motion removed: Clavet's impulse `I = vₙ − μ·vₜ` with
/// zero restitution. A particle found inside a solid shape is extracted to the nearest
/// point of its surface (parry point projection). The position change `Δx` is the
/// particle's momentum change `m·Δx/Δt`; its opposite goes to the body at the contact
/// point, so momentum is conserved and buoyancy comes out of the liquid's own pressure.
///
/// # Cost
/// Colliders whose swept bounding box misses the box the liquid can reach this frame (its
/// particles', its emitters' jets and where the bodies moving through it can push it) are
/// skipped after one box test each (or not visited at all with
/// [`step_with_broad_phase`](Self::step_with_broad_phase), which asks rapier's BVH). For
/// the rest, only particles in the spatial-hash cells under each piece's box are tested:
/// no loop over all particles × all colliders. Only a collider turning more than 22.5° in
/// a substep (or a frame, for its box) costs more: its poses at the sweeps' ends are
/// computed once per piece and substep, and each particle–piece pair costs one ray cast
/// per sweep and pass (at most `PASSES + 1 = 5` passes). A frame has at most `4·n + 8`
/// sweeps for a body that rapier integrates in `n` substeps
/// ([`rapier_substeps`](CouplingParams::rapier_substeps); 24 with rapier's defaults, i.e.
/// at most 6 a substep over 4 liquid substeps), and never more than 256 in a substep, so a
/// substep costs at most `pairs × 5 × sweeps` ray casts.
///
/// # Limits
/// Curves (segments, polylines, heightfields) have no inside: a particle spawned on the
/// wrong side of one stays there. Liquid does not push static or kinematic bodies.
#[derive(Debug, Default)]
pub struct RapierCoupling {
    state: State,
    /// The poses at the last step of the colliders that were near the liquid then.
    last_pose: HashMap<ColliderHandle, Pose>,
    seen: Vec<(ColliderHandle, Pose)>,
    /// This step's colliders that passed the filters, with their motions.
    cands: Vec<Candidate>,
    candidates_buf: Vec<ColliderHandle>,
    report: CouplingReport,
    /// The colliders touched in the last step, for the contact events.
    touching: Vec<ColliderHandle>,
    sensors: Sensors,
}

impl RapierCoupling {
    /// A coupling with the given settings.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] from [`CouplingParams::validate`].
    pub fn new(params: CouplingParams) -> Result<Self, Error> {
        params.validate()?;
        Ok(Self {
            state: State {
                params,
                ..State::default()
            },
            ..Self::default()
        })
    }

    /// The settings.
    pub fn params(&self) -> &CouplingParams {
        &self.state.params
    }

    /// Replaces the settings.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`]; the old settings stay in force then.
    pub fn set_params(&mut self, params: CouplingParams) -> Result<(), Error> {
        params.validate()?;
        self.state.params = params;
        Ok(())
    }

    /// What the last step did.
    pub fn report(&self) -> &CouplingReport {
        &self.report
    }

    /// Forgets every collider's previous pose, so the next step does not sweep colliders
    /// from where they were (call it after teleporting bodies or moving colliders that have
    /// none; a collider not near the liquid at the last step is not swept from there
    /// anyway).
    pub fn reset_poses(&mut self) {
        self.last_pose.clear();
    }

    /// Steps `fluid` by `frame_dt` against every collider in `colliders`, then applies the
    /// particles' impulses to the dynamic bodies in `bodies`. Call it after rapier's
    /// `PhysicsPipeline::step` (see the type's docs).
    ///
    /// # Errors
    /// As [`FluidWorld::step`]; then no impulse is applied and the liquid is unchanged.
    ///
    /// Momentum is exchanged exactly unless
    /// [`FluidParams::max_speed`](crate::FluidParams::max_speed) clamps a particle after a
    /// contact (the clamped part is lost, not given back to the body).
    pub fn step(
        &mut self,
        fluid: &mut FluidWorld,
        frame_dt: f32,
        bodies: &mut RigidBodySet,
        colliders: &ColliderSet,
    ) -> Result<&CouplingReport, Error> {
        let fluid_box = liquid_box(fluid, frame_dt);
        self.begin(fluid);
        self.gather(bodies, colliders.iter(), fluid_box.is_some(), frame_dt);
        if let Some((b, spread)) = fluid_box {
            let reach = self.reach(&b, spread);
            self.select(colliders, bodies, &reach);
        }
        self.run(fluid, frame_dt, bodies, colliders)
    }

    /// [`step`](Self::step), asking rapier's broad phase (its BVH, as updated by the last
    /// `PhysicsPipeline::step`) for the colliders near the liquid instead of visiting all.
    /// Worth it with many colliders far from the liquid. The particles' positions and
    /// velocities, the impulses applied to the bodies and the [`CouplingReport`] (compared
    /// with `==`; `skipped` in the collider set's order on both paths) are bitwise those of
    /// [`step`](Self::step), with one exception: without particles or emission this frame,
    /// `step` still reports the skipped colliders of the whole set, this one none. The BVH
    /// is asked for the liquid's box grown by `h`, and the colliders of bodies that move
    /// farther than `h/2` in the frame (by `|v|·dt + r·min(|ω|·dt, 2)` for a collider
    /// reaching `r` from its body's centre of mass), and those near the liquid at the last
    /// step, are added to its answer; then, when the bodies moving through the liquid
    /// widen the box it can reach (see [`CouplingReport::colliders`]), the BVH is asked a
    /// second time for that box grown by `h`. So every collider whose swept box meets the
    /// reach box is visited (a body crossing the liquid in one frame, one leaving it fast,
    /// a fixed wall in the way of a pushed particle). It costs one velocity test per moving
    /// body, and one box per collider of a turning one.
    ///
    /// # Errors
    /// As [`step`](Self::step).
    pub fn step_with_broad_phase(
        &mut self,
        fluid: &mut FluidWorld,
        frame_dt: f32,
        bodies: &mut RigidBodySet,
        colliders: &ColliderSet,
        broad_phase: &BroadPhaseBvh,
    ) -> Result<&CouplingReport, Error> {
        let fluid_box = liquid_box(fluid, frame_dt);
        self.begin(fluid);
        if let Some((b, spread)) = fluid_box {
            // The BVH holds each collider's box at one pose of the frame; a collider whose
            // motion stays within `margin / 2` of it is found by the grown box, the others
            // are added by velocity, and those with a remembered pose by name.
            let margin = fluid.params().interaction_radius;
            let mut handles = std::mem::take(&mut self.candidates_buf);
            handles.clear();
            let query = broad_phase.as_query_pipeline(
                &DefaultQueryDispatcher,
                bodies,
                colliders,
                QueryFilter::default(),
            );
            handles.extend(
                query
                    .intersect_aabb_conservative(b.loosened(margin))
                    .map(|(h, _)| h),
            );
            handles.extend(self.last_pose.keys().copied());
            fast_colliders(bodies, colliders, frame_dt, 0.5 * margin, &mut handles);
            // The BVH's and the map's orders depend on their history; sort for a
            // deterministic result, in the order of the collider set (as the scan).
            handles.sort_unstable_by_key(|h| h.into_raw_parts());
            handles.dedup();
            let known = handles
                .iter()
                .filter_map(|&h| colliders.get(h).map(|c| (h, c)));
            self.gather(bodies, known, true, frame_dt);
            // Bodies moving through the liquid widen the region it can reach; ask again for
            // what lies there.
            let reach = self.reach(&b, spread);
            let asked = b.loosened(margin);
            if !asked.contains(&reach) {
                let mut more: Vec<ColliderHandle> = query
                    .intersect_aabb_conservative(reach.loosened(margin))
                    .map(|(h, _)| h)
                    .filter(|h| {
                        handles
                            .binary_search_by_key(&h.into_raw_parts(), |g| g.into_raw_parts())
                            .is_err()
                    })
                    .collect();
                more.sort_unstable_by_key(|h| h.into_raw_parts());
                more.dedup();
                let more = more
                    .iter()
                    .filter_map(|&h| colliders.get(h).map(|c| (h, c)));
                self.gather(bodies, more, true, frame_dt);
                self.cands.sort_by_key(|c| c.handle.into_raw_parts());
            }
            self.candidates_buf = handles;
            self.select(colliders, bodies, &reach);
        }
        self.run(fluid, frame_dt, bodies, colliders)
    }

    fn run(
        &mut self,
        fluid: &mut FluidWorld,
        frame_dt: f32,
        bodies: &mut RigidBodySet,
        colliders: &ColliderSet,
    ) -> Result<&CouplingReport, Error> {
        // Both paths report the skipped colliders in the collider set's order.
        self.report
            .skipped
            .sort_by_key(|c| c.handle.into_raw_parts());
        let mut hook = Hook {
            state: &mut self.state,
            colliders,
        };
        fluid.step_with(frame_dt, &mut hook)?;
        self.finish(bodies);
        self.sensors.update(fluid, colliders);
        Ok(&self.report)
    }

    /// Clears this step's entries, pieces and report.
    fn begin(&mut self, fluid: &FluidWorld) {
        let state = &mut self.state;
        state.entries.clear();
        state.pieces.clear();
        state.candidates = 0;
        state.contacts = 0;
        state.mass = state.params.liquid_density * fluid.params().rest_spacing().powi(2);
        state.h = fluid.params().interaction_radius;
        self.report = CouplingReport::default();
        self.seen.clear();
        self.cands.clear();
    }

    /// Filters `colliders` (sensors, groups, bad poses and shapes, reported) and, with
    /// `sweep`, records each one's motion over the frame and its swept box.
    fn gather<'c>(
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
    fn reach(&self, fluid_box: &Aabb, spread: f32) -> Aabb {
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
    fn select(&mut self, colliders: &ColliderSet, bodies: &RigidBodySet, reach: &Aabb) {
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
            state.entries.push(Entry {
                handle: c.handle,
                body: body.map(|(b, _)| b),
                motion: c.motion,
                com: body.map_or(c.motion.end.translation, |(_, rb)| rb.center_of_mass()),
                impulse: Vec2::ZERO,
                torque: 0.0,
                contacts: 0,
            });
        }
        self.report.colliders = state.entries.len();
        self.report.pieces = state.pieces.len();
    }

    /// Applies the summed impulses to the dynamic bodies and remembers the poses.
    fn finish(&mut self, bodies: &mut RigidBodySet) {
        let state = &mut self.state;
        self.report.candidates = state.candidates;
        self.report.contacts = state.contacts;
        if state.params.two_way {
            for e in &state.entries {
                let Some(rb) = e.body.and_then(|b| bodies.get_mut(b)) else {
                    continue;
                };
                if e.impulse != Vec2::ZERO || e.torque != 0.0 {
                    rb.apply_impulse(e.impulse, true);
                    rb.apply_torque_impulse(e.torque, true);
                    self.report.impulse += e.impulse;
                }
            }
        }
        self.last_pose.clear();
        self.last_pose.extend(self.seen.iter().copied());
        let touched = state
            .entries
            .iter()
            .filter(|e| e.contacts > 0)
            .map(|e| ColliderContact {
                collider: e.handle,
                contacts: e.contacts,
                impulse: e.impulse,
            });
        events::contact_events(touched, &mut self.touching, &mut self.report);
    }

    /// Turns the sensor reports on or off (off by default; off costs nothing). While on,
    /// every step reports, for each enabled sensor collider, the particles inside its shape
    /// and how many entered and left since the last step ([`sensors`](Self::sensors));
    /// with `indices`, also which. Tracking gives the liquid's particles stable handles
    /// ([`Particles::enable_handles`](crate::Particles::enable_handles)), by which entering
    /// and leaving are told apart through reorders.
    ///
    /// Cost: one shape query per sensor near the liquid (see
    /// [`FluidWorld::particles_in_shape`]) and the queries' hash rebuild: about 0.24 ms a
    /// step for 10 sensors in a 16k-particle pool on the development VM (`cargo bench
    /// --features rapier --bench coupling -- sensors`).
    ///
    /// ```
    /// use rapier2d::prelude::*;
    /// use sph2d::coupling::{CouplingParams, RapierCoupling};
    /// use sph2d::{glam::Vec2, Container, FluidParams, FluidWorld};
    ///
    /// let mut fluid = FluidWorld::new(FluidParams::default(), Container::aabb(Vec2::ZERO, Vec2::ONE)?)?;
    /// let s = fluid.params().rest_spacing();
    /// fluid.particles_mut().spawn_block(Vec2::ZERO, Vec2::new(1.0, 0.3), s)?;
    /// let (mut bodies, mut colliders) = (RigidBodySet::new(), ColliderSet::new());
    /// let drain_area = ColliderBuilder::ball(0.1).translation(Vec2::new(0.5, 0.1)).sensor(true);
    /// colliders.insert(drain_area);
    /// let mut coupling = RapierCoupling::new(CouplingParams::default())?;
    /// coupling.track_sensors(true, true);
    /// coupling.step(&mut fluid, 1.0 / 60.0, &mut bodies, &colliders)?;
    /// let report = &coupling.sensors()[0];
    /// assert_eq!(report.particles.len(), report.inside);
    /// # Ok::<(), sph2d::Error>(())
    /// ```
    pub fn track_sensors(&mut self, on: bool, indices: bool) {
        self.sensors.set(on, indices);
    }

    /// What each sensor collider held after the last step (empty unless
    /// [`track_sensors`](Self::track_sensors) is on), in the order of the collider set.
    pub fn sensors(&self) -> &[SensorReport] {
        self.sensors.reports()
    }
}

/// The box the liquid can reach this frame: its particles' bounds, grown by the fastest
/// particle's travel, gravity, the relaxation and one radius; and, for every emitter that
/// spawns this frame, the path of its new particles (their spots, moved by the emitter's
/// velocity over the frame, grown the same way), so a jet or a first emission into an
/// empty world meets the colliders in its way. `None` without particles or emission. With
/// the box, the margin it was grown by besides the particles' own travel (gravity, the
/// relaxation, one radius).
fn liquid_box(fluid: &FluidWorld, frame_dt: f32) -> Option<(Aabb, f32)> {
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
fn fast_colliders(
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

/// Whether a shape is too degenerate to collide with (and might give NaN in queries).
fn is_degenerate(shape: &dyn Shape) -> bool {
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
fn add_pieces(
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

/// The substep hook: borrows the coupling state and the colliders for one fluid step.
struct Hook<'a> {
    state: &'a mut State,
    colliders: &'a ColliderSet,
}

impl State {
    /// World poses of every piece at the start and end of substep `index` of `count`.
    fn substep_poses(&mut self, index: u32, count: u32) {
        let (t0, t1) = (
            index as f32 / count as f32,
            (index + 1) as f32 / count as f32,
        );
        self.poses.clear();
        self.sweeps.clear();
        self.sweep_poses.clear();
        for piece in &self.pieces {
            let m = &self.entries[piece.entry as usize].motion;
            self.poses
                .push((m.at(t0) * piece.local, m.at(t1) * piece.local));
            let n = m.sweeps(t1 - t0);
            self.sweeps.push((n, self.sweep_poses.len() as u32));
            for j in 1..n {
                let f = j as f32 / n as f32;
                self.sweep_poses
                    .push(m.at(t0 + (t1 - t0) * f) * piece.local);
            }
        }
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
        state.substep_poses(view.index, view.count);
        let travel = max_travel(view.positions, view.previous);
        state.travel = Some(travel);
        let reach = Vec2::splat(h + travel);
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
                    if x.x < b.mins.x - h
                        || x.x > b.maxs.x + h
                        || x.y < b.mins.y - h
                        || x.y > b.maxs.y + h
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
                state.substep_poses(view.index, view.count);
                max_travel(view.positions, view.previous)
            }
        };
        // Every particle whose motion this substep meets a piece's box, grown by the skin
        // and by the motion's length: resolving a contact moves a particle by at most about
        // that, possibly onto a neighbouring piece (the other side of a corner).
        let reach = Vec2::splat(2.0 * travel + skin);
        state.pairs.clear();
        for (k, piece) in state.pieces.iter().enumerate() {
            let b = piece.aabb;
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
            let mut settled = false;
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
                    let (p0, p1) = &state.poses[k as usize];
                    let (sweeps, first) = state.sweeps[k as usize];
                    let hit = if sweeps <= 1 {
                        resolve(shape, segment, piece.solid, p0, p1, prev, x, skin, mu)
                    } else {
                        let first = first as usize;
                        let turning = Turning {
                            inner: &state.sweep_poses[first..first + sweeps as usize - 1],
                        };
                        turning.resolve(shape, segment, piece.solid, (p0, p1), prev, x, skin, mu)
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
                    settled = true;
                    break;
                }
            }
            let _ = settled;
            view.positions[i] = x;
            start = end;
        }
        if let Some(stick) = state.params.stickiness {
            let mut view = view;
            stick_to_pieces(state, self.colliders, &mut view, &stick);
        }
    }
}

/// Pulls particles within reach of a piece's surface toward it ([`Stickiness`]) and gives
/// the body the opposite impulse. Particles near several pieces are pulled by each.
fn stick_to_pieces(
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
        let b = piece.aabb;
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

/// The shape of a piece, looked up in this step's colliders.
fn piece_shape<'a>(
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

/// A piece turning by more than [`SWEEP_TURN`] in the substep: its motion cut into
/// sweeps of equal angle, by its world poses at the inner sweep boundaries.
struct Turning<'a> {
    inner: &'a [Pose],
}

impl Turning<'_> {
    /// [`resolve`], sweep by sweep along the piece's rotation: the particle's motion
    /// `prev → x` is cut in the same fractions. A particle hit in a sweep is put outside
    /// the piece there and carried with it to the end of the substep (`poses.1`); one clear
    /// in every sweep gets the end-of-substep tests of [`resolve`] (extraction, touching).
    #[allow(clippy::too_many_arguments)]
    fn resolve(
        &self,
        shape: &dyn Shape,
        segment: Option<&Segment>,
        solid: bool,
        poses: (&Pose, &Pose),
        prev: Vec2,
        x: Vec2,
        skin: f32,
        mu: f32,
    ) -> Option<(Vec2, Vec2)> {
        let (p0, p1) = poses;
        let n = self.inner.len() as u32 + 1;
        let (mut q0, mut a) = (*p0, prev);
        for (j, &q1) in (1..n).zip(self.inner) {
            let f = j as f32 / n as f32;
            let b = prev.lerp(x, f);
            if let Some((new_b, contact)) = sweep(shape, segment, &q0, &q1, a, b, skin, mu) {
                let carry = |w: Vec2| p1.transform_point(q1.inverse_transform_point(w));
                return Some((carry(new_b), carry(contact)));
            }
            (q0, a) = (q1, b);
        }
        resolve(shape, segment, solid, &q0, p1, a, x, skin, mu)
    }
}

/// The sweep test of [`resolve`]: where the motion `prev → x` relative to the piece moving
/// from `p0` to `p1` crosses its surface, the corrected position and the contact point
/// (world, at `p1`); `None` without a crossing.
#[allow(clippy::too_many_arguments)]
fn sweep(
    shape: &dyn Shape,
    segment: Option<&Segment>,
    p0: &Pose,
    p1: &Pose,
    prev: Vec2,
    x: Vec2,
    skin: f32,
    mu: f32,
) -> Option<(Vec2, Vec2)> {
    let l0 = p0.inverse_transform_point(prev);
    let l1 = p1.inverse_transform_point(x);
    let d = l1 - l0;
    let tiny = skin * 1e-3;
    let tangential = |n: Vec2| d - d.dot(n) * n;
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
    let c = l0 + d * toi;
    let rest = l1 - c;
    let slide = rest - rest.dot(n) * n;
    let out = c + n * skin + slide - mu * tangential(n);
    Some((p1.transform_point(out), p1.transform_point(c)))
}

/// Resolves one particle against one piece moving from pose `p0` to `p1` over the substep,
/// for the particle's motion `prev → x`. Returns the corrected position and the contact
/// point (world), or `None` when the particle is clear.
#[allow(clippy::too_many_arguments)]
fn resolve(
    shape: &dyn Shape,
    segment: Option<&Segment>,
    solid: bool,
    p0: &Pose,
    p1: &Pose,
    prev: Vec2,
    x: Vec2,
    skin: f32,
    mu: f32,
) -> Option<(Vec2, Vec2)> {
    if let Some(hit) = sweep(shape, segment, p0, p1, prev, x, skin, mu) {
        return Some(hit);
    }
    // Work in the piece's frame: `l0 → l1` is the motion relative to the piece.
    let l0 = p0.inverse_transform_point(prev);
    let l1 = p1.inverse_transform_point(x);
    let d = l1 - l0;
    let tiny = skin * 1e-3;
    let tangential = |n: Vec2| d - d.dot(n) * n;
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
        let out = proj.point + n * skin - mu * tangential(n);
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
            mu * tangential(n)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The whole turns are those nearest rapier's turn `n·atan(ω·dt/n)`: none for a body
    /// turning less than half a turn away from its shortest rotation, and never the
    /// `ω·dt / 2π` turns of the angular velocity alone (rapier turns a body less).
    #[test]
    fn turns_unwrap_to_rapier_estimate() {
        assert_eq!(rapier_turn(0.0, 4), 0.0);
        assert!(rapier_turn(f32::NAN, 4).is_nan());
        assert!((rapier_turn(12.0, 4) - 4.0 * 3.0f32.atan()).abs() < 1e-6);
        // With 4 substeps a frame turns a body by less than a whole turn (to round-off).
        assert!(rapier_turn(1e9, 4) <= TAU && rapier_turn(-1e9, 4) >= -TAU);
        let short = -1.82f32;
        assert!((unwrap_turn(short, short + TAU + 3.0) - (short + TAU)).abs() < 1e-5);
        assert!((unwrap_turn(short, short + TAU - 3.0) - (short + TAU)).abs() < 1e-5);
        assert_eq!(unwrap_turn(0.5, 0.5), 0.5);
        assert_eq!(unwrap_turn(-0.5, -0.5), -0.5);
        assert_eq!(unwrap_turn(0.3, 0.0), 0.3);
        assert!(unwrap_turn(0.3, f32::NAN).is_nan());
        // A kinematic body turned 170° by its next pose: `ω·dt = short`, estimate below it.
        let k = 170f32.to_radians();
        assert_eq!(unwrap_turn(k, rapier_turn(k, 4)), k);
        assert_eq!(unwrap_turn(-k, rapier_turn(-k, 4)), -k);
        // ω·dt = 12 with 4 substeps: rapier turns the body 5.00 rad, not 12 − 2π·… .
        let real = rapier_turn(12.0, 4);
        let short = (real + PI).rem_euclid(TAU) - PI;
        assert!((unwrap_turn(short, real) - real).abs() < 1e-5);
        assert!((unwrap_turn(1.0, -20.0) - (1.0 - 3.0 * TAU)).abs() < 1e-4);
    }

    /// rapier (default 4 substeps, fast rotation allowed) turns a body spinning at
    /// `ω·dt = 12`, `20`, `40` by `4·atan(ω·dt/4)` (5.00, 5.49, 5.88 rad) in a frame: the
    /// motion the coupling builds from the body's two poses has that turn, and so does the
    /// one it builds for a collider new to the liquid, which starts at the body's last pose.
    #[test]
    fn motion_turn_matches_rapier_for_fast_spins() {
        use rapier2d::prelude::{ColliderBuilder, PhysicsWorld, RigidBodyBuilder};
        for w in [12.0f32, 20.0, 40.0, -12.0, -40.0] {
            let mut physics = PhysicsWorld::new();
            assert_eq!(physics.integration_parameters.num_solver_iterations, 4);
            let dt = physics.integration_parameters.dt;
            let b = physics.insert_body(
                RigidBodyBuilder::kinematic_velocity_based().allow_fast_rotation(true),
            );
            let c = physics.insert_collider(
                ColliderBuilder::segment(Vec2::ZERO, Vec2::new(0.5, 0.0)),
                Some(b),
            );
            physics.step();
            let last = *physics.colliders[c].position();
            physics.bodies[b].set_angvel(w / dt, true);
            physics.step();
            let collider = &physics.colliders[c];
            // Each substep turns the body by less than π/2 in the direction of ω, so the
            // frame by less than 2π: the poses tell the real turn.
            let short = last.rotation.angle_between(&collider.position().rotation);
            let real = if w > 0.0 {
                short.rem_euclid(TAU)
            } else {
                -(-short).rem_euclid(TAU)
            };
            assert!((real - 4.0 * (w / 4.0).atan()).abs() < 1e-3, "{w}: {real}");
            let m = Motion::of(collider, &physics.bodies, Some(last), dt, 4);
            let fresh = Motion::of(collider, &physics.bodies, None, dt, 4);
            // The rule before: the most whole turns within `ω·dt`.
            let before = short + TAU * ((w * 1.001 - short) / TAU).floor().max(0.0);
            eprintln!(
                "ω·dt = {w}: rapier turned {real}, the coupling assumes {} (before: {})",
                m.turn,
                if w > 0.0 { before } else { f32::NAN }
            );
            assert!((m.turn - real).abs() < 1e-4, "{w}: {} vs {real}", m.turn);
            assert!(
                (fresh.turn - real).abs() < 1e-4,
                "{w}: {} vs {real}",
                fresh.turn
            );
            let back = fresh.start.rotation.angle_between(&last.rotation);
            assert!(back.abs() < 1e-4, "{w}: the new collider starts {back} off");
        }
    }

    /// `rapier_substeps` must be in `1..=1024`; the default is rapier's default.
    #[test]
    fn rapier_substeps_is_validated() {
        let d = CouplingParams::default();
        assert_eq!(
            d.rapier_substeps as usize,
            rapier2d::dynamics::IntegrationParameters::default().num_solver_iterations
        );
        for (n, ok) in [(0, false), (1, true), (1024, true), (1025, false)] {
            let p = CouplingParams {
                rapier_substeps: n,
                ..d
            };
            assert_eq!(p.validate().is_ok(), ok, "{n}");
        }
    }

    /// `at(1)` is the end pose exactly, on the plain and the pivoting path.
    #[test]
    fn motion_ends_exactly_at_its_end_pose() {
        let p = Pose::new(Vec2::new(1.0, 2.0), 0.3);
        let end = Pose::new(Vec2::new(1.7, -2.1), 2.9);
        for (pivot, turn) in [
            (Vec2::ZERO, p.rotation.angle_between(&end.rotation)),
            (Vec2::new(0.4, 0.1), 2.6 + TAU),
        ] {
            let m = Motion::new(p, end, pivot, turn);
            assert_eq!(m.at(1.0), end);
        }
    }

    /// A motion whose poses coincide stays put, with no NaN; one about an off-origin pivot
    /// ends at its end pose and keeps the pivot on the line between its two positions.
    #[test]
    fn motion_interpolates_about_its_pivot() {
        let p = Pose::new(Vec2::new(1.0, 2.0), 0.3);
        let still = Motion::new(p, p, Vec2::new(0.5, 0.0), 0.0);
        for t in [0.0, 0.5, 1.0] {
            let q = still.at(t);
            assert!(q.is_finite() && (q.translation - p.translation).length() < 1e-6);
        }
        let end = Pose::new(Vec2::new(1.0, 2.0), 0.3 + 3.0);
        let pivot = Vec2::new(0.4, 0.0);
        let m = Motion::new(p, end, pivot, 3.0);
        let q = m.at(1.0);
        assert!((q.translation - end.translation).length() < 1e-5);
        let c0 = p.transform_point(pivot);
        let c1 = end.transform_point(pivot);
        let mid = m.at(0.5).transform_point(pivot);
        assert!((mid - c0.lerp(c1, 0.5)).length() < 1e-5);
        // Its swept box covers the arc: the pose at a quarter turn sits inside it.
        let blade = parry2d::shape::Cuboid::new(Vec2::new(0.3, 0.01));
        let b = swept_aabb(&blade, &Pose::IDENTITY, &m);
        for k in 0..=32 {
            let a = blade.compute_aabb(&m.at(k as f32 / 32.0));
            assert!(b.contains(&a), "{k}");
        }
    }
}
