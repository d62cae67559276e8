//! Rows given at each call: hull28 (f64) with the rate box `|x - p| <= 3` deg around a centre
//! `p` given per call, against the fixed polytope and against DAQP with the same box, on the
//! same queries, one run.
//!
//! Two query sets: the trajectory, run as a rate-limited control loop (`p` is the previous
//! command, so the box always holds with the polytope), and the random set with `p` a random
//! point of the polytope. Timed like the rest of the benchmark: cold calls batched, warm calls
//! in order, and a sweep over the distinct queries. DAQP takes the box as its simple bounds
//! (updated per call, `DAQP_UPDATE_d`); the fixed row is `generated::hull28::project` on the
//! same `y`. The interior-point method's `project_with` (`hull28_rate_ipm`, cold: it has no
//! warm start) follows, on the same queries. Every output is checked inside the polytope and
//! the box.

use std::fmt::Write as _;

use super::daqp::{Daqp, Start};
use super::{
    calibrate, fmt_ns, iteration_stats, make_queries, repeat, status_counts, summarize,
    time_batched, time_streaming, time_sweep, Config, Hull28, Overhead, Subject, Summary,
};

#[allow(
    clippy::all,
    clippy::pedantic,
    missing_docs,
    dead_code,
    reason = "generated at build time by build.rs: linted where qpgen is"
)]
mod generated_rate {
    include!(concat!(env!("OUT_DIR"), "/hull28_rate.rs"));
}
use generated_rate::hull28_rate as rate;

#[allow(
    clippy::all,
    clippy::pedantic,
    missing_docs,
    dead_code,
    reason = "generated at build time by build.rs: linted where qpgen is"
)]
mod generated_rate_ipm {
    include!(concat!(env!("OUT_DIR"), "/hull28_rate_ipm.rs"));
}
use generated_rate_ipm::hull28_rate_ipm as rate_ipm;

/// The interior-point module's parameters of a query (the same fields).
fn ipm_params(q: &Query) -> rate_ipm::Params {
    rate_ipm::Params {
        center: q.params.center,
        delta: q.params.delta,
        b: q.params.b,
    }
}

const N: usize = rate::N_VARS;

/// One query: the input and the box centre.
#[derive(Clone, Copy)]
struct Query {
    y: [f64; N],
    params: rate::Params,
}

/// The box of a query, as DAQP's bounds.
fn bounds(q: &Query) -> ([f64; N], [f64; N]) {
    let p = &q.params;
    (
        core::array::from_fn(|k| p.center[k] - p.delta[k]),
        core::array::from_fn(|k| p.center[k] + p.delta[k]),
    )
}

/// The largest violation of the polytope or the box at `x` (negative inside).
fn violation(poly: &super::Polytope, q: &Query, x: &[f64; N]) -> f64 {
    let (lo, hi) = bounds(q);
    (0..N)
        .map(|k| (lo[k] - x[k]).max(x[k] - hi[k]))
        .fold(poly.violation(x), f64::max)
}

/// The query sets of the section: trajectory as a control loop, and random.
fn query_sets(cfg: &Config, poly: &super::Polytope) -> [(&'static str, Vec<Query>); 2] {
    let sets = make_queries(poly, cfg.queries, cfg.seed);
    let delta = rate::Params::DEFAULT.delta;
    let mut previous = rate::SAFE_POINT;
    let trajectory = sets
        .trajectory
        .iter()
        .map(|y| {
            let q = Query {
                y: Hull28::point(y),
                params: rate::Params {
                    center: previous,
                    delta,
                    ..rate::Params::DEFAULT
                },
            };
            previous = rate::project_with(&q.y, &q.params).x;
            q
        })
        .collect();
    let random: Vec<Query> = sets
        .random
        .iter()
        .zip(sets.random.iter().rev())
        .map(|((y, _), (c, _))| {
            let c = Hull28::point(c);
            Query {
                y: Hull28::point(y),
                params: rate::Params {
                    center: generated::hull28::project(&c).x,
                    delta,
                    ..rate::Params::DEFAULT
                },
            }
        })
        .collect();
    [
        ("trajectory (control loop)", trajectory),
        ("random", random),
    ]
}

struct Row {
    label: String,
    time: Summary,
    sweep: Option<f64>,
    outside: usize,
    /// Mean and largest iteration count, for the generated solvers.
    iterations: Option<(f64, u32)>,
    note: String,
}

fn row(label: &str, timed: &mut [f64], sweep: Option<f64>, outside: usize, note: String) -> Row {
    Row {
        label: label.to_owned(),
        time: summarize(timed),
        sweep,
        outside,
        iterations: None,
        note,
    }
}

/// The section's tables, as Markdown.
pub(super) fn run(cfg: &Config) -> String {
    let poly = Hull28::polytope();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\n### Rows given at each call: hull28 (f64) with a rate box of half-width {} deg, one run\n",
        rate::Params::DEFAULT.delta[0]
    );
    for (name, queries) in query_sets(cfg, &poly) {
        let oh: Overhead = calibrate(&queries[0]);
        let mut rows = Vec::new();
        let fixed: Vec<[f64; N]> = queries.iter().map(|q| q.y).collect();
        let mut t = repeat(|| time_batched(&fixed, oh, generated::hull28::project)).raw;
        let sweep = time_sweep(&fixed, oh, generated::hull28::project);
        rows.push(Row {
            iterations: Some(iteration_stats(
                fixed
                    .iter()
                    .map(|y| generated::hull28::project(y).iterations),
            )),
            ..row(
                "fixed polytope (`generated::hull28::project`, same y)",
                &mut t,
                Some(sweep),
                0,
                String::new(),
            )
        });

        let cold: Vec<rate::Solution> = queries
            .iter()
            .map(|q| rate::project_with(&q.y, &q.params))
            .collect();
        let outside = queries
            .iter()
            .zip(&cold)
            .filter(|(q, s)| violation(&poly, q, &s.x) > 1e-9)
            .count();
        let statuses = status_counts(cold.iter().map(|s| s.status));
        let mut t =
            repeat(|| time_batched(&queries, oh, |q| rate::project_with(&q.y, &q.params))).raw;
        let sweep = time_sweep(&queries, oh, |q| rate::project_with(&q.y, &q.params));
        rows.push(Row {
            iterations: Some(iteration_stats(cold.iter().map(|s| s.iterations))),
            ..row(
                "rate box, cold (`project_with`)",
                &mut t,
                Some(sweep),
                outside,
                statuses,
            )
        });
        let mut solver = rate::Solver::new();
        let warm_iterations = iteration_stats(
            queries
                .iter()
                .map(|q| solver.project_with(&q.y, &q.params).iterations),
        );
        let mut solver = rate::Solver::new();
        let mut t =
            repeat(|| time_streaming(&queries, oh, |q| solver.project_with(&q.y, &q.params))).raw;
        rows.push(Row {
            iterations: Some(warm_iterations),
            ..row(
                "rate box, warm (`Solver::project_with`, in order)",
                &mut t,
                None,
                outside,
                String::new(),
            )
        });

        match (
            Daqp::with_box(&poly, Some(super::daqp::TIGHT_PRIMAL_TOL)),
            Daqp::with_box(&poly, Some(super::daqp::TIGHT_PRIMAL_TOL)),
        ) {
            (Ok(mut cold_daqp), Ok(mut warm_daqp)) => {
                let solve = |d: &mut Daqp, q: &Query, start| {
                    let (lo, hi) = bounds(q);
                    let mut x = [0.0; N];
                    let (flag, _) = d.project_bounds(&q.y, (&lo, &hi), &mut x, start);
                    (x, flag)
                };
                let outs: Vec<([f64; N], i32)> = queries
                    .iter()
                    .map(|q| solve(&mut cold_daqp, q, Start::Cold))
                    .collect();
                let outside = queries
                    .iter()
                    .zip(&outs)
                    .filter(|(q, o)| violation(&poly, q, &o.0) > 1e-9)
                    .count();
                let diff = outs
                    .iter()
                    .zip(&cold)
                    .map(|(o, s)| super::dist_inf(&o.0, &s.x))
                    .fold(0.0, f64::max);
                let not_optimal = outs
                    .iter()
                    .filter(|o| o.1 != super::daqp::EXIT_OPTIMAL)
                    .count();
                let mut t = repeat(|| {
                    time_batched(&queries, oh, |q| solve(&mut cold_daqp, q, Start::Cold))
                })
                .raw;
                let sweep = time_sweep(&queries, oh, |q| solve(&mut cold_daqp, q, Start::Cold));
                rows.push(row(
                    "DAQP 0.11, the box as simple bounds, cold",
                    &mut t,
                    Some(sweep),
                    outside,
                    format!("max |x_daqp - x_project_with| {diff:.1e}; {not_optimal} not optimal"),
                ));
                let mut t = repeat(|| {
                    time_streaming(&queries, oh, |q| solve(&mut warm_daqp, q, Start::Warm))
                })
                .raw;
                rows.push(row(
                    "DAQP 0.11, the box as simple bounds, warm (in order)",
                    &mut t,
                    None,
                    0,
                    String::new(),
                ));
            }
            (Err(e), _) | (_, Err(e)) => {
                let _ = writeln!(out, "DAQP skipped: {e}\n");
            }
        }

        let with_ipm: Vec<(Query, rate_ipm::Params)> =
            queries.iter().map(|q| (*q, ipm_params(q))).collect();
        let ipm: Vec<rate_ipm::Solution> = with_ipm
            .iter()
            .map(|(q, p)| rate_ipm::project_with(&q.y, p))
            .collect();
        let outside = queries
            .iter()
            .zip(&ipm)
            .filter(|(q, s)| violation(&poly, q, &s.x) > 1e-9)
            .count();
        let diff = ipm
            .iter()
            .zip(&cold)
            .map(|(a, b)| super::dist_inf(&a.x, &b.x))
            .fold(0.0, f64::max);
        let statuses = status_counts(ipm.iter().map(|s| s.status));
        let mut t =
            repeat(|| time_batched(&with_ipm, oh, |(q, p)| rate_ipm::project_with(&q.y, p))).raw;
        let sweep = time_sweep(&with_ipm, oh, |(q, p)| rate_ipm::project_with(&q.y, p));
        rows.push(Row {
            iterations: Some(iteration_stats(ipm.iter().map(|s| s.iterations))),
            ..row(
                "rate box, interior point, cold (`hull28_rate_ipm::project_with`)",
                &mut t,
                Some(sweep),
                outside,
                format!("{statuses}; max |x_ipm - x_project_with| {diff:.1e}"),
            )
        });
        let fixed_median = rows[0].time.median;
        let cold_median = rows[1].time.median;
        let _ = writeln!(out, "{name}, {} queries:\n", queries.len());
        let _ = writeln!(out, "| solver | median | p99 | max | sweep mean | mean / max iter | outside P or the box | vs `project_with` cold (median) | note |");
        let _ = writeln!(out, "|---|---:|---:|---:|---:|---:|---:|---:|---|");
        for r in &rows {
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} | {:.2}x | {} |",
                r.label,
                fmt_ns(r.time.median),
                fmt_ns(r.time.p99),
                fmt_ns(r.time.max),
                r.sweep.map_or_else(|| "-".to_owned(), fmt_ns),
                r.iterations.map_or_else(
                    || "-".to_owned(),
                    |(mean, max)| format!("{mean:.2} / {max}")
                ),
                r.outside,
                r.time.median / cold_median,
                r.note
            );
        }
        let _ = writeln!(
            out,
            "\n`project_with` cold / fixed `project` (median): {:.2}x (target at most 1.3x)\n",
            cold_median / fixed_median
        );
    }
    out
}
