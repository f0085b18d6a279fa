//! LiquidFun (Box2D 2.4 + LiquidFun, through `libliquidfun-sys`): one water particle group
//! filled from a box, a static tank of four box fixtures.

use crate::common::{self, Clock, Engine, Row, Schedule, A, FRAME_DT, GRAVITY, TANK_H, TANK_W};
use autocxx::prelude::{c_int, c_uint, WithinBox};
use libliquidfun_sys::box2d::ffi::{
    b2BodyDef, b2BodyType, b2ParticleSystem, b2ParticleSystemDef, b2PolygonShape, b2Shape, b2Vec2,
    b2World, CreateParticleGroupDef,
};
use std::pin::Pin;

/// LiquidFun's default stride (`b2_particleStride`): lattice spacing ÷ particle diameter.
const STRIDE_OVER_DIAMETER: f32 = 0.75;
/// The particle index is 16-bit in this build (`B2_USE_16_BIT_PARTICLE_INDICES`).
pub const MAX_PARTICLES: usize = 0x7FFF;

struct LiquidFun {
    world: Pin<Box<b2World>>,
    system: *mut b2ParticleSystem,
    iterations: i32,
}

impl Engine for LiquidFun {
    fn frame(&mut self) {
        self.world
            .as_mut()
            .Step(FRAME_DT, c_int(8), c_int(3), c_int(self.iterations));
    }

    fn positions(&self) -> Vec<[f32; 2]> {
        // SAFETY: `system` is owned by `world`, which lives as long as `self`; the position
        // buffer holds `GetParticleCount()` entries.
        unsafe {
            let system = &*self.system;
            let n = system.GetParticleCount().0.max(0) as usize;
            let buf = system.GetPositionBuffer1();
            if buf.is_null() {
                return Vec::new();
            }
            std::slice::from_raw_parts(buf, n)
                .iter()
                .map(|p| [p.x, p.y])
                .collect()
        }
    }
}

fn vec2(x: f32, y: f32) -> b2Vec2 {
    b2Vec2 { x, y }
}

/// Runs the dam break with about `target` particles, single-threaded. `None` when the
/// count exceeds LiquidFun's 16-bit particle index.
pub fn run(target: usize, schedule: Schedule, iterations_override: Option<i32>) -> Option<Row> {
    let nx = ((target as f64 / 2.0).sqrt().round() as usize).max(1);
    if 2 * nx * nx > MAX_PARTICLES {
        return None;
    }
    let stride = A / nx as f32;
    let radius = 0.5 * stride / STRIDE_OVER_DIAMETER;
    let diameter = 2.0 * radius;

    let gravity = vec2(0.0, -GRAVITY);
    let mut world = b2World::new(&gravity).within_box();

    // Static tank: four boxes just outside [0, 4a] × [0, 3a].
    let t = 0.25 * A;
    // SAFETY: the defs and shapes outlive the calls; the world owns what it creates.
    unsafe {
        let mut body_def = b2BodyDef::new().within_box();
        body_def.type_ = b2BodyType::b2_staticBody;
        let body = world.as_mut().CreateBody(&*body_def);
        let mut body = Pin::new_unchecked(&mut *body);
        let walls = [
            (-0.5 * t, 0.5 * TANK_H, 0.5 * t, 0.5 * TANK_H + t),
            (TANK_W + 0.5 * t, 0.5 * TANK_H, 0.5 * t, 0.5 * TANK_H + t),
            (0.5 * TANK_W, -0.5 * t, 0.5 * TANK_W + t, 0.5 * t),
            (0.5 * TANK_W, TANK_H + 0.5 * t, 0.5 * TANK_W + t, 0.5 * t),
        ];
        for (cx, cy, hx, hy) in walls {
            let mut shape = b2PolygonShape::new().within_box();
            shape.as_mut().SetAsBox1(hx, hy, &vec2(cx, cy), 0.0);
            let shape: &b2Shape = (*shape).as_ref();
            body.as_mut().CreateFixture1(shape, 0.0);
        }
    }

    // The particle system with LiquidFun's default coefficients.
    let system = unsafe {
        let mut def = b2ParticleSystemDef::new().within_box();
        def.radius = radius;
        world.as_mut().CreateParticleSystem(&*def)
    };
    // b2World::CalculateReasonableParticleIterations = b2CalculateParticleIterations(|g|,
    // smallest particle radius, dt).
    let recommended = world.CalculateReasonableParticleIterations(FRAME_DT).0;
    let iterations = iterations_override.unwrap_or(recommended);

    // The water group: a box whose lattice points (multiples of `stride` in its frame) are
    // the cell centres (i + ½, j + ½)·stride of the a × 2a column.
    unsafe {
        let mut shape = b2PolygonShape::new().within_box();
        shape.as_mut().SetAsBox1(
            0.5 * A,
            A,
            &vec2(0.5 * A - 0.5 * stride, A - 0.5 * stride),
            0.0,
        );
        let shape: &b2Shape = (*shape).as_ref();
        let group_def = CreateParticleGroupDef(
            c_uint(0), // b2_waterParticle
            c_uint(0),
            vec2(0.5 * stride, 0.5 * stride),
            0.0,
            vec2(0.0, 0.0),
            0.0,
            1.0,
            shape,
            stride,
            0.0,
        );
        let mut system = Pin::new_unchecked(&mut *system);
        system.as_mut().CreateParticleGroup(&*group_def);
        // `group_def` came from C++ `new`; it is a few bytes and is left to leak rather than
        // freed with the wrong allocator.
    }

    let mut engine = LiquidFun {
        world,
        system,
        iterations,
    };
    let setting = format!(
        "water group, r={radius:.4} m, {iterations} particle it. (b2CalculateParticleIterations: {recommended}), defaults, 1 thread"
    );
    Some(common::run(
        &mut engine,
        Clock::ThreadCpu,
        schedule,
        diameter,
        "LiquidFun",
        setting,
    ))
}
