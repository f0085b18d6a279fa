//! Stickiness to walls (Clavet et al. 2005, §6).

use glam::Vec2;

use crate::container::Container;
use crate::error::{check_range, Error};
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
        check_range(
            "stickiness.strength",
            self.strength,
            0.0,
            true,
            1e9,
            "a stickiness strength in [0, 1e9] 1/s²",
        )?;
        check_range(
            "stickiness.distance",
            self.distance,
            0.0,
            false,
            1e6,
            "a reach in (0, 1e6] m",
        )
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
}

/// Pulls particles near the container walls toward them ([`Stickiness`]). A gather over
/// particles: each moves only itself.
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
        *x += pull;
    });
}
