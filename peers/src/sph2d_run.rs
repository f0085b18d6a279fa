//! sph2d: a quality preset (`FluidParams::default().with_quality(q)`; Balanced is the
//! default), refined with `with_resolution`.

use crate::common::{self, Clock, Engine, Row, Schedule, A, TANK_H, TANK_W};
use sph2d::glam::Vec2;
use sph2d::{Container, FluidParams, FluidWorld, Quality};

/// Particles a `a × 2a` block at the rest spacing of `params` spawns (the floor formula of
/// `Particles::spawn_block`).
fn block_count(params: &FluidParams) -> usize {
    let s = params.rest_spacing() as f64;
    let nx = (A as f64 / s + 1e-6).floor();
    let ny = (2.0 * A as f64 / s + 1e-6).floor();
    (nx * ny) as usize
}

/// The resolution factor whose block count is nearest `target`.
pub fn factor_for(target: usize) -> f32 {
    let base = FluidParams::default();
    let n1 = block_count(&base) as f64;
    let f0 = (n1 / target as f64).sqrt();
    let mut best = (f0 as f32, usize::MAX);
    for k in 0..=400 {
        let f = (f0 * (0.9 + 0.2 * k as f64 / 400.0)) as f32;
        let d = block_count(&base.with_resolution(f)).abs_diff(target);
        if d < best.1 {
            best = (f, d);
        }
    }
    best.0
}

struct Sph2d {
    world: FluidWorld,
}

impl Engine for Sph2d {
    fn frame(&mut self) {
        self.world
            .step(common::FRAME_DT)
            .expect("sph2d step failed");
    }

    fn positions(&self) -> Vec<[f32; 2]> {
        self.world
            .particles()
            .positions()
            .iter()
            .map(|p| [p.x, p.y])
            .collect()
    }
}

/// Runs the dam break with about `target` particles at preset `quality` on a rayon pool of
/// `threads`.
pub fn run(target: usize, quality: Quality, threads: usize, schedule: Schedule) -> Row {
    let f = factor_for(target);
    let params = FluidParams::default()
        .with_quality(quality)
        .with_resolution(f);
    let h = params.interaction_radius;
    let setting = format!(
        "{quality:?} ×{f:.3}: h={h:.4} m, {} substeps, {} relax it., {} thread{}",
        params.substeps,
        params.relaxation_iterations,
        threads,
        if threads == 1 { "" } else { "s" }
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("rayon pool");
    pool.install(|| {
        let container = Container::aabb(Vec2::ZERO, Vec2::new(TANK_W, TANK_H)).expect("tank");
        let mut world = FluidWorld::new(params.clone(), container).expect("world");
        world
            .particles_mut()
            .spawn_block(Vec2::ZERO, Vec2::new(A, 2.0 * A), params.rest_spacing())
            .expect("spawn");
        let mut engine = Sph2d { world };
        let clock = if threads == 1 {
            Clock::ThreadCpu
        } else {
            Clock::Wall
        };
        common::run(&mut engine, clock, schedule, h, "sph2d", setting)
    })
}
