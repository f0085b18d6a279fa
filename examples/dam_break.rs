//! Headless dam break: a 1:2 (width:height) water column released in a tank.
//!
//! ```text
//! cargo run --release --example dam_break -- [--particles N] [--seconds S]
//!     [--gauss-seidel] [--iterations N] [--substeps N]
//!     [--k STIFFNESS] [--kn NEAR_STIFFNESS] [--sigma σ] [--beta β] [--rho0 ρ₀]
//! ```
//!
//! Prints, per simulated second: particle count, mean density / ρ₀, max speed,
//! milliseconds per step (one step = one 1/60 s frame of `substeps` substeps), and the
//! state hash.

use std::time::Instant;

use sph2d::glam::Vec2;
use sph2d::{Container, FluidParams, FluidWorld, Relaxation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut particles = 4000usize;
    let mut seconds = 5u32;
    let mut params = FluidParams::default();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--particles" => particles = args.next().ok_or("--particles needs a value")?.parse()?,
            "--seconds" => seconds = args.next().ok_or("--seconds needs a value")?.parse()?,
            "--gauss-seidel" => params.relaxation = Relaxation::GaussSeidel,
            "--iterations" => {
                params.relaxation_iterations =
                    args.next().ok_or("--iterations needs a value")?.parse()?
            }
            "--substeps" => {
                params.substeps = args.next().ok_or("--substeps needs a value")?.parse()?
            }
            "--k" => params.stiffness = args.next().ok_or("--k needs a value")?.parse()?,
            "--kn" => params.near_stiffness = args.next().ok_or("--kn needs a value")?.parse()?,
            "--sigma" => {
                params.viscosity_linear = args.next().ok_or("--sigma needs a value")?.parse()?
            }
            "--beta" => {
                params.viscosity_quadratic = args.next().ok_or("--beta needs a value")?.parse()?
            }
            "--rho0" => params.rest_density = args.next().ok_or("--rho0 needs a value")?.parse()?,
            other => return Err(format!("unknown argument `{other}`").into()),
        }
    }

    let spacing = params.rest_spacing();
    let width = spacing * (particles as f32 / 2.0).sqrt();
    let tank =
        Container::aabb(Vec2::ZERO, Vec2::new(4.0 * width, 2.5 * width))?.with_friction(0.1)?;
    let rho0 = params.rest_density;
    let mut world = FluidWorld::new(params, tank)?;
    world
        .particles_mut()
        .spawn_block(Vec2::ZERO, Vec2::new(width, 2.0 * width), spacing)?;
    println!(
        "dam break: {} particles, column {:.2} m x {:.2} m, spacing {:.4} m",
        world.particles().len(),
        width,
        2.0 * width,
        spacing
    );
    println!(" t[s]  particles  density/rho0  max speed[m/s]  ms/step  neighbours  hash");

    let dt = 1.0 / 60.0;
    for second in 1..=seconds {
        let start = Instant::now();
        for _ in 0..60 {
            world.step(dt)?;
        }
        let ms = start.elapsed().as_secs_f64() * 1000.0 / 60.0;
        let p = world.particles();
        let n = p.len().max(1) as f32;
        let mean_density = p.densities().iter().sum::<f32>() / n;
        let max_speed = p
            .velocities()
            .iter()
            .map(|v| v.length())
            .fold(0.0, f32::max);
        println!(
            "{second:5}  {:9}  {:12.4}  {:14.3}  {:7.3}  {:10.1}  {:016x}",
            p.len(),
            mean_density / rho0,
            max_speed,
            ms,
            // The lists refer to the positions the last substep started from.
            world
                .neighbors()
                .count_within(p.previous_positions(), world.params().interaction_radius)
                as f32
                / n,
            p.state_hash()
        );
    }
    let stats = world.stats();
    let per = 1e9 / (stats.substeps.max(1) as f64 * world.particles().len().max(1) as f64);
    let stages: Vec<String> = sph2d::Stage::ALL
        .iter()
        .map(|&s| format!("{} {:.0}", s.name(), stats.time(s).as_secs_f64() * per))
        .collect();
    println!(
        "last step, ns per particle per substep: {}",
        stages.join(", ")
    );
    Ok(())
}
