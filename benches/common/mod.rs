//! Scenes shared by the benchmarks.

use sph2d::glam::Vec2;
use sph2d::{Container, FluidParams, FluidWorld};

/// Settled depth of the benchmark pool, in metres (about 30 particle layers).
pub const POOL_DEPTH: f32 = 1.0;

/// The default substep at the default resolution: a frame of 1/60 s over
/// `FluidParams::default().substeps`.
#[allow(dead_code)]
pub fn substep_dt() -> f32 {
    1.0 / (60.0 * FluidParams::default().substeps as f32)
}

/// A dam break that has settled: a pool [`POOL_DEPTH`] deep and as wide as `n` particles
/// need, after one simulated second of settling. Default parameters except `substeps = 1`,
/// so one `step(substep_dt())` is exactly one default substep.
pub fn settled_pool(n: usize) -> FluidWorld {
    let params = FluidParams {
        substeps: 1,
        ..FluidParams::default()
    };
    let spacing = params.rest_spacing();
    let layers = (POOL_DEPTH / spacing).floor();
    let width = (n as f32 / layers).ceil() * spacing;
    let tank = Vec2::new(width, 3.0 * POOL_DEPTH);
    let second = (1.0 / substep_dt()).round() as usize;
    released(params, tank, Vec2::new(width, layers * spacing), second)
}

/// `params` in a tank of `size` with friction 0.1, a block of `block` at rest spacing in
/// its lower left corner, after `substeps` default substeps.
fn released(params: FluidParams, size: Vec2, block: Vec2, substeps: usize) -> FluidWorld {
    let spacing = params.rest_spacing();
    let tank = Container::aabb(Vec2::ZERO, size)
        .unwrap()
        .with_friction(0.1)
        .unwrap();
    let mut world = FluidWorld::new(params, tank).unwrap();
    world
        .particles_mut()
        .spawn_block(Vec2::ZERO, block, spacing)
        .unwrap();
    for _ in 0..substeps {
        world.step(substep_dt()).unwrap();
    }
    world
}

/// A dam break in full flow: a column of `n` particles, 1:2 (width:height), released in a
/// tank four columns wide and stepped for 0.3 s, when the front hits the far wall. Default
/// parameters except `substeps = 1` and the given neighbour skin.
#[allow(dead_code)]
pub fn flowing_dam_break(n: usize, neighbor_skin: f32) -> FluidWorld {
    let params = FluidParams {
        substeps: 1,
        neighbor_skin,
        ..FluidParams::default()
    };
    let width = (n as f32 / 2.0).sqrt() * params.rest_spacing();
    let tank = Vec2::new(4.0 * width, 3.0 * width);
    let flow = (0.3 / substep_dt()).round() as usize;
    released(params, tank, Vec2::new(width, 2.0 * width), flow)
}
