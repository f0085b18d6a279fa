//! The stages of one substep, in the order of Clavet, Beaudoin & Poulin 2005, Algorithm 1.
//! [`FluidWorld::step`](crate::FluidWorld::step) calls them in this order; each is a plain
//! function over the state it reads and writes, so a custom pipeline can call them too.
//!
//! Every stage that reads neighbours is a gather (see [`Relaxation`](crate::Relaxation)),
//! except the paper's sequential Gauss–Seidel relaxation, which is named as such.

mod boundary;
mod collide;
mod gravity;
mod predict;
mod relax;
mod velocity;
mod viscosity;

pub use crate::obstacles::{Boundary, BoundarySample};
pub use boundary::{BoundaryTable, WallSample, WallSamples};
pub use collide::{apply_wall_drag, collide_container};
pub use gravity::apply_gravity;
pub use predict::predict_positions;
pub use relax::{
    relax_gauss_seidel, relax_jacobi, relax_jacobi_with_boundary, PairScratch,
    BOUNDARY_STIFF_MIRROR, INCOMPRESSIBILITY_GAIN_MAX, MAX_DISPLACEMENT, PRESSURE_CARRY,
    WALL_TENSION_FLOOR,
};
pub(crate) use relax::{relax_gauss_seidel_general, relax_jacobi_general, RestStiffness};
pub use velocity::update_velocities;
pub use viscosity::apply_viscosity;

pub use crate::kernel::{coincident_direction, COINCIDENT_EPS2};

use crate::neighbors::Neighbors;

/// What every neighbour stage reads besides the particles' own arrays: this substep's
/// neighbour lists, the interaction radius and the substep's length. The positions are not
/// in it: the relaxation and the springs move them while the lists and `h` stay fixed.
///
/// ```
/// use sph2d::{step::PairContext, Neighbors};
/// let lists = Neighbors::new();
/// let ctx = PairContext { neighbors: &lists, h: 0.1, dt: 1.0 / 360.0 };
/// assert_eq!(ctx.neighbors.len(), 0);
/// ```
#[derive(Debug, Clone, Copy)]
pub struct PairContext<'a> {
    /// The neighbour lists, built for the particles the stage is given.
    pub neighbors: &'a Neighbors,
    /// Interaction radius `h` (the [`FluidParams::interaction_radius`] of the parameters a
    /// stage is given, if any). Unit: m.
    ///
    /// [`FluidParams::interaction_radius`]: crate::FluidParams::interaction_radius
    pub h: f32,
    /// The substep. Unit: s.
    pub dt: f32,
}
