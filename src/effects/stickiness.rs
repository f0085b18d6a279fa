//! Stickiness to walls (Clavet et al. 2005, §6).

use glam::Vec2;

use crate::container::Container;
use crate::error::{range, Error};
use crate::exec;

/// Stickiness: within `distance` of a wall, a particle is pulled toward it by the impulse
/// `I = −Δt·k_stick·d·(1 − d/d_stick)·n̂` (Clavet et al. 2005, §6), applied as a position
/// change `Δt·I`. Liquid then clings to walls and ceilings and drips off slowly.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Stickiness {
    /// Strength `k_stick`. Unit: 1/s². Default `20000`: holds a film of water under a
    /// ceiling against gravity. Range `[0, 1e9]`.
    pub strength: f32,
    /// Reach `d_stick`: particles farther than this from a wall are not pulled. Unit: m.
    /// Default `0.05` (half the default `h`). Range `(0, 1e6]`.
    pub distance: f32,
}

impl Default for Stickiness {
    fn default() -> Self {
        Self {
            strength: 20000.0,
            distance: 0.05,
        }
    }
}

impl Stickiness {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        range!("a stickiness strength" in closed(0, 1e9), "1/s²")
            .check("stickiness.strength", self.strength)?;
        range!("a reach" in left_open(0, 1e6), "m").check("stickiness.distance", self.distance)
    }

    /// The position change toward a wall at distance `d` along the wall's inward normal
    /// `n`, for a substep `dt`; zero outside `(0, distance)`. The pull is capped at `d/2`,
    /// so it never drags a particle through the wall.
    #[inline]
    pub fn pull(&self, d: f32, n: Vec2, dt: f32) -> Vec2 {
        if d > 0.0 && d < self.distance {
            let m = (dt * dt * self.strength * d * (1.0 - d / self.distance)).min(0.5 * d);
            -m * n
        } else {
            Vec2::ZERO
        }
    }

    /// Shortens a stickiness `pull` so that, for every surface given as `(d, n)` (the
    /// particle's distance `d` from it and its unit normal `n` toward the particle's side), the
    /// particle ends at least `d/2` from it: a surface the pull approaches by `−n·pull > d/2`
    /// scales the pull by `(d/2)/(−n·pull)` (never a division by zero: the divisor is
    /// positive). A particle on or behind a surface (`d ≤ 0`) is not pulled toward it at all.
    /// One surface alone never shortens its own pull ([`Stickiness::pull`] is capped at
    /// `d/2`), so the pull is unchanged unless several surfaces meet at an angle.
    pub(crate) fn limit_to_surfaces(
        pull: Vec2,
        surfaces: impl IntoIterator<Item = (f32, Vec2)>,
    ) -> Vec2 {
        let mut scale = 1.0f32;
        for (d, n) in surfaces {
            let approach = -n.dot(pull);
            // Round-off slack: a wall's own capped pull approaches it by `d/2` within an ulp.
            let room = 0.5 * d.max(0.0) * (1.0 + 1e-6);
            if approach > room {
                scale = scale.min(room / approach);
            }
        }
        if scale < 1.0 {
            pull * scale
        } else {
            pull
        }
    }
}

/// Pulls particles near the container walls toward them ([`Stickiness`]). A gather over
/// particles: each moves only itself.
///
/// The pulls of all walls within reach add up; the sum is then shortened (see
/// `Stickiness::limit_to_surfaces`) so that no wall's distance drops below half of what it was, so the
/// pass never takes a particle out of the container: in an obtuse corner or a polygon
/// container the pull toward one wall also approaches its neighbour, which that wall's own
/// cap (`d/2`) does not bound.
pub fn stick_to_container(pos: &mut [Vec2], container: &Container, stick: &Stickiness, dt: f32) {
    let planes = container.planes();
    if planes.is_empty() {
        return;
    }
    exec::update(pos, |_, x| {
        let mut pull = Vec2::ZERO;
        for wall in planes {
            pull += stick.pull(wall.distance(*x), wall.normal, dt);
        }
        if pull != Vec2::ZERO {
            pull = Stickiness::limit_to_surfaces(
                pull,
                planes.iter().map(|w| (w.distance(*x), w.normal)),
            );
        }
        *x += pull;
    });
}
