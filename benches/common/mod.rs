//! Scenes shared by the benchmarks.

use sph2d::effects::{Drain, Emitter, EmitterShape};
use sph2d::glam::Vec2;
use sph2d::{Container, FluidParams, FluidWorld, StepStats};

/// Settled depth of the benchmark pool, in metres (about 30 particle layers).
#[allow(dead_code)]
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
#[allow(dead_code)]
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

/// A frame, as games step: 1/60 s.
#[allow(dead_code)]
pub const FRAME: f32 = 1.0 / 60.0;

/// The scenes games run, for `benches/scenes.rs`: each a world at the default (Balanced)
/// parameters, stepped by frames of [`FRAME`], built for about `n` particles at the
/// default radius (the scene grows with `n`; the liquid stays the same).
#[allow(dead_code)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scene {
    /// A column `a` wide and `2a` high released against the left wall of a closed tank
    /// `4a × 3a`, from one second in: the surge, the impact on the far wall, the slosh.
    DamBreak,
    /// A jet falling from a segment into a tank holding a pool, drained at the far floor
    /// corner so the count stays near `n`: the splash of a waterfall, from two seconds in.
    Pour,
    /// A pool half as deep as its tank is wide under gravity that turns 30° left and right,
    /// switching every second, from two seconds in.
    Slosh,
}

#[allow(dead_code)]
impl Scene {
    /// Every scene.
    pub const ALL: [Scene; 3] = [Scene::DamBreak, Scene::Pour, Scene::Slosh];

    /// Its name in the benchmark ids.
    pub fn name(self) -> &'static str {
        match self {
            Scene::DamBreak => "dam-break",
            Scene::Pour => "pour",
            Scene::Slosh => "slosh",
        }
    }

    /// The world for about `n` particles with `params`, stepped to where timing starts
    /// (`frame` frames in; see [`Scene::gravity`]).
    pub fn build(self, n: usize, params: FluidParams) -> (FluidWorld, usize) {
        let s = params.rest_spacing();
        let g = params.gravity;
        let block = |w: f32, h: f32| Vec2::new((w / s).floor() * s, (h / s).floor() * s);
        let (mut world, frames) = match self {
            Scene::DamBreak => {
                let a = (n as f32 / 2.0).sqrt() * s;
                let tank = Container::aabb(Vec2::ZERO, Vec2::new(4.0 * a, 3.0 * a)).unwrap();
                let mut world = FluidWorld::new(params, tank).unwrap();
                let b = block(a, 2.0 * a);
                world.particles_mut().spawn_block(Vec2::ZERO, b, s).unwrap();
                (world, 60)
            }
            Scene::Pour => {
                // A pool of 0.85 n in a tank 2w × w, and a jet 0.1 w wide at 0.9 w that
                // brings the rest in (the drain takes about as much out).
                let w = (n as f32 * 0.85 / 0.5).sqrt() * s;
                let tank = Container::aabb(Vec2::ZERO, Vec2::new(2.0 * w, w)).unwrap();
                let mut world = FluidWorld::new(params, tank).unwrap();
                let b = block(2.0 * w, 0.25 * w);
                world.particles_mut().spawn_block(Vec2::ZERO, b, s).unwrap();
                let (y, x) = (0.9 * w, 0.3 * w);
                let jet = EmitterShape::Segment(Vec2::new(x, y), Vec2::new(x + 0.1 * w, y));
                let speed = 2.0;
                let rate = 0.1 * w / s * speed / s;
                let emitter = Emitter::new(jet, Vec2::new(0.0, -speed), rate).unwrap();
                world.add_emitter(emitter).unwrap();
                let corner = Vec2::new(1.9 * w, 0.0);
                world.add_drain(Drain::new(corner, corner + Vec2::splat(0.1 * w)).unwrap());
                (world, 120)
            }
            Scene::Slosh => {
                let w = (n as f32 / 0.5).sqrt() * s;
                let tank = Container::aabb(Vec2::ZERO, Vec2::new(w, w)).unwrap();
                let mut world = FluidWorld::new(params, tank).unwrap();
                let b = block(w, 0.5 * w);
                world.particles_mut().spawn_block(Vec2::ZERO, b, s).unwrap();
                (world, 120)
            }
        };
        for f in 0..frames {
            self.frame(&mut world, g, f);
        }
        (world, frames)
    }

    /// Steps `world` by the frame `index` of the scene (`g`: the gravity of its
    /// parameters), returning the frame's statistics.
    pub fn frame(self, world: &mut FluidWorld, g: Vec2, index: usize) -> StepStats {
        if self == Scene::Slosh {
            let angle = if (index / 60).is_multiple_of(2) {
                std::f32::consts::FRAC_PI_6
            } else {
                -std::f32::consts::FRAC_PI_6
            };
            let gravity = Vec2::from_angle(angle).rotate(g);
            if world.params().gravity != gravity {
                let params = FluidParams {
                    gravity,
                    ..world.params().clone()
                };
                world.set_params(params).unwrap();
            }
        }
        world.step(FRAME).unwrap().clone()
    }
}
