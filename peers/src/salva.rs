//! salva2d 0.11: DFSPH with its default tuning, the artificial viscosity of its examples,
//! a tank of four static cuboid walls sampled as boundary particles.

use crate::common::{self, Clock, Engine, Row, Schedule, A, FRAME_DT, GRAVITY, TANK_H, TANK_W};
use nalgebra::Vector2;
use salva2d::kernel::CubicSplineKernel;
use salva2d::object::interaction_groups::InteractionGroups;
use salva2d::object::{Boundary, Fluid};
use salva2d::solver::{ArtificialViscosity, DFSPHSolver};
use salva2d::LiquidWorld;

/// Default substeps per frame (`LiquidWorld::step` is called this many times with
/// `FRAME_DT / n`).
pub const SUBSTEPS: usize = 4;
/// Smoothing factor of salva's examples: kernel radius `h = 2 · smoothing · r = 4r`.
const SMOOTHING: f32 = 2.0;
/// Rest density (kg/m³).
const DENSITY: f32 = 1000.0;

/// Samples the perimeter of the box `[min, max]` at about `spacing`, the way salva's surface
/// ray sampling of a cuboid does (one layer of particles on the surface).
fn sample_box_surface(min: [f32; 2], max: [f32; 2], spacing: f32, out: &mut Vec<Vector2<f32>>) {
    let corners = [
        [min[0], min[1]],
        [max[0], min[1]],
        [max[0], max[1]],
        [min[0], max[1]],
    ];
    for k in 0..4 {
        let (p, q) = (corners[k], corners[(k + 1) % 4]);
        let len = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
        let n = (len / spacing).round().max(1.0) as usize;
        for i in 0..n {
            let t = i as f32 / n as f32;
            out.push(Vector2::new(
                p[0] + t * (q[0] - p[0]),
                p[1] + t * (q[1] - p[1]),
            ));
        }
    }
}

struct Salva {
    world: LiquidWorld,
    substeps: usize,
    gravity: Vector2<f32>,
}

impl Engine for Salva {
    fn frame(&mut self) {
        for _ in 0..self.substeps {
            self.world
                .step(FRAME_DT / self.substeps as f32, &self.gravity);
        }
    }

    fn positions(&self) -> Vec<[f32; 2]> {
        self.world
            .fluids()
            .iter()
            .flat_map(|(_, f)| f.positions.iter().map(|p| [p.x, p.y]))
            .collect()
    }
}

/// Columns of the `a × 2a` block with `2·nx²` particles nearest `target`.
pub fn columns_for(target: usize) -> usize {
    ((target as f64 / 2.0).sqrt().round() as usize).max(1)
}

/// Runs the dam break with about `target` particles, single-threaded.
pub fn run(target: usize, schedule: Schedule, substeps: usize) -> Row {
    let nx = columns_for(target);
    let ny = 2 * nx;
    let spacing = A / nx as f32;
    let r = 0.5 * spacing;
    let h = 2.0 * SMOOTHING * r;

    let mut world = LiquidWorld::new(
        DFSPHSolver::<CubicSplineKernel, CubicSplineKernel>::new(),
        r,
        SMOOTHING,
        1.0,
    );
    let mut points = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            points.push(Vector2::new(
                (i as f32 + 0.5) * spacing,
                (j as f32 + 0.5) * spacing,
            ));
        }
    }
    let mut fluid = Fluid::new(points, r, DENSITY, InteractionGroups::default());
    fluid
        .nonpressure_forces
        .push(Box::new(ArtificialViscosity::new(0.5, 0.0)));
    let _ = world.add_fluid(fluid);

    // Four static walls, each a cuboid outside the tank whose inner face is the tank wall.
    let t = 2.0 * spacing;
    let walls = [
        ([-t, -t], [0.0, TANK_H + t]),
        ([TANK_W, -t], [TANK_W + t, TANK_H + t]),
        ([0.0, -t], [TANK_W, 0.0]),
        ([0.0, TANK_H], [TANK_W, TANK_H + t]),
    ];
    for (min, max) in walls {
        let mut samples = Vec::new();
        sample_box_surface(min, max, spacing, &mut samples);
        let _ = world.add_boundary(Boundary::new(samples, InteractionGroups::default()));
    }

    let mut engine = Salva {
        world,
        substeps,
        gravity: Vector2::new(0.0, -GRAVITY),
    };
    let setting = format!(
        "DFSPH (defaults), r={r:.4} m, h={h:.4} m, {substeps} substeps, artificial visc. 0.5, 1 thread"
    );
    common::run(
        &mut engine,
        Clock::ThreadCpu,
        schedule,
        h,
        "salva2d",
        setting,
    )
}
