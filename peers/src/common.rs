//! The scene, the frame loop and the measurements shared by all engines.

use std::time::Instant;

/// Column width `a` of the dam break (m). The tank is `4a × 3a`, the column `a × 2a`.
pub const A: f32 = 1.0;
/// Tank width (m).
pub const TANK_W: f32 = 4.0 * A;
/// Tank height (m).
pub const TANK_H: f32 = 3.0 * A;
/// Gravity (m/s²), downwards.
pub const GRAVITY: f32 = 9.81;
/// Frame length (s).
pub const FRAME_DT: f32 = 1.0 / 60.0;
/// Height the spawned area (`a · 2a`) fills in the `4a`-wide tank (m).
pub const SETTLED_HEIGHT: f32 = 2.0 * A * A / TANK_W;
/// Tolerance of the leak test (m).
const LEAK_TOL: f32 = 0.01;

/// One engine, set up with the dam break.
pub trait Engine {
    /// Advances one frame of [`FRAME_DT`].
    fn frame(&mut self);
    /// Current particle positions.
    fn positions(&self) -> Vec<[f32; 2]>;
}

/// How many frames to run.
#[derive(Debug, Clone, Copy)]
pub struct Schedule {
    /// First timed frame (frames before it are warm-up).
    pub timed_from: usize,
    /// One past the last timed frame.
    pub timed_to: usize,
    /// Untimed frames run after the timed ones before the settled measurements.
    pub settle: usize,
}

/// How a frame is timed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    /// CPU time of the calling thread (single-threaded runs).
    ThreadCpu,
    /// Wall-clock time (multi-threaded runs).
    Wall,
}

/// One row of the table.
#[derive(Debug, Clone)]
pub struct Row {
    pub engine: &'static str,
    pub setting: String,
    pub particles: usize,
    /// Median over the timed frames of the frame cost per particle (µs).
    pub us_per_particle: f64,
    /// Median wall-clock frame time over the timed frames (ms).
    pub frame_ms: f64,
    /// Total wall-clock time of the timed frames (s).
    pub timed_wall_s: f64,
    /// Frames actually timed.
    pub timed_frames: usize,
    /// Particles outside the tank (or non-finite, or lost) at the end of the timed frames (%).
    pub leaked_pct: f64,
    /// Particles outside the tank after the settle frames (%).
    pub leaked_settled_pct: f64,
    /// Lowest particle centre after the settle frames (m).
    pub min_y_settled: f32,
    /// Settled compression (%): `(SETTLED_HEIGHT / (2·mean y) − 1)·100` over the particles in
    /// the tank after the settle frames.
    pub compression_pct: f64,
    /// Mean number of other particles within the engine's interaction radius, settled.
    pub neighbours: f64,
}

/// CPU time of the calling thread (s).
pub fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn inside(p: [f32; 2]) -> bool {
    p[0].is_finite()
        && p[1].is_finite()
        && p[0] >= -LEAK_TOL
        && p[0] <= TANK_W + LEAK_TOL
        && p[1] >= -LEAK_TOL
        && p[1] <= TANK_H + LEAK_TOL
}

/// Particles outside the tank or non-finite, plus particles the engine lost, in % of `n0`.
pub fn leaked_pct(positions: &[[f32; 2]], n0: usize) -> f64 {
    let outside = positions.iter().filter(|&&p| !inside(p)).count();
    let lost = n0.saturating_sub(positions.len());
    100.0 * (outside + lost) as f64 / n0.max(1) as f64
}

/// Settled compression (%): the liquid height is taken as `2 × mean y` of the particles in
/// the tank (exact for a uniformly filled layer whose bottom is at y = 0) and compared
/// with [`SETTLED_HEIGHT`]. Positive = compressed.
pub fn compression_pct(positions: &[[f32; 2]]) -> f64 {
    let ys: Vec<f64> = positions
        .iter()
        .filter(|&&p| inside(p))
        .map(|p| p[1] as f64)
        .collect();
    if ys.is_empty() {
        return f64::NAN;
    }
    let height = 2.0 * ys.iter().sum::<f64>() / ys.len() as f64;
    (SETTLED_HEIGHT as f64 / height - 1.0) * 100.0
}

/// Mean number of other particles closer than `radius` (strictly), with a uniform grid of
/// cell `radius`. Non-finite positions are skipped.
pub fn mean_neighbours(positions: &[[f32; 2]], radius: f32) -> f64 {
    use std::collections::HashMap;
    let pts: Vec<[f32; 2]> = positions
        .iter()
        .copied()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    if pts.is_empty() {
        return 0.0;
    }
    let cell = |p: [f32; 2]| {
        (
            (p[0] / radius).floor() as i64,
            (p[1] / radius).floor() as i64,
        )
    };
    let mut grid: HashMap<(i64, i64), Vec<u32>> = HashMap::new();
    for (i, &p) in pts.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(i as u32);
    }
    let r2 = radius * radius;
    let mut total = 0usize;
    for (i, &p) in pts.iter().enumerate() {
        let (cx, cy) = cell(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(list) = grid.get(&(cx + dx, cy + dy)) {
                    total += list
                        .iter()
                        .filter(|&&j| {
                            let q = pts[j as usize];
                            let (ex, ey) = (q[0] - p[0], q[1] - p[1]);
                            j as usize != i && ex * ex + ey * ey < r2
                        })
                        .count();
                }
            }
        }
    }
    total as f64 / pts.len() as f64
}

/// Runs the schedule on `engine` and measures it. `neighbour_radius` is the engine's own
/// interaction radius.
pub fn run(
    engine: &mut dyn Engine,
    clock: Clock,
    schedule: Schedule,
    neighbour_radius: f32,
    engine_name: &'static str,
    setting: String,
) -> Row {
    let n0 = engine.positions().len();
    let mut cost = Vec::with_capacity(schedule.timed_to);
    let mut wall = Vec::with_capacity(schedule.timed_to);
    for frame in 0..schedule.timed_to {
        let (c0, w0) = (thread_cpu_s(), Instant::now());
        engine.frame();
        let w = w0.elapsed().as_secs_f64();
        let c = thread_cpu_s() - c0;
        if frame >= schedule.timed_from {
            wall.push(w);
            cost.push(match clock {
                Clock::ThreadCpu => c,
                Clock::Wall => w,
            });
        }
    }
    let timed_frames = wall.len();
    let timed_wall_s = wall.iter().sum::<f64>();
    let leaked = leaked_pct(&engine.positions(), n0);
    for _ in 0..schedule.settle {
        engine.frame();
    }
    let settled = engine.positions();
    Row {
        engine: engine_name,
        setting,
        particles: n0,
        us_per_particle: median(&mut cost) * 1e6 / n0.max(1) as f64,
        frame_ms: median(&mut wall) * 1e3,
        timed_wall_s,
        timed_frames,
        leaked_pct: leaked,
        leaked_settled_pct: leaked_pct(&settled, n0),
        min_y_settled: settled.iter().map(|p| p[1]).fold(f32::INFINITY, f32::min),
        compression_pct: compression_pct(&settled),
        neighbours: mean_neighbours(&settled, neighbour_radius),
    }
}

/// Prints the rows as one markdown table.
pub fn print_table(rows: &[Row]) {
    println!(
        "| engine | setting | particles | µs/particle/frame | frame ms (median) | leaked % | compression % | neighbours | timed frames | timed wall s |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let (compression, neighbours) = if r.leaked_settled_pct > 50.0 {
            ("n/a".to_string(), "n/a".to_string())
        } else {
            (
                format!("{:.1}", r.compression_pct),
                format!("{:.1}", r.neighbours),
            )
        };
        println!(
            "| {} | {} | {} | {:.3} | {:.2} | {:.2} | {} | {} | {} | {:.2} |",
            r.engine,
            r.setting,
            r.particles,
            r.us_per_particle,
            r.frame_ms,
            r.leaked_pct,
            compression,
            neighbours,
            r.timed_frames,
            r.timed_wall_s
        );
    }
}
