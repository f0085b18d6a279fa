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

pub use boundary::{BoundaryTable, WallSample, WallSamples};
pub use crate::obstacles::{Boundary, BoundarySample};
pub use collide::collide_container;
pub use gravity::apply_gravity;
pub use predict::predict_positions;
pub use relax::{
    relax_gauss_seidel, relax_jacobi, relax_jacobi_with_boundary, RelaxCoeffs,
    BODY_INCOMPRESSIBILITY, BOUNDARY_STIFF_MIRROR, MAX_DISPLACEMENT, WALL_TENSION_FLOOR,
};
pub(crate) use relax::{relax_gauss_seidel_general, relax_jacobi_general, RestStiffness};
pub use velocity::update_velocities;
pub use viscosity::apply_viscosity;

pub use crate::kernel::{coincident_direction, COINCIDENT_EPS2};
