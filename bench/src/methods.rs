//! Every method on hull28 (f64), same queries, one run: the generated solvers of each method,
//! DAQP (when `build.rs` could build it), OSQP (feature `osqp`), Clarabel and the
//! box-saturation floor, on each of the three query sets (random, the trajectory, the hard set
//! of the worst-case search).
//!
//! The generated methods are a list ([`METHODS`]); a new solver of the `generated` crate is one
//! more entry. OSQP (the `osqp` crate 0.6, OSQP 0.6 C code) is set up once with `P = I`, the rows
//! `A`, `l = -inf`, `u = b`, warm starting and polishing on, `eps_abs = eps_rel = 1e-9`; per
//! query `update_lin_cost(-y)` and `solve()` are timed, one call per timer pair, like Clarabel.
//! The box floor clamps each coordinate into the polytope's bounding box (from its vertices):
//! no optimisation at all, and not a projection; the table says how often it leaves `P`.
//! DAQP is set up once (see [`super::daqp`]) and solves cold: `f = -y`, working set reset.
//! It is timed like the generated methods, and its exit flags are counted.
//! Accuracy is measured against the generated active-set solver (exact to about 1e-12 here).
//!
//! Besides the batched per-query times, every method that is batched is also timed in a
//! sweep ([`super::time_sweep`]): one pass over all the distinct queries, so that no query
//! is repeated back to back (repetition trains the branch predictor on that query).

use std::fmt::Write as _;
use std::hint::black_box;

use super::daqp::{self, Daqp, Start};
use super::{
    calibrate, daqp_flag_counts, dist_inf, fmt_ns, make_queries, repeat, summarize, time_batched,
    time_sweep, Clarabel, ClarabelSolve, Config, DaqpOut, Hull28, Overhead, Subject, Summary,
};

/// Number of variables of hull28.
const N: usize = generated::hull28::N_VARS;

/// One generated method: a label and a cold `project` returning the point and the
/// iteration (or hyperplane test) count.
struct Method {
    /// Name in the table.
    label: &'static str,
    /// The projection.
    project: fn(&[f64; N]) -> ([f64; N], u32),
}

/// The generated methods on hull28, f64. The interior-point solver is added here as
/// `Method { label: "interior point (generated::hull28_ipm)", project: |y| { let s = generated::hull28_ipm::project(y); (s.x, s.iterations) } }`.
const METHODS: &[Method] = &[
    Method {
        label: "active set (`generated::hull28`)",
        project: |y| {
            let s = generated::hull28::project(y);
            (s.x, s.iterations)
        },
    },
    Method {
        label: "explicit (`generated::hull28_explicit`)",
        project: |y| {
            let s = generated::hull28_explicit::project(y);
            (s.x, s.iterations)
        },
    },
    Method {
        label: "interior point (`generated::hull28_ipm`)",
        project: |y| {
            let s = generated::hull28_ipm::project(y);
            (s.x, s.iterations)
        },
    },
];

/// Largest `|x - x_active_set|_inf` and largest row violation of a method's points.
type AccuracyOf<'a> = dyn Fn(&[[f64; N]]) -> (f64, f64) + 'a;

/// One row of the methods table.
struct Line {
    label: String,
    time: Summary,
    best_max: Option<f64>,
    iters: Option<(f64, u32)>,
    /// Largest `|x - x_active_set|_inf` and largest row violation.
    accuracy: Option<(f64, f64)>,
    /// Mean time per query of a sweep over all queries ([`time_sweep`]), and the mean of the
    /// batched per-query times (first timed pass), to compare like with like.
    sweep: Option<(f64, f64)>,
    note: String,
}

impl Line {
    /// A row without figures: a method that was not run, and why (in `label`).
    fn skipped(label: String) -> Self {
        Line {
            label,
            time: Summary {
                median: f64::NAN,
                p99: f64::NAN,
                max: f64::NAN,
            },
            best_max: None,
            iters: None,
            accuracy: None,
            sweep: None,
            note: String::new(),
        }
    }
}

/// The bounding box of hull28 from its vertices.
fn bounding_box(p: &super::Polytope) -> ([f64; N], [f64; N]) {
    let mut lo = [f64::INFINITY; N];
    let mut hi = [f64::NEG_INFINITY; N];
    for v in p.vertices() {
        for k in 0..N {
            lo[k] = lo[k].min(v.x[k]);
            hi[k] = hi[k].max(v.x[k]);
        }
    }
    (lo, hi)
}

/// Runs the comparison; returns the Markdown section.
pub(super) fn run(cfg: &Config) -> String {
    let poly = Hull28::polytope();
    let sets = make_queries(&poly, cfg.queries, cfg.seed);
    let random: Vec<[f64; N]> = sets.random.iter().map(|(y, _)| Hull28::point(y)).collect();
    let trajectory: Vec<[f64; N]> = sets.trajectory.iter().map(|y| Hull28::point(y)).collect();
    let mut out = table(cfg, &poly, "random set", &random);
    out.push_str(&table(
        cfg,
        &poly,
        "trajectory (every call cold, the control loop's inputs in order)",
        &trajectory,
    ));
    match hard_set() {
        Ok(hard) => out.push_str(&table(
            cfg,
            &poly,
            "hard set of the worst-case search",
            &hard,
        )),
        Err(e) => {
            let _ = writeln!(out, "\nHard set skipped: {e}");
        }
    }
    out
}

/// The hard query set of hull28 that the generator's worst-case search exports
/// (`qpgen::math::worst_case::hard_inputs`, as `qpgen check --export-hard` writes it): the
/// inputs with the most active-set iterations, far inputs and inputs near the vertices
/// closest to degenerate.
fn hard_set() -> Result<Vec<[f64; N]>, String> {
    use qpgen::math::worst_case::{hard_inputs, HARD_KEEP, HARD_SEARCH_POINTS};
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../polytopes/hull28.json");
    let poly = qpgen::read_and_validate(std::path::Path::new(path), &qpgen::Options::default())
        .map_err(|e| e.to_string())?;
    let data = qpgen::codegen::method_data(&poly, &qpgen::Options::default())
        .map_err(|e| e.to_string())?;
    let set = hard_inputs(&data, HARD_SEARCH_POINTS, HARD_KEEP);
    Ok(set
        .most_iterations
        .iter()
        .chain(&set.far)
        .chain(&set.near_degenerate)
        .map(|y| Hull28::point(y))
        .collect())
}

/// The methods table on one query set.
fn table(cfg: &Config, poly: &super::Polytope, set: &str, queries: &[[f64; N]]) -> String {
    let poly = poly.clone();
    let queries = queries.to_vec();
    let oh = calibrate(&queries[0]);
    let reference: Vec<[f64; N]> = queries
        .iter()
        .map(|y| generated::hull28::project(y).x)
        .collect();
    let accuracy = |outs: &[[f64; N]]| {
        let err = outs
            .iter()
            .zip(&reference)
            .map(|(x, r)| dist_inf(x, r))
            .fold(0.0, f64::max);
        let viol = outs
            .iter()
            .map(|x| poly.violation(x))
            .fold(f64::NEG_INFINITY, f64::max);
        (err, viol)
    };
    let mut lines = Vec::new();

    // Clarabel first: its median is the yardstick.
    let nc = cfg.clarabel_queries.min(queries.len());
    let mut clarabel = Clarabel::new(&poly);
    let clar: Vec<ClarabelSolve> = queries[..nc]
        .iter()
        .map(|y| clarabel.solve(y, oh))
        .collect();
    let mut t: Vec<f64> = clar.iter().map(|s| s.ns).collect();
    let clar_outs: Vec<[f64; N]> = clar
        .iter()
        .map(|s| core::array::from_fn(|k| s.x[k]))
        .collect();
    let clar_time = summarize(&mut t);
    let err = {
        let e = clar_outs
            .iter()
            .zip(&reference)
            .map(|(x, r)| dist_inf(x, r))
            .fold(0.0, f64::max);
        let v = clar_outs
            .iter()
            .map(|x| poly.violation(x))
            .fold(f64::NEG_INFINITY, f64::max);
        (e, v)
    };
    let clar_iters = super::iteration_stats(clar.iter().map(|s| &s.iterations));

    for m in METHODS {
        let outs: Vec<([f64; N], u32)> = queries.iter().map(|y| (m.project)(y)).collect();
        let timed = repeat(|| time_batched(&queries, oh, |y| (m.project)(y)));
        let sweep = time_sweep(&queries, oh, |y| (m.project)(y));
        let xs: Vec<[f64; N]> = outs.iter().map(|o| o.0).collect();
        lines.push(Line {
            label: m.label.to_owned(),
            time: summarize(&mut timed.raw.clone()),
            best_max: Some(summarize(&mut timed.best.clone()).max),
            iters: Some(super::iteration_stats(outs.iter().map(|o| &o.1))),
            accuracy: Some(accuracy(&xs)),
            sweep: Some((sweep, mean(&timed.raw))),
            note: String::new(),
        });
    }

    lines.push(daqp_line(&poly, &queries, &accuracy, &lines[0], None, oh));
    if cfg!(daqp) {
        lines.push(daqp_line(
            &poly,
            &queries,
            &accuracy,
            &lines[0],
            Some(daqp::TIGHT_PRIMAL_TOL),
            oh,
        ));
    }
    lines.extend(osqp_line(&poly, &queries[..nc], &reference[..nc], oh));

    lines.push(Line {
        label: format!("Clarabel 0.11.1 ({nc} queries)"),
        time: clar_time,
        best_max: None,
        iters: Some(clar_iters),
        accuracy: Some(err),
        sweep: None,
        note: "tolerances 1e-10".into(),
    });

    // The box-saturation floor.
    let (lo, hi) = bounding_box(&poly);
    let clamp = |y: &[f64; N]| -> [f64; N] { core::array::from_fn(|k| y[k].clamp(lo[k], hi[k])) };
    let timed = repeat(|| time_batched(&queries, oh, |y| clamp(black_box(y))));
    let sweep = time_sweep(&queries, oh, |y| clamp(black_box(y)));
    let outs: Vec<[f64; N]> = queries.iter().map(clamp).collect();
    let tol = 1e-9 * (1.0 + poly.b.iter().fold(0.0_f64, |a, b| a.max(b.abs())));
    let outside = outs.iter().filter(|x| poly.violation(*x) > tol).count();
    let outside_of_outside = queries
        .iter()
        .zip(&outs)
        .filter(|(y, x)| poly.violation(*y) > 0.0 && poly.violation(*x) > tol)
        .count();
    let n_outside_queries = queries.iter().filter(|y| poly.violation(*y) > 0.0).count();
    let fmt_box = |v: &[f64; N]| {
        v.iter()
            .map(|x| format!("{x:.1}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    lines.push(Line {
        label: format!(
            "box saturation into the bounding box [{}]..[{}] (floor, not a projection)",
            fmt_box(&lo),
            fmt_box(&hi)
        ),
        time: summarize(&mut timed.raw.clone()),
        best_max: Some(summarize(&mut timed.best.clone()).max),
        iters: None,
        accuracy: Some(accuracy(&outs)),
        sweep: Some((sweep, mean(&timed.raw))),
        note: format!(
            "leaves P on {outside} of {} queries ({:.1} %; {outside_of_outside} of the {n_outside_queries} queries outside P)",
            outs.len(),
            100.0 * outside as f64 / outs.len() as f64
        ),
    });

    let mut out = String::new();
    let _ = writeln!(
        out,
        "\n### Methods on hull28 (f64), {set}, one run\n\n\
         Same {} queries for every row (Clarabel and OSQP: the first {nc}). Generated methods, DAQP and the box floor: batched \
         timing as above; Clarabel and OSQP: one solve per timer pair. Sweep: one pass over all {} queries in order, \
         each call on a different query (no back-to-back repetition to train the branch predictor), loop overhead \
         subtracted; mean per query (and the pass's total), median of {} passes after a warm-up; \
         next to it the mean of the batched per-query times (the median hides the tail). \
         Clarabel and OSQP are timed one distinct query per call already. \
         Accuracy: largest `|x - x_active_set|_inf` \
         (the active-set solver is exact to ~1e-12 here) and the largest row violation `max(A x - b)`. \
         Ratios: Clarabel's median over this row's median, and over this row's raw max.\n",
        queries.len(),
        queries.len(),
        super::REPS
    );
    let explicit = lines.iter().find(|l| l.label.starts_with("explicit"));
    if let Some(e) = explicit {
        let _ = writeln!(
            out,
            "Targets: explicit max <= 300 ns: {} (raw {}, best of 3 {}); every method >= 20x faster than Clarabel's median: see the ratio column.\n",
            if e.time.max <= 300.0 || e.best_max.is_some_and(|b| b <= 300.0) { "PASS" } else { "FAIL" },
            fmt_ns(e.time.max),
            e.best_max.map_or("-".into(), fmt_ns)
        );
    }
    out.push_str(
        "| method | median | p99 | max (raw) | max of per-query best of 3 | mean: sweep (its total) / batched | mean iter | max iter | max abs(x - x_as) | max violation | Clarabel median / median | Clarabel median / max | notes |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for l in &lines {
        let (mean_it, max_it) = l.iters.map_or(("-".to_owned(), "-".to_owned()), |(a, m)| {
            (format!("{a:.2}"), m.to_string())
        });
        let (acc, viol) = l.accuracy.map_or(("-".into(), "-".into()), |(a, v)| {
            (format!("{a:.1e}"), format!("{v:.1e}"))
        });
        let ratio = |t: f64| {
            if t >= 1.0 {
                format!("{:.0}x", clar_time.median / t)
            } else {
                "-".into()
            }
        };
        let sweep = l.sweep.map_or("-".into(), |(s, b)| {
            format!(
                "{} ({}) / {}",
                fmt_ns(s),
                fmt_ns(s * queries.len() as f64),
                fmt_ns(b)
            )
        });
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {sweep} | {mean_it} | {max_it} | {acc} | {viol} | {} | {} | {} |",
            l.label,
            fmt_ns(l.time.median),
            fmt_ns(l.time.p99),
            fmt_ns(l.time.max),
            l.best_max.map_or("-".into(), fmt_ns),
            ratio(l.time.median),
            ratio(l.time.max),
            l.note
        );
    }
    out
}

/// OSQP on the queries, warm-started; `None` without the `osqp` feature.
#[cfg(feature = "osqp")]
fn osqp_line(
    poly: &super::Polytope,
    queries: &[[f64; N]],
    reference: &[[f64; N]],
    oh: Overhead,
) -> Option<Line> {
    use osqp::{CscMatrix, Problem, Settings};
    use std::time::Instant;
    let m = poly.a.len();
    let p = CscMatrix::from(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).into_upper_tri();
    let rows: Vec<[f64; N]> = poly
        .a
        .iter()
        .map(|r| core::array::from_fn(|k| r[k]))
        .collect();
    let a = CscMatrix::from(&rows[..]);
    let lower = vec![-f64::INFINITY; m];
    let q0: Vec<f64> = poly.centre.iter().map(|c| -c).collect();
    let settings = Settings::default()
        .verbose(false)
        .eps_abs(1e-9)
        .eps_rel(1e-9)
        .polish(true)
        .warm_start(true)
        .max_iter(1_000_000);
    let mut prob = match Problem::new(p, &q0, a, &lower, &poly.b, &settings) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("OSQP setup failed: {e:?}");
            return None;
        }
    };
    let mut times = Vec::with_capacity(queries.len());
    let mut outs = Vec::with_capacity(queries.len());
    let mut iters = Vec::with_capacity(queries.len());
    let mut failed = 0;
    for y in queries {
        let q: Vec<f64> = y.iter().map(|v| -v).collect();
        let t0 = Instant::now();
        prob.update_lin_cost(&q);
        let status = prob.solve();
        let ns = (t0.elapsed().as_nanos() as f64 - oh.pair).max(0.0);
        times.push(ns);
        iters.push(status.iter());
        match status.x() {
            Some(x) => outs.push(core::array::from_fn(|k| x[k])),
            None => {
                failed += 1;
                outs.push([f64::NAN; N]);
            }
        }
    }
    let err = outs
        .iter()
        .zip(reference)
        .map(|(x, r)| dist_inf(x, r))
        .fold(0.0, f64::max);
    let viol = outs
        .iter()
        .map(|x| poly.violation(x))
        .fold(f64::NEG_INFINITY, f64::max);
    let errs: Vec<f64> = outs
        .iter()
        .zip(reference)
        .map(|(x, r)| dist_inf(x, r))
        .collect();
    let mut sorted = errs.clone();
    let med_err = summarize(&mut sorted).median;
    Some(Line {
        label: format!("OSQP 0.6 (`osqp` crate, warm-started, {} queries)", queries.len()),
        time: summarize(&mut times),
        best_max: None,
        iters: Some(super::iteration_stats(iters.iter())),
        accuracy: Some((err, viol)),
        sweep: None,
        note: format!(
            "eps_abs = eps_rel = 1e-9, polish on; median error {med_err:.1e}; {failed} without a solution"
        ),
    })
}

/// Without the `osqp` feature: a row saying how to get it.
#[cfg(not(feature = "osqp"))]
fn osqp_line(
    _poly: &super::Polytope,
    _queries: &[[f64; N]],
    _reference: &[[f64; N]],
    _oh: Overhead,
) -> Option<Line> {
    Some(Line::skipped(
        "OSQP: not built (run with `--features osqp`)".into(),
    ))
}

/// DAQP, cold, on the queries (default settings, or `primal_tol`): timed like the generated
/// methods; the note gives its exit flags and its times over those of `ours` (the active-set
/// row).
fn daqp_line(
    poly: &super::Polytope,
    queries: &[[f64; N]],
    accuracy: &AccuracyOf<'_>,
    ours: &Line,
    primal_tol: Option<f64>,
    oh: Overhead,
) -> Line {
    let mut solver = match Daqp::new(poly, primal_tol) {
        Ok(s) => s,
        Err(why) => return Line::skipped(format!("DAQP: skipped ({why})")),
    };
    let mut x = [0.0; N];
    let outs: Vec<DaqpOut> = queries
        .iter()
        .map(|y| {
            let (flag, iterations) = solver.project(y, &mut x, Start::Cold);
            (x.to_vec(), flag, iterations)
        })
        .collect();
    let mut cold = |y: &[f64; N]| solver.project(y, &mut x, Start::Cold);
    let timed = repeat(|| time_batched(queries, oh, &mut cold));
    let sweep = time_sweep(queries, oh, &mut cold);
    let xs: Vec<[f64; N]> = outs
        .iter()
        .map(|o| core::array::from_fn(|k| o.0[k]))
        .collect();
    let time = summarize(&mut timed.raw.clone());
    let best_max = summarize(&mut timed.best.clone()).max;
    let non_optimal = outs.iter().filter(|o| o.1 != daqp::EXIT_OPTIMAL).count();
    let times = |a: f64, b: f64| format!("{:.1}x", a / b);
    let note = format!(
        "cold, f = -y; exit flags: {} ({non_optimal} not optimal); DAQP's time over the active \
         set's: median {}, p99 {}, max {}, best-of-3 max {}, sweep {}",
        daqp_flag_counts(&outs),
        times(time.median, ours.time.median),
        times(time.p99, ours.time.p99),
        times(time.max, ours.time.max),
        times(best_max, ours.best_max.unwrap_or(f64::NAN)),
        times(sweep, ours.sweep.map_or(f64::NAN, |s| s.0)),
    );
    Line {
        label: match primal_tol {
            None => "DAQP 0.11 (C, -O3), cold, default settings (primal_tol 1e-6)".into(),
            Some(t) => format!("DAQP 0.11 (C, -O3), cold, primal_tol {t:e}"),
        },
        time,
        best_max: Some(best_max),
        iters: Some(super::iteration_stats(outs.iter().map(|o| &o.2))),
        accuracy: Some(accuracy(&xs)),
        sweep: Some((sweep, mean(&timed.raw))),
        note,
    }
}

/// Arithmetic mean (NaN for an empty sample).
fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}
