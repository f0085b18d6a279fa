//! Collision geometry beyond the [`Container`](crate::Container): the hook through which
//! moving bodies (for example rapier colliders, feature `rapier`) take part in every
//! substep.

use glam::Vec2;

use crate::grid::SpatialHash;
use crate::params::FluidParams;
use crate::step::Boundary;

/// What an [`Obstacles`] hook sees of one substep, after the relaxation moved the
/// particles to their predicted positions and before the container walls are applied.
///
/// A particle moved this substep along the segment `previous[i] → positions[i]`; the hook
/// moves `positions[i]` (and nothing else) to resolve collisions, and the step derives the
/// velocity from the result (`v = (x − xᵖʳᵉᵛ)/Δt`), so moving a particle by `Δx` changes its
/// momentum by `m·Δx/Δt`.
pub struct SubstepView<'a> {
    /// Predicted positions, to correct. Unit: m.
    pub positions: &'a mut [Vec2],
    /// Positions at the start of the substep. Unit: m.
    pub previous: &'a [Vec2],
    /// The spatial hash of `previous` (cell size `h·(1 + skin)`, see
    /// [`FluidParams::neighbor_skin`]), for finding particles near a shape with
    /// [`SpatialHash::for_each_in_rect`].
    pub grid: &'a SpatialHash,
    /// The fluid's parameters.
    pub params: &'a FluidParams,
    /// Substep length. Unit: s.
    pub dt: f32,
    /// Index of this substep within the frame, `0..count`.
    pub index: u32,
    /// Substeps in this frame.
    pub count: u32,
    /// This substep's boundary samples and how far they pushed each particle away from the
    /// solids ([`Boundary::push`]); `None` without boundary density this substep.
    pub boundary: Option<&'a Boundary>,
}

/// What an [`Obstacles`] hook sees before the relaxation of a substep, to report the solid
/// surfaces near each particle (boundary density, see
/// [`BoundarySample`](crate::step::BoundarySample)).
pub struct BoundaryView<'a> {
    /// Predicted positions (the relaxation starts from these). Unit: m.
    pub positions: &'a [Vec2],
    /// Positions at the start of the substep. Unit: m.
    pub previous: &'a [Vec2],
    /// The spatial hash of `previous`.
    pub grid: &'a SpatialHash,
    /// The fluid's parameters.
    pub params: &'a FluidParams,
    /// Index of this substep within the frame, `0..count`.
    pub index: u32,
    /// Substeps in this frame.
    pub count: u32,
    /// Empty on entry: [`set`](Boundary::set) a
    /// [`BoundarySample`](crate::step::BoundarySample) for each particle within
    /// `h` of a solid.
    pub boundary: &'a mut Boundary,
}

/// Collision geometry resolved in every substep of [`FluidWorld::step_with`]
/// (Clavet et al. 2005, §6 and Algorithm 6: particle–body collisions after the
/// relaxation).
///
/// [`FluidWorld::step_with`]: crate::FluidWorld::step_with
pub trait Obstacles {
    /// Whether [`boundary`](Self::boundary) should be called this substep (default
    /// `false`: no boundary samples are allocated or filled).
    fn wants_boundary(&self) -> bool {
        false
    }

    /// Before the relaxation, when [`wants_boundary`](Self::wants_boundary): sets the
    /// boundary samples of the particles near solid surfaces. Used with
    /// [`Relaxation::Jacobi`](crate::Relaxation::Jacobi) only.
    fn boundary(&mut self, view: BoundaryView<'_>) {
        let _ = view;
    }

    /// Resolves collisions of the particles with this geometry for one substep.
    fn collide(&mut self, substep: SubstepView<'_>);
}
