//! Two-way coupling with rigid-body engines (feature `rapier`).
//!
//! [`RapierCoupling`] makes every rapier collider collision geometry for the liquid and
//! returns the particles' impulses to the dynamic bodies, so bodies float, sink, push
//! liquid and are pushed by it.
//!
//! # References
//! - S. Clavet, P. Beaudoin, P. Poulin. *Particle-based Viscoelastic Fluid Simulation*.
//!   SCA 2005. §6 and Algorithm 6 (particle–body interaction: advance bodies, collision
//!   impulses `I = vₙ − μ·vₜ` to particles and bodies, extraction).

mod events;
mod hook;
mod motion;
mod params;
mod pieces;
mod rapier;
mod report;
mod resolve;
mod response;
mod select;
mod stick;

pub use self::events::{ColliderContact, SensorReport};
pub use self::params::CouplingParams;
pub use self::rapier::RapierCoupling;
pub use self::report::{CouplingReport, SkipReason, SkippedCollider};
