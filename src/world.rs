//! [`FluidWorld`]: the particles, the walls and the solver state, and the step that runs
//! the stages of Clavet et al. 2005, Algorithm 1, in order.

mod lists;
mod query;
mod raycast;
#[cfg(feature = "serde")]
pub(crate) mod snapshot;

use std::time::Duration;

use crate::clock::Stopwatch;

pub use raycast::{Isosurface, RayHit};

use glam::Vec2;

use crate::container::Container;
use crate::effects::{self, Drain, Emitter, Materials};
use crate::error::{check_range, Error};
use crate::exec;
use crate::grid::SpatialHash;
use crate::neighbors::Neighbors;
use crate::obstacles::{BoundaryView, Obstacles, SubstepView};
use crate::params::{FluidParams, Relaxation};
use crate::particles::Particles;
use crate::step;
use crate::step::{Boundary, WallSamples};

use lists::{list_cap, VerletLists};

/// Smallest accepted frame time. Below it `Δx/Δt` loses the velocity to f32 round-off.
/// Unit: s.
pub const MIN_FRAME_DT: f32 = 1e-6;
/// Largest accepted frame time; split longer pauses into several steps. Unit: s.
pub const MAX_FRAME_DT: f32 = 1.0;

/// A stage of the substep, in execution order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stage {
    /// Spatial hash rebuild, plus the periodic reorder of the particle arrays by cell (only
    /// in substeps that rebuild the neighbour lists, or that have obstacles).
    Hash,
    /// The check whether the neighbour lists are still valid, and their rebuild when
    /// not.
    Neighbors,
    /// Gravity.
    Gravity,
    /// Viscosity impulses.
    Viscosity,
    /// Heat diffusion (effect `temperature`).
    Temperature,
    /// Save previous positions and predict.
    Predict,
    /// Spring adjustment and displacements (effect `springs`).
    Springs,
    /// Double density relaxation.
    Relax,
    /// Collisions with [`Obstacles`] (only in [`FluidWorld::step_with`]).
    Obstacles,
    /// Container collisions.
    Collide,
    /// Velocity from positions, and the walls' drag ([`Container::with_drag`]).
    Velocity,
    /// Colour mixing (effect `color_mixing`), once per frame after the substeps.
    ColorMix,
}

impl Stage {
    /// The number of stages.
    pub const COUNT: usize = 12;

    /// Every stage, in execution order.
    pub const ALL: [Stage; Stage::COUNT] = [
        Stage::Hash,
        Stage::Neighbors,
        Stage::Gravity,
        Stage::Viscosity,
        Stage::Temperature,
        Stage::Predict,
        Stage::Springs,
        Stage::Relax,
        Stage::Obstacles,
        Stage::Collide,
        Stage::Velocity,
        Stage::ColorMix,
    ];

    /// Lower-case name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Hash => "hash",
            Stage::Neighbors => "neighbors",
            Stage::Gravity => "gravity",
            Stage::Viscosity => "viscosity",
            Stage::Temperature => "temperature",
            Stage::Predict => "predict",
            Stage::Springs => "springs",
            Stage::Relax => "relax",
            Stage::Obstacles => "obstacles",
            Stage::Collide => "collide",
            Stage::Velocity => "velocity",
            Stage::ColorMix => "color-mix",
        }
    }
}

/// What the last [`FluidWorld::step`] did and how long each stage took (summed over its
/// substeps; wall-clock, so noisy — benchmarks are the place for precise figures). On
/// `wasm32-unknown-unknown`, which has no clock without JavaScript, the times are zero.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepStats {
    /// Wall-clock time per stage, indexed like [`Stage::ALL`].
    pub stage_time: [Duration; Stage::COUNT],
    /// Substeps run.
    pub substeps: u32,
    /// Directed neighbour pairs in the lists of the last substep (with the
    /// [skin](FluidParams::neighbor_skin), some are farther apart than `h`).
    pub neighbor_pairs: usize,
    /// Substeps that rebuilt the neighbour lists (the others reused them).
    pub neighbor_rebuilds: u32,
    /// Particles whose neighbour list hit its cap at the last rebuild
    /// ([`MAX_NEIGHBORS`](crate::MAX_NEIGHBORS), scaled by `(1 + skin)²`; 0 in any normal
    /// liquid).
    pub capped_particles: usize,
    /// Particles the emitters spawned this step.
    pub emitted: usize,
    /// Spawns the emitters refused: the spot was dense or already taken this frame, the
    /// spawn template was invalid, or the particle limit was reached.
    pub emit_skipped: usize,
    /// Particles removed this step because they outlived their lifetime.
    pub expired: usize,
    /// Particles removed this step by drains.
    pub drained: usize,
}

impl StepStats {
    /// Time spent in `stage`.
    pub fn time(&self, stage: Stage) -> Duration {
        self.stage_time[stage as usize]
    }

    /// Time spent in all stages.
    pub fn total(&self) -> Duration {
        self.stage_time.iter().sum()
    }
}

/// A 2D liquid: particles, walls, parameters and the reusable solver buffers.
///
/// ```
/// use sph2d::{Container, FluidParams, FluidWorld};
/// use glam::Vec2;
///
/// let params = FluidParams::default();
/// let spacing = params.rest_spacing();
/// let walls = Container::aabb(Vec2::ZERO, Vec2::new(2.0, 2.0))?;
/// let mut world = FluidWorld::new(params, walls)?;
/// world.particles_mut().spawn_block(Vec2::ZERO, Vec2::new(0.5, 1.0), spacing)?;
/// world.step(1.0 / 60.0)?;
/// assert!(world.particles().positions().iter().all(|p| p.is_finite()));
/// # Ok::<(), sph2d::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct FluidWorld {
    params: FluidParams,
    container: Container,
    particles: Particles,
    grid: SpatialHash,
    neighbors: Neighbors,
    scratch: Vec<Vec2>,
    pair_scratch: step::PairScratch,
    /// Boundary samples; allocated only when an obstacle hook uses them.
    boundary: Boundary,
    /// The container walls' boundary samples of the substep.
    walls: WallSamples,
    /// [`FluidParams::rest_tension_ratio`] and [`FluidParams::rest_spacing`] of `params`,
    /// kept with them (each takes a few microseconds to compute).
    tension_ratio: f32,
    rest_spacing: f32,
    /// The uniform pressure law of `params` (see [`pressure_law`](crate::pressure_law)).
    uniform_law: [f32; 4],
    /// What the incompressibility stiffness depends on, for `params`.
    rest_stiffness: step::RestStiffness,
    emitters: Vec<Emitter>,
    drains: Vec<Drain>,
    /// Scratch of the temperature stage (empty unless it runs).
    heat_scratch: HeatScratch,
    /// Per-particle material laws (empty unless several liquids or temperature need them).
    material_cache: MaterialCache,
    /// Scratch of the emitters: this frame's spawn spots.
    spots: Vec<Vec2>,
    stats: StepStats,
    /// The neighbour lists' last build and the reorder count (see
    /// [`FluidParams::neighbor_skin`]).
    lists: VerletLists,
    /// The spatial queries' hash (see [`FluidWorld::particles_in_aabb`]).
    query: query::QueryIndex,
    /// Scratch of the colour mixing.
    color_scratch: Vec<[u8; 4]>,
    /// Frames of colour mixing so far: salts its stochastic rounding, which a hash of the
    /// position alone would repeat every frame for a liquid at rest.
    mix_rounds: u64,
    /// This frame's emitted particles, for the emitters' crowding check.
    burst: crate::effects::BurstCells,
}

impl FluidWorld {
    /// An empty world with the given parameters and walls.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] from [`FluidParams::validate`] or
    /// [`Container::validate`] (a hand-made [`HalfPlane`](crate::HalfPlane) with a
    /// non-unit normal, an offset beyond the state limit).
    pub fn new(params: FluidParams, container: Container) -> Result<Self, Error> {
        params.validate()?;
        container.validate()?;
        let mut world = Self {
            tension_ratio: 0.0,
            rest_spacing: 0.0,
            rest_stiffness: Default::default(),
            uniform_law: [0.0; 4],
            walls: WallSamples::new(),
            params,
            container,
            particles: Particles::new(),
            grid: SpatialHash::new(),
            neighbors: Neighbors::new(),
            scratch: Vec::new(),
            pair_scratch: step::PairScratch::new(),
            boundary: Boundary::new(),
            emitters: Vec::new(),
            drains: Vec::new(),
            heat_scratch: HeatScratch::default(),
            material_cache: MaterialCache::default(),
            spots: Vec::new(),
            stats: StepStats::default(),
            lists: VerletLists::default(),
            query: Default::default(),
            color_scratch: Vec::new(),
            mix_rounds: 0,
            burst: Default::default(),
        };
        world.derive_rest();
        Ok(world)
    }

    /// The parameters.
    pub fn params(&self) -> &FluidParams {
        &self.params
    }

    /// Replaces the parameters (takes effect at the next step).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`]; the old parameters stay in force then.
    pub fn set_params(&mut self, params: FluidParams) -> Result<(), Error> {
        params.validate()?;
        self.params = params;
        self.derive_rest();
        Ok(())
    }

    /// Recomputes what is derived from the parameters' rest state (a few microseconds).
    fn derive_rest(&mut self) {
        let p = &self.params;
        self.tension_ratio = p.rest_tension_ratio();
        self.rest_spacing = p.rest_spacing();
        self.uniform_law = p.uniform_pressure_law(self.tension_ratio);
        self.rest_stiffness = step::RestStiffness::new(p, self.uniform_law, self.rest_spacing);
    }

    /// The walls.
    pub fn container(&self) -> &Container {
        &self.container
    }

    /// Replaces the walls.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] from [`Container::validate`]; the old walls stay then.
    pub fn set_container(&mut self, container: Container) -> Result<(), Error> {
        container.validate()?;
        self.container = container;
        Ok(())
    }

    /// The particles.
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// The particles, to spawn, remove or edit.
    pub fn particles_mut(&mut self) -> &mut Particles {
        self.query.invalidate();
        &mut self.particles
    }

    /// Neighbour lists of the last substep: every pair within `h·(1 + skin)` of the
    /// positions at their last rebuild (see [`FluidParams::neighbor_skin`]), a superset of
    /// the pairs within `h` at the start of that substep (except in rows that hit the cap,
    /// counted in [`StepStats::capped_particles`]).
    /// [`Neighbors::count_within`] counts the pairs within `h`. When the step removed particles at
    /// its end (lifetimes, drains: see [`StepStats::expired`] and [`StepStats::drained`])
    /// the indices refer to the arrays before those removals.
    /// Clavet et al. search at the predicted positions; the lists serve both the viscosity
    /// and the relaxation, and a pair that closes from beyond `h·(1 + skin)` within one
    /// substep is seen at the next. Keep `speed·Δt` well below `h`
    /// ([`adaptive_substeps`](FluidParams::adaptive_substeps) does this).
    pub fn neighbors(&self) -> &Neighbors {
        &self.neighbors
    }

    /// Each particle's pressure in the last Jacobi relaxation iteration of the last step
    /// (see [`PairScratch::pressures`](step::PairScratch::pressures)): in a liquid at rest it
    /// grows linearly with depth. Indexed like [`particles`](Self::particles) after the
    /// step; empty before the first Jacobi relaxation.
    pub fn pressures(&self) -> Vec<[f32; 2]> {
        let n = self.particles.len();
        let p = self.pair_scratch.pressures();
        if p.len() == n {
            p
        } else {
            Vec::new()
        }
    }

    /// Statistics of the last step.
    pub fn stats(&self) -> &StepStats {
        &self.stats
    }

    /// Heap bytes held by the particles and the solver buffers (capacities).
    pub fn heap_bytes(&self) -> usize {
        let p = &self.particles;
        let v2 = std::mem::size_of::<Vec2>();
        (p.pos.capacity() + p.prev.capacity() + p.vel.capacity() + self.scratch.capacity()) * v2
            + self.lists.heap_bytes()
            + (p.density.capacity() + p.near_density.capacity() + p.carried_pressure.capacity()) * 4
            + self.pair_scratch.heap_bytes()
            + self.boundary.heap_bytes()
            + self.walls.heap_bytes()
            + p.attribute_bytes()
            + self.heat_scratch.heap_bytes()
            + self.material_cache.heap_bytes()
            + self.grid.heap_bytes()
            + self.neighbors.heap_bytes()
    }

    /// Advances the liquid by `frame_dt` seconds in [`substeps`](FluidParams::substeps)
    /// equal substeps of Clavet et al. 2005, Algorithm 1 (more under
    /// [`adaptive_substeps`](FluidParams::adaptive_substeps); `StepStats::substeps` says
    /// how many ran).
    ///
    /// # Errors
    /// - [`Error::InvalidParameter`] unless `MIN_FRAME_DT ≤ frame_dt ≤ MAX_FRAME_DT`;
    /// - [`Error::NonFiniteState`] if a position or velocity is NaN or infinite (for
    ///   example written through [`Particles::velocities_mut`]), and
    ///   [`Error::StateOutOfRange`] if one is beyond
    ///   [`MAX_STATE_MAGNITUDE`](crate::MAX_STATE_MAGNITUDE).
    ///
    /// In both cases nothing was changed.
    ///
    /// # Threads
    /// With the `parallel` feature, a step called from a thread outside rayon's pools (a
    /// game's main thread) runs as one job on the global pool while the caller waits: one
    /// hand-over per step instead of one per parallel stage (measured here: a 1000-particle
    /// step from the main thread 89 → 76 µs on two threads). Called from inside a pool
    /// (`ThreadPool::install`), it runs there. [`step_with`](Self::step_with) always runs
    /// on the calling thread (its obstacles need not be `Send`); where they are, calling it
    /// inside `ThreadPool::install` has the same effect.
    pub fn step(&mut self, frame_dt: f32) -> Result<&StepStats, Error> {
        let n = self.particles.len();
        exec::in_pool(n, || self.step_inner(frame_dt, None).map(|_| ()))?;
        Ok(&self.stats)
    }

    /// [`step`](Self::step), with `obstacles` resolved in every substep after the
    /// relaxation and before the container walls (Clavet et al. 2005, Algorithm 6).
    /// `sph2d::coupling::RapierCoupling` (feature `rapier`) calls this for rapier
    /// colliders.
    ///
    /// # Errors
    /// As [`step`](Self::step).
    pub fn step_with(
        &mut self,
        frame_dt: f32,
        obstacles: &mut dyn Obstacles,
    ) -> Result<&StepStats, Error> {
        self.step_inner(frame_dt, Some(obstacles))
    }

    /// The number of substeps the next `step(frame_dt)` will run: the configured count, or
    /// the adaptive one (see [`FluidParams::adaptive_substeps`]).
    pub fn substeps_for(&self, frame_dt: f32) -> u32 {
        if self.params.adaptive_substeps.is_some() {
            let v2 = self
                .particles
                .vel
                .iter()
                .map(|v| v.length_squared())
                .fold(0.0, f32::max);
            self.params.substeps_for(frame_dt, v2.sqrt())
        } else {
            self.params.substeps
        }
    }

    fn step_inner(
        &mut self,
        frame_dt: f32,
        mut obstacles: Option<&mut dyn Obstacles>,
    ) -> Result<&StepStats, Error> {
        check_range(
            "frame_dt",
            frame_dt,
            MIN_FRAME_DT,
            true,
            MAX_FRAME_DT,
            "a frame time in seconds within [1e-6, 1]",
        )?;
        self.particles.check_state()?;
        self.query.invalidate();
        self.stats = StepStats::default();
        self.prepare_effects();
        self.emit(frame_dt);
        let substeps = self.substeps_for(frame_dt);
        let dt = frame_dt / substeps as f32;
        for index in 0..substeps {
            let hook = obstacles.as_mut().map(|o| ObstacleHook {
                obstacles: &mut **o,
                index,
                count: substeps,
            });
            self.substep(dt, hook);
        }
        self.mix_colors(frame_dt);
        self.age_and_drain(frame_dt);
        Ok(&self.stats)
    }

    /// Adds an emitter; returns its index in [`emitters`](Self::emitters).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] from [`Emitter::validate`].
    pub fn add_emitter(&mut self, emitter: Emitter) -> Result<usize, Error> {
        emitter.validate()?;
        self.emitters.push(emitter);
        Ok(self.emitters.len() - 1)
    }

    /// The emitters.
    pub fn emitters(&self) -> &[Emitter] {
        &self.emitters
    }

    /// The emitters, to move, retarget, enable or disable. They are validated again at
    /// each step: one made invalid emits nothing, and carries nothing over, until it is
    /// valid again.
    pub fn emitters_mut(&mut self) -> &mut Vec<Emitter> {
        &mut self.emitters
    }

    /// Adds a drain; returns its index in [`drains`](Self::drains_mut).
    pub fn add_drain(&mut self, drain: Drain) -> usize {
        self.drains.push(drain);
        self.drains.len() - 1
    }

    /// The drains.
    pub fn drains_mut(&mut self) -> &mut Vec<Drain> {
        &mut self.drains
    }

    /// Allocates what the enabled effects need and frees what disabled ones held: the
    /// temperature column when heat is on, the spring set while springs are on.
    fn prepare_effects(&mut self) {
        let e = &self.params.effects;
        if e.temperature.is_some() {
            self.particles.temperatures_mut();
        } else {
            self.heat_scratch = HeatScratch::default();
        }
        if !e.per_particle_pressure() {
            self.material_cache = MaterialCache::default();
        }
        if e.color_mixing.is_none() {
            self.color_scratch = Vec::new();
        }
        match (&e.springs, &self.particles.springs) {
            (Some(_), None) => self.particles.springs = Some(Default::default()),
            (None, Some(_)) => self.particles.springs = None,
            _ => {}
        }
    }

    /// Runs the emitters for one frame. Never fails: a spot that cannot take a particle
    /// (dense, taken by another spawn this frame, an invalid emitter or template, the
    /// particle limit) is counted in `emit_skipped`.
    fn emit(&mut self, frame_dt: f32) {
        if !self.emitters.iter().any(|e| e.enabled && e.rate > 0.0) {
            return;
        }
        let h = self.params.interaction_radius;
        let spacing = self.rest_spacing;
        let rho0 = self.params.rest_density;
        let template_ok = self.particles.template.validate().is_ok();
        // The hash of the current positions, to refuse spots that are already dense.
        self.grid.build(&self.particles.pos, h);
        self.burst.begin(0.5 * spacing);
        for e in &mut self.emitters {
            if !e.enabled {
                continue;
            }
            if e.validate().is_err() {
                // An emitter made invalid through `emitters_mut`: it emits nothing and
                // carries nothing over, so fixing it later starts clean.
                e.carry = 0.0;
                continue;
            }
            e.carry = (e.carry + e.rate * frame_dt).max(0.0);
            let count = e.carry.floor() as usize;
            e.carry -= count as f32;
            if count == 0 {
                continue;
            }
            if !template_ok {
                self.stats.emit_skipped += count;
                continue;
            }
            e.spots(count, spacing, &mut self.spots);
            for &spot in &self.spots {
                let mut rho = 0.0f32;
                let pos = &self.particles.pos;
                self.grid
                    .for_each_in_rect(spot - Vec2::splat(h), spot + Vec2::splat(h), |i| {
                        let r = (pos[i] - spot).length();
                        if r < h {
                            rho += (1.0 - r / h).powi(2);
                        }
                    });
                // Particles spawned earlier this frame are not in the hash: their own,
                // within half a spacing.
                if self.burst.crowded(spot) || rho > e.max_density * rho0 {
                    self.stats.emit_skipped += 1;
                    continue;
                }
                match self.particles.spawn(spot, e.velocity) {
                    Ok(_) => {
                        self.burst.insert(spot);
                        self.stats.emitted += 1;
                    }
                    Err(_) => self.stats.emit_skipped += 1,
                }
            }
        }
    }

    /// One frame of colour mixing, if the effect is on and the colour column exists.
    fn mix_colors(&mut self, frame_dt: f32) {
        let Some(mixing) = self.params.effects.color_mixing else {
            return;
        };
        let Some(colors) = self.particles.color.as_mut() else {
            return;
        };
        let (pos, neighbors) = (&self.particles.pos, &self.neighbors);
        let (h, out) = (self.params.interaction_radius, &mut self.color_scratch);
        let round = self.mix_rounds;
        self.mix_rounds = round.wrapping_add(1);
        timed(&mut self.stats, Stage::ColorMix, || {
            mixing.mix(pos, colors, neighbors, h, frame_dt, round, out);
            if out.len() == colors.len() {
                std::mem::swap(colors, out);
            }
        });
    }

    /// Ages particles with a lifetime and removes the expired, then runs the drains.
    fn age_and_drain(&mut self, frame_dt: f32) {
        self.stats.expired = self.particles.age(frame_dt);
        for d in &self.drains {
            self.stats.drained += self.particles.remove_in_region(d.min, d.max);
        }
    }

    /// One substep: the stages of Algorithm 1 in the order of [`Stage::ALL`], each timed.
    fn substep(&mut self, dt: f32, mut hook: Option<ObstacleHook<'_>>) {
        self.scratch.resize(self.particles.len(), Vec2::ZERO);
        let reuse = self.lists_still_hold();
        self.hash(reuse, hook.is_some());
        if !reuse {
            self.rebuild_lists();
        }
        self.gravity(dt);
        self.viscosity(dt);
        self.temperature(dt);
        self.predict(dt);
        self.springs(dt);
        let use_boundary = self.sample_boundary(hook.as_mut());
        self.relax(dt, use_boundary);
        if let Some(hook) = hook {
            self.collide_obstacles(hook, dt, use_boundary);
        }
        self.collide_container(dt);
        self.update_velocities(dt);
        self.lists.substep_done();
        self.stats.substeps += 1;
        self.stats.neighbor_pairs = self.neighbors.pair_count();
        self.stats.capped_particles = self.neighbors.capped();
    }

    /// The radius the neighbour lists are built with: `h·(1 + skin)`.
    fn list_radius(&self) -> f32 {
        // The same skin for every build: switching it by flow speed (no skin when the lists
        // would not last two substeps) measured faster in violent flows but toggles which
        // closing pairs the relaxation sees, and pumped energy into a resting pool.
        self.params.interaction_radius * (1.0 + self.params.neighbor_skin)
    }

    /// Whether the Verlet lists still hold (see [`FluidParams::neighbor_skin`]): no
    /// particle has moved more than `skin·h/2` since they were built. Timed as
    /// [`Stage::Neighbors`].
    fn lists_still_hold(&mut self) -> bool {
        let (p, lists) = (&self.params, &self.lists);
        let pos = &self.particles.pos;
        timed(&mut self.stats, Stage::Neighbors, || {
            lists.still_hold(pos, p.interaction_radius, p.neighbor_skin)
        })
    }

    /// [`Stage::Hash`]: the spatial hash of the current positions, when the lists are
    /// rebuilt or obstacles query it (they do in every substep), and the periodic reorder
    /// of the particle arrays by cell in substeps that rebuild the lists.
    fn hash(&mut self, reuse: bool, obstacles: bool) {
        if reuse && !obstacles {
            return;
        }
        let radius = self.list_radius();
        let interval = self.params.reorder_interval;
        let (grid, particles, lists) = (&mut self.grid, &mut self.particles, &mut self.lists);
        let scratch = &mut self.scratch;
        timed(&mut self.stats, Stage::Hash, || {
            grid.build(&particles.pos, radius);
            if !reuse && lists.reorder_due(interval) {
                particles.permute(grid.sorted(), scratch);
                grid.renumber_to_sorted(&particles.pos);
                lists.reordered();
            }
        });
    }

    /// [`Stage::Neighbors`]: the lists from the hash, and their record.
    fn rebuild_lists(&mut self) {
        let (h, skin) = (self.params.interaction_radius, self.params.neighbor_skin);
        let radius = self.list_radius();
        let (grid, neighbors, lists) = (&self.grid, &mut self.neighbors, &mut self.lists);
        let pos = &self.particles.pos;
        timed(&mut self.stats, Stage::Neighbors, || {
            neighbors.build_rows(grid, pos, radius, list_cap(skin));
            lists.rebuilt(pos, h, skin);
        });
        self.stats.neighbor_rebuilds += 1;
    }

    /// [`Stage::Gravity`] (Algorithm 1, line 2).
    fn gravity(&mut self, dt: f32) {
        let g = self.params.gravity;
        if g != Vec2::ZERO {
            let vel = &mut self.particles.vel;
            timed(&mut self.stats, Stage::Gravity, || {
                step::apply_gravity(vel, g, dt)
            });
        }
    }

    /// [`Stage::Viscosity`] (Algorithm 5): per particle when several liquids give each its
    /// own `σ, β`, else uniform (skipped when both are zero).
    fn viscosity(&mut self, dt: f32) {
        let p = &self.params;
        if p.effects.liquids.is_some() {
            self.viscosity_per_liquid(dt);
        } else if p.viscosity_linear > 0.0 || p.viscosity_quadratic > 0.0 {
            self.viscosity_uniform(dt);
        }
    }

    fn viscosity_per_liquid(&mut self, dt: f32) {
        let ctx = pair_context(&self.neighbors, &self.params, dt);
        let (params, particles) = (&self.params, &mut self.particles);
        let scratch = &mut self.scratch;
        let cache = &mut self.material_cache.viscosities;
        timed(&mut self.stats, Stage::Viscosity, || {
            let materials = Materials::new(params, particles.kind.as_deref(), None);
            materials.viscosities(particles.len(), cache);
            effects::apply_viscosity_per_particle(
                &ctx,
                &particles.pos,
                &particles.vel,
                scratch,
                cache,
            );
            std::mem::swap(&mut particles.vel, scratch);
        });
    }

    fn viscosity_uniform(&mut self, dt: f32) {
        let ctx = pair_context(&self.neighbors, &self.params, dt);
        let (params, particles) = (&self.params, &mut self.particles);
        let (scratch, pairs) = (&mut self.scratch, &mut self.pair_scratch);
        timed(&mut self.stats, Stage::Viscosity, || {
            step::apply_viscosity(
                &ctx,
                &particles.pos,
                &particles.vel,
                scratch,
                params.viscosity_linear,
                params.viscosity_quadratic,
                pairs,
            );
            std::mem::swap(&mut particles.vel, scratch);
        });
    }

    /// [`Stage::Temperature`] (effect `temperature`).
    fn temperature(&mut self, dt: f32) {
        let ctx = pair_context(&self.neighbors, &self.params, dt);
        let particles = &mut self.particles;
        let (Some(heat), Some(temps)) =
            (&self.params.effects.temperature, &mut particles.temperature)
        else {
            return;
        };
        let HeatScratch { scale, out } = &mut self.heat_scratch;
        let pos = &particles.pos;
        timed(&mut self.stats, Stage::Temperature, || {
            effects::diffuse_temperature(&ctx, temps, pos, heat, scale, out)
        });
    }

    /// [`Stage::Predict`] (Algorithm 1, lines 6–9).
    fn predict(&mut self, dt: f32) {
        let p = &mut self.particles;
        timed(&mut self.stats, Stage::Predict, || {
            step::predict_positions(&mut p.pos, &mut p.prev, &p.vel, dt)
        });
    }

    /// [`Stage::Springs`] (effect `springs`, Algorithms 3 and 4).
    fn springs(&mut self, dt: f32) {
        let ctx = pair_context(&self.neighbors, &self.params, dt);
        let h = ctx.h;
        let particles = &mut self.particles;
        let (Some(config), Some(set)) = (&self.params.effects.springs, &mut particles.springs)
        else {
            return;
        };
        timed(&mut self.stats, Stage::Springs, || {
            let kinds = particles.kind.as_deref();
            effects::adjust_springs(&ctx, set, &particles.pos, kinds, config);
            effects::apply_springs(set, &mut particles.pos, config, h, dt);
        });
    }

    /// The obstacles' boundary samples for the relaxation (timed as [`Stage::Obstacles`]),
    /// when a hook wants them and the relaxation is Jacobi. Returns whether it took them.
    fn sample_boundary(&mut self, hook: Option<&mut ObstacleHook<'_>>) -> bool {
        let Some(hook) = hook.filter(|o| o.obstacles.wants_boundary()) else {
            return false;
        };
        if self.params.relaxation != Relaxation::Jacobi {
            return false;
        }
        let (params, particles, grid) = (&self.params, &self.particles, &self.grid);
        let (boundary, spacing) = (&mut self.boundary, self.rest_spacing);
        timed(&mut self.stats, Stage::Obstacles, || {
            boundary.begin(particles.len());
            hook.obstacles.boundary(BoundaryView {
                positions: &particles.pos,
                previous: &particles.prev,
                grid,
                params,
                index: hook.index,
                count: hook.count,
                boundary,
            });
            boundary.follow(&particles.pos, params.interaction_radius, spacing);
        });
        true
    }

    /// [`Stage::Relax`]: double density relaxation (Algorithm 2) with the container walls'
    /// samples and, if `use_boundary`, the obstacles', in the configured
    /// [`Relaxation`] mode and with the uniform or per-particle pressure law.
    fn relax(&mut self, dt: f32, use_boundary: bool) {
        let ctx = pair_context(&self.neighbors, &self.params, dt);
        let params = &self.params;
        let h = params.interaction_radius;
        let (particles, scratch) = (&mut self.particles, &mut self.scratch);
        let (pair_scratch, boundary) = (&mut self.pair_scratch, &mut self.boundary);
        let (walls, container) = (&mut self.walls, &self.container);
        let (ratio, spacing, uniform) = (self.tension_ratio, self.rest_spacing, self.uniform_law);
        let pressure_cache = &mut self.material_cache.pressure_laws;
        let k_c = self.rest_stiffness.at(dt);
        let effects = &params.effects;
        timed(&mut self.stats, Stage::Relax, || {
            // A substep's relaxation moves a particle by at most MAX_DISPLACEMENT·h.
            let reach = step::MAX_DISPLACEMENT * h;
            walls.build(&particles.pos, container, h, spacing, reach, params.gravity);
            walls.set_wet_ceilings(effects.stickiness.is_some());
            let walls = (!walls.is_empty()).then_some(&*walls);
            let per_particle = if effects.per_particle_pressure() {
                let kinds = particles.kind.as_deref();
                Materials::new(params, kinds, particles.temperature.as_deref()).pressures(
                    particles.len(),
                    ratio,
                    pressure_cache,
                );
                Some(&pressure_cache[..])
            } else {
                None
            };
            // One loop per kind of pressure law (a macro, not a closure over `dyn Fn`, so
            // each is compiled for its law and the uniform one reads no table).
            macro_rules! relax {
                ($material:expr) => {
                    match params.relaxation {
                        Relaxation::Jacobi => step::relax_jacobi_general(
                            &ctx,
                            particles,
                            params,
                            k_c,
                            scratch,
                            pair_scratch,
                            use_boundary.then_some(&mut *boundary),
                            walls,
                            $material,
                        ),
                        Relaxation::GaussSeidel => {
                            pair_scratch.forget_pressures();
                            step::relax_gauss_seidel_general(
                                &ctx, particles, params, k_c, walls, $material,
                            )
                        }
                    }
                };
            }
            match per_particle {
                None => relax!(|_| uniform),
                Some(laws) => relax!(|i| laws[i]),
            }
        });
    }

    /// [`Stage::Obstacles`]: the hook's collisions (Algorithm 6), after the relaxation.
    fn collide_obstacles(&mut self, hook: ObstacleHook<'_>, dt: f32, use_boundary: bool) {
        let (params, particles, grid) = (&self.params, &mut self.particles, &self.grid);
        let boundary = &self.boundary;
        timed(&mut self.stats, Stage::Obstacles, || {
            hook.obstacles.collide(SubstepView {
                positions: &mut particles.pos,
                previous: &particles.prev,
                grid,
                params,
                dt,
                index: hook.index,
                count: hook.count,
                boundary: use_boundary.then_some(boundary),
            })
        });
    }

    /// [`Stage::Collide`]: the container walls, and the stickiness to them (effect
    /// `stickiness`).
    fn collide_container(&mut self, dt: f32) {
        let (pos, prev) = (&mut self.particles.pos, &self.particles.prev);
        let (container, stick) = (&self.container, &self.params.effects.stickiness);
        timed(&mut self.stats, Stage::Collide, || {
            step::collide_container(pos, prev, container, dt);
            if let Some(stick) = stick {
                effects::stick_to_container(pos, container, stick, dt);
            }
        });
    }

    /// [`Stage::Velocity`] (Algorithm 1, lines 16–18), then the walls' shear
    /// ([`Container::with_drag`]).
    fn update_velocities(&mut self, dt: f32) {
        let p = &mut self.particles;
        let max_speed = self.params.max_speed;
        let (container, spacing) = (&self.container, self.rest_spacing);
        timed(&mut self.stats, Stage::Velocity, || {
            step::update_velocities(&mut p.vel, &p.pos, &p.prev, dt, max_speed);
            step::apply_wall_drag(&mut p.vel, &p.pos, container, spacing, dt);
        });
    }
}

/// The obstacles of one substep, as [`FluidWorld::step_with`] passes them on: the hook, and
/// which substep of how many this is.
struct ObstacleHook<'a> {
    obstacles: &'a mut dyn Obstacles,
    index: u32,
    count: u32,
}

/// Scratch of the temperature stage: the per-particle limiter scales and the new
/// temperatures (see [`effects::diffuse_temperature`]).
#[derive(Debug, Clone, Default)]
struct HeatScratch {
    scale: Vec<f32>,
    out: Vec<f32>,
}

impl HeatScratch {
    fn heap_bytes(&self) -> usize {
        (self.scale.capacity() + self.out.capacity()) * 4
    }
}

/// Per-particle material laws, when several liquids or temperature give each particle its
/// own: the pressure laws `[k·ρ₀ + Pₜ, k, k_near, ρ₀]` (see
/// [`pressure_law`](crate::pressure_law)) and the viscosities `[σ, β]`.
#[derive(Debug, Clone, Default)]
struct MaterialCache {
    pressure_laws: Vec<[f32; 4]>,
    viscosities: Vec<[f32; 2]>,
}

impl MaterialCache {
    fn heap_bytes(&self) -> usize {
        self.pressure_laws.capacity() * 16 + self.viscosities.capacity() * 8
    }
}

/// What a substep's neighbour stages read: the lists, `h` and `dt`.
fn pair_context<'a>(
    neighbors: &'a Neighbors,
    params: &FluidParams,
    dt: f32,
) -> step::PairContext<'a> {
    step::PairContext {
        neighbors,
        h: params.interaction_radius,
        dt,
    }
}

#[inline]
fn timed<R>(stats: &mut StepStats, stage: Stage, f: impl FnOnce() -> R) -> R {
    let start = Stopwatch::start();
    let r = f();
    stats.stage_time[stage as usize] += start.elapsed();
    r
}
