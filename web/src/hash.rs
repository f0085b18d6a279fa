//! The web page's scene stepped natively, with no window: prints the state hash that the
//! page in test mode (`?fixed=1`) must report after the same number of frames.
//!
//! ```text
//! cargo run --release -p sph2d-web --bin sph2d-web-hash -- --particles 3000 --frames 120
//! ```

#[allow(dead_code)] // The window and input half is the page's.
#[path = "../../examples/shared/mod.rs"]
mod shared;

use shared::app::{App, Options};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut options = Options {
        particles: sph2d_web_defaults::PARTICLES,
        ..Options::default()
    };
    let mut frames = 120u32;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut value = || args.next().ok_or(format!("{arg} needs a value"));
        match arg.as_str() {
            "--particles" => options.particles = value()?.parse()?,
            "--scene" => options.scene = value()?.parse()?,
            "--frames" => frames = value()?.parse()?,
            other => return Err(format!("unknown argument {other:?}").into()),
        }
    }
    let mut app = App::new(options)?;
    let status = app.run_headless(frames)?;
    println!("0x{:016x}", status.hash);
    eprintln!(
        "{} frames, {} particles, state hash 0x{:016x}",
        status.frames, status.particles, status.hash
    );
    Ok(())
}

/// The page's defaults (kept in one place with `src/lib.rs`).
mod sph2d_web_defaults {
    include!("defaults.rs");
}
