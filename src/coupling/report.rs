//! What a step of a [`RapierCoupling`](super::RapierCoupling) did: [`CouplingReport`], and
//! the colliders it left out ([`SkippedCollider`], [`SkipReason`]).

use glam::Vec2;
use rapier2d::geometry::ColliderHandle;

use super::events::ColliderContact;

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

/// What the last [`RapierCoupling::step`](super::RapierCoupling::step) did.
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
