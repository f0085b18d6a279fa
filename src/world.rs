//! [`FluidWorld`]: the particles, the walls and the solver state, and the step that runs
//! the stages of Clavet et al. 2005, Algorithm 1, in order.

use std::time::{Duration, Instant};

use glam::Vec2;

use crate::container::Container;
use crate::error::{check_range, Error};
use crate::grid::SpatialHash;
use crate::neighbors::Neighbors;
use crate::obstacles::{BoundaryView, Obstacles, SubstepView};
use crate::params::{FluidParams, Relaxation};
use crate::particles::Particles;
use crate::step;
use crate::step::Boundary;

/// Smallest accepted frame time. Below it `Δx/Δt` loses the velocity to f32 round-off.
/// Unit: s.
pub const MIN_FRAME_DT: f32 = 1e-6;
/// Largest accepted frame time; split longer pauses into several steps. Unit: s.
pub const MAX_FRAME_DT: f32 = 1.0;

/// A stage of the substep, in execution order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stage {
    /// Spatial hash rebuild, plus the periodic reorder of the particle arrays by cell.
    Hash,
    /// Neighbour-list (CSR) rebuild.
    Neighbors,
    /// Gravity.
    Gravity,
    /// Viscosity impulses.
    Viscosity,
    /// Save previous positions and predict.
    Predict,
    /// Double density relaxation.
    Relax,
    /// Collisions with [`Obstacles`] (only in [`FluidWorld::step_with`]).
    Obstacles,
    /// Container collisions.
    Collide,
    /// Velocity from positions.
    Velocity,
}

impl Stage {
    /// Every stage, in execution order.
    pub const ALL: [Stage; 9] = [
        Stage::Hash,
        Stage::Neighbors,
        Stage::Gravity,
        Stage::Viscosity,
        Stage::Predict,
        Stage::Relax,
        Stage::Obstacles,
        Stage::Collide,
        Stage::Velocity,
    ];

    /// Lower-case name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Hash => "hash",
            Stage::Neighbors => "neighbors",
            Stage::Gravity => "gravity",
            Stage::Viscosity => "viscosity",
            Stage::Predict => "predict",
            Stage::Relax => "relax",
            Stage::Obstacles => "obstacles",
            Stage::Collide => "collide",
            Stage::Velocity => "velocity",
        }
    }
}

/// What the last [`FluidWorld::step`] did and how long each stage took (summed over its
/// substeps; wall-clock, so noisy — benchmarks are the place for precise figures).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepStats {
    /// Wall-clock time per stage, indexed like [`Stage::ALL`].
    pub stage_time: [Duration; 9],
    /// Substeps run.
    pub substeps: u32,
    /// Directed neighbour pairs in the last substep.
    pub neighbor_pairs: usize,
    /// Particles whose neighbour list hit [`MAX_NEIGHBORS`](crate::MAX_NEIGHBORS) in the
    /// last substep (0 in any normal liquid).
    pub capped_particles: usize,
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
    relax_coeffs: Vec<[f32; 3]>,
    /// Boundary samples; allocated only when an obstacle hook uses them.
    boundary: Boundary,
    stats: StepStats,
    substeps_run: u64,
}

impl FluidWorld {
    /// An empty world with the given parameters and walls.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] from [`FluidParams::validate`].
    pub fn new(params: FluidParams, container: Container) -> Result<Self, Error> {
        params.validate()?;
        Ok(Self {
            params,
            container,
            particles: Particles::new(),
            grid: SpatialHash::new(),
            neighbors: Neighbors::new(),
            scratch: Vec::new(),
            relax_coeffs: Vec::new(),
            boundary: Boundary::new(),
            stats: StepStats::default(),
            substeps_run: 0,
        })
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
        Ok(())
    }

    /// The walls.
    pub fn container(&self) -> &Container {
        &self.container
    }

    /// Replaces the walls.
    pub fn set_container(&mut self, container: Container) {
        self.container = container;
    }

    /// The particles.
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// The particles, to spawn, remove or edit.
    pub fn particles_mut(&mut self) -> &mut Particles {
        &mut self.particles
    }

    /// Neighbour lists of the last substep, built from the positions it started from.
    /// Clavet et al. search at the predicted positions; building once per substep before the
    /// viscosity serves both stages, and a pair that closes from beyond `h` within one
    /// substep is seen at the next. Keep `speed·Δt` well below `h`
    /// ([`adaptive_substeps`](FluidParams::adaptive_substeps) does this).
    pub fn neighbors(&self) -> &Neighbors {
        &self.neighbors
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
            + (p.density.capacity() + p.near_density.capacity()) * 4
            + self.relax_coeffs.capacity() * 12
            + self.boundary.heap_bytes()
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
    pub fn step(&mut self, frame_dt: f32) -> Result<&StepStats, Error> {
        self.step_inner(frame_dt, None)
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
        self.stats = StepStats::default();
        let substeps = self.substeps_for(frame_dt);
        let dt = frame_dt / substeps as f32;
        for index in 0..substeps {
            let hook: Option<(&mut dyn Obstacles, u32, u32)> = match obstacles {
                Some(ref mut o) => Some((&mut **o, index, substeps)),
                None => None,
            };
            self.substep(dt, hook);
        }
        Ok(&self.stats)
    }

    /// One substep: the stages of Algorithm 1 in order, each timed.
    fn substep(&mut self, dt: f32, mut obstacles: Option<(&mut dyn Obstacles, u32, u32)>) {
        let params = &self.params;
        let h = params.interaction_radius;
        let stats = &mut self.stats;
        let particles = &mut self.particles;
        let (grid, neighbors, scratch) = (&mut self.grid, &mut self.neighbors, &mut self.scratch);
        let relax_coeffs = &mut self.relax_coeffs;
        let boundary = &mut self.boundary;
        scratch.resize(particles.len(), Vec2::ZERO);

        timed(stats, Stage::Hash, || {
            grid.build(&particles.pos, h);
            let interval = params.reorder_interval as u64;
            if interval > 0 && self.substeps_run.is_multiple_of(interval) {
                particles.permute(grid.sorted(), scratch);
                grid.build(&particles.pos, h);
            }
        });
        timed(stats, Stage::Neighbors, || {
            neighbors.build(grid, &particles.pos, h)
        });
        if params.gravity != Vec2::ZERO {
            timed(stats, Stage::Gravity, || {
                step::apply_gravity(&mut particles.vel, params.gravity, dt)
            });
        }
        if params.viscosity_linear > 0.0 || params.viscosity_quadratic > 0.0 {
            timed(stats, Stage::Viscosity, || {
                step::apply_viscosity(
                    &particles.pos,
                    &particles.vel,
                    scratch,
                    neighbors,
                    h,
                    params.viscosity_linear,
                    params.viscosity_quadratic,
                    dt,
                );
                std::mem::swap(&mut particles.vel, scratch);
            });
        }
        timed(stats, Stage::Predict, || {
            step::predict_positions(&mut particles.pos, &mut particles.prev, &particles.vel, dt)
        });
        let mut use_boundary = false;
        if let (Some((hook, index, count)), Relaxation::Jacobi) = (
            obstacles.as_mut().filter(|o| o.0.wants_boundary()),
            params.relaxation,
        ) {
            timed(stats, Stage::Obstacles, || {
                boundary.begin(particles.len());
                hook.boundary(BoundaryView {
                    positions: &particles.pos,
                    previous: &particles.prev,
                    grid,
                    params,
                    index: *index,
                    count: *count,
                    boundary,
                });
            });
            use_boundary = true;
        }
        timed(stats, Stage::Relax, || match params.relaxation {
            Relaxation::Jacobi if use_boundary => step::relax_jacobi_with_boundary(
                particles,
                neighbors,
                params,
                dt,
                scratch,
                relax_coeffs,
                boundary,
            ),
            Relaxation::Jacobi => {
                step::relax_jacobi(particles, neighbors, params, dt, scratch, relax_coeffs)
            }
            Relaxation::GaussSeidel => step::relax_gauss_seidel(particles, neighbors, params, dt),
        });
        if let Some((obstacles, index, count)) = obstacles {
            timed(stats, Stage::Obstacles, || {
                obstacles.collide(SubstepView {
                    positions: &mut particles.pos,
                    previous: &particles.prev,
                    grid,
                    params,
                    dt,
                    index,
                    count,
                    boundary: use_boundary.then_some(&*boundary),
                })
            });
        }
        timed(stats, Stage::Collide, || {
            step::collide_container(&mut particles.pos, &particles.prev, &self.container, dt)
        });
        timed(stats, Stage::Velocity, || {
            step::update_velocities(
                &mut particles.vel,
                &particles.pos,
                &particles.prev,
                dt,
                params.max_speed,
            )
        });
        stats.substeps += 1;
        stats.neighbor_pairs = neighbors.pair_count();
        stats.capped_particles = neighbors.capped();
        self.substeps_run += 1;
    }
}

#[inline]
fn timed<R>(stats: &mut StepStats, stage: Stage, f: impl FnOnce() -> R) -> R {
    let start = Instant::now();
    let r = f();
    stats.stage_time[stage as usize] += start.elapsed();
    r
}
