//! Emitters (spawn particles at a rate) and drains (remove particles in a region).

use glam::Vec2;

use crate::error::{check_finite_vec, check_range, check_state_vec, Error};

/// Where an [`Emitter`] spawns.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum EmitterShape {
    /// All particles from one point; a burst of several in one frame lines up behind the
    /// point, against the velocity, one spacing apart.
    Point(Vec2),
    /// Along a segment, at slots one particle spacing apart, filled in turn.
    Segment(Vec2, Vec2),
}

/// Spawns particles at a rate with a velocity, from a point or a segment.
///
/// It refuses to spawn where the liquid is already dense (a spot whose kernel density
/// exceeds `max_density` times the rest density), so a submerged or blocked emitter does
/// not build pressure; refused spawns are counted in
/// [`StepStats::emit_skipped`](crate::StepStats::emit_skipped). New particles get the
/// [`Particles::template`](crate::Particles::template) attributes.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Emitter {
    /// Where particles appear.
    pub shape: EmitterShape,
    /// Their initial velocity. Unit: m/s.
    pub velocity: Vec2,
    /// Particles per second. Range `[0, 1e7]`.
    pub rate: f32,
    /// Spawn only where the kernel density is below this fraction of the rest density.
    /// Default `0.5`. Range `(0, 10]`.
    pub max_density: f32,
    /// Whether it runs.
    pub enabled: bool,
    /// Fractional particles carried to the next frame.
    pub(crate) carry: f32,
    /// Next slot of a segment emitter.
    pub(crate) slot: u32,
}

impl Emitter {
    /// An enabled emitter with `max_density` 0.5.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] from [`validate`](Self::validate).
    pub fn new(shape: EmitterShape, velocity: Vec2, rate: f32) -> Result<Self, Error> {
        let e = Self {
            shape,
            velocity,
            rate,
            max_density: 0.5,
            enabled: true,
            carry: 0.0,
            slot: 0,
        };
        e.validate()?;
        Ok(e)
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field.
    pub fn validate(&self) -> Result<(), Error> {
        match self.shape {
            EmitterShape::Point(p) => check_state_vec("emitter.point", p)?,
            EmitterShape::Segment(a, b) => {
                check_state_vec("emitter.segment", a)?;
                check_state_vec("emitter.segment", b)?;
            }
        }
        check_state_vec("emitter.velocity", self.velocity)?;
        check_range(
            "emitter.rate",
            self.rate,
            0.0,
            true,
            1e7,
            "a rate in [0, 1e7] particles per second",
        )?;
        check_range(
            "emitter.max_density",
            self.max_density,
            0.0,
            false,
            10.0,
            "a fraction of the rest density in (0, 10]",
        )
    }

    /// The spots for the next `count` particles at `spacing`, advancing the slot counter.
    pub(crate) fn spots(&mut self, count: usize, spacing: f32, out: &mut Vec<Vec2>) {
        out.clear();
        match self.shape {
            EmitterShape::Point(p) => {
                // Without a velocity, a burst stacks upward instead of on one spot.
                let dir = self.velocity.try_normalize().unwrap_or(Vec2::NEG_Y);
                let back = -dir * spacing;
                out.extend((0..count).map(|k| p + back * k as f32));
            }
            EmitterShape::Segment(a, b) => {
                let slots = (((b - a).length() / spacing).floor() as u32).max(1);
                for _ in 0..count {
                    let t = (self.slot % slots) as f32 + 0.5;
                    out.push(a + (b - a) * (t / slots as f32));
                    self.slot = self.slot.wrapping_add(1);
                }
            }
        }
    }
}

/// Removes every particle that enters the rectangle `min..=max` at the end of each step;
/// removals are counted in [`StepStats::drained`](crate::StepStats::drained).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Drain {
    /// Lower corner. Unit: m.
    pub min: Vec2,
    /// Upper corner. Unit: m.
    pub max: Vec2,
}

impl Drain {
    /// A drain over `min..=max`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless both corners are finite and `min ≤ max`.
    pub fn new(min: Vec2, max: Vec2) -> Result<Self, Error> {
        check_finite_vec("drain.min", min)?;
        check_finite_vec("drain.max", max)?;
        if max.x < min.x || max.y < min.y {
            return Err(Error::InvalidParameter {
                name: "drain.max",
                value: max.x.min(max.y) as f64,
                expected: "a corner >= `min` on both axes",
            });
        }
        Ok(Self { min, max })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (review): a burst from a point emitter without velocity put every
    /// particle of the burst on one spot.
    #[test]
    fn burst_spots_are_a_spacing_apart_even_without_velocity() {
        for velocity in [Vec2::ZERO, Vec2::new(3.0, -1.0)] {
            let mut e =
                Emitter::new(EmitterShape::Point(Vec2::new(1.0, 2.0)), velocity, 600.0).unwrap();
            let mut spots = Vec::new();
            e.spots(10, 0.04, &mut spots);
            assert_eq!(spots.len(), 10);
            for i in 0..10 {
                for j in 0..i {
                    assert!(
                        (spots[i] - spots[j]).length() > 0.039,
                        "{velocity}: {i} {j}"
                    );
                }
            }
        }
        let mut e = Emitter::new(
            EmitterShape::Segment(Vec2::ZERO, Vec2::new(0.4, 0.0)),
            Vec2::NEG_Y,
            600.0,
        )
        .unwrap();
        let mut spots = Vec::new();
        e.spots(10, 0.04, &mut spots);
        for i in 0..10 {
            for j in 0..i {
                assert!((spots[i] - spots[j]).length() > 0.039, "segment: {i} {j}");
            }
        }
    }
}
