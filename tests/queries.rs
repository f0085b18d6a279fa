//! The world's spatial queries against brute force: boxes, circles, shapes and the nearest
//! particle, on a flowing scene, after the positions change, and with bad input.

mod common;

use sph2d::glam::Vec2;
use sph2d::{FluidParams, FluidWorld};

/// A small deterministic generator (xorshift), for query shapes.
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A dam break in full flow: splashes, a front, particles at every density.
fn flowing() -> FluidWorld {
    let mut world = common::dam_break(FluidParams::default(), 0.6);
    for _ in 0..40 {
        world.step(1.0 / 60.0).unwrap();
    }
    world
}

fn sorted(mut v: Vec<usize>) -> Vec<usize> {
    v.sort_unstable();
    v
}

#[test]
fn boxes_and_circles_find_exactly_what_a_scan_finds() {
    let mut world = flowing();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut out = Vec::new();
    let (mut boxes_hit, mut circles_hit) = (0, 0);
    for _ in 0..200 {
        let c = Vec2::new(rng.unit() * 2.6 - 0.1, rng.unit() * 1.9 - 0.1);
        let half = Vec2::new(rng.unit(), rng.unit()) * 0.5;
        let (min, max) = (c - half, c + half);
        world.particles_in_aabb(min, max, &mut out);
        let scan: Vec<usize> = (0..world.particles().len())
            .filter(|&i| {
                let p = world.particles().positions()[i];
                p.x >= min.x && p.x <= max.x && p.y >= min.y && p.y <= max.y
            })
            .collect();
        boxes_hit += usize::from(!scan.is_empty());
        assert_eq!(sorted(out.clone()), scan, "box {min} {max}");
        let r = rng.unit() * 0.6;
        world.particles_in_circle(c, r, &mut out);
        let scan: Vec<usize> = (0..world.particles().len())
            .filter(|&i| {
                let d = world.particles().positions()[i] - c;
                (d.x as f64).powi(2) + (d.y as f64).powi(2) <= (r as f64).powi(2)
            })
            .collect();
        circles_hit += usize::from(!scan.is_empty());
        assert_eq!(sorted(out.clone()), scan, "circle {c} {r}");
    }
    // The shapes really met the liquid, most of the time.
    assert!(
        boxes_hit > 50 && circles_hit > 50,
        "{boxes_hit} {circles_hit}"
    );
}

#[test]
fn queries_see_positions_changed_after_the_last_query() {
    let mut world = flowing();
    let mut out = Vec::new();
    let far = Vec2::new(2.3, 1.7);
    world.particles_in_circle(far, 0.01, &mut out);
    assert!(out.is_empty());
    // Moved by hand: the next query sees it.
    world.particles_mut().positions_mut()[7] = far;
    world.particles_in_circle(far, 0.01, &mut out);
    assert_eq!(out, [7]);
    // Moved by a step: the query follows the new positions, not the hash's old ones.
    world.step(1.0 / 60.0).unwrap();
    let p = world.particles().positions()[7];
    world.particles_in_circle(p, 0.0, &mut out);
    assert!(out.contains(&7), "{out:?}");
    // Spawned and removed particles.
    let n = world.particles_mut().spawn(far, Vec2::ZERO).unwrap();
    world.particles_in_circle(far, 1e-3, &mut out);
    assert!(out.contains(&n));
    world.particles_mut().remove_indices(&[n]).unwrap();
    world.particles_in_aabb(Vec2::splat(-10.0), Vec2::splat(10.0), &mut out);
    assert_eq!(out.len(), world.particles().len());
}

#[test]
fn nearest_particle_matches_a_scan() {
    let mut world = flowing();
    let mut rng = Rng(42);
    for _ in 0..300 {
        // Points in and far outside the liquid.
        let q = Vec2::new(rng.unit() * 8.0 - 3.0, rng.unit() * 6.0 - 2.0);
        let (i, d) = world.nearest_particle(q, f32::INFINITY).unwrap();
        let pos = world.particles().positions();
        let best = (0..pos.len())
            .min_by(|&a, &b| {
                let (da, db) = (pos[a].distance_squared(q), pos[b].distance_squared(q));
                da.partial_cmp(&db).unwrap().then(a.cmp(&b))
            })
            .unwrap();
        assert_eq!(
            pos[i].distance_squared(q),
            pos[best].distance_squared(q),
            "{q}"
        );
        assert!((d - pos[best].distance(q)).abs() <= 1e-5 * (1.0 + d), "{q}");
        // A limit below the distance finds nothing; at the distance it finds it.
        assert_eq!(world.nearest_particle(q, 0.99 * d), None);
        assert!(world.nearest_particle(q, d * 1.0001 + 1e-6).is_some());
    }
}

#[test]
fn nearest_particle_breaks_ties_by_index_and_handles_edge_cases() {
    let walls = sph2d::Container::aabb(Vec2::splat(-2.0), Vec2::splat(2.0)).unwrap();
    let mut world = FluidWorld::new(FluidParams::default(), walls).unwrap();
    assert_eq!(world.nearest_particle(Vec2::ZERO, f32::INFINITY), None);
    let p = world.particles_mut();
    p.spawn(Vec2::new(0.5, 0.0), Vec2::ZERO).unwrap();
    p.spawn(Vec2::new(-0.5, 0.0), Vec2::ZERO).unwrap();
    p.spawn(Vec2::new(0.0, 0.5), Vec2::ZERO).unwrap();
    assert_eq!(world.nearest_particle(Vec2::ZERO, 1.0), Some((0, 0.5)));
    assert_eq!(world.nearest_particle(Vec2::NAN, 1.0), None);
    assert_eq!(world.nearest_particle(Vec2::ZERO, f32::NAN), None);
    assert_eq!(world.nearest_particle(Vec2::ZERO, -1.0), None);
    assert_eq!(world.nearest_particle(Vec2::ZERO, 0.0), None);
    // From very far away the search widens until it finds the liquid.
    let (i, _) = world
        .nearest_particle(Vec2::new(1e30, 0.0), f32::INFINITY)
        .unwrap();
    assert_eq!(i, 0);
}

#[test]
fn bad_query_shapes_find_nothing() {
    let mut world = flowing();
    let mut out = vec![1, 2, 3];
    world.particles_in_aabb(Vec2::NAN, Vec2::ONE, &mut out);
    assert!(out.is_empty());
    world.particles_in_aabb(Vec2::ONE, Vec2::ZERO, &mut out);
    assert!(out.is_empty());
    world.particles_in_circle(Vec2::new(0.3, 0.3), -1.0, &mut out);
    assert!(out.is_empty());
    world.particles_in_circle(Vec2::new(0.3, 0.3), f32::INFINITY, &mut out);
    assert!(out.is_empty());
    world.particles_in_aabb(Vec2::splat(f32::MIN), Vec2::splat(f32::MAX), &mut out);
    assert_eq!(out.len(), world.particles().len());
}

#[cfg(feature = "rapier")]
#[test]
fn shapes_find_exactly_what_a_scan_finds() {
    use parry2d::math::{Pose, Vector};
    use parry2d::shape::{Ball, Cuboid, Shape, Triangle};
    let mut world = flowing();
    let mut out = Vec::new();
    let shapes: [Box<dyn Shape>; 3] = [
        Box::new(Cuboid::new(Vector::new(0.3, 0.1))),
        Box::new(Ball::new(0.25)),
        Box::new(Triangle::new(
            Vector::new(0.0, 0.0),
            Vector::new(0.5, 0.1),
            Vector::new(0.1, 0.4),
        )),
    ];
    let mut hits = 0;
    for (k, shape) in shapes.iter().enumerate() {
        for step in 0..12 {
            let pose = Pose::new(
                Vector::new(0.2 + 0.15 * step as f32, 0.1 + 0.05 * k as f32),
                0.4 * step as f32,
            );
            world.particles_in_shape(shape.as_ref(), &pose, &mut out);
            let scan: Vec<usize> = (0..world.particles().len())
                .filter(|&i| {
                    let p = world.particles().positions()[i];
                    shape.contains_point(&pose, Vector::new(p.x, p.y))
                })
                .collect();
            hits += usize::from(!scan.is_empty());
            assert_eq!(sorted(out.clone()), scan, "shape {k} at {step}");
        }
    }
    assert!(hits > 12, "{hits}");
}

/// The field of the renderer's splats at `x`, over every particle (brute force).
fn field(world: &FluidWorld, s: sph2d::Isosurface, x: Vec2) -> f32 {
    world
        .particles()
        .positions()
        .iter()
        .map(|p| {
            let s2 = (x - *p).length_squared() / (s.radius * s.radius);
            if s2 < 1.0 {
                (1.0 - s2).powi(3)
            } else {
                0.0
            }
        })
        .sum()
}

#[test]
fn particle_ray_casts_find_the_first_disc_a_scan_finds() {
    let mut world = flowing();
    let mut rng = Rng(7);
    let radius = 0.03;
    let mut hits = 0;
    for _ in 0..300 {
        let origin = Vec2::new(rng.unit() * 4.0 - 0.7, rng.unit() * 3.0 - 0.5);
        // Normalised as the cast normalises it, so the scan's arithmetic is the same.
        let dir = Vec2::from_angle(rng.unit() * std::f32::consts::TAU)
            .try_normalize()
            .unwrap();
        let max = if rng.unit() < 0.5 { f32::INFINITY } else { 1.5 };
        let got = world.ray_cast_particles(origin, dir, max, radius);
        let pos = world.particles().positions();
        // With the condition of `t` for a grazing ray: `b² − c` cancels digits, and an
        // error of an ulp of `b²` in it moves `t` by that over `2√(b² − c)`.
        let mut best: Option<(f32, usize, f32)> = None;
        for (i, p) in pos.iter().enumerate() {
            let m = *p - origin;
            let b = dir.dot(m);
            let c = m.length_squared() - radius * radius;
            let disc = b * b - c;
            if disc < 0.0 {
                continue;
            }
            let t = if c <= 0.0 { 0.0 } else { b - disc.sqrt() };
            if t >= 0.0 && t <= max && best.is_none_or(|(bt, bi, _)| t < bt || (t == bt && i < bi))
            {
                let slack = 4.0 * f32::EPSILON * (b * b).max(c.abs()) / disc.sqrt().max(1e-12);
                best = Some((t, i, slack.min(radius)));
            }
        }
        match (got, best) {
            (None, None) => {}
            (Some(h), Some((t, i, slack))) => {
                hits += 1;
                assert_eq!(h.particle, i, "{origin} {dir}");
                assert!(
                    (h.distance - t).abs() <= 1e-4 + slack,
                    "{origin} {dir}: {} vs {t}",
                    h.distance
                );
                assert!((h.point - (origin + dir * t)).length() < 2e-4 + slack);
                assert!((h.normal.length() - 1.0).abs() < 1e-4);
            }
            (g, b) => panic!("{origin} {dir} {max}: got {g:?}, scan {b:?}"),
        }
    }
    assert!(hits > 50, "{hits} hits");
}

#[test]
fn surface_ray_casts_stop_where_the_rendered_field_crosses_its_threshold() {
    let mut world = flowing();
    let s = sph2d::Isosurface::default();
    let mut rng = Rng(11);
    let mut hits = 0;
    for _ in 0..150 {
        let origin = Vec2::new(rng.unit() * 4.0 - 0.7, rng.unit() * 3.0 - 0.5);
        let dir = Vec2::from_angle(rng.unit() * std::f32::consts::TAU);
        let got = world.ray_cast_surface(origin, dir, f32::INFINITY, s);
        // Brute force on the same samples, every R/8 from the origin over 8 m.
        let step = s.radius / 8.0;
        let first = (0..=(8.0 / step) as usize)
            .map(|k| k as f32 * step)
            .find(|&t| field(&world, s, origin + dir * t) >= s.threshold);
        match (got, first) {
            (None, None) => {}
            (Some(h), Some(t)) => {
                hits += 1;
                assert!(
                    h.distance <= t + 1e-4 && h.distance >= t - step - 1e-4,
                    "{origin} {dir}: hit at {}, the scan crosses by {t}",
                    h.distance
                );
                // On the surface, with the liquid ahead and none just before.
                let f = field(&world, s, h.point);
                assert!(f >= s.threshold * 0.999, "{f}");
                if h.distance > 0.0 {
                    let before = h.point - dir * (s.radius * 2e-3);
                    assert!(field(&world, s, before) < s.threshold * 1.001);
                    // The normal points back out of the liquid, against the ray.
                    assert!(h.normal.dot(dir) < 0.0, "{h:?}");
                }
            }
            (g, b) => panic!("{origin} {dir}: got {g:?}, scan {b:?}"),
        }
    }
    assert!(hits > 30, "{hits} hits");
}

#[test]
fn ray_cast_edge_cases() {
    let mut world = flowing();
    let s = sph2d::Isosurface::default();
    let inside = world.particles().positions()[0];
    let h = world.ray_cast_surface(inside, Vec2::X, 1.0, s).unwrap();
    assert_eq!(h.distance, 0.0);
    let h = world
        .ray_cast_particles(inside, Vec2::X, 1.0, 0.01)
        .unwrap();
    assert_eq!(h.distance, 0.0);
    // Away from the liquid, from above the tank.
    let above = Vec2::new(1.0, 10.0);
    assert!(world
        .ray_cast_surface(above, Vec2::Y, f32::INFINITY, s)
        .is_none());
    assert!(world
        .ray_cast_particles(above, Vec2::Y, f32::INFINITY, 0.02)
        .is_none());
    // Towards it, but stopping short.
    assert!(world.ray_cast_surface(above, Vec2::NEG_Y, 1.0, s).is_none());
    assert!(world
        .ray_cast_surface(above, Vec2::NEG_Y, 20.0, s)
        .is_some());
    // Bad input.
    assert!(world.ray_cast_surface(above, Vec2::ZERO, 20.0, s).is_none());
    assert!(world
        .ray_cast_surface(Vec2::NAN, Vec2::Y, 20.0, s)
        .is_none());
    assert!(world
        .ray_cast_particles(above, Vec2::NEG_Y, f32::NAN, 0.02)
        .is_none());
    assert!(world
        .ray_cast_particles(above, Vec2::NEG_Y, 20.0, -1.0)
        .is_none());
    let bad = sph2d::Isosurface {
        radius: 0.0,
        threshold: 0.35,
    };
    assert!(world
        .ray_cast_surface(above, Vec2::NEG_Y, 20.0, bad)
        .is_none());
}

#[test]
fn far_rays_end_and_hit() {
    // A pool 5 km along the ray: far past where R/1000 is below one f32 step.
    let mut world = FluidWorld::new(
        FluidParams {
            gravity: Vec2::ZERO,
            ..FluidParams::default()
        },
        sph2d::Container::unbounded(),
    )
    .unwrap();
    let s = world.params().rest_spacing();
    world
        .particles_mut()
        .spawn_block(Vec2::new(5000.0, 0.0), Vec2::new(5000.5, 0.5), s)
        .unwrap();
    let surface = sph2d::Isosurface::default();
    let from = Vec2::new(0.0, 0.25);
    let hit = world
        .ray_cast_surface(from, Vec2::X, f32::INFINITY, surface)
        .unwrap();
    assert!((hit.point.x - 5000.0).abs() < 0.1, "{hit:?}");
    let hit = world
        .ray_cast_particles(from, Vec2::X, f32::INFINITY, 0.5 * s)
        .unwrap();
    assert!((hit.point.x - 5000.0).abs() < 0.1, "{hit:?}");
    // Liquid spread over 4e6 m along the ray (two blocks far apart): the casts end.
    world
        .particles_mut()
        .spawn_block(Vec2::new(4e6, 0.0), Vec2::new(4e6 + 1.0, 0.5), s)
        .unwrap();
    let behind = Vec2::new(5001.0, 0.25);
    let _ = world.ray_cast_surface(behind, Vec2::X, f32::INFINITY, surface);
    let _ = world.ray_cast_particles(behind, Vec2::X, f32::INFINITY, 0.5 * s);
    // And from far beyond the liquid, back towards it.
    let back = world.ray_cast_particles(Vec2::new(1e7, 0.25), Vec2::NEG_X, f32::INFINITY, s);
    assert!(back.is_some());
}
