//! What accuracy costs in time: sweeps the solver's knobs over two reference scenes
//! (`sph2d::accuracy`), measures each setting's errors against a converged reference run
//! and its wall time in the same run, and writes `docs/accuracy.md` (table) and
//! `docs/accuracy.svg` (error against cost, log–log, Pareto front marked).
//!
//! ```text
//! cargo run --release --example accuracy
//! ```
//! Runs on one thread so that costs compare; takes a few minutes.

use std::fmt::Write as _;

use sph2d::accuracy::{curve_error, dam_break, hydrostatic, DamBreakReport, HydrostaticReport};
use sph2d::{FluidParams, Quality, Relaxation};

/// Column width of the dam break (m) and its duration (s).
const A: f32 = 0.6;
const DAM_SECONDS: f32 = 2.0;
/// Front and height errors are compared up to this dimensionless time, before the surge
/// reaches the far wall.
const T_MAX: f32 = 3.0;

struct Row {
    name: String,
    hydro: HydrostaticReport,
    dam: DamBreakReport,
}

/// Same parameters at `f` times the interaction radius (coarser for `f > 1`): lengths and
/// stiffnesses scale, gravity does not.
fn resolution(p: &FluidParams, f: f32) -> FluidParams {
    FluidParams {
        interaction_radius: p.interaction_radius * f,
        stiffness: p.stiffness * f,
        near_stiffness: p.near_stiffness * f,
        viscosity_quadratic: p.viscosity_quadratic / f,
        ..p.clone()
    }
}

/// Runs both scenes three times: the results are deterministic, the cost is the fastest
/// of the three (the least disturbed by other load on a shared machine).
fn run(name: &str, p: FluidParams) -> Row {
    eprintln!("running {name}");
    let mut hydro = hydrostatic(&p, 1.2, 0.8, 3.0, 2.0).expect("hydrostatic scene");
    let mut dam = dam_break(&p, A, DAM_SECONDS).expect("dam break scene");
    for _ in 0..2 {
        hydro.cost = hydro
            .cost
            .min(hydrostatic(&p, 1.2, 0.8, 3.0, 2.0).unwrap().cost);
        dam.cost = dam.cost.min(dam_break(&p, A, DAM_SECONDS).unwrap().cost);
    }
    Row {
        name: name.to_string(),
        hydro,
        dam,
    }
}

/// A tick label without float noise (`0.7`, not `0.7000000001`).
fn tick(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn until(r: &DamBreakReport, v: &[f32]) -> Vec<f32> {
    r.time
        .iter()
        .zip(v)
        .take_while(|(t, _)| **t <= T_MAX)
        .map(|(_, x)| *x)
        .collect()
}

fn main() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(main_1t);
}

fn main_1t() {
    let d = FluidParams::default();
    let with = |f: &dyn Fn(&mut FluidParams)| {
        let mut p = d.clone();
        f(&mut p);
        p
    };
    let reference = run(
        "reference (32 substeps, 8 iterations)",
        with(&|p| {
            p.substeps = 32;
            p.relaxation_iterations = 8;
        }),
    );
    let settings: Vec<(String, FluidParams)> = vec![
        (
            "Fast preset (2 substeps)".into(),
            d.with_quality(Quality::Fast),
        ),
        (
            "Balanced preset = defaults (4 substeps)".into(),
            d.with_quality(Quality::Balanced),
        ),
        (
            "Accurate preset (8 substeps, 2 iterations)".into(),
            d.with_quality(Quality::Accurate),
        ),
        ("1 substep".into(), with(&|p| p.substeps = 1)),
        ("16 substeps".into(), with(&|p| p.substeps = 16)),
        (
            "4 substeps, 2 iterations".into(),
            with(&|p| p.relaxation_iterations = 2),
        ),
        (
            "4 substeps, 4 iterations".into(),
            with(&|p| p.relaxation_iterations = 4),
        ),
        (
            "Gauss-Seidel, 4 substeps".into(),
            with(&|p| p.relaxation = Relaxation::GaussSeidel),
        ),
        (
            "stiffness ×0.5".into(),
            with(&|p| {
                p.stiffness *= 0.5;
                p.near_stiffness *= 0.5;
            }),
        ),
        (
            "stiffness ×2".into(),
            with(&|p| {
                p.stiffness *= 2.0;
                p.near_stiffness *= 2.0;
            }),
        ),
        ("coarse (h ×1.4)".into(), resolution(&d, 1.4)),
        ("fine (h ×0.7)".into(), resolution(&d, 0.7)),
        (
            "adaptive substeps (0.05·h, min 2)".into(),
            with(&|p| {
                p.substeps = 2;
                p.adaptive_substeps = Some(0.05);
            }),
        ),
        (
            "adaptive substeps (0.05·h, min 4)".into(),
            with(&|p| p.adaptive_substeps = Some(0.05)),
        ),
    ];
    let rows: Vec<Row> = settings.into_iter().map(|(n, p)| run(&n, p)).collect();

    let ref_front = until(&reference.dam, &reference.dam.front);
    let ref_height = until(&reference.dam, &reference.dam.height);
    struct Point {
        name: String,
        cost_ms: f64,
        front_err: f32,
    }
    let mut points = Vec::new();
    let mut md = String::new();
    writeln!(md, "# What accuracy costs in time\n").unwrap();
    writeln!(
        md,
        "Generated by `cargo run --release --example accuracy` (one thread). Scenes: a \
         hydrostatic pool 1.2 m × 0.8 m ({} particles at the defaults) and a dam break with \
         column a = {A} m ({} particles), both from `sph2d::accuracy`. Errors are against \
         the converged reference run (32 substeps, 8 Jacobi iterations); the front and \
         height errors are mean |ΔZ| and |Δ(H/2a)| over T = t·√(2g/a) ≤ {T_MAX}. Cost is \
         wall time per simulated second, averaged over both scenes, measured in the same \
         run (fastest of three repetitions); the machine is shared, so compare ratios. The \
         pressure-linearity R² is high when the solver needs a clear pressure gradient to \
         hold the pool up and drops in the converged runs, whose many iterations need \
         almost none (their density spread over depth is the better measure).\n",
        reference.hydro.particles, reference.dam.particles
    )
    .unwrap();
    writeln!(
        md,
        "| setting | cost (ms / sim s) | surge-front error ΔZ | column-height error | bulk density error % | density spread over depth % | pressure linearity R² | surface drift % | residual speed (m/s) |"
    )
    .unwrap();
    writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|").unwrap();
    for r in std::iter::once(&reference).chain(rows.iter()) {
        let cost_ms = 500.0 * (r.hydro.cost + r.dam.cost);
        let front_err = curve_error(&until(&r.dam, &r.dam.front), &ref_front);
        let height_err = curve_error(&until(&r.dam, &r.dam.height), &ref_height);
        let density_err = 100.0 * (r.hydro.bulk_density - reference.hydro.bulk_density).abs()
            / reference.hydro.bulk_density;
        writeln!(
            md,
            "| {} | {:.0} | {:.3} | {:.3} | {:.2} | {:.2} | {:.3} | {:+.2} | {:.4} |",
            r.name,
            cost_ms,
            front_err,
            height_err,
            density_err,
            r.hydro.density_spread_percent,
            r.hydro.pressure_linearity,
            r.hydro.surface_drift_percent,
            r.hydro.residual_speed
        )
        .unwrap();
        if !std::ptr::eq(r, &reference) {
            points.push(Point {
                name: r.name.clone(),
                cost_ms,
                front_err: front_err.max(1e-4),
            });
        }
    }
    // Pareto front: no other setting is both cheaper and more accurate.
    let pareto: Vec<bool> = points
        .iter()
        .map(|p| {
            !points.iter().any(|q| {
                q.cost_ms <= p.cost_ms
                    && q.front_err <= p.front_err
                    && (q.cost_ms < p.cost_ms || q.front_err < p.front_err)
            })
        })
        .collect();
    writeln!(
        md,
        "\nPareto front (surge-front error against cost): {}.\n",
        points
            .iter()
            .zip(&pareto)
            .filter(|(_, &on)| on)
            .map(|(p, _)| p.name.as_str())
            .collect::<Vec<_>>()
            .join("; ")
    )
    .unwrap();
    writeln!(md, "![error against cost](accuracy.svg)").unwrap();

    // The plot, as a plain SVG: log–log axes, every setting a dot, the front a line.
    let (w, h, m) = (1120.0f64, 480.0f64, 70.0f64);
    let plot_w = 640.0f64;
    let (cmin, cmax) = points.iter().fold((f64::MAX, 0.0f64), |(a, b), p| {
        (a.min(p.cost_ms), b.max(p.cost_ms))
    });
    let (emin, emax) = points.iter().fold((f64::MAX, 0.0f64), |(a, b), p| {
        (a.min(p.front_err as f64), b.max(p.front_err as f64))
    });
    let (lx0, lx1) = ((cmin * 0.8).log10(), (cmax * 1.25).log10());
    let (ly0, ly1) = ((emin * 0.8).log10(), (emax * 1.25).log10());
    let px = |c: f64| m + (c.log10() - lx0) / (lx1 - lx0) * (plot_w - m);
    let py = |e: f64| h - m - (e.log10() - ly0) / (ly1 - ly0) * (h - 2.0 * m);
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"11\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{}\" y=\"24\" font-size=\"15\" text-anchor=\"middle\">Surge-front error against cost (log–log); Pareto front in red</text>\n\
         <line x1=\"{m}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n\
         <line x1=\"{m}\" y1=\"{m}\" x2=\"{m}\" y2=\"{}\" stroke=\"black\"/>\n\
         <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">wall time per simulated second (ms, one thread)</text>\n\
         <text x=\"18\" y=\"{}\" transform=\"rotate(-90 18 {})\" text-anchor=\"middle\">mean surge-front error |ΔZ| vs reference</text>\n",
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
        .map(|p| format!("{:.1},{:.1}", px(p.cost_ms), py(p.front_err as f64)))
        .collect();
    svg += &format!(
        "<polyline points=\"{}\" fill=\"none\" stroke=\"red\" stroke-width=\"2\"/>\n",
        line.join(" ")
    );
    for (k, (p, &on)) in points.iter().zip(&pareto).enumerate() {
        let (x, y) = (px(p.cost_ms), py(p.front_err as f64));
        let colour = if on { "red" } else { "#246" };
        // Numbered dots, named in a legend beside the plot (names would overlap).
        svg += &format!(
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4\" fill=\"{colour}\"/><text x=\"{:.1}\" y=\"{:.1}\" fill=\"{colour}\">{}</text>\n\
             <text x=\"{}\" y=\"{}\" fill=\"{colour}\">{}: {} ({:.0} ms, ΔZ {:.2})</text>\n",
            x + 5.0, y - 5.0, k + 1,
            plot_w + 30.0, m + 18.0 * k as f64, k + 1, p.name, p.cost_ms, p.front_err
        );
    }
    svg += "</svg>\n";

    std::fs::create_dir_all("docs").expect("create docs/");
    std::fs::write("docs/accuracy.md", &md).expect("write docs/accuracy.md");
    std::fs::write("docs/accuracy.svg", svg).expect("write docs/accuracy.svg");
    println!("{md}");
    println!("wrote docs/accuracy.md and docs/accuracy.svg");
}
