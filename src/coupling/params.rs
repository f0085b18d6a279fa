//! [`CouplingParams`]: the settings of a [`RapierCoupling`](super::RapierCoupling), their
//! defaults and their ranges.

use rapier2d::geometry::InteractionGroups;

use crate::effects::Stickiness;
use crate::error::{range, Error};

/// Largest [`CouplingParams::rapier_substeps`].
pub(super) const MAX_RAPIER_SUBSTEPS: u32 = 1024;

/// Settings of a [`RapierCoupling`](super::RapierCoupling).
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
    /// Whether a dynamic body answers the liquid within the frame (with
    /// [`two_way`](Self::two_way)): each substep's impulses change its velocity for the
    /// substeps after it, and the frame ends with the body moved where that motion took
    /// it (its pose set in rapier, its velocity given the frame's impulse). Off, the
    /// impulses reach the body only at the end of the frame, and a light floating body
    /// buzzes at the frame rate (measured, `tests/coupling.rs`: a box of 0.3 the liquid's
    /// density at 0.40 m/s rms with 4 substeps of 1 iteration, against 0.04 with it; with
    /// it, 0.03 m/s or less at every preset: `light_floating_box_rests_at_every_preset`
    /// measures 0.033, 0.029 and 0.016 at `Fast`, `Balanced` and `Accurate`). Within the frame the body moves by the
    /// liquid's impulses alone, with rapier's effective mass: joints and contacts with
    /// other bodies act on it at rapier's next step, which pulls a jointed or resting body
    /// back onto its constraint (turn this off for jointed mechanisms whose joints must
    /// hold exactly within the frame). Colliders keep rapier's pose until that step.
    /// Default: `true`.
    pub respond_in_frame: bool,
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
            respond_in_frame: true,
        }
    }
}

impl CouplingParams {
    /// Checks every field against its documented range.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        range!("a liquid mass per unit area" in left_open(0, 1e12), "1000 for water in kg/m²")
            .check("liquid_density", self.liquid_density)?;
        crate::container::FRICTION.check("friction", self.friction)?;
        range!("a fraction of the interaction radius" in left_open(0, 0.5))
            .check("skin", self.skin)?;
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
