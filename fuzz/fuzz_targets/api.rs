//! Fuzzes the public API with sequences of spawn / parameter change / step / remove, and
//! checks after every successful step that every particle is finite and inside the
//! container and that the count matches what the calls reported.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use sph2d::glam::Vec2;
use sph2d::{Container, FluidParams, FluidWorld, Relaxation};

#[derive(Arbitrary, Debug)]
enum Op {
    Spawn(f32, f32, f32, f32),
    Block(f32, f32, f32, f32, f32),
    Disc(f32, f32, f32, f32),
    Step(f32),
    Param(u8, f32),
    RemoveIndices(Vec<u16>),
    RemoveRegion(f32, f32, f32, f32),
    SetVelocity(u16, f32, f32),
    SetPosition(u16, f32, f32),
}

/// Keeps runs fast: no op may take the world past this many particles.
const MAX: usize = 3000;

fn set_param(p: &mut FluidParams, field: u8, v: f32) {
    match field % 13 {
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
        _ => {
            p.relaxation = if v > 0.0 {
                Relaxation::GaussSeidel
            } else {
                Relaxation::Jacobi
            }
        }
    }
}

fuzz_target!(|ops: Vec<Op>| {
    let walls = Container::aabb(Vec2::splat(-1.0), Vec2::splat(1.0))
        .unwrap()
        .with_friction(0.3)
        .unwrap();
    let mut world = FluidWorld::new(FluidParams::default(), walls).unwrap();
    let mut count = 0usize;
    for op in ops.into_iter().take(48) {
        match op {
            Op::Spawn(x, y, vx, vy) => {
                if count < MAX
                    && world
                        .particles_mut()
                        .spawn(Vec2::new(x, y), Vec2::new(vx, vy))
                        .is_ok()
                {
                    count += 1;
                }
            }
            Op::Block(x0, y0, x1, y1, s) => {
                let area = ((x1 - x0) * (y1 - y0)).abs() as f64;
                if area / (s as f64 * s as f64) < MAX.saturating_sub(count) as f64 {
                    if let Ok(r) =
                        world
                            .particles_mut()
                            .spawn_block(Vec2::new(x0, y0), Vec2::new(x1, y1), s)
                    {
                        count += r.len();
                    }
                }
            }
            Op::Disc(x, y, r, s) => {
                if (r as f64 / s as f64).powi(2) * 4.0 < MAX.saturating_sub(count) as f64 {
                    if let Ok(r) = world.particles_mut().spawn_disc(Vec2::new(x, y), r, s) {
                        count += r.len();
                    }
                }
            }
            Op::Step(dt) => {
                if world.step(dt).is_ok() {
                    let p = world.particles();
                    assert_eq!(p.len(), count);
                    let tol = 1e-3 * world.params().interaction_radius.max(1.0);
                    for (i, (x, v)) in p.positions().iter().zip(p.velocities()).enumerate() {
                        assert!(x.is_finite() && v.is_finite(), "particle {i}: {x} {v}");
                        assert!(
                            world.container().contains(*x, tol),
                            "particle {i} escaped: {x}"
                        );
                    }
                }
            }
            Op::Param(field, v) => {
                let mut p = world.params().clone();
                set_param(&mut p, field, v);
                let _ = world.set_params(p);
            }
            Op::RemoveIndices(idx) => {
                let idx: Vec<usize> = idx.into_iter().map(usize::from).collect();
                if let Ok(n) = world.particles_mut().remove_indices(&idx) {
                    count -= n;
                }
            }
            Op::RemoveRegion(x0, y0, x1, y1) => {
                count -= world
                    .particles_mut()
                    .remove_in_region(Vec2::new(x0, y0), Vec2::new(x1, y1));
            }
            Op::SetVelocity(i, vx, vy) => {
                if let Some(v) = world.particles_mut().velocities_mut().get_mut(i as usize) {
                    *v = Vec2::new(vx, vy);
                }
            }
            Op::SetPosition(i, x, y) => {
                if let Some(p) = world.particles_mut().positions_mut().get_mut(i as usize) {
                    *p = Vec2::new(x, y);
                }
            }
        }
        assert_eq!(world.particles().len(), count);
    }
});
