//! The renderer's golden scene (`tests/golden/dam_break.png`): a settled little dam break
//! drawn with speed colours and a rim, at 128×128 into an `Rgba8Unorm` target. One
//! definition for the native render tests (`tests/render.rs`) and the web page's golden mode
//! (`web/`, `?golden=1`), so that both compare the same picture against the same file.

use sph2d::glam::Vec2;
use sph2d::render::{Camera2d, ColorMode, RenderConfig};
use sph2d::{Container, FluidParams, FluidWorld};

/// Side of the golden image in pixels.
pub const SIZE: u32 = 128;

/// The target format: linear, so the comparison sees the shader's output as written.
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The liquid: a block spawned at rest spacing in a 1 m tank, stepped 20 frames of 1/60 s
/// (bitwise the same on any thread count and platform).
pub fn world() -> FluidWorld {
    let params = FluidParams::default();
    let tank = Container::aabb(Vec2::ZERO, Vec2::new(1.0, 1.0)).expect("a valid tank");
    let mut world = FluidWorld::new(params.clone(), tank).expect("default parameters");
    world
        .particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(0.3, 0.6), params.rest_spacing())
        .expect("a small block");
    for _ in 0..20 {
        world.step(1.0 / 60.0).expect("the golden scene steps");
    }
    world
}

/// How it is drawn.
pub fn config() -> RenderConfig {
    RenderConfig {
        radius: 0.06,
        color_mode: ColorMode::Speed {
            slow: [0.05, 0.2, 0.6, 1.0],
            fast: [0.8, 0.95, 1.0, 1.0],
            max_speed: 2.0,
        },
        clear: Some([0.0; 4]),
        ..RenderConfig::default()
    }
}

/// The camera: the tank, square.
pub fn camera() -> Camera2d {
    Camera2d::fit(Vec2::ZERO, Vec2::ONE, 1.0, 0.02).expect("a valid box")
}

/// Per-channel difference above which a pixel counts as different.
pub const PIXEL_TOLERANCE: u8 = 24;

/// Most pixels that may differ by more than [`PIXEL_TOLERANCE`], as a fraction.
pub const MAX_DIFFERING: f64 = 0.005;
