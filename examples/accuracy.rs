//! What accuracy costs in time, measured against experiment: sweeps the solver's knobs at
//! two resolutions over a resting pool (analytic: it must keep its volume and a
//! hydrostatic pressure) and a dam break (Martin & Moyce 1952 and Koshizuka & Oka 1996,
//! `tests/data/`), with the error against a converged run of the solver as a second
//! column, and writes `docs/accuracy.md` (table) and `docs/accuracy.svg` (error against
//! cost, log–log, Pareto front marked).
//!
//! ```text
//! cargo run --release --example accuracy
//! ```
//! Runs on one thread so that costs compare; takes several minutes.

use std::fmt::Write as _;

use sph2d::accuracy::{
    dam_break, hydrostatic, parse_series, rms_relative_error, DamBreakReport, HydrostaticReport,
};
use sph2d::{FluidParams, Quality, Relaxation};

/// Column width of the dam break (m): the experiments' 1 m × 2 m column.
const A: f32 = 1.0;
/// Dam-break duration (s): past T = t·√(2g/a) = 3, where the surge reaches the far wall.
const DAM_SECONDS: f32 = 0.75;
/// Errors against the fronts are taken up to this dimensionless time.
const T_MAX: f32 = 3.0;

struct Row {
    name: String,
    hydro: HydrostaticReport,
    dam: DamBreakReport,
}

/// Runs both scenes `repeats` times: the results are deterministic, the cost is the
/// fastest run (the least disturbed by other load on a shared machine).
fn run(name: &str, p: FluidParams, repeats: usize) -> Row {
    eprintln!("running {name}");
    let pool = |p: &FluidParams| hydrostatic(p, 1.2, 0.6, 10.0, 1.0).expect("pool scene");
    let mut hydro = pool(&p);
    let mut dam = dam_break(&p, A, DAM_SECONDS).expect("dam break scene");
    for _ in 1..repeats {
        hydro.cost = hydro.cost.min(pool(&p).cost);
        dam.cost = dam.cost.min(dam_break(&p, A, DAM_SECONDS).unwrap().cost);
    }
    Row {
        name: name.to_string(),
        hydro,
        dam,
    }
}

fn data(name: &str) -> Vec<[f32; 2]> {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    parse_series(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// A tick label without float noise (`0.7`, not `0.7000000001`).
fn tick(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn main() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(main_1t);
}

fn main_1t() {
    let mm_front = data("martin_moyce_1952_front.csv");
    let ko_front = data("koshizuka_oka_1996_front.csv");
    let mm_height = data("martin_moyce_1952_height.csv");
    let d = FluidParams::default();
    let with = |f: &dyn Fn(&mut FluidParams)| {
        let mut p = d.clone();
        f(&mut p);
        p
    };
    let reference = run(
        "converged (32 substeps, 8 iterations)",
        with(&|p| {
            p.substeps = 32;
            p.relaxation_iterations = 8;
        }),
        1,
    );
    let mut settings: Vec<(String, FluidParams, usize)> = Vec::new();
    for (label, q) in [
        ("Fast", Quality::Fast),
        ("Balanced (defaults)", Quality::Balanced),
        ("Accurate", Quality::Accurate),
    ] {
        let p = d.with_quality(q);
        settings.push((
            format!("{label}: {} × {}", p.substeps, p.relaxation_iterations),
            p,
            2,
        ));
    }
    for (sub, it) in [
        (2, 2),
        (3, 1),
        (3, 2),
        (3, 3),
        (4, 1),
        (5, 2),
        (5, 3),
        (5, 4),
        (6, 1),
        (6, 2),
        (6, 3),
        (8, 1),
        (8, 2),
        (8, 3),
    ] {
        settings.push((
            format!("{sub} substeps × {it} iterations"),
            with(&|p| {
                p.substeps = sub;
                p.relaxation_iterations = it;
            }),
            2,
        ));
    }
    let counts = format!("{} × {}", d.substeps, d.relaxation_iterations);
    settings.push((
        format!("Gauss–Seidel, {counts}"),
        with(&|p| p.relaxation = Relaxation::GaussSeidel),
        2,
    ));
    settings.push((
        format!("no incompressibility pressure, {counts}"),
        with(&|p| p.incompressibility = 0.0),
        2,
    ));
    settings.push((
        format!("Clavet stiffnesses ×2, {counts}"),
        with(&|p| {
            p.stiffness *= 2.0;
            p.near_stiffness *= 2.0;
        }),
        2,
    ));
    for (label, q) in [
        ("Fast", Quality::Fast),
        ("Balanced", Quality::Balanced),
        ("Accurate", Quality::Accurate),
    ] {
        let p = d.with_resolution(0.5).with_quality(q);
        settings.push((
            format!("h/2, {label}: {} × {}", p.substeps, p.relaxation_iterations),
            p,
            1,
        ));
    }
    let rows: Vec<Row> = settings
        .into_iter()
        .map(|(n, p, k)| run(&n, p, k))
        .collect();

    let ref_front = reference.dam.front_curve();
    struct Point {
        name: String,
        cost_ms: f64,
        error: f32,
    }
    let mut points = Vec::new();
    let mut md = String::new();
    writeln!(md, "# What accuracy costs in time\n").unwrap();
    writeln!(
        md,
        "Generated by `cargo run --release --example accuracy` (one thread). Scenes, from \
         `sph2d::accuracy`: a resting pool 1.2 m × 0.6 m ({} particles at the defaults), \
         spawned at the rest spacing and settled for 10 s (the spawned lattice recrystallises and needs seconds to come to rest); and a dam break, a column a = {A} m \
         wide and 2a high in a tank 4a wide ({} particles). Against experiment and analytic \
         solutions: the surge front's RMS relative error against Martin & Moyce 1952 (Table \
         2) and Koshizuka & Oka 1996 for T = t·√(2g/a) ≤ {T_MAX}, the residual column \
         height's against Martin & Moyce (Table 6), the pool's volume error (its settled \
         height against the spawned one; an incompressible liquid keeps it) and its \
         pressure slope against the hydrostatic one. Second column: the front's RMS \
         relative difference from the solver's own converged run (32 substeps, 8 \
         iterations). Cost is wall time per simulated second over both scenes (fastest of \
         two runs at h, one at h/2); the machine is shared, so compare ratios. The combined \
         error is the larger of the front error against Martin & Moyce and the pool's \
         volume error.\n",
        reference.hydro.particles, reference.dam.particles
    )
    .unwrap();
    writeln!(
        md,
        "| setting | particles (dam) | cost (ms / sim s) | front vs Martin & Moyce | front vs Koshizuka & Oka | height vs Martin & Moyce | pool volume error | pressure slope / ρg | front vs converged run | combined |"
    )
    .unwrap();
    writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|").unwrap();
    let pct = |e: Option<f32>| e.map_or("–".to_string(), |e| format!("{:.1}%", 100.0 * e));
    for r in std::iter::once(&reference).chain(rows.iter()) {
        let cost_ms = 500.0 * (r.hydro.cost + r.dam.cost);
        let front = r.dam.front_curve();
        let mm = rms_relative_error(&front, &mm_front, T_MAX);
        let ko = rms_relative_error(&front, &ko_front, T_MAX);
        let height = rms_relative_error(&r.dam.height_curve(), &mm_height, T_MAX);
        let converged = rms_relative_error(&front, &ref_front, T_MAX);
        let volume = (r.hydro.height_ratio - 1.0).abs();
        let combined = mm.unwrap_or(1.0).max(volume);
        writeln!(
            md,
            "| {} | {} | {:.0} | {} | {} | {} | {:.1}% | {:.2} | {} | {:.1}% |",
            r.name,
            r.dam.particles,
            cost_ms,
            pct(mm),
            pct(ko),
            pct(height),
            100.0 * volume,
            r.hydro.pressure_slope_ratio,
            pct(converged),
            100.0 * combined,
        )
        .unwrap();
        if !std::ptr::eq(r, &reference) {
            points.push(Point {
                name: r.name.clone(),
                cost_ms,
                error: combined.max(1e-4),
            });
        }
    }
    // Pareto front: no other setting is both cheaper and more accurate.
    let pareto: Vec<bool> = points
        .iter()
        .map(|p| {
            !points.iter().any(|q| {
                q.cost_ms <= p.cost_ms
                    && q.error <= p.error
                    && (q.cost_ms < p.cost_ms || q.error < p.error)
            })
        })
        .collect();
    writeln!(
        md,
        "\nPareto front (combined error against cost): {}.\n",
        points
            .iter()
            .zip(&pareto)
            .filter(|(_, &on)| on)
            .map(|(p, _)| p.name.as_str())
            .collect::<Vec<_>>()
            .join("; ")
    )
    .unwrap();
    writeln!(
        md,
        "How the presets were chosen. Every setting that converges (front within about 1% \
         of the converged run) lies about 5% from Martin & Moyce and 4% from Koshizuka & \
         Oka: that is the model's own distance from the experiments (an inviscid liquid on \
         frictionless walls, against small-scale tanks), and no count of substeps or \
         iterations removes it. The cheap settings on the front get there by being \
         compressible (a liquid that gives under the column slumps more slowly), which \
         shows in their pool volume error. The presets share 4 substeps (at 3 the pool \
         loses more of its volume) and differ in iterations, which are cheaper than \
         substeps: from Fast to Accurate the pool's volume error falls and the front moves \
         towards the converged run, which is a little further from the experiments than \
         Fast (more time does not buy accuracy against experiment here: issue 17's bar, \
         not met).\n"
    )
    .unwrap();
    writeln!(md, "![error against cost](accuracy.svg)").unwrap();

    // The plot, as a plain SVG: log–log axes, every setting a dot, the front a line.
    let (w, h, m) = (1180.0f64, 560.0f64, 70.0f64);
    let plot_w = 640.0f64;
    let (cmin, cmax) = points.iter().fold((f64::MAX, 0.0f64), |(a, b), p| {
        (a.min(p.cost_ms), b.max(p.cost_ms))
    });
    let (emin, emax) = points.iter().fold((f64::MAX, 0.0f64), |(a, b), p| {
        (a.min(p.error as f64), b.max(p.error as f64))
    });
    let (lx0, lx1) = ((cmin * 0.8).log10(), (cmax * 1.25).log10());
    let (ly0, ly1) = ((emin * 0.8).log10(), (emax * 1.25).log10());
    let px = |c: f64| m + (c.log10() - lx0) / (lx1 - lx0) * (plot_w - m);
    let py = |e: f64| h - m - (e.log10() - ly0) / (ly1 - ly0) * (h - 2.0 * m);
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"11\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{}\" y=\"24\" font-size=\"15\" text-anchor=\"middle\">Error against experiment vs cost (log–log); Pareto front in red</text>\n\
         <line x1=\"{m}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n\
         <line x1=\"{m}\" y1=\"{m}\" x2=\"{m}\" y2=\"{}\" stroke=\"black\"/>\n\
         <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">wall time per simulated second (ms, one thread)</text>\n\
         <text x=\"18\" y=\"{}\" transform=\"rotate(-90 18 {})\" text-anchor=\"middle\">combined error vs experiment (fraction)</text>\n",
        w / 2.0, h - m, plot_w, h - m, h - m, (m + plot_w) / 2.0, h - 25.0, h / 2.0, h / 2.0
    );
    for decade in (lx0.floor() as i32)..=(lx1.ceil() as i32) {
        for k in [1.0, 2.0, 5.0] {
            let c = k * 10f64.powi(decade);
            if c.log10() >= lx0 && c.log10() <= lx1 {
                let x = px(c);
                svg += &format!("<line x1=\"{x:.1}\" y1=\"{}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"black\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", h - m, h - m + 5.0, h - m + 18.0, tick(c));
            }
        }
    }
    for decade in (ly0.floor() as i32)..=(ly1.ceil() as i32) {
        for k in [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0] {
            let e = k * 10f64.powi(decade);
            if e.log10() >= ly0 && e.log10() <= ly1 {
                let y = py(e);
                svg += &format!("<line x1=\"{}\" y1=\"{y:.1}\" x2=\"{m}\" y2=\"{y:.1}\" stroke=\"black\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>\n", m - 5.0, m - 8.0, y + 4.0, tick(e));
            }
        }
    }
    let mut front: Vec<&Point> = points
        .iter()
        .zip(&pareto)
        .filter(|(_, &on)| on)
        .map(|(p, _)| p)
        .collect();
    front.sort_by(|a, b| a.cost_ms.total_cmp(&b.cost_ms));
    let line: Vec<String> = front
        .iter()
        .map(|p| format!("{:.1},{:.1}", px(p.cost_ms), py(p.error as f64)))
        .collect();
    svg += &format!(
        "<polyline points=\"{}\" fill=\"none\" stroke=\"red\" stroke-width=\"2\"/>\n",
        line.join(" ")
    );
    for (k, (p, &on)) in points.iter().zip(&pareto).enumerate() {
        let (x, y) = (px(p.cost_ms), py(p.error as f64));
        let colour = if on { "red" } else { "#246" };
        // Numbered dots, named in a legend beside the plot (names would overlap).
        svg += &format!(
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4\" fill=\"{colour}\"/><text x=\"{:.1}\" y=\"{:.1}\" fill=\"{colour}\">{}</text>\n\
             <text x=\"{}\" y=\"{}\" fill=\"{colour}\">{}: {} ({:.0} ms, {:.1}%)</text>\n",
            x + 5.0, y - 5.0, k + 1,
            plot_w + 30.0, m + 18.0 * k as f64, k + 1, p.name, p.cost_ms, 100.0 * p.error
        );
    }
    svg += "</svg>\n";

    std::fs::create_dir_all("docs").expect("create docs/");
    std::fs::write("docs/accuracy.md", &md).expect("write docs/accuracy.md");
    std::fs::write("docs/accuracy.svg", svg).expect("write docs/accuracy.svg");
    println!("{md}");
    println!("wrote docs/accuracy.md and docs/accuracy.svg");
}
