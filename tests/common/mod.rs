//! Scenes and helpers shared by the integration tests.
#![allow(dead_code)]

#[cfg(feature = "rapier")]
pub mod rapier_scene;

use sph2d::glam::Vec2;
use sph2d::{Container, FluidParams, FluidWorld};

/// A small deterministic generator (xorshift64*), so tests need no extra crates.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [0, 1).
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }
}

/// The reference dam break: a `width × 2·width` column at rest spacing in the left corner
/// of a `4·width × 3·width` tank with friction 0.1.
pub fn dam_break(params: FluidParams, width: f32) -> FluidWorld {
    let spacing = params.rest_spacing();
    let tank = Container::aabb(Vec2::ZERO, Vec2::new(4.0 * width, 3.0 * width))
        .unwrap()
        .with_friction(0.1)
        .unwrap();
    let mut world = FluidWorld::new(params, tank).unwrap();
    world
        .particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(width, 2.0 * width), spacing)
        .unwrap();
    world
}

/// A pool released at rest: a `width × depth` block at rest spacing on the floor of a
/// `width × height` box without friction.
pub fn still_pool(params: FluidParams, width: f32, depth: f32, height: f32) -> FluidWorld {
    let spacing = params.rest_spacing();
    let walls = Container::aabb(Vec2::ZERO, Vec2::new(width, height)).unwrap();
    let mut world = FluidWorld::new(params, walls).unwrap();
    world
        .particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(width, depth), spacing)
        .unwrap();
    world
}

/// Panics with a useful message if any particle is non-finite or outside the container.
pub fn assert_valid(world: &FluidWorld, step: usize) {
    let tol = 1e-4 * world.params().interaction_radius;
    let p = world.particles();
    for (i, (x, v)) in p.positions().iter().zip(p.velocities()).enumerate() {
        assert!(
            x.is_finite() && v.is_finite(),
            "step {step}: particle {i} non-finite: x={x} v={v}"
        );
        assert!(
            world.container().contains(*x, tol),
            "step {step}: particle {i} escaped the container: {x}"
        );
    }
}

/// Mean kinetic energy per particle (per unit mass).
pub fn kinetic_energy(world: &FluidWorld) -> f32 {
    let v = world.particles().velocities();
    v.iter().map(|v| 0.5 * v.length_squared()).sum::<f32>() / v.len().max(1) as f32
}
