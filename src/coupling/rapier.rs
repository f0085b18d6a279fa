//! rapier2d colliders as the liquid's collision geometry, with the particles' impulses
//! returned to dynamic bodies (Clavet et al. 2005, §6, Algorithm 6): [`RapierCoupling`],
//! its public methods and the frame it runs (the colliders' selection is in `select.rs`,
//! the substep hook in `hook.rs`).

use std::collections::HashMap;

use glam::Vec2;
use parry2d::bounding_volume::BoundingVolume;
use parry2d::math::Pose;
use parry2d::query::DefaultQueryDispatcher;
use rapier2d::dynamics::RigidBodySet;
use rapier2d::geometry::{BroadPhaseBvh, ColliderHandle, ColliderSet};
use rapier2d::pipeline::QueryFilter;

use super::events::{self, ColliderContact, SensorReport, Sensors};
use super::hook::{Hook, State};
use super::params::CouplingParams;
use super::report::CouplingReport;
use super::select::{fast_colliders, liquid_box, Candidate};

use crate::error::Error;
use crate::world::FluidWorld;

/// Makes every rapier collider — ball, cuboid, capsule, convex polygon, triangle, segment,
/// polyline, heightfield, compound, half-space — collision geometry for a [`FluidWorld`],
/// and applies the particles' impulses to dynamic bodies (two-way coupling).
///
/// # Order of calls per frame (Clavet et al. 2005, Algorithm 6)
/// 1. advance the bodies: rapier's own step, unchanged;
/// 2. step the liquid against the bodies' new poses with [`step`](Self::step): in every
///    substep, particles that hit a collider get the zero-restitution friction impulse and
///    are extracted; the impulses are summed per body. A dynamic body answers them within
///    the frame (see [`respond_in_frame`](CouplingParams::respond_in_frame)): from the next
///    substep on the liquid meets it moved by the velocity they give; at the end it is set
///    to the pose it reached and the impulses are applied to it, so rapier's next step
///    starts from there.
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
    pub(super) state: State,
    /// The poses at the last step of the colliders that were near the liquid then.
    pub(super) last_pose: HashMap<ColliderHandle, Pose>,
    pub(super) seen: Vec<(ColliderHandle, Pose)>,
    /// This step's colliders that passed the filters, with their motions.
    pub(super) cands: Vec<Candidate>,
    candidates_buf: Vec<ColliderHandle>,
    pub(super) report: CouplingReport,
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
        self.state.frame_dt = frame_dt;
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
        state.responses.clear();
        state.response_of.clear();
        state.mass = state.params.liquid_density * fluid.params().rest_spacing().powi(2);
        state.h = fluid.params().interaction_radius;
        self.report = CouplingReport::default();
        self.seen.clear();
        self.cands.clear();
    }

    /// Applies the summed impulses to the dynamic bodies and remembers the poses.
    fn finish(&mut self, bodies: &mut RigidBodySet) {
        let state = &mut self.state;
        self.report.candidates = state.candidates;
        self.report.contacts = state.contacts;
        if state.params.two_way {
            // The bodies end the frame where the liquid moved them (see `Response`)...
            // ... and every collider of theirs that was near the liquid (pieces or not)
            // is remembered at the pose it reached, so the next frame sweeps it from there.
            let mut moved = state.responses.iter().filter(|r| r.moved()).peekable();
            if moved.peek().is_some() {
                let index: HashMap<ColliderHandle, usize> = (self.seen.iter().enumerate())
                    .map(|(k, s)| (s.0, k))
                    .collect();
                for r in moved {
                    let Some(rb) = bodies.get_mut(r.body) else {
                        continue;
                    };
                    let com = rb.center_of_mass();
                    for c in rb.colliders() {
                        if let Some(&k) = index.get(c) {
                            let pose = self.seen[k].1;
                            let pivot = pose.inverse_transform_point(com);
                            self.seen[k].1 = r.at_end(pose, pivot);
                        }
                    }
                    let pose = *rb.position();
                    let pivot = pose.inverse_transform_point(com);
                    rb.set_position(r.at_end(pose, pivot), true);
                }
            }
            // ... with the frame's impulses in their velocities.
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
