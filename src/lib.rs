//! # sph2d
//!
//! Real-time 2D particle liquids for games, after Clavet, Beaudoin & Poulin 2005,
//! "Particle-based Viscoelastic Fluid Simulation" (prediction–relaxation SPH): gravity,
//! viscosity impulses, predicted positions, double density relaxation, wall collisions and
//! velocity from positions, on a struct-of-arrays particle store with a compact spatial hash.
//! Stages run in parallel on rayon and give bitwise-identical results on any thread count.
//!
//! ## Quick start
//!
//! ```
//! use glam::Vec2;
//! use sph2d::{Container, FluidParams, FluidWorld};
//!
//! // A 2 m × 1 m tank with a 0.5 m × 1 m column of water on the left.
//! let params = FluidParams::default(); // metres; see FluidParams::scaled for pixels
//! let spacing = params.rest_spacing();
//! let tank = Container::aabb(Vec2::ZERO, Vec2::new(2.0, 1.0))?.with_friction(0.1)?;
//! let mut world = FluidWorld::new(params, tank)?;
//! let column = world.particles_mut().spawn_block(Vec2::ZERO, Vec2::new(0.5, 1.0), spacing)?;
//! println!("{} particles", column.len());
//!
//! for _frame in 0..30 {
//!     world.step(1.0 / 60.0)?; // four substeps of 1/240 s by default
//! }
//! let p = world.particles();
//! assert!(p.positions().iter().all(|x| x.x >= 0.0 && x.x <= 2.0 && x.y >= 0.0));
//! # Ok::<(), sph2d::Error>(())
//! ```
//!
//! ## Features
//!
//! | feature        | default | what it adds |
//! |----------------|---------|--------------|
//! | `parallel`     | yes     | stages run on rayon's thread pool (results identical without it) |
//! | `render`       | no      | module `render`: the wgpu metaball renderer and its WGSL shaders |
//! | `debug-render` | no      | the demo's overlays in `render` (implies `render`): `ShapeRenderer`, `TextOverlay` |
//! | `rapier`       | no      | module `coupling`: rapier2d colliders as geometry, two-way impulses |
//! | `serde`        | no      | `FluidWorld` saves and loads with serde, and continues bitwise |
//!
//! Run the step inside your own pool (`pool.install(|| world.step(dt))`) to choose the
//! thread count.
//!
//! ## Effects and rigid bodies
//!
//! [`effects`]: opt-in effects a scene enables in [`FluidParams::effects`] — several
//! liquids, temperature, elastic/plastic springs, stickiness — plus optional per-particle
//! attributes (colour, lifetime, tag) and emitters and drains. An effect that is off
//! costs nothing. With feature `rapier`, `coupling::RapierCoupling` makes rapier colliders
//! the liquid's collision geometry and returns its impulses to the bodies, through the
//! [`Obstacles`] hook of [`FluidWorld::step_with`].
//!
//! ## Accuracy and cost
//!
//! [`FluidParams::with_quality`] applies a [`Quality`] preset (substeps and relaxation
//! iterations) chosen from the measured error-against-cost front of the [`accuracy`]
//! scenes; [`FluidParams::adaptive_substeps`] bounds each substep's motion. The numbers are
//! in `docs/accuracy.md` (`cargo run --release --example accuracy`).
//!
//! ## Numerical guards
//!
//! Coincident particles get a deterministic separation direction
//! ([`step::COINCIDENT_EPS2`]); relaxation displacements are clamped
//! ([`step::MAX_DISPLACEMENT`]); relaxation and viscosity carry stability limiters that
//! only engage where the paper's explicit update would overshoot; neighbour rows are capped
//! at [`MAX_NEIGHBORS`]; positions and velocities beyond [`MAX_STATE_MAGNITUDE`] or not
//! finite make [`FluidWorld::step`] return an error without touching the state.
//!
//! ## Layout
//!
//! [`Particles`] → [`SpatialHash`] → [`Neighbors`] → [`step`] stages → [`Particles`];
//! [`FluidWorld::step`] lists the stages in the paper's order.
//!
//! # References
//! - S. Clavet, P. Beaudoin, P. Poulin. *Particle-based Viscoelastic Fluid Simulation*.
//!   SCA 2005. (Algorithm 1: the step; 2: double density relaxation; 5: viscosity; §6:
//!   collisions.)
//! - M. Teschner et al. *Optimized Spatial Hashing for Collision Detection of Deformable
//!   Objects*. VMV 2003. (The tile hash.)
//! - M. Ihmsen et al. *A Parallel SPH Implementation on Multi-Core CPUs*. CGF 2011.
//!   (Compact hashing, counting sort, z-order.)
//! - N. Akinci et al. *Versatile Rigid-Fluid Coupling for Incompressible SPH*. SIGGRAPH
//!   2012. (Boundary density of solids, [`step::BoundarySample`].)

#![warn(missing_docs)]

pub mod accuracy;
mod clock;
mod container;
#[cfg(feature = "rapier")]
pub mod coupling;
pub mod effects;
mod error;
mod exec;
mod grid;
mod handles;
mod kernel;
mod lanes;
mod neighbors;
mod obstacles;
mod params;
mod particles;
#[cfg(feature = "render")]
pub mod render;
pub mod step;
mod world;

/// Xorshift32 (Marsaglia 2003) for the unit tests' random inputs: the same stream from
/// the same seed on every platform.
#[cfg(test)]
pub(crate) fn test_rng(mut seed: u32) -> impl FnMut() -> u32 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        seed
    }
}

pub use container::{Container, HalfPlane};
pub use error::Error;
#[doc(hidden)]
pub use exec::force_baseline_kernels;
pub use grid::SpatialHash;
pub use handles::ParticleHandle;
pub use neighbors::{Neighbors, Row, RowIter, MAX_NEIGHBORS};
pub use obstacles::{BoundaryView, Obstacles, SubstepView};
pub use params::{
    lattice_density, lattice_sums, pressure_law, FluidParams, LatticeSums, Quality, Relaxation,
    DEFAULT_REST_DENSITY, MAX_RELAXATION_ITERATIONS, MAX_SUBSTEPS, REFERENCE_RADIUS_M,
};
pub use particles::{
    Particles, Template, DEFAULT_TEMPERATURE, MAX_PARTICLES, MAX_STATE_MAGNITUDE,
    MAX_TEMPERATURE_MAGNITUDE,
};
pub use world::{FluidWorld, Isosurface, RayHit, Stage, StepStats, MAX_FRAME_DT, MIN_FRAME_DT};

/// Re-export of the glam version this crate's API uses.
pub use glam;

/// The README's usage example, compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
