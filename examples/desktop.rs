//! The desktop demo: a dam break in a window, drawn by the metaball renderer, with rapier
//! bodies floating in it and a rotating paddle.
//!
//! ```text
//! cargo run --release --features debug-render,rapier --example desktop -- [--particles N]
//!     [--scene 0-5] [--frames N --screenshot out.png]
//! ```
//!
//! S cycles the scenes — water with floating bodies, honey, jelly, oil and water, a sticky
//! wall, a lava lamp — each enabling only its own effects; `--scene N` starts at one.
//!
//! Left mouse pours, right mouse pushes, B or the middle button drops a body, R resets,
//! arrow keys tilt gravity, Space pauses, 1 toggles colour by speed, 2 the relaxation
//! solver, 3 the quality preset, 4 the paddle, 5 two-way coupling. The overlay shows FPS,
//! step time, particle and body counts. With `--frames N` the demo runs N frames at a
//! fixed 1/60 s and exits; `--screenshot` saves the last one and fails if it shows no
//! liquid (CI runs this under Xvfb).

mod shared;

use shared::app::{App, Options};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut options = Options {
        particles: 6000,
        ..Options::default()
    };
    // The desktop keeps the budget fixed (captures must be reproducible).
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--particles" => {
                options.particles = args.next().ok_or("--particles needs a value")?.parse()?
            }
            "--frames" => {
                options.frames = Some(args.next().ok_or("--frames needs a value")?.parse()?)
            }
            "--scene" => options.scene = args.next().ok_or("--scene needs a value")?.parse()?,
            "--screenshot" => {
                options.screenshot = Some(args.next().ok_or("--screenshot needs a path")?.into())
            }
            "--help" | "-h" => {
                println!(
                    "usage: desktop [--particles N] [--scene 0-5] [--frames N --screenshot out.png]"
                );
                return Ok(());
            }
            other => return Err(format!("unknown argument {other:?} (try --help)").into()),
        }
    }
    if options.screenshot.is_some() && options.frames.is_none() {
        return Err("--screenshot needs --frames N".into());
    }
    let event_loop = winit::event_loop::EventLoop::new()?;
    let mut app = App::new(options)?;
    event_loop.run_app(&mut app)?;
    match app.error {
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}
