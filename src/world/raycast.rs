//! Ray casts against the liquid: its rendered surface (the metaball isosurface the
//! renderer draws) or its particles as discs.

use glam::Vec2;

use super::FluidWorld;

/// Where a ray met the liquid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// The point hit. Unit: m.
    pub point: Vec2,
    /// The surface normal there, unit length, pointing out of the liquid (towards the
    /// ray's origin for a ray that arrives from outside).
    pub normal: Vec2,
    /// Distance from the origin along the ray. Unit: m.
    pub distance: f32,
    /// The particle hit ([`ray_cast_particles`](FluidWorld::ray_cast_particles)), or the
    /// one nearest the point ([`ray_cast_surface`](FluidWorld::ray_cast_surface)).
    pub particle: usize,
}

/// The liquid's surface as the renderer draws it: the level set `F(x) = threshold` of the
/// field `F(x) = Σ (1 − |x − pᵢ|²/R²)³` over the particles within `R = radius` (the splat of
/// `shaders/splat.wgsl`; the fields of `render::RenderConfig` of the same names).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Isosurface {
    /// The splat radius `R`. Unit: m. Default 0.1.
    pub radius: f32,
    /// The field value at the surface, in `(0, 64]`. Default 0.35.
    pub threshold: f32,
}

impl Default for Isosurface {
    fn default() -> Self {
        Self {
            radius: 0.1,
            threshold: 0.35,
        }
    }
}

impl Isosurface {
    /// The field and its gradient at `x` over the particles `near` of `pos`.
    fn field(&self, pos: &[Vec2], near: &[usize], x: Vec2) -> (f32, Vec2, usize) {
        let inv_r2 = 1.0 / (self.radius * self.radius);
        let (mut f, mut grad, mut best, mut best_d2) = (0.0f32, Vec2::ZERO, 0, f32::INFINITY);
        for &i in near {
            let d = x - pos[i];
            let s2 = d.length_squared() * inv_r2;
            if s2 < 1.0 {
                let u = 1.0 - s2;
                f += u * u * u;
                grad += (-6.0 * u * u * inv_r2) * d;
            }
            let d2 = d.length_squared();
            if d2 < best_d2 {
                (best, best_d2) = (i, d2);
            }
        }
        (f, grad, best)
    }
}

/// Steps of the surface march per splat radius: a feature thinner than `R/8` along the ray
/// (the edge of a lone particle's disc, grazed) may be missed.
const MARCH_STEPS_PER_RADIUS: f32 = 8.0;

impl FluidWorld {
    /// The first point where the ray from `origin` along `direction` (any length, not zero)
    /// enters the liquid's rendered surface `surface` (see [`Isosurface`]), within
    /// `max_distance`: what a player sees is what the ray hits. A ray that starts inside the
    /// liquid hits at distance 0. `None` if it hits nothing, or the input is not finite
    /// (`max_distance` may be `f32::INFINITY`: the ray is then cut where it leaves the
    /// liquid's bounding box).
    ///
    /// The field is sampled every `R/8` along the ray, and the crossing found by bisection
    /// to `R/1000`; the normal is the field's negative gradient there.
    ///
    /// Cost: the particles within `R` of the ray up to the hit (or to where it leaves the
    /// liquid's bounding box), about eight field evaluations per `R` of that length (and
    /// the queries' hash, see [`particles_in_aabb`](Self::particles_in_aabb)).
    ///
    /// ```
    /// # use sph2d::{glam::Vec2, Container, FluidParams, FluidWorld, Isosurface};
    /// # let walls = Container::aabb(Vec2::ZERO, Vec2::new(2.0, 2.0))?;
    /// # let mut world = FluidWorld::new(FluidParams::default(), walls)?;
    /// let s = world.params().rest_spacing();
    /// world.particles_mut().spawn_block(Vec2::ZERO, Vec2::new(2.0, 0.5), s)?;
    /// // Straight down from above: the surface is near the top row of particles.
    /// let hit = world
    ///     .ray_cast_surface(Vec2::new(1.0, 1.5), Vec2::NEG_Y, 2.0, Isosurface::default())
    ///     .unwrap();
    /// assert!((hit.point.y - 0.5).abs() < 0.05, "{}", hit.point);
    /// assert!(hit.normal.y > 0.9);
    /// # Ok::<(), sph2d::Error>(())
    /// ```
    pub fn ray_cast_surface(
        &mut self,
        origin: Vec2,
        direction: Vec2,
        max_distance: f32,
        surface: Isosurface,
    ) -> Option<RayHit> {
        let r = surface.radius;
        let shape_ok = surface.threshold > 0.0 && surface.threshold <= 64.0;
        let (dir, start, end) = self.begin_ray(origin, direction, max_distance, r, shape_ok)?;
        let mut near = std::mem::take(&mut self.query.ray_scratch);
        let hit = self.march_surface(origin, dir, start, end, surface, &mut near);
        self.query.ray_scratch = near;
        hit
    }

    /// The march of [`ray_cast_surface`](Self::ray_cast_surface) over `start..=end` along
    /// the unit `dir`, with `near` as the scratch of each piece's particles.
    fn march_surface(
        &self,
        origin: Vec2,
        dir: Vec2,
        start: f32,
        end: f32,
        surface: Isosurface,
        near: &mut Vec<usize>,
    ) -> Option<RayHit> {
        let r = surface.radius;
        let pos = &self.particles.pos;
        let step = r / MARCH_STEPS_PER_RADIUS;
        // The ray in pieces of length R from where it enters the liquid's box: each gathers
        // the particles within R of it once.
        let mut t0 = start;
        let mut prev: Option<(f32, f32)> = None;
        while t0 <= end {
            let t1 = (t0 + r).min(end);
            // From the last sample of the piece before, which a bisection may revisit.
            let (a, b) = (origin + dir * (t0 - step).max(0.0), origin + dir * t1);
            near.clear();
            let (lo, hi) = (a.min(b) - Vec2::splat(r), a.max(b) + Vec2::splat(r));
            self.visit_box(lo, hi, |i| near.push(i));
            if near.is_empty() {
                prev = None;
            } else {
                let mut t = t0;
                loop {
                    let (f, _, _) = surface.field(pos, near, origin + dir * t);
                    if f >= surface.threshold {
                        // Entered between the last sample and this one (or starts inside).
                        let (mut lo_t, mut hi_t) = match prev {
                            Some((pt, _)) => (pt, t),
                            None if t == 0.0 => (0.0, 0.0),
                            None => ((t - step).max(0.0), t),
                        };
                        // At most 24 halvings (R/8 down to below R/1000), and none once
                        // the interval is a single f32 step (far along a long ray).
                        for _ in 0..24 {
                            let mid = 0.5 * (lo_t + hi_t);
                            if hi_t - lo_t <= r * 1e-3 || mid <= lo_t || mid >= hi_t {
                                break;
                            }
                            if surface.field(pos, near, origin + dir * mid).0 >= surface.threshold {
                                hi_t = mid;
                            } else {
                                lo_t = mid;
                            }
                        }
                        let point = origin + dir * hi_t;
                        let (_, grad, particle) = surface.field(pos, near, point);
                        let normal = (-grad).try_normalize().unwrap_or(-dir);
                        return Some(RayHit {
                            point,
                            normal,
                            distance: hi_t,
                            particle,
                        });
                    }
                    prev = Some((t, f));
                    let next = (t + step).min(t1);
                    // `next <= t`: the step is below one f32 step at this distance.
                    if t >= t1 || next <= t {
                        break;
                    }
                    t = next;
                }
            }
            if t1 >= end || t1 <= t0 {
                break;
            }
            t0 = t1;
        }
        None
    }

    /// The first particle disc of radius `radius` (centred on each particle) that the ray
    /// from `origin` along `direction` meets within `max_distance`: cheaper than
    /// [`ray_cast_surface`](Self::ray_cast_surface) and exact for discs. A ray that starts
    /// inside a disc hits it at distance 0. The normal is the disc's, at the point hit.
    /// `None` for no hit or input that is not finite (`max_distance` may be infinite).
    ///
    /// ```
    /// # use sph2d::{glam::Vec2, Container, FluidParams, FluidWorld};
    /// # let walls = Container::aabb(Vec2::ZERO, Vec2::new(2.0, 2.0))?;
    /// # let mut world = FluidWorld::new(FluidParams::default(), walls)?;
    /// world.particles_mut().spawn(Vec2::new(1.0, 1.0), Vec2::ZERO)?;
    /// let hit = world.ray_cast_particles(Vec2::new(0.0, 1.0), Vec2::X, 5.0, 0.1).unwrap();
    /// assert_eq!(hit.particle, 0);
    /// assert!((hit.distance - 0.9).abs() < 1e-5 && hit.normal == Vec2::NEG_X);
    /// # Ok::<(), sph2d::Error>(())
    /// ```
    pub fn ray_cast_particles(
        &mut self,
        origin: Vec2,
        direction: Vec2,
        max_distance: f32,
        radius: f32,
    ) -> Option<RayHit> {
        let (dir, start, end) = self.begin_ray(origin, direction, max_distance, radius, true)?;
        let pos = &self.particles.pos;
        let piece = radius.max(self.params.interaction_radius);
        let mut t0 = start;
        loop {
            let t1 = (t0 + piece).min(end);
            let (a, b) = (origin + dir * t0, origin + dir * t1);
            let (lo, hi) = (
                a.min(b) - Vec2::splat(radius),
                a.max(b) + Vec2::splat(radius),
            );
            let mut best: Option<(f32, usize)> = None;
            self.visit_box(lo, hi, |i| {
                // |o + t·d − p|² = r²: t = b ± √(b² − c) with b = d·(p − o).
                let m = pos[i] - origin;
                let bq = dir.dot(m);
                let c = m.length_squared() - radius * radius;
                let disc = bq * bq - c;
                if disc < 0.0 {
                    return;
                }
                let t = if c <= 0.0 { 0.0 } else { bq - disc.sqrt() };
                if t >= 0.0 && t <= end {
                    let better = match best {
                        None => true,
                        Some((bt, bi)) => t < bt || (t == bt && i < bi),
                    };
                    if better {
                        best = Some((t, i));
                    }
                }
            });
            // A disc met in this piece (or starting before it) is the first on the ray:
            // every disc reaching the ray before `t1` lies in this piece's box or an earlier
            // one.
            if let Some((t, i)) = best {
                if t <= t1 {
                    let point = origin + dir * t;
                    let normal = (point - pos[i]).try_normalize().unwrap_or(-dir);
                    return Some(RayHit {
                        point,
                        normal,
                        distance: t,
                        particle: i,
                    });
                }
            }
            if t1 >= end || t1 <= t0 {
                return None;
            }
            t0 = t1;
        }
    }

    /// What both casts check and set up: the unit direction and the span of the ray to visit
    /// (see [`ray_span`](Self::ray_span)), after bringing the queries' hash up to date. `None`
    /// for a zero or non-finite direction, a non-finite origin, a NaN or negative
    /// `max_distance`, a `reach` that is not finite and positive, `shape_ok` false, no
    /// particles, or a ray that misses the liquid's box.
    fn begin_ray(
        &mut self,
        origin: Vec2,
        direction: Vec2,
        max_distance: f32,
        reach: f32,
        shape_ok: bool,
    ) -> Option<(Vec2, f32, f32)> {
        let dir = direction.try_normalize()?;
        let ok = shape_ok
            && origin.is_finite()
            && !max_distance.is_nan()
            && max_distance >= 0.0
            && reach.is_finite()
            && reach > 0.0;
        if !ok || self.particles.is_empty() {
            return None;
        }
        self.refresh_query_grid();
        let (start, end) = self.ray_span(origin, dir, max_distance, reach)?;
        Some((dir, start, end))
    }

    /// The part of a ray a cast visits: from where it enters the particles' bounding box
    /// (kept with the queries' hash) grown by `reach`, to `max_distance` or sooner where it
    /// leaves that box. `None` if the ray misses the box within `max_distance`.
    fn ray_span(
        &self,
        origin: Vec2,
        dir: Vec2,
        max_distance: f32,
        reach: f32,
    ) -> Option<(f32, f32)> {
        let (lo, hi) = self.query.bounds;
        let (lo, hi) = (lo - Vec2::splat(reach), hi + Vec2::splat(reach));
        // Slab test: the ray's parameter range inside the box.
        let (mut t_in, mut t_out) = (0.0f32, max_distance);
        for k in 0..2 {
            let (o, d) = (origin[k], dir[k]);
            if d == 0.0 {
                if o < lo[k] || o > hi[k] {
                    return None;
                }
            } else {
                let (a, b) = ((lo[k] - o) / d, (hi[k] - o) / d);
                t_in = t_in.max(a.min(b));
                t_out = t_out.min(a.max(b));
            }
        }
        (t_in <= t_out && t_out.is_finite()).then_some((t_in, t_out))
    }
}
