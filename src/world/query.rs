//! Spatial queries on the liquid: which particles are in a box, a circle or (feature
//! `rapier`) a parry shape, and which is nearest to a point.
//!
//! The queries share one spatial hash of the particles' current positions, built by the
//! first query after anything moved them (a step, or [`FluidWorld::particles_mut`]): that
//! build is one pass over the particles (about the cost of the step's own hash stage,
//! ~12 ns per particle on the development VM), and every later query of the same frame
//! costs the cells it covers. Nothing is built, allocated or paid for while nobody asks.

use glam::Vec2;

use super::FluidWorld;
use crate::grid::SpatialHash;

/// The queries' spatial hash and whether it matches the current positions.
#[derive(Debug, Clone, Default)]
pub(crate) struct QueryIndex {
    grid: SpatialHash,
    /// The cell size it was built with (0: never built).
    cell: f32,
    /// Whether the positions may have changed since it was built.
    stale: bool,
    /// The particles' bounding box when it was built (`lo > hi` without particles).
    pub(super) bounds: (Vec2, Vec2),
    /// Scratch of the surface ray cast (the particles near a piece of the ray).
    pub(super) ray_scratch: Vec<usize>,
}

impl QueryIndex {
    /// Marks the hash out of date (the positions may have changed).
    #[inline]
    pub(crate) fn invalidate(&mut self) {
        self.stale = true;
    }
}

impl FluidWorld {
    /// Brings the queries' hash up to date if the positions may have changed since it was
    /// built.
    pub(super) fn refresh_query_grid(&mut self) {
        let h = self.params.interaction_radius;
        let q = &mut self.query;
        if q.stale || q.cell != h || q.cell == 0.0 {
            q.grid.build(&self.particles.pos, h);
            q.cell = h;
            q.stale = false;
            let mut b = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
            for p in &self.particles.pos {
                b = (b.0.min(*p), b.1.max(*p));
            }
            q.bounds = b;
        }
    }

    /// Calls `f(i)` for every particle whose position may lie in the finite box
    /// `min..=max` (callers test the exact shape), after
    /// [`refresh_query_grid`](Self::refresh_query_grid): the hash's cells of the box, or every
    /// particle when the box spans more cells than there are particles (also the case for
    /// boxes beyond the hash's `i32` cell range). Returns whether it visited every particle.
    pub(super) fn visit_box(&self, min: Vec2, max: Vec2, f: impl FnMut(usize)) -> bool {
        let n = self.particles.len();
        let cell = self.query.cell.max(f32::MIN_POSITIVE) as f64;
        let span = |lo: f32, hi: f32| (hi as f64 - lo as f64) / cell + 2.0;
        if span(min.x, max.x) * span(min.y, max.y) > n as f64 {
            (0..n).for_each(f);
            true
        } else {
            self.query.grid.for_each_in_rect(min, max, f);
            false
        }
    }

    /// The indices of the particles inside the box `min..=max` (bounds included), written
    /// to `out` (cleared first) in a deterministic order: cell by cell, ascending within a
    /// cell (ascending overall for a box wider than the liquid, which is one pass over the
    /// particles). An empty or non-finite box finds nothing. Allocates only if `out` must grow.
    ///
    /// Cost: the hash's cells that the box covers (the first query after a step, or after
    /// [`particles_mut`](Self::particles_mut), also rebuilds the queries' hash: one pass over
    /// the particles); a box wider than the liquid costs one pass over the particles.
    ///
    /// ```
    /// # use sph2d::{glam::Vec2, Container, FluidParams, FluidWorld};
    /// let walls = Container::aabb(Vec2::ZERO, Vec2::new(2.0, 2.0))?;
    /// let mut world = FluidWorld::new(FluidParams::default(), walls)?;
    /// world.particles_mut().spawn_block(Vec2::ZERO, Vec2::new(1.0, 0.5), 0.05)?;
    /// let mut found = Vec::new();
    /// world.particles_in_aabb(Vec2::new(0.0, 0.0), Vec2::new(0.2, 0.2), &mut found);
    /// assert_eq!(found.len(), 16); // a 4 × 4 corner of the lattice (it starts half a spacing in)
    /// # Ok::<(), sph2d::Error>(())
    /// ```
    pub fn particles_in_aabb(&mut self, min: Vec2, max: Vec2, out: &mut Vec<usize>) {
        out.clear();
        if !(min.is_finite() && max.is_finite()) || min.x > max.x || min.y > max.y {
            return;
        }
        self.refresh_query_grid();
        let pos = &self.particles.pos;
        self.visit_box(min, max, |i| {
            let p = pos[i];
            if p.x >= min.x && p.x <= max.x && p.y >= min.y && p.y <= max.y {
                out.push(i);
            }
        });
    }

    /// The indices of the particles within `radius` of `center` (distance `≤ radius`),
    /// written to `out` (cleared first) in the order of
    /// [`particles_in_aabb`](Self::particles_in_aabb). A negative or non-finite radius or
    /// centre finds nothing.
    ///
    /// ```
    /// # use sph2d::{glam::Vec2, Container, FluidParams, FluidWorld};
    /// # let walls = Container::aabb(Vec2::ZERO, Vec2::new(2.0, 2.0))?;
    /// # let mut world = FluidWorld::new(FluidParams::default(), walls)?;
    /// world.particles_mut().spawn(Vec2::new(1.0, 1.0), Vec2::ZERO)?;
    /// let mut near = Vec::new();
    /// world.particles_in_circle(Vec2::new(1.0, 1.05), 0.1, &mut near);
    /// assert_eq!(near, [0]);
    /// # Ok::<(), sph2d::Error>(())
    /// ```
    pub fn particles_in_circle(&mut self, center: Vec2, radius: f32, out: &mut Vec<usize>) {
        out.clear();
        if !(center.is_finite() && radius.is_finite()) || radius < 0.0 {
            return;
        }
        let r = Vec2::splat(radius);
        self.refresh_query_grid();
        let pos = &self.particles.pos;
        let r2 = radius as f64 * radius as f64;
        self.visit_box(center - r, center + r, |i| {
            if distance_squared(pos[i], center) <= r2 {
                out.push(i);
            }
        });
    }

    /// The particle nearest to `point` within `max_distance` (`f32::INFINITY` for no limit),
    /// as `(index, distance)`; the lowest index among equally near ones. `None` if there is
    /// none that near, or `point` is not finite.
    ///
    /// Cost: the cells of squares around `point` that double in size from `h` until one
    /// holds a particle (or covers `max_distance`), so a point in or near the liquid costs a
    /// few cells.
    ///
    /// ```
    /// # use sph2d::{glam::Vec2, Container, FluidParams, FluidWorld};
    /// # let walls = Container::aabb(Vec2::ZERO, Vec2::new(2.0, 2.0))?;
    /// # let mut world = FluidWorld::new(FluidParams::default(), walls)?;
    /// world.particles_mut().spawn(Vec2::new(0.5, 0.5), Vec2::ZERO)?;
    /// world.particles_mut().spawn(Vec2::new(1.5, 0.5), Vec2::ZERO)?;
    /// let (i, d) = world.nearest_particle(Vec2::new(1.2, 0.5), f32::INFINITY).unwrap();
    /// assert_eq!(i, 1);
    /// assert!((d - 0.3).abs() < 1e-6);
    /// # Ok::<(), sph2d::Error>(())
    /// ```
    pub fn nearest_particle(&mut self, point: Vec2, max_distance: f32) -> Option<(usize, f32)> {
        if !point.is_finite() || max_distance.is_nan() || max_distance < 0.0 {
            return None;
        }
        if self.particles.is_empty() {
            return None;
        }
        let h = self.params.interaction_radius;
        self.refresh_query_grid();
        let pos = &self.particles.pos;
        let limit = max_distance as f64 * max_distance as f64;
        let mut reach = h.min(max_distance);
        loop {
            // Every particle within `reach` of `point` lies in this square, so the best one
            // found within `reach` is the nearest of all.
            let mut best: Option<(usize, f64)> = None;
            let r = Vec2::splat(reach);
            let everything = self.visit_box(point - r, point + r, |i| {
                let d2 = distance_squared(pos[i], point);
                let better = match best {
                    None => true,
                    Some((j, b)) => d2 < b || (d2 == b && i < j),
                };
                if better {
                    best = Some((i, d2));
                }
            });
            let reach2 = reach as f64 * reach as f64;
            if let Some((i, d2)) = best {
                if d2 <= reach2 || everything {
                    return (d2 <= limit).then(|| (i, d2.sqrt() as f32));
                }
            }
            if everything || reach >= max_distance {
                return None;
            }
            reach = (2.0 * reach).min(max_distance);
        }
    }

    /// The indices of the particles inside `shape` placed at `pose` (parry's
    /// `Shape::contains_point`), written to `out` (cleared first), in the order of
    /// [`particles_in_aabb`](Self::particles_in_aabb): the particles in the shape's
    /// bounding box, each tested against the shape. For a rapier sensor, pass the
    /// collider's `shape()` and `position()`. A shape without a finite bounding box (a
    /// half-space) finds nothing.
    ///
    /// ```
    /// # use sph2d::{glam::Vec2, Container, FluidParams, FluidWorld};
    /// use parry2d::{math::Pose, shape::Ball};
    /// # let walls = Container::aabb(Vec2::ZERO, Vec2::new(2.0, 2.0))?;
    /// # let mut world = FluidWorld::new(FluidParams::default(), walls)?;
    /// world.particles_mut().spawn(Vec2::new(1.0, 1.0), Vec2::ZERO)?;
    /// let mut inside = Vec::new();
    /// let pose = Pose::translation(1.0, 0.9);
    /// world.particles_in_shape(&Ball::new(0.2), &pose, &mut inside);
    /// assert_eq!(inside, [0]);
    /// # Ok::<(), sph2d::Error>(())
    /// ```
    #[cfg(feature = "rapier")]
    pub fn particles_in_shape(
        &mut self,
        shape: &dyn parry2d::shape::Shape,
        pose: &parry2d::math::Pose,
        out: &mut Vec<usize>,
    ) {
        out.clear();
        let aabb = shape.compute_aabb(pose);
        let (min, max) = (
            Vec2::new(aabb.mins.x, aabb.mins.y),
            Vec2::new(aabb.maxs.x, aabb.maxs.y),
        );
        if !(min.is_finite() && max.is_finite()) {
            return;
        }
        self.refresh_query_grid();
        let pos = &self.particles.pos;
        self.visit_box(min, max, |i| {
            let p = pos[i];
            if shape.contains_point(pose, parry2d::math::Vector::new(p.x, p.y)) {
                out.push(i);
            }
        });
    }
}

/// `|a − b|²` in f64, so neither far coordinates nor huge radii overflow.
#[inline]
fn distance_squared(a: Vec2, b: Vec2) -> f64 {
    let (dx, dy) = ((a.x - b.x) as f64, (a.y - b.y) as f64);
    dx * dx + dy * dy
}
