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
    dam_break_ensemble, hydrostatic, mean_error, parse_series, rms_relative_error, DamBreakReport,
    HydrostaticReport, DAM_BREAK_DRAG,
};
use sph2d::{FluidParams, Quality, Relaxation};

/// Column width of the dam break (m): the experiments' 1 m × 2 m column.
const A: f32 = 1.0;
/// Dam-break duration (s): past T = t·√(2g/a) = 3, where the surge reaches the far wall.
const DAM_SECONDS: f32 = 0.75;
/// Errors against the fronts are taken up to this dimensionless time.
const T_MAX: f32 = 3.0;
/// Dam breaks per ensemble at `h` (columns 0.9a to 1.1a wide), and at `h/2` and for the
/// converged run (fewer: each costs 8 to 20 times as much).
const MEMBERS: usize = 21;
const MEMBERS_FINE: usize = 7;
/// The resting pool, width × depth (m): the released block of `tests/validation.rs`.
const POOL: [f32; 2] = [1.0, 0.5];
/// Seconds the pool settles before it is measured (the spawned lattice recrystallises).
const POOL_SETTLE: f32 = 12.0;
/// The rest bar a preset must meet: the pool settles within 1% of its spawned height.
const REST_BAR: f32 = 0.01;

struct Row {
    name: String,
    hydro: HydrostaticReport,
    /// The dam-break ensemble (`accuracy::dam_break_ensemble`), its middle member the
    /// experiments' 1 × 2 m column.
    dams: Vec<DamBreakReport>,
}

impl Row {
    /// The member whose column is `A` wide.
    fn middle(&self) -> &DamBreakReport {
        &self.dams[self.dams.len() / 2]
    }

    /// Keeps, run by run, the faster of this row's costs and `other`'s (the same setting
    /// run again: its results are bitwise the same).
    fn keep_faster(&mut self, other: &Row) {
        self.hydro.cost = self.hydro.cost.min(other.hydro.cost);
        for (d, o) in self.dams.iter_mut().zip(&other.dams) {
            d.cost = d.cost.min(o.cost);
        }
    }

    /// Wall time per simulated second: the pool's, plus the dam break's at the middle
    /// member's particle count from the ensemble's cheapest run per particle (the least
    /// disturbed by other load on a shared machine).
    fn cost(&self) -> f64 {
        let per_particle = self
            .dams
            .iter()
            .map(|d| d.cost / d.particles.max(1) as f64)
            .fold(f64::INFINITY, f64::min);
        self.hydro.cost + per_particle * self.middle().particles as f64
    }
}

/// Runs the pool (three times: the results are deterministic, the cost is the fastest
/// run's) and an ensemble of `members` dam breaks (odd, so that the middle one is `A` wide).
fn run(name: &str, p: FluidParams, members: usize) -> Row {
    eprintln!("running {name}");
    let pool = || hydrostatic(&p, POOL[0], POOL[1], POOL_SETTLE, 1.0).expect("pool scene");
    let mut hydro = pool();
    for _ in 0..2 {
        hydro.cost = hydro.cost.min(pool().cost);
    }
    let dams = dam_break_ensemble(&p, A, DAM_SECONDS, members).expect("dam break scene");
    Row {
        name: name.to_string(),
        hydro,
        dams,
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
        MEMBERS_FINE,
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
            MEMBERS,
        ));
    }
    for (sub, it) in [
        (2, 2),
        (3, 1),
        (3, 2),
        (3, 3),
        (4, 1),
        (4, 4),
        (5, 2),
        (5, 3),
        (5, 4),
        (6, 1),
        (6, 2),
        (6, 4),
        (8, 1),
        (8, 2),
        (8, 3),
        (8, 4),
        // Iterations instead of substeps.
        (3, 4),
        (3, 5),
        (2, 8),
    ] {
        settings.push((
            format!("{sub} substeps × {it} iterations"),
            with(&|p| {
                p.substeps = sub;
                p.relaxation_iterations = it;
            }),
            MEMBERS,
        ));
    }
    let counts = format!("{} × {}", d.substeps, d.relaxation_iterations);
    settings.push((
        format!("Gauss–Seidel, {counts}"),
        with(&|p| p.relaxation = Relaxation::GaussSeidel),
        MEMBERS,
    ));
    settings.push((
        format!("no incompressibility pressure, {counts}"),
        with(&|p| p.incompressibility = 0.0),
        MEMBERS,
    ));
    settings.push((
        format!("Clavet stiffnesses ×2, {counts}"),
        with(&|p| {
            p.stiffness *= 2.0;
            p.near_stiffness *= 2.0;
        }),
        MEMBERS,
    ));
    // Fewer neighbours at the same particle count: a lower rest density at the same rest
    // spacing (so a smaller `h`), with the substeps `with_resolution` gives that `h`, and
    // at the defaults' 4.
    for rest in [1.4f32, 1.0] {
        let mut p = d.clone();
        p.rest_density = rest;
        let p = p.with_resolution(d.rest_spacing() / p.rest_spacing());
        for substeps in [p.substeps, d.substeps] {
            let mut p = p.clone();
            p.substeps = substeps;
            settings.push((
                format!(
                    "rest density {rest} (h {:.3} m at the same spacing), {} × {}",
                    p.interaction_radius, p.substeps, p.relaxation_iterations
                ),
                p,
                MEMBERS,
            ));
        }
    }
    for (label, q) in [
        ("Fast", Quality::Fast),
        ("Balanced", Quality::Balanced),
        ("Accurate", Quality::Accurate),
    ] {
        let p = d.with_resolution(0.5).with_quality(q);
        settings.push((
            format!("h/2, {label}: {} × {}", p.substeps, p.relaxation_iterations),
            p,
            MEMBERS_FINE,
        ));
    }
    let mut rows: Vec<Row> = settings
        .iter()
        .map(|(n, p, k)| run(n, p.clone(), *k))
        .collect();
    // A second sweep in the opposite order, for the costs only: each row keeps its faster
    // run, so a burst of other load on the machine during one sweep does not move a
    // setting off the front.
    for ((n, p, k), row) in settings.iter().zip(rows.iter_mut()).rev() {
        row.keep_faster(&run(n, p.clone(), *k));
    }

    let ref_front = reference.middle().front_curve();
    struct Point {
        name: String,
        cost_ms: f64,
        error: f32,
        /// Whether the setting meets the rest bar (only those may be presets).
        eligible: bool,
    }
    let mut points = Vec::new();
    let mut md = String::new();
    writeln!(md, "# What accuracy costs in time\n").unwrap();
    writeln!(
        md,
        "Generated by `cargo run --release --example accuracy` (one thread). Scenes, from \
         `sph2d::accuracy`: a resting pool, the released block of `tests/validation.rs` \
         ({} m × {} m, {} particles at the defaults), spawned at the rest spacing and \
         settled for {POOL_SETTLE} s (the spawned lattice recrystallises and needs seconds \
         to come to rest); and a dam break, a column a = \
         {A} m wide and 2a high in a tank 4a wide ({} particles), whose floor has the \
         shear of the experiments' glass (`accuracy::DAM_BREAK_DRAG` = {DAM_BREAK_DRAG}, \
         from Manning's law). A single dam break is chaotic at the particle scale, so each \
         setting runs an ensemble of columns 0.9a to 1.1a wide ({MEMBERS} at h, \
         {MEMBERS_FINE} at h/2 and for the converged run; `accuracy::dam_break_ensemble`) \
         and the table gives the mean error ± its standard deviation over the ensemble. \
         Against experiment and analytic solutions: the surge front's RMS relative error \
         against Martin & Moyce 1952 (Table 2) and Koshizuka & Oka 1996 for T = t·√(2g/a) \
         ≤ {T_MAX}, the residual column height's against Martin & Moyce (Table 6), the \
         pool's volume error (its settled height against the spawned one; an \
         incompressible liquid keeps it) and its pressure slope against the hydrostatic \
         one. Second column: the front's RMS relative difference from the solver's own \
         converged run (32 substeps, 8 iterations; the middle member of each ensemble). \
         Cost is wall time per simulated second, the pool's (fastest of six runs) plus the \
         dam break's (from the ensemble's fastest run per particle, over two sweeps of the \
         table in opposite orders); the machine is shared, so compare ratios. A preset must meet the rest bar \
         (the pool within {}% of its spawned height, issue 17); among the settings that \
         do, the Pareto front is taken on the mean front error against Martin & Moyce.\n",
        POOL[0],
        POOL[1],
        reference.hydro.particles,
        reference.middle().particles,
        100.0 * REST_BAR
    )
    .unwrap();
    writeln!(
        md,
        "| setting | particles (dam) × runs | cost (ms / sim s) | front vs Martin & Moyce | front vs Koshizuka & Oka | height vs Martin & Moyce | pool volume error | pressure slope / ρg | front vs converged run | meets the rest bar |"
    )
    .unwrap();
    writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|").unwrap();
    let pct = |e: Option<f32>| e.map_or("–".to_string(), |e| format!("{:.1}%", 100.0 * e));
    for r in std::iter::once(&reference).chain(rows.iter()) {
        let cost_ms = 500.0 * r.cost();
        let fronts: Vec<_> = r.dams.iter().map(|d| d.front_curve()).collect();
        let heights: Vec<_> = r.dams.iter().map(|d| d.height_curve()).collect();
        let mm = mean_error(&fronts, &mm_front, T_MAX);
        let ko = mean_error(&fronts, &ko_front, T_MAX);
        let height = mean_error(&heights, &mm_height, T_MAX);
        let converged = rms_relative_error(&r.middle().front_curve(), &ref_front, T_MAX);
        let volume = (r.hydro.height_ratio - 1.0).abs();
        let error = mm.map_or(1.0, |e| e[0]);
        let eligible = volume <= REST_BAR;
        let spread = |e: Option<[f32; 2]>| {
            e.map_or("–".to_string(), |[m, sd]| {
                format!("{:.2}% ± {:.2}", 100.0 * m, 100.0 * sd)
            })
        };
        writeln!(
            md,
            "| {} | {} × {} | {:.0} | {} | {} | {} | {:.2}% | {:.2} | {} | {} |",
            r.name,
            r.middle().particles,
            r.dams.len(),
            cost_ms,
            spread(mm),
            spread(ko),
            pct(height.map(|e| e[0])),
            100.0 * volume,
            r.hydro.pressure_slope_ratio,
            pct(converged),
            if eligible { "yes" } else { "no" },
        )
        .unwrap();
        if !std::ptr::eq(r, &reference) {
            points.push(Point {
                name: r.name.clone(),
                cost_ms,
                error: error.max(1e-4),
                eligible,
            });
        }
    }
    // Pareto front among the settings that meet the rest bar: no other is both cheaper and
    // closer to experiment.
    let pareto: Vec<bool> = points
        .iter()
        .map(|p| {
            p.eligible
                && !points.iter().any(|q| {
                    q.eligible
                        && q.cost_ms <= p.cost_ms
                        && q.error <= p.error
                        && (q.cost_ms < p.cost_ms || q.error < p.error)
                })
        })
        .collect();
    writeln!(
        md,
        "\nPareto front (mean front error against Martin & Moyce against cost, among the \
         settings that meet the rest bar): {}.\n",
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
        "How the presets were chosen. A preset must keep a released block within 1% of \
         its height, which rules out 2 substeps at 2 iterations, 3 at up to 3 (3 × 3 \
         settles 1.3% low) and one iteration at 4. Among the rest, iterations buy rest \
         density and substeps buy the front: at 4 substeps a 4th iteration leaves the front \
         where it was (4.08% at 3 iterations, 4.11% at 4), 6 substeps move it to 3.72%. The presets \
         are points of that front (the costs of one setting move by 10–30% from run to run \
         on this shared machine, and with them its neighbours on the front): Fast 4 × 2, \
         Balanced 4 × 3 (the defaults) and Accurate 6 × 3, and the front's mean error \
         falls from one to the next against both experiments (4.16%, 4.08%, 3.72% against \
         Martin & Moyce; 3.93%, 3.77%, 3.49% against Koshizuka & Oka), towards the \
         converged run's. The first step, 0.08 of a point, is within the scatter of the \
         mean; without the walls' shear it went the other way (4.29%, 4.33%). Iterations \
         instead of substeps: 3 × 4 is on the front at 0.9 of Balanced's cost with Fast's \
         error and 0.68% of volume lost, and 2 × 8 meets the rest bar at Balanced's cost. \
         Fewer neighbours at the same particle count (the rest density rows: a smaller h \
         at the same spacing, about 12 neighbours in a hexagonal packing instead of 18): \
         the front comes closer to the experiments (3.55–3.73%) and at 4 substeps the cost \
         falls to 0.8–0.9 of Balanced's, but none of these meets the rest bar (the pool \
         settles 2.0–2.2% low, with the substeps of its h too) and the residual column is \
         further from Martin & Moyce (3.7–4.7% against 2.1%). Two findings \
         are not presets. Doubling Clavet's stiffnesses at 4 × 3 comes about as close to \
         the experiments as Accurate (3.79%) at Balanced's counts, but those set the \
         liquid's tension and droplets, its look, which a preset does not change. And at \
         h/2 the order is not kept (the h/2 rows; over 21 columns 4.57%, 4.75%, 4.96%): the \
         finer liquid's thinner surge tip runs further ahead with every step of \
         convergence, towards the inviscid limit. Most of the remaining error is the \
         model's, where the experiment is least certain: at T = 0.41 every setting is \
         7–10% behind Martin & Moyce, from T = 1.2 to 1.6 4–8% ahead (their column was held \
         by a paper diaphragm, and their clock is offset).\n"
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
         <text x=\"{}\" y=\"24\" font-size=\"15\" text-anchor=\"middle\">Front error against Martin &amp; Moyce vs cost (log–log); Pareto front in red, grey: misses the rest bar</text>\n\
         <line x1=\"{m}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n\
         <line x1=\"{m}\" y1=\"{m}\" x2=\"{m}\" y2=\"{}\" stroke=\"black\"/>\n\
         <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">wall time per simulated second (ms, one thread)</text>\n\
         <text x=\"18\" y=\"{}\" transform=\"rotate(-90 18 {})\" text-anchor=\"middle\">mean front error vs Martin &amp; Moyce (fraction)</text>\n",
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
        let colour = match (on, p.eligible) {
            (true, _) => "red",
            (false, true) => "#246",
            (false, false) => "#aaa",
        };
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
