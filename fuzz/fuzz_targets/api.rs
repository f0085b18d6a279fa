//! Fuzzes the public API with sequences of calls: spawns, parameter and effect changes,
//! containers (boxes, hand-made and constructed half-planes), the `*_mut` accessors,
//! emitters and drains, queries and ray casts, the grid's helpers, rapier bodies of random
//! shapes, poses and velocities (coupled steps, scan and broad phase), and steps. It checks
//! what the README promises:
//! - no call panics (bad input is an error value);
//! - after every successful step each particle is finite and inside the container;
//! - the particle count is what the calls and the step's report say (no particle is lost
//!   without being reported);
//! - a failed step changes nothing.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use sph2d::coupling::RapierCoupling;
use sph2d::effects::{
    ColorMixing, Drain, Emitter, EmitterShape, Liquid, Springs, Stickiness, Temperature,
};
use sph2d::glam::Vec2;
use sph2d::{Container, FluidParams, FluidWorld, HalfPlane, Isosurface, Relaxation};
use sph2d_rapier::prelude::{ColliderBuilder, PhysicsWorld, RigidBodyBuilder, Vector};

#[derive(Arbitrary, Debug)]
enum Op {
    Spawn(f32, f32, f32, f32),
    Block(f32, f32, f32, f32, f32),
    Disc(f32, f32, f32, f32),
    Step(f32),
    Param(u8, f32),
    Effect(u8, f32, f32),
    Walls(u8, f32, f32, f32, f32),
    RemoveIndices(Vec<u16>),
    RemoveRegion(f32, f32, f32, f32),
    SetVelocity(u16, f32, f32),
    SetPosition(u16, f32, f32),
    SetColumn(u8, u16, f32, f32),
    Template(u8, f32),
    AddEmitter(bool, f32, f32, f32, f32, f32),
    EditEmitter(u8, u8, f32),
    AddDrain(f32, f32, f32, f32),
    Query(u8, f32, f32, f32, f32, f32),
    Grid(f32, f32, f32, f32, f32),
    Body(u8, [f32; 7]),
    CoupledStep(f32, bool),
}

/// Keeps runs fast: no op may take the world past this many particles.
const MAX: usize = 3000;

fn v(x: f32, y: f32) -> Vec2 {
    Vec2::new(x, y)
}

fn set_param(p: &mut FluidParams, field: u8, v: f32) {
    match field % 16 {
        0 => p.interaction_radius = v,
        1 => p.rest_density = v,
        2 => p.stiffness = v,
        3 => p.near_stiffness = v,
        4 => p.viscosity_linear = v,
        5 => p.viscosity_quadratic = v,
        6 => p.gravity.x = v,
        7 => p.gravity.y = v,
        8 => p.substeps = v as u32,
        9 => p.relaxation_iterations = v as u32,
        10 => p.max_speed = v,
        11 => p.reorder_interval = v as u32,
        12 => p.adaptive_substeps = (v > 0.0).then_some(v),
        13 => p.neighbor_skin = v,
        14 => p.incompressibility = v,
        _ => {
            p.relaxation = if v > 0.0 {
                Relaxation::GaussSeidel
            } else {
                Relaxation::Jacobi
            }
        }
    }
}

/// Switches one effect on (with fields from the fuzzer) or off.
fn set_effect(p: &mut FluidParams, which: u8, a: f32, b: f32) {
    let e = &mut p.effects;
    let on = which & 0x80 == 0;
    match which % 5 {
        0 => {
            e.liquids = on.then(|| {
                let mut other = Liquid::from_params(p_base(), [a, b, 0.5, 1.0]);
                other.rest_density = a;
                other.stiffness = b;
                vec![Liquid::from_params(p_base(), [1.0; 4]), other]
            })
        }
        1 => {
            e.temperature = on.then_some(Temperature {
                diffusivity: a,
                expansion: b,
                ..Default::default()
            })
        }
        2 => {
            e.springs = on.then(|| Springs {
                stiffness: a,
                yield_ratio: b,
                ..Default::default()
            })
        }
        3 => {
            e.stickiness = on.then_some(Stickiness {
                strength: a,
                distance: b,
            })
        }
        _ => e.color_mixing = on.then_some(ColorMixing { rate: a }),
    }
}

fn p_base() -> &'static FluidParams {
    static BASE: std::sync::OnceLock<FluidParams> = std::sync::OnceLock::new();
    BASE.get_or_init(FluidParams::default)
}

fn walls(kind: u8, a: f32, b: f32, c: f32, d: f32) -> Option<Container> {
    let base = Container::aabb(Vec2::splat(-1.0), Vec2::splat(1.0)).ok()?;
    match kind % 4 {
        0 => Container::aabb(v(a, b), v(c, d)).ok(),
        // A hand-made wall: any normal and offset; the world must refuse the bad ones.
        1 => Some(base.with_half_plane(HalfPlane {
            normal: v(a, b),
            offset: c,
        })),
        2 => Some(base.with_half_plane(HalfPlane::new(v(a, b), v(c, d)).ok()?)),
        _ => Some(base.with_friction(a).ok()?.with_boundary_density(b > 0.0)),
    }
}

/// Adds a body of one of five shapes (box, ball, capsule, thin box, segment), kinematic or
/// dynamic, at a pose and with velocities from the fuzzer (bounded: rapier itself asserts
/// finite input, which is not what this target tests).
fn add_body(physics: &mut PhysicsWorld, kind: u8, f: [f32; 7]) {
    let [x, y, angle, vx, vy, w, size] = f;
    let ok = |v: f32, m: f32| v.is_finite() && v.abs() <= m;
    if !(ok(x, 5.0) && ok(y, 5.0) && ok(angle, 100.0) && ok(vx, 500.0) && ok(vy, 500.0)) {
        return;
    }
    if !(ok(w, 300.0) && size.is_finite() && (1e-3..=2.0).contains(&size)) {
        return;
    }
    let body = if kind & 8 == 0 {
        RigidBodyBuilder::kinematic_velocity_based()
    } else {
        RigidBodyBuilder::dynamic()
    }
    .translation(Vector::new(x, y))
    .rotation(angle)
    .linvel(Vector::new(vx, vy))
    .angvel(w)
    .build();
    let collider = match kind % 5 {
        0 => ColliderBuilder::cuboid(size, 0.3 * size),
        1 => ColliderBuilder::ball(size),
        2 => ColliderBuilder::capsule_y(size, 0.2 * size),
        3 => ColliderBuilder::cuboid(size, 0.01 * size),
        _ => ColliderBuilder::segment(
            Vector::new(-size, 0.0).into(),
            Vector::new(size, 0.0).into(),
        ),
    }
    .density(500.0 + 1000.0 * (kind >> 4) as f32)
    .build();
    let handle = physics.bodies.insert(body);
    physics
        .colliders
        .insert_with_parent(collider, handle, &mut physics.bodies);
}

/// The checks after every successful step: finite, inside, counted.
fn check_step(world: &FluidWorld, count: usize) {
    let p = world.particles();
    assert_eq!(p.len(), count);
    let tol = 1e-3 * world.params().interaction_radius.max(1.0);
    for (i, (x, u)) in p.positions().iter().zip(p.velocities()).enumerate() {
        assert!(x.is_finite() && u.is_finite(), "particle {i}: {x} {u}");
        assert!(
            world.container().contains(*x, tol),
            "particle {i} escaped: {x}"
        );
    }
    if let Some(t) = p.temperatures() {
        assert!(t.iter().all(|t| t.is_finite()), "temperature");
    }
}

fuzz_target!(|ops: Vec<Op>| {
    let walls0 = Container::aabb(Vec2::splat(-1.0), Vec2::splat(1.0))
        .unwrap()
        .with_friction(0.3)
        .unwrap();
    let mut world = FluidWorld::new(FluidParams::default(), walls0).unwrap();
    let mut count = 0usize;
    let mut out = Vec::new();
    let mut physics = PhysicsWorld::new();
    let mut coupling = RapierCoupling::new(Default::default()).unwrap();
    for op in ops.into_iter().take(48) {
        match op {
            Op::Spawn(x, y, vx, vy) => {
                if count < MAX && world.particles_mut().spawn(v(x, y), v(vx, vy)).is_ok() {
                    count += 1;
                }
            }
            Op::Block(x0, y0, x1, y1, s) => {
                // The counts in f64 from the components: an f32 area underflows to 0 for
                // thin blocks and let 16-million-particle spawns through.
                let (w, h) = (x1 as f64 - x0 as f64, y1 as f64 - y0 as f64);
                // As `spawn_block` counts them (its 1e-6 absorbs round-off at whole multiples).
                let (nx, ny) = ((w / s as f64 + 1e-6).floor(), (h / s as f64 + 1e-6).floor());
                if nx < 1.0 || ny < 1.0 {
                    // No lattice point: the call must return at once (a thin block with a
                    // tiny spacing used to loop ~2⁶⁴ times) and spawn nothing.
                    if let Ok(r) = world.particles_mut().spawn_block(v(x0, y0), v(x1, y1), s) {
                        assert!(r.is_empty(), "{} particles from a thin block", r.len());
                    }
                } else if (nx + 1.0) * (ny + 1.0) < MAX.saturating_sub(count) as f64 {
                    if let Ok(r) = world.particles_mut().spawn_block(v(x0, y0), v(x1, y1), s) {
                        count += r.len();
                    }
                }
            }
            Op::Disc(x, y, r, s) => {
                if (r as f64 / s as f64 + 1.0).powi(2) * 4.0 < MAX.saturating_sub(count) as f64 {
                    if let Ok(r) = world.particles_mut().spawn_disc(v(x, y), r, s) {
                        count += r.len();
                    }
                }
            }
            Op::Step(dt) => {
                let before = world.particles().state_hash();
                match world.step(dt) {
                    Ok(stats) => {
                        count = count + stats.emitted - stats.drained - stats.expired;
                        check_step(&world, count);
                    }
                    Err(_) => assert_eq!(world.particles().state_hash(), before),
                }
            }
            Op::Param(field, x) => {
                let mut p = world.params().clone();
                set_param(&mut p, field, x);
                let _ = world.set_params(p);
            }
            Op::Effect(which, a, b) => {
                let mut p = world.params().clone();
                set_effect(&mut p, which, a, b);
                let _ = world.set_params(p);
            }
            Op::Walls(kind, a, b, c, d) => {
                if let Some(w) = walls(kind, a, b, c, d) {
                    let old = world.container().clone();
                    if world.set_container(w).is_err() {
                        assert_eq!(world.container(), &old);
                    }
                }
            }
            Op::RemoveIndices(idx) => {
                let idx: Vec<usize> = idx.into_iter().map(usize::from).collect();
                if let Ok(n) = world.particles_mut().remove_indices(&idx) {
                    count -= n;
                }
            }
            Op::RemoveRegion(x0, y0, x1, y1) => {
                count -= world.particles_mut().remove_in_region(v(x0, y0), v(x1, y1));
            }
            Op::SetVelocity(i, vx, vy) => {
                if let Some(u) = world.particles_mut().velocities_mut().get_mut(i as usize) {
                    *u = v(vx, vy);
                }
            }
            Op::SetPosition(i, x, y) => {
                if let Some(p) = world.particles_mut().positions_mut().get_mut(i as usize) {
                    *p = v(x, y);
                }
            }
            Op::SetColumn(column, i, a, b) => {
                let p = world.particles_mut();
                let i = i as usize;
                match column % 5 {
                    0 => {
                        if let Some(t) = p.temperatures_mut().get_mut(i) {
                            *t = a;
                        }
                    }
                    1 => {
                        if let Some(k) = p.kinds_mut().get_mut(i) {
                            *k = a as u8;
                        }
                    }
                    2 => {
                        if let Some(c) = p.colors_mut().get_mut(i) {
                            *c = [a as u8, b as u8, 0, 255];
                        }
                    }
                    3 => {
                        if let Some(l) = p.lives_mut().get_mut(i) {
                            *l = [a, b];
                        }
                    }
                    _ => {
                        if let Some(t) = p.tags_mut().get_mut(i) {
                            *t = a as u32;
                        }
                    }
                }
            }
            Op::Template(field, x) => {
                let t = &mut world.particles_mut().template;
                match field % 3 {
                    0 => t.temperature = x,
                    1 => t.lifetime = x,
                    _ => t.kind = x as u8,
                }
            }
            Op::AddEmitter(segment, x, y, vx, vy, rate) => {
                let shape = if segment {
                    EmitterShape::Segment(v(x, y), v(x + 0.3, y))
                } else {
                    EmitterShape::Point(v(x, y))
                };
                // Rates within what a short run can hold.
                if let Ok(e) = Emitter::new(shape, v(vx, vy), rate.min(2e4)) {
                    let _ = world.add_emitter(e);
                }
            }
            Op::EditEmitter(k, field, x) => {
                if let Some(e) = world.emitters_mut().get_mut(k as usize) {
                    match field % 4 {
                        0 => e.rate = x,
                        1 => e.max_density = x,
                        2 => e.velocity.x = x,
                        _ => e.enabled = x > 0.0,
                    }
                }
            }
            Op::AddDrain(x0, y0, x1, y1) => {
                if let Ok(d) = Drain::new(v(x0, y0), v(x1, y1)) {
                    world.add_drain(d);
                }
            }
            Op::Query(kind, x, y, a, b, r) => {
                let n = world.particles().len();
                match kind % 5 {
                    0 => world.particles_in_aabb(v(x, y), v(a, b), &mut out),
                    1 => world.particles_in_circle(v(x, y), r, &mut out),
                    2 => {
                        if let Some((i, _)) = world.nearest_particle(v(x, y), r) {
                            assert!(i < n);
                        }
                    }
                    3 => {
                        let s = Isosurface {
                            radius: r,
                            ..Default::default()
                        };
                        if let Some(hit) = world.ray_cast_surface(v(x, y), v(a, b), 3.0, s) {
                            assert!(hit.point.is_finite() && hit.normal.is_finite());
                        }
                    }
                    _ => {
                        if let Some(hit) = world.ray_cast_particles(v(x, y), v(a, b), 3.0, r) {
                            assert!(hit.particle < n && hit.distance.is_finite());
                        }
                    }
                }
                assert!(out.iter().all(|&i| i < n));
                out.clear();
            }
            Op::Grid(h, x0, y0, x1, y1) => {
                let mut grid = sph2d::SpatialHash::new();
                let pos = world.particles().positions().to_vec();
                grid.build(&pos, h);
                let mut visited = 0;
                grid.for_each_in_rect(v(x0, y0), v(x1, y1), |i| {
                    assert!(i < pos.len());
                    visited += 1;
                });
                assert!(visited <= pos.len());
                let mut lists = sph2d::Neighbors::new();
                if h.is_finite() && h > 0.0 {
                    let _ = lists.build(&grid, &pos, h);
                }
            }
            Op::Body(kind, f) => {
                if physics.bodies.len() < 8 {
                    add_body(&mut physics, kind, f);
                }
            }
            Op::CoupledStep(dt, broad_phase) => {
                if !(dt.is_finite() && (1e-4..=0.1).contains(&dt)) {
                    continue;
                }
                physics.integration_parameters.dt = dt;
                physics.step();
                let before = world.particles().state_hash();
                let (bodies, colliders) = (&mut physics.bodies, &physics.colliders);
                let result = if broad_phase {
                    let bp = &physics.broad_phase;
                    coupling
                        .step_with_broad_phase(&mut world, dt, bodies, colliders, bp)
                        .map(|r| r.clone())
                } else {
                    coupling
                        .step(&mut world, dt, bodies, colliders)
                        .map(|r| r.clone())
                };
                match result {
                    Ok(_) => {
                        let stats = world.stats();
                        count = count + stats.emitted - stats.drained - stats.expired;
                        check_step(&world, count);
                    }
                    Err(_) => assert_eq!(world.particles().state_hash(), before),
                }
            }
        }
        assert_eq!(world.particles().len(), count);
    }
});
