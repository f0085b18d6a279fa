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
