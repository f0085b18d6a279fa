//! Dam-break benchmark: sph2d against salva2d and LiquidFun. See README.md.

mod common;
#[cfg(feature = "liquidfun")]
mod liquidfun;
mod salva;
mod sph2d_run;

use common::{Row, Schedule};

const USAGE: &str = "usage: peers [--sizes 1000,4000,16000] [--frames 300] [--settle 180] \
[--engines sph2d,salva,liquidfun] [--sph2d-presets balanced,fast] [--salva-frames N] [--salva-substeps 4] [--lf-iterations N]
  --sizes         target particle counts (64000 is allowed; LiquidFun stops at 32767)
  --frames        last timed frame + 1 (timed frames are 60..frames; 0..frames/2 when frames <= 60)
  --settle        untimed frames after the timed ones before the settled measurements (default 180 = 3 s)
  --engines       which engines to run
  --sph2d-presets sph2d quality presets to run (fast, balanced, accurate; default balanced,fast)
  --salva-frames  cap salva2d's --frames (its settle frames are kept)
  --salva-substeps salva2d substeps per frame (default 4)
  --lf-iterations LiquidFun particle iterations (default: b2CalculateParticleIterations)";

struct Args {
    sizes: Vec<usize>,
    frames: usize,
    settle: usize,
    engines: Vec<String>,
    presets: Vec<sph2d::Quality>,
    salva_frames: Option<usize>,
    lf_iterations: Option<i32>,
    salva_substeps: usize,
}

fn parse_list(s: &str) -> Vec<String> {
    s.split(',')
        .map(|x| x.trim().to_string())
        .filter(|x| !x.is_empty())
        .collect()
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        sizes: vec![1000, 4000, 16000],
        frames: 300,
        settle: 180,
        engines: vec!["sph2d".into(), "salva".into(), "liquidfun".into()],
        presets: vec![sph2d::Quality::Balanced, sph2d::Quality::Fast],
        salva_frames: None,
        lf_iterations: None,
        salva_substeps: salva::SUBSTEPS,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or_else(|| format!("{flag} needs a value"));
        let num = |v: String| v.parse::<usize>().map_err(|e| format!("{v}: {e}"));
        match flag.as_str() {
            "--sizes" => {
                args.sizes = parse_list(&value()?)
                    .into_iter()
                    .map(num)
                    .collect::<Result<_, _>>()?;
            }
            "--frames" => args.frames = num(value()?)?,
            "--settle" => args.settle = num(value()?)?,
            "--engines" => args.engines = parse_list(&value()?),
            "--sph2d-presets" => {
                args.presets = parse_list(&value()?)
                    .iter()
                    .map(|p| match p.as_str() {
                        "fast" => Ok(sph2d::Quality::Fast),
                        "balanced" => Ok(sph2d::Quality::Balanced),
                        "accurate" => Ok(sph2d::Quality::Accurate),
                        other => Err(format!("unknown preset {other}")),
                    })
                    .collect::<Result<_, _>>()?;
            }
            "--salva-frames" => args.salva_frames = Some(num(value()?)?),
            "--salva-substeps" => args.salva_substeps = num(value()?)?.max(1),
            "--lf-iterations" => args.lf_iterations = Some(num(value()?)?.clamp(1, 1000) as i32),
            "-h" | "--help" => return Err(String::new()),
            other => return Err(format!("unknown flag {other}")),
        }
    }
    Ok(args)
}

fn schedule(frames: usize, settle: usize) -> Schedule {
    let timed_from = if frames > 60 { 60 } else { frames / 2 };
    Schedule {
        timed_from,
        timed_to: frames,
        settle,
    }
}

fn report(row: &Row) {
    eprintln!(
        "  {} {} n={}: {:.3} µs/particle/frame, {:.2} ms/frame, leaked {:.2} % (settled {:.2} %, min y {:.4} m), compression {:.1} %, {:.1} neighbours ({:.1} s timed)",
        row.engine,
        row.setting,
        row.particles,
        row.us_per_particle,
        row.frame_ms,
        row.leaked_pct,
        row.leaked_settled_pct,
        row.min_y_settled,
        row.compression_pct,
        row.neighbours,
        row.timed_wall_s
    );
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            if !e.is_empty() {
                eprintln!("{e}");
            }
            eprintln!("{USAGE}");
            std::process::exit(2);
        }
    };
    let wants = |name: &str| args.engines.iter().any(|e| e == name);
    let sched = schedule(args.frames, args.settle);
    let mut rows = Vec::new();
    for &n in &args.sizes {
        eprintln!("size {n}:");
        if wants("sph2d") {
            for &quality in &args.presets {
                for threads in [1, 2] {
                    let row = sph2d_run::run(n, quality, threads, sched);
                    report(&row);
                    rows.push(row);
                }
            }
        }
        if wants("salva") {
            let frames = args
                .salva_frames
                .map_or(args.frames, |f| f.min(args.frames));
            let row = salva::run(n, schedule(frames, args.settle), args.salva_substeps);
            report(&row);
            rows.push(row);
        }
        if wants("liquidfun") {
            #[cfg(feature = "liquidfun")]
            match liquidfun::run(n, sched, args.lf_iterations) {
                Some(row) => {
                    report(&row);
                    rows.push(row);
                }
                None => eprintln!(
                    "  LiquidFun: skipped, {n} particles exceed its 16-bit index ({})",
                    liquidfun::MAX_PARTICLES
                ),
            }
            #[cfg(not(feature = "liquidfun"))]
            eprintln!("  LiquidFun: skipped, built without the `liquidfun` feature");
        }
    }
    println!(
        "Dam break: column 1 m × 2 m in a closed 4 m × 3 m tank, g = 9.81, frames of 1/60 s; \
timed frames {}..{}, then {} settle frames.\n",
        sched.timed_from, sched.timed_to, sched.settle
    );
    common::print_table(&rows);
}
