//! Emitters (spawn particles at a rate) and drains (remove particles in a region).

use glam::Vec2;

use crate::error::{check_finite_vec, check_state_vec, range, Error};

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
        range!("a rate" in closed(0, 1e7), "particles per second")
            .check("emitter.rate", self.rate)?;
        range!("a fraction of the rest density" in left_open(0, 10))
            .check("emitter.max_density", self.max_density)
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

/// The particles spawned so far in one frame's emission, hashed in cells of the crowding
/// radius, so that refusing a spot within that radius of an earlier spawn costs a few
/// look-ups instead of a pass over the whole burst (a burst at the maximum rate is 166,666
/// particles per 1/60 s frame: the pass made it quadratic, 19.8 s for one frame).
#[derive(Debug, Clone, Default)]
pub(crate) struct BurstCells {
    /// Cell → first spawn in it (an index into `next` and the spawn list).
    head: std::collections::HashMap<(i64, i64), u32>,
    /// Next spawn in the same cell, `u32::MAX` at the end.
    next: Vec<u32>,
    /// Spawn positions, in order.
    pos: Vec<Vec2>,
    inv_cell: f64,
    radius2: f32,
}

impl BurstCells {
    /// Empties the set for a frame whose spawns may not come closer than `radius`.
    pub(crate) fn begin(&mut self, radius: f32) {
        self.head.clear();
        self.next.clear();
        self.pos.clear();
        self.radius2 = radius * radius;
        // A radius of 0 (impossible for a valid spacing) degrades to one cell.
        self.inv_cell = if radius > 0.0 {
            1.0 / radius as f64
        } else {
            0.0
        };
    }

    fn cell(&self, p: Vec2) -> (i64, i64) {
        // `as i64` saturates, so far or non-finite spots still get a cell.
        (
            (p.x as f64 * self.inv_cell).floor() as i64,
            (p.y as f64 * self.inv_cell).floor() as i64,
        )
    }

    /// Whether an earlier spawn of this frame lies strictly within the radius of `p`. A
    /// spot within the radius lies in one of the 3×3 cells around `p`'s cell.
    pub(crate) fn crowded(&self, p: Vec2) -> bool {
        let (cx, cy) = self.cell(p);
        for dy in -1..=1i64 {
            for dx in -1..=1i64 {
                let key = (cx.saturating_add(dx), cy.saturating_add(dy));
                let mut k = self.head.get(&key).copied().unwrap_or(u32::MAX);
                while k != u32::MAX {
                    if (self.pos[k as usize] - p).length_squared() < self.radius2 {
                        return true;
                    }
                    k = self.next[k as usize];
                }
            }
        }
        false
    }

    /// Records a spawn at `p`.
    pub(crate) fn insert(&mut self, p: Vec2) {
        let k = self.pos.len() as u32;
        let slot = self.head.entry(self.cell(p)).or_insert(u32::MAX);
        self.next.push(*slot);
        *slot = k;
        self.pos.push(p);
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

    /// The hashed crowding check answers as the pass over every earlier spawn did.
    #[test]
    fn burst_cells_match_the_pairwise_check() {
        let mut cells = BurstCells::default();
        let radius = 0.02;
        cells.begin(radius);
        let mut spawned: Vec<Vec2> = Vec::new();
        let mut rng = crate::test_rng(7);
        let mut rand = || rng() as f32 / u32::MAX as f32;
        let (mut kept, mut refused) = (0, 0);
        for _ in 0..2000 {
            let p = Vec2::new(rand() - 0.5, rand() - 0.5) * 0.6;
            let pairwise = spawned
                .iter()
                .any(|q| (*q - p).length_squared() < radius * radius);
            assert_eq!(cells.crowded(p), pairwise, "{p}");
            if pairwise {
                refused += 1;
            } else {
                kept += 1;
                cells.insert(p);
                spawned.push(p);
            }
        }
        assert!(
            kept > 100 && refused > 100,
            "{kept} kept, {refused} refused"
        );
    }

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
