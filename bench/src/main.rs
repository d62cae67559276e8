//! `qpgen-bench`: per-solve timing of the committed generated projection solvers against
//! Clarabel and DAQP, on fixed seeded query sets.
//!
//! Run with `cargo run --release -p qpgen-bench` (about 65 s on the 2-core development
//! machine with DAQP, after the build) or `cargo run --release -p qpgen-bench -- --quick`
//! (about 5 s, 2,000 queries per set and 500 of them for Clarabel).
//! `--seed N` changes the query sets. Everything is printed as Markdown to stdout.
//!
//! # What is measured
//!
//! For each generated module (`hull28`, `hull28_f32`, `box_cut`, `arm6_velocity`):
//!
//! * **Random set** (20,000 queries, `--quick` 2,000), shuffled, the same for every solver:
//!   25 % inside, 25 % within a relative 1e-9..1e-2 of the boundary (either side, along rays
//!   from the safe point), 20 % at or near vertices (the vertex itself, or the vertex moved
//!   into its normal cone so that the projection is the degenerate vertex, optionally
//!   perturbed), 30 % far outside at 1..10 polytope radii from the safe point. The radius is
//!   the largest distance of a vertex from the safe point; vertices are found by enumerating
//!   all `n`-row subsets.
//! * **Trajectory set** (as many queries): a smooth random walk, a damped second-order process
//!   sampled every 25 ms (one control-loop tick), scaled so that its RMS distance from the
//!   safe point is 0.8 radii. Consecutive queries are close, which is what warm start exploits.
//!
//! Solvers: the generated `project` (cold start), the generated `Solver::project` (warm start
//! from the previous query of the trajectory), DAQP 0.11 (f64 modules; see below),
//! Clarabel 0.11.1 and, for `hull28`, clamping
//! each coordinate to `[110, 150]` (the box-saturation reference, not a projection onto
//! `hull28`; it is the floor of what any per-tick safety filter can cost).
//!
//! # Timing method
//!
//! A generated solve takes on the order of 100 ns, while one `Instant::now()` costs about
//! 20-30 ns. So each query is timed as a batch of `K = 32` back-to-back calls on that query
//! (`std::hint::black_box` on input and output of every call, so that nothing is hoisted
//! or removed), the measured overhead of an empty batch (the timer pair plus the loop with
//! its `black_box`es) is subtracted, and the rest is divided by `K`. The overhead is printed.
//! For the warm solver, each of the `K` calls starts from a copy of the solver state that
//! the previous trajectory query left (the state is a few machine words), so every timed call
//! is a genuine warm start from the previous tick, not from the same query.
//!
//! Before the timed passes there is an untimed warm-up pass (which also records the outputs,
//! iterations and statuses). Three timed passes follow: median, p99 and max are those of the
//! first pass ("raw"); "max of per-query best of 3" is the maximum over queries of the
//! smallest of the three per-query times, which removes most one-off interrupts but not
//! systematically slow queries. Nothing is pinned and no privileges are needed, so the raw
//! maximum includes whatever the OS does.
//!
//! Repeating one query `K` times trains caches and the branch predictor on it, which
//! flatters the per-query time. Two cross-checks are printed in a second table:
//! *unbatched* (one call per timer pair, overhead subtracted: honest about the first call
//! but with timer noise) and *streaming* (chunks of `K` consecutive different queries, per
//! chunk mean; for warm start with a live solver, exactly as in a control loop).
//!
//! Clarabel is built once per polytope with `P = W` (upper-triangular CSC; `W = I` except for
//! `arm6_velocity`, whose weights are `[4, 4, 2, 1, 1, 1]` as in
//! `polytopes/arm6_velocity.json`), `q = -W c` for the safe point `c`, the rows `A`, `b` in a
//! nonnegative cone, presolve disabled and `tol_gap_abs = tol_gap_rel = tol_feas = 1e-10`.
//! Per query it is timed once around `update_q(&q)` with `q = -W y` and `solve()`; one call per
//! timer pair is fine at tens of microseconds. Its solutions are the sanity check of the
//! generated ones: `max |x_generated - x_clarabel|_inf`, also relative to `1 + |y - c|_inf`
//! (the reference doc notes Clarabel's own error of up to ~1e-3 far away, so this bound is
//! dominated by Clarabel).
//!
//! DAQP 0.11 (C, built by `build.rs` when its sources can be had, see [`daqp`]) is set up once
//! per f64 polytope with `H = W`, `f = -W c`, the rows `A`, `bupper = b`, `blower = -inf`,
//! default settings but `primal_tol = 1e-10` (its default, 1e-6, accepts points a few 1e-6
//! from the projection; the method comparison has a row with it).
//! A cold solve writes `f = -W y`, resets the working set and solves; it is timed exactly like
//! the generated cold solver (batches of `K`, best of 3, streaming, unbatched). A warm solve
//! keeps DAQP's working set from the previous trajectory tick; its workspace cannot be copied
//! like a generated `Solver`, so it is timed with one live workspace: one call per timer pair
//! in trajectory order (and streaming). Every DAQP exit flag is counted, and its points are
//! compared with the generated solver's.

// Unsafe code is denied everywhere but in the FFI of `daqp`, which allows it item by item.
#![deny(unsafe_code)]

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::hint::black_box;
use std::time::Instant;

mod daqp;
mod methods;
mod runtime;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SupportedConeT};
use qpgen::math::rng::SplitMix64;

/// Calls per timed batch.
const K: usize = 32;
/// Timed passes after the warm-up pass (the first one gives the raw statistics).
const REPS: usize = 3;
/// Fraction of the random set in each class, in the order of [`Class::ALL`].
const CLASS_SHARE: [f64; 4] = [0.25, 0.25, 0.20, 0.30];
/// Control-loop period of the trajectory (seconds).
const TICK: f64 = 0.025;
/// RMS distance of the trajectory from the safe point, in polytope radii.
const TRAJ_RMS_RADII: f64 = 0.8;
/// Box of the saturation reference for `hull28` (deg, every coordinate).
const HULL28_BOX: (f64, f64) = (110.0, 150.0);
/// Weights of `arm6_velocity` (from `polytopes/arm6_velocity.json`).
const ARM6_WEIGHTS: [f64; 6] = [4.0, 4.0, 2.0, 1.0, 1.0, 1.0];

// ---------------------------------------------------------------------------------------
// Command line

/// Run configuration.
#[derive(Clone, Copy, Debug)]
struct Config {
    /// `--quick` was given.
    quick: bool,
    /// Queries in the random set and in the trajectory.
    queries: usize,
    /// Queries of each set solved (and timed) by Clarabel: a prefix of the set.
    clarabel_queries: usize,
    /// Seed of the query sets.
    seed: u64,
}

impl Config {
    /// Parses the arguments after the program name.
    fn from_args(args: &[String]) -> Result<Config, String> {
        let mut quick = false;
        let mut seed = 0x5eed_2024_u64;
        let mut it = args.iter();
        while let Some(arg) = it.next() {
            match arg.as_str() {
                "--quick" => quick = true,
                "--seed" => {
                    let v = it.next().ok_or("--seed needs a value")?;
                    seed = v.parse().map_err(|e| format!("--seed {v}: {e}"))?;
                }
                "-h" | "--help" => {
                    return Err(
                        "usage: cargo run --release -p qpgen-bench [-- --quick] [--seed N]"
                            .to_owned(),
                    )
                }
                other => return Err(format!("unknown argument {other:?} (try --help)")),
            }
        }
        let (queries, clarabel_queries) = if quick {
            (2_000, 500)
        } else {
            (20_000, 20_000)
        };
        Ok(Config {
            quick,
            queries,
            clarabel_queries,
            seed,
        })
    }
}

// ---------------------------------------------------------------------------------------
// Geometry (f64, original coordinates)

/// Dot product.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Euclidean norm.
fn norm2(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// Max norm of `a - b`.
fn dist_inf(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// A polytope `{x : A x <= b}` with its safe point and the weights of the projection.
#[derive(Clone, Debug)]
struct Polytope {
    /// Number of variables.
    n: usize,
    /// Rows of `A`.
    a: Vec<Vec<f64>>,
    /// Right-hand sides.
    b: Vec<f64>,
    /// The safe (interior) point; the centre of the query sets.
    centre: Vec<f64>,
    /// Weights `W` of `|x - y|_W^2`.
    weights: Vec<f64>,
}

/// A vertex and the rows active there.
struct Vertex {
    /// The point.
    x: Vec<f64>,
    /// Indices of the rows with `a . x = b` (to a tolerance).
    active: Vec<usize>,
}

impl Polytope {
    /// Largest `a_i . x - b_i`.
    fn violation(&self, x: &[f64]) -> f64 {
        self.a
            .iter()
            .zip(&self.b)
            .map(|(a, b)| dot(a, x) - b)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Distance from the centre to the boundary along the unit direction `d`.
    fn ray_exit(&self, d: &[f64]) -> f64 {
        let mut t = f64::INFINITY;
        for (a, b) in self.a.iter().zip(&self.b) {
            let ad = dot(a, d);
            if ad > 1e-12 {
                t = t.min((b - dot(a, &self.centre)) / ad);
            }
        }
        t
    }

    /// All vertices, by solving every `n`-row subsystem and keeping the feasible solutions.
    fn vertices(&self) -> Vec<Vertex> {
        let n = self.n;
        let m = self.a.len();
        let scale = 1.0 + self.b.iter().fold(0.0f64, |s, b| s.max(b.abs()));
        let tol = 1e-9 * scale;
        let mut found: Vec<Vertex> = Vec::new();
        let mut subset: Vec<usize> = (0..n).collect();
        loop {
            if let Some(x) = self.solve_rows(&subset) {
                // A degenerate vertex is the solution of several subsets: keep it once.
                if self.violation(&x) <= tol && found.iter().all(|v| dist_inf(&v.x, &x) > 1e3 * tol)
                {
                    let active = (0..m)
                        .filter(|&i| (dot(&self.a[i], &x) - self.b[i]).abs() <= tol)
                        .collect();
                    found.push(Vertex { x, active });
                }
            }
            // Next n-subset of 0..m in lexicographic order.
            let mut i = n;
            loop {
                if i == 0 {
                    return found;
                }
                i -= 1;
                if subset[i] < m - n + i {
                    subset[i] += 1;
                    for j in i + 1..n {
                        subset[j] = subset[j - 1] + 1;
                    }
                    break;
                }
            }
        }
    }

    /// Solves `a_i . x = b_i` for the given `n` rows (Gaussian elimination, partial
    /// pivoting); `None` when they are (nearly) dependent.
    fn solve_rows(&self, rows: &[usize]) -> Option<Vec<f64>> {
        let n = self.n;
        let mut m: Vec<Vec<f64>> = rows
            .iter()
            .map(|&i| {
                let mut r = self.a[i].clone();
                r.push(self.b[i]);
                r
            })
            .collect();
        for col in 0..n {
            let piv = (col..n).max_by(|&p, &q| m[p][col].abs().total_cmp(&m[q][col].abs()))?;
            if m[piv][col].abs() < 1e-9 {
                return None;
            }
            m.swap(col, piv);
            let pivot_row = m[col].clone();
            for (r, row) in m.iter_mut().enumerate() {
                let f = row[col] / pivot_row[col];
                if r != col && f != 0.0 {
                    for (x, p) in row[col..].iter_mut().zip(&pivot_row[col..]) {
                        *x -= f * p;
                    }
                }
            }
        }
        Some((0..n).map(|i| m[i][n] / m[i][i]).collect())
    }
}

// ---------------------------------------------------------------------------------------
// Query sets

/// Kind of a query of the random set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Class {
    /// Strictly inside.
    Inside,
    /// Within a relative 1e-9..1e-2 of the boundary, either side.
    Boundary,
    /// At a vertex or in (or near) its normal cone.
    Vertex,
    /// 1..10 radii from the centre.
    Far,
}

impl Class {
    /// All classes, in the order of [`CLASS_SHARE`].
    const ALL: [Class; 4] = [Class::Inside, Class::Boundary, Class::Vertex, Class::Far];

    /// Label for the tables.
    fn label(self) -> &'static str {
        match self {
            Class::Inside => "inside",
            Class::Boundary => "near boundary",
            Class::Vertex => "at/near vertex",
            Class::Far => "far (1-10 radii)",
        }
    }
}

/// The two query sets of one polytope, in f64.
struct QuerySets {
    /// Random set with the class of each query.
    random: Vec<(Vec<f64>, Class)>,
    /// Smooth trajectory.
    trajectory: Vec<Vec<f64>>,
    /// Polytope radius (largest vertex distance from the centre).
    radius: f64,
    /// Number of vertices found.
    n_vertices: usize,
    /// Median step between consecutive trajectory queries, in radii.
    median_step: f64,
}

/// Builds both query sets of `p` from `seed`.
fn make_queries(p: &Polytope, count: usize, seed: u64) -> QuerySets {
    let n = p.n;
    let verts = p.vertices();
    let radius = verts
        .iter()
        .map(|v| norm2(&sub(&v.x, &p.centre)))
        .fold(0.0, f64::max);
    let mut rng = SplitMix64::new(seed);
    let mut random = Vec::with_capacity(count);
    for (class, share) in Class::ALL.iter().zip(CLASS_SHARE) {
        let k = if *class == Class::Far {
            count - random.len()
        } else {
            (count as f64 * share).round() as usize
        };
        for _ in 0..k {
            let y = match class {
                Class::Inside => {
                    let d = rng.direction(n);
                    let t = p.ray_exit(&d) * 0.999 * rng.unit().powf(1.0 / n as f64);
                    axpy(&p.centre, t, &d)
                }
                Class::Boundary => {
                    let d = rng.direction(n);
                    let sign = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
                    let rel = 10f64.powf(rng.uniform(-9.0, -2.0));
                    axpy(&p.centre, p.ray_exit(&d) * (1.0 + sign * rel), &d)
                }
                Class::Vertex => vertex_query(p, &verts, radius, &mut rng),
                Class::Far => {
                    let d = rng.direction(n);
                    axpy(&p.centre, radius * rng.uniform(1.0, 10.0), &d)
                }
            };
            random.push((y, *class));
        }
    }
    rng.shuffle(&mut random);
    let trajectory = make_trajectory(p, count, radius, &mut rng);
    let mut steps: Vec<f64> = trajectory
        .windows(2)
        .map(|w| norm2(&sub(&w[1], &w[0])) / radius)
        .collect();
    QuerySets {
        random,
        trajectory,
        radius,
        n_vertices: verts.len(),
        median_step: summarize(&mut steps).median,
    }
}

/// A query whose projection is (or is close to) a vertex: the vertex itself (10 %), or the
/// vertex moved by 1e-6..3 radii along a random direction of its normal cone (in the metric
/// `W`, so that the projection is the vertex), half of them perturbed by up to 1e-3 radii.
fn vertex_query(p: &Polytope, verts: &[Vertex], radius: f64, rng: &mut SplitMix64) -> Vec<f64> {
    let v = &verts[rng.below(verts.len())];
    if rng.unit() < 0.1 {
        return v.x.clone();
    }
    let mut g = vec![0.0; p.n];
    for &i in &v.active {
        let e = -(1.0 - rng.unit()).ln();
        for (gj, aj) in g.iter_mut().zip(&p.a[i]) {
            *gj += e * aj;
        }
    }
    for (gj, w) in g.iter_mut().zip(&p.weights) {
        *gj /= w;
    }
    let norm = norm2(&g);
    let dist = radius * 10f64.powf(rng.uniform(-6.0, 0.5));
    let mut y = axpy(&v.x, dist / norm, &g);
    if rng.unit() < 0.5 {
        let d = rng.direction(p.n);
        y = axpy(&y, radius * 10f64.powf(rng.uniform(-9.0, -3.0)), &d);
    }
    y
}

/// Smooth random walk: per coordinate a damped oscillator (natural period 4 s, damping
/// ratio 0.4) driven by white noise, sampled every [`TICK`], after a burn-in; then scaled
/// about the centre to an RMS distance of [`TRAJ_RMS_RADII`] radii.
fn make_trajectory(p: &Polytope, count: usize, radius: f64, rng: &mut SplitMix64) -> Vec<Vec<f64>> {
    let omega = std::f64::consts::TAU / 4.0;
    let zeta = 0.4;
    let mut x = vec![0.0; p.n];
    let mut v = vec![0.0; p.n];
    let mut raw = Vec::with_capacity(count);
    for step in 0..count + 2_000 {
        for (xi, vi) in x.iter_mut().zip(v.iter_mut()) {
            *vi += TICK * (-omega * omega * *xi - 2.0 * zeta * omega * *vi)
                + TICK.sqrt() * rng.normal();
            *xi += TICK * *vi;
        }
        if step >= 2_000 {
            raw.push(x.clone());
        }
    }
    let rms = (raw.iter().map(|r| dot(r, r)).sum::<f64>() / count as f64).sqrt();
    let s = TRAJ_RMS_RADII * radius / rms;
    raw.iter().map(|r| axpy(&p.centre, s, r)).collect()
}

/// `a - b`.
fn sub(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// `x + t d`.
fn axpy(x: &[f64], t: f64, d: &[f64]) -> Vec<f64> {
    x.iter().zip(d).map(|(xi, di)| xi + t * di).collect()
}

// ---------------------------------------------------------------------------------------
// The generated solvers, behind one trait

/// Status of a generated solve (the modules' `Status` enums have the same variants).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Status {
    /// Input inside, returned unchanged.
    Inside,
    /// Projected.
    Solved,
    /// Iteration limit.
    MaxIterations,
    /// Numerical problem.
    NumericalError,
    /// NaN or infinite input.
    InvalidInput,
    /// Runtime rows that cannot hold (`project_with` only).
    Infeasible,
}

/// A generated solver module. Only `cold`, `warm` and `clamp` are timed; everything else
/// converts to and from f64 for the bookkeeping.
trait Subject {
    /// Name in the tables.
    const LABEL: &'static str;
    /// Box of the saturation reference, when it makes sense for this polytope.
    const CLAMP_BOX: Option<(f64, f64)>;
    /// The module computes in f64 (DAQP is built in f64, so it runs on these only).
    const IS_F64: bool;
    /// `[Real; N_VARS]`.
    type Point: Copy;
    /// The module's `Solver`.
    type Solver: Copy;
    /// The module's `Solution`.
    type Output;
    /// The polytope in f64.
    fn polytope() -> Polytope;
    /// The polytope whose geometry generates the query sets (for `hull28_f32` that of
    /// `hull28`, so that both get the same queries).
    fn query_polytope() -> Polytope;
    /// A query in the module's scalar type (rounded for f32).
    fn point(y: &[f64]) -> Self::Point;
    /// Cold-start projection (the module's free `project`).
    fn cold(y: &Self::Point) -> Self::Output;
    /// A fresh solver.
    fn new_solver() -> Self::Solver;
    /// Warm-start projection.
    fn warm(s: &mut Self::Solver, y: &Self::Point) -> Self::Output;
    /// Coordinate-wise clamp to `CLAMP_BOX`.
    fn clamp(y: &Self::Point) -> Self::Point;
    /// The query back in f64.
    fn point_f64(y: &Self::Point) -> Vec<f64>;
    /// Point, status and iterations of a solution, in f64.
    fn unpack(o: &Self::Output) -> (Vec<f64>, Status, u32);
}

/// Implements [`Subject`] for one module of the `generated` crate.
macro_rules! subject {
    ($ty:ident, $m:ident, $label:expr, $clamp:expr, $weights:expr, $queries_of:ty) => {
        #[doc = concat!("The module `generated::", stringify!($m), "`.")]
        struct $ty;

        impl Subject for $ty {
            const LABEL: &'static str = $label;
            const CLAMP_BOX: Option<(f64, f64)> = $clamp;
            const IS_F64: bool = core::mem::size_of::<generated::$m::Real>() == 8;
            type Point = [generated::$m::Real; generated::$m::N_VARS];
            type Solver = generated::$m::Solver;
            type Output = generated::$m::Solution;

            fn polytope() -> Polytope {
                use generated::$m as m;
                let weights: Option<[f64; m::N_VARS]> = $weights;
                Polytope {
                    n: m::N_VARS,
                    a: m::A
                        .iter()
                        .map(|r| r.iter().map(|&v| f64::from(v)).collect())
                        .collect(),
                    b: m::B.iter().map(|&v| f64::from(v)).collect(),
                    centre: m::SAFE_POINT.iter().map(|&v| f64::from(v)).collect(),
                    weights: weights.map_or_else(|| vec![1.0; m::N_VARS], |w| w.to_vec()),
                }
            }

            fn query_polytope() -> Polytope {
                <$queries_of as Subject>::polytope()
            }

            fn point(y: &[f64]) -> Self::Point {
                core::array::from_fn(|i| Scalar::from_f64(y[i]))
            }

            #[inline]
            fn cold(y: &Self::Point) -> Self::Output {
                generated::$m::project(y)
            }

            fn new_solver() -> Self::Solver {
                generated::$m::Solver::new()
            }

            #[inline]
            fn warm(s: &mut Self::Solver, y: &Self::Point) -> Self::Output {
                s.project(y)
            }

            #[inline]
            fn clamp(y: &Self::Point) -> Self::Point {
                let (lo, hi) = $clamp.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                let lo: generated::$m::Real = Scalar::from_f64(lo);
                let hi: generated::$m::Real = Scalar::from_f64(hi);
                y.map(|v| v.clamp(lo, hi))
            }

            fn point_f64(y: &Self::Point) -> Vec<f64> {
                y.iter().map(|&v| f64::from(v)).collect()
            }

            fn unpack(o: &Self::Output) -> (Vec<f64>, Status, u32) {
                use generated::$m::Status as S;
                let status = match o.status {
                    S::Inside => Status::Inside,
                    S::Solved => Status::Solved,
                    S::MaxIterations => Status::MaxIterations,
                    S::NumericalError => Status::NumericalError,
                    S::InvalidInput => Status::InvalidInput,
                    S::Infeasible => Status::Infeasible,
                };
                (
                    o.x.iter().map(|&v| f64::from(v)).collect(),
                    status,
                    o.iterations,
                )
            }
        }
    };
}

/// Conversion from f64 to a module's `Real`.
trait Scalar {
    /// Nearest value (rounding for f32).
    fn from_f64(v: f64) -> Self;
}

impl Scalar for f64 {
    fn from_f64(v: f64) -> Self {
        v
    }
}

impl Scalar for f32 {
    fn from_f64(v: f64) -> Self {
        v as f32
    }
}

subject!(
    Hull28,
    hull28,
    "hull28 (f64)",
    Some(HULL28_BOX),
    None,
    Hull28
);
subject!(
    Hull28F32,
    hull28_f32,
    "hull28_f32 (f32)",
    Some(HULL28_BOX),
    None,
    Hull28
);
subject!(BoxCut, box_cut, "box_cut (f64)", None, None, BoxCut);
subject!(
    Arm6,
    arm6_velocity,
    "arm6_velocity (f64, weighted)",
    None,
    Some(ARM6_WEIGHTS),
    Arm6
);

// ---------------------------------------------------------------------------------------
// Timing

/// Timer calibration, in nanoseconds.
#[derive(Clone, Copy, Debug)]
struct Overhead {
    /// Median of two back-to-back `Instant::now()` calls.
    pair: f64,
    /// Median of an empty batch of `K` iterations (timer pair, loop, `black_box`es).
    batch: f64,
}

/// Measures the timer overheads (median of many repetitions); the empty batch passes
/// `point` through `black_box` as the timed batches do with their queries.
fn calibrate<P: Copy>(point: &P) -> Overhead {
    let mut pair: Vec<f64> = (0..100_000)
        .map(|_| {
            let t0 = Instant::now();
            black_box(point);
            t0.elapsed().as_nanos() as f64
        })
        .collect();
    let mut batch: Vec<f64> = (0..100_000)
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..K {
                black_box(*black_box(point));
            }
            t0.elapsed().as_nanos() as f64
        })
        .collect();
    Overhead {
        pair: summarize(&mut pair).median,
        batch: summarize(&mut batch).median,
    }
}

/// Per-query time (ns per call) of `K` back-to-back calls of `f` on each query.
fn time_batched<Q, R>(queries: &[Q], oh: Overhead, mut f: impl FnMut(&Q) -> R) -> Vec<f64> {
    queries
        .iter()
        .map(|q| {
            let t0 = Instant::now();
            for _ in 0..K {
                black_box(f(black_box(q)));
            }
            let dt = t0.elapsed().as_nanos() as f64;
            ((dt - oh.batch) / K as f64).max(0.0)
        })
        .collect()
}

/// Per-query time (ns) of a single call of `f` on each query.
fn time_unbatched<Q, R>(queries: &[Q], oh: Overhead, mut f: impl FnMut(&Q) -> R) -> Vec<f64> {
    queries
        .iter()
        .map(|q| {
            let t0 = Instant::now();
            black_box(f(black_box(q)));
            let dt = t0.elapsed().as_nanos() as f64;
            (dt - oh.pair).max(0.0)
        })
        .collect()
}

/// Per-chunk mean time (ns per call) of `f` on chunks of `K` consecutive queries.
fn time_streaming<Q, R>(queries: &[Q], oh: Overhead, mut f: impl FnMut(&Q) -> R) -> Vec<f64> {
    queries
        .chunks(K)
        .map(|chunk| {
            let t0 = Instant::now();
            for q in chunk {
                black_box(f(black_box(q)));
            }
            let dt = t0.elapsed().as_nanos() as f64;
            ((dt - oh.batch * chunk.len() as f64 / K as f64) / chunk.len() as f64).max(0.0)
        })
        .collect()
}

/// Mean time per call (ns) of one pass of `f` over all `queries` in order: a sweep, in which
/// no query is repeated back to back, so the branch predictor and the caches are not trained
/// on any one of them. One untimed warm-up pass, then [`REPS`] timed passes; the median of
/// their means, less the loop overhead per call (`oh.batch / K`).
fn time_sweep<Q, R>(queries: &[Q], oh: Overhead, mut f: impl FnMut(&Q) -> R) -> f64 {
    let mut pass = || {
        let t0 = Instant::now();
        for q in queries {
            black_box(f(black_box(q)));
        }
        let dt = t0.elapsed().as_nanos() as f64;
        let n = queries.len().max(1) as f64;
        ((dt - oh.batch * n / K as f64) / n).max(0.0)
    };
    black_box(pass());
    let mut means: Vec<f64> = (0..REPS).map(|_| pass()).collect();
    summarize(&mut means).median
}

/// Raw times of the first pass and the per-query best of [`REPS`] passes.
struct Timed {
    /// First timed pass.
    raw: Vec<f64>,
    /// Per-query minimum over all timed passes.
    best: Vec<f64>,
}

/// One untimed warm-up pass of `timer`, then [`REPS`] timed passes.
fn repeat(mut timer: impl FnMut() -> Vec<f64>) -> Timed {
    black_box(timer());
    let raw = timer();
    let mut best = raw.clone();
    for _ in 1..REPS {
        for (b, t) in best.iter_mut().zip(timer()) {
            *b = b.min(t);
        }
    }
    Timed { raw, best }
}

/// Median, p99 and max of a sample.
#[derive(Clone, Copy, Debug)]
struct Summary {
    /// Median.
    median: f64,
    /// 99th percentile (nearest rank).
    p99: f64,
    /// Maximum.
    max: f64,
}

/// Summarizes (and sorts) a sample.
fn summarize(v: &mut [f64]) -> Summary {
    if v.is_empty() {
        return Summary {
            median: f64::NAN,
            p99: f64::NAN,
            max: f64::NAN,
        };
    }
    v.sort_by(f64::total_cmp);
    let rank = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
    Summary {
        median: rank(0.5),
        p99: rank(0.99),
        max: v[v.len() - 1],
    }
}

// ---------------------------------------------------------------------------------------
// Clarabel

/// A Clarabel solver set up once for a polytope; only `q` changes per query.
struct Clarabel {
    /// The solver.
    solver: DefaultSolver<f64>,
    /// Weights (the diagonal of `P`).
    weights: Vec<f64>,
}

/// One Clarabel solve.
struct ClarabelSolve {
    /// Solution.
    x: Vec<f64>,
    /// Status, in words.
    status: String,
    /// Interior-point iterations.
    iterations: u32,
    /// Time of `update_q` + `solve` (ns, timer overhead subtracted).
    ns: f64,
}

impl Clarabel {
    /// `min 1/2 x' W x - (W y)' x  s.t.  A x <= b`, presolve off, tolerances 1e-10.
    fn new(p: &Polytope) -> Clarabel {
        let n = p.n;
        let m = p.a.len();
        let pmat = CscMatrix::new(n, n, (0..=n).collect(), (0..n).collect(), p.weights.clone());
        let mut colptr = vec![0];
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        for col in 0..n {
            for (i, row) in p.a.iter().enumerate() {
                if row[col] != 0.0 {
                    rowval.push(i);
                    nzval.push(row[col]);
                }
            }
            colptr.push(rowval.len());
        }
        let amat = CscMatrix::new(m, n, colptr, rowval, nzval);
        let q: Vec<f64> = p
            .centre
            .iter()
            .zip(&p.weights)
            .map(|(c, w)| -w * c)
            .collect();
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .tol_gap_abs(1e-10)
            .tol_gap_rel(1e-10)
            .tol_feas(1e-10)
            .build()
            .expect("valid Clarabel settings");
        let cones = [SupportedConeT::NonnegativeConeT(m)];
        let solver =
            DefaultSolver::new(&pmat, &q, &amat, &p.b, &cones, settings).expect("Clarabel setup");
        Clarabel {
            solver,
            weights: p.weights.clone(),
        }
    }

    /// Projects `y`, timing `update_q` + `solve`.
    fn solve(&mut self, y: &[f64], oh: Overhead) -> ClarabelSolve {
        let q: Vec<f64> = y.iter().zip(&self.weights).map(|(y, w)| -w * y).collect();
        let t0 = Instant::now();
        self.solver
            .update_q(&q)
            .expect("update_q allowed (presolve off)");
        self.solver.solve();
        let ns = (t0.elapsed().as_nanos() as f64 - oh.pair).max(0.0);
        let sol = &self.solver.solution;
        ClarabelSolve {
            x: sol.x.clone(),
            status: format!("{:?}", sol.status),
            iterations: sol.iterations,
            ns,
        }
    }
}

// ---------------------------------------------------------------------------------------
// DAQP

/// One DAQP solve: the point, the exit flag and the iterations.
type DaqpOut = (Vec<f64>, i32, u32);

/// Everything DAQP did on one polytope's two query sets.
struct DaqpRun {
    /// Cold, random set: outputs of the untimed pass and batched times.
    cold_random: (Vec<DaqpOut>, Timed),
    /// Cold, trajectory.
    cold_traj: (Vec<DaqpOut>, Timed),
    /// Warm from the previous tick, trajectory, one live workspace: one call per timer pair.
    warm_traj: (Vec<DaqpOut>, Timed),
    /// Cold, random set, one call per timer pair (raw).
    unbatched: Vec<f64>,
    /// Cold, random set, per-chunk mean of `K` consecutive queries (raw).
    stream_cold: Vec<f64>,
    /// Cold, trajectory, streaming (raw).
    stream_cold_traj: Vec<f64>,
    /// Warm, trajectory, streaming with the live workspace (raw).
    stream_warm: Vec<f64>,
}

/// Runs DAQP on both sets of a polytope (queries in f64); `Err` says why it cannot.
fn run_daqp(
    poly: &Polytope,
    random: &[Vec<f64>],
    traj: &[Vec<f64>],
    oh: Overhead,
) -> Result<DaqpRun, String> {
    use daqp::{Daqp, Start};
    let mut solver = Daqp::new(poly, Some(daqp::TIGHT_PRIMAL_TOL))?;
    let mut x = vec![0.0; poly.n];
    let mut outputs = |solver: &mut Daqp, queries: &[Vec<f64>], start: Start| -> Vec<DaqpOut> {
        queries
            .iter()
            .map(|y| {
                let (flag, iterations) = solver.project(y, &mut x, start);
                (x.clone(), flag, iterations)
            })
            .collect()
    };
    let out_random = outputs(&mut solver, random, Start::Cold);
    let out_cold_traj = outputs(&mut solver, traj, Start::Cold);
    // The warm pass starts from a cold solve of the first tick.
    let mut out_warm_traj = outputs(&mut solver, &traj[..1], Start::Cold);
    out_warm_traj.extend(outputs(&mut solver, &traj[1..], Start::Warm));

    let mut x = vec![0.0; poly.n];
    let mut cold = |y: &Vec<f64>| solver.project(y, &mut x, Start::Cold);
    let t_cold_random = repeat(|| time_batched(random, oh, &mut cold));
    let t_cold_traj = repeat(|| time_batched(traj, oh, &mut cold));
    let unbatched = repeat(|| time_unbatched(random, oh, &mut cold)).raw;
    let stream_cold = repeat(|| time_streaming(random, oh, &mut cold)).raw;
    let stream_cold_traj = repeat(|| time_streaming(traj, oh, &mut cold)).raw;
    // Warm: every pass goes through the trajectory in order with the live workspace, so that
    // each call starts from the working set of the tick before (the first from the last
    // tick of the pass before, once per pass).
    let mut warm = |y: &Vec<f64>| solver.project(y, &mut x, Start::Warm);
    let t_warm_traj = repeat(|| time_unbatched(traj, oh, &mut warm));
    let stream_warm = repeat(|| time_streaming(traj, oh, &mut warm)).raw;
    Ok(DaqpRun {
        cold_random: (out_random, t_cold_random),
        cold_traj: (out_cold_traj, t_cold_traj),
        warm_traj: (out_warm_traj, t_warm_traj),
        unbatched,
        stream_cold,
        stream_cold_traj,
        stream_warm,
    })
}

/// Exit-flag counts of DAQP solves, e.g. `optimal 19998, optimal inexact 2`.
fn daqp_flag_counts(outs: &[DaqpOut]) -> String {
    let mut counts: BTreeMap<std::cmp::Reverse<i32>, usize> = BTreeMap::new();
    for o in outs {
        *counts.entry(std::cmp::Reverse(o.1)).or_default() += 1;
    }
    counts
        .iter()
        .map(|(f, c)| format!("{} {c}", daqp::flag_name(f.0)))
        .collect::<Vec<_>>()
        .join(", ")
}

// ---------------------------------------------------------------------------------------
// Results

/// One row of the timing tables.
struct Row {
    /// Polytope label.
    polytope: &'static str,
    /// Query set label.
    set: &'static str,
    /// Solver label.
    solver: String,
    /// Raw statistics.
    time: Summary,
    /// Max of the per-query best of [`REPS`], when measured.
    best_max: Option<f64>,
    /// Mean and max iterations.
    iters: Option<(f64, u32)>,
    /// Status counts, in words.
    statuses: String,
    /// Clarabel median / this median (same set, same run).
    ratio: Option<f64>,
}

/// One row of the accuracy table.
struct AccuracyRow {
    /// Polytope label.
    polytope: &'static str,
    /// Query set label.
    set: &'static str,
    /// Queries compared.
    compared: usize,
    /// `max |x_gen - x_clarabel|_inf`.
    max_abs: f64,
    /// `max |x_gen - x_clarabel|_inf / (1 + |y - c|_inf)`.
    max_rel: f64,
    /// Largest row violation of a generated output.
    max_violation: f64,
    /// `max |x_warm - x_cold|_inf` (trajectory only).
    warm_cold: Option<f64>,
}

/// One row of the per-class table.
struct ClassRow {
    /// Polytope label.
    polytope: &'static str,
    /// Query class.
    class: Class,
    /// Number of queries.
    count: usize,
    /// Raw timing statistics (cold, batched).
    time: Summary,
    /// Mean and max iterations.
    iters: (f64, u32),
}

/// DAQP against the generated solver on one query set.
struct DaqpCheckRow {
    /// Polytope label.
    polytope: &'static str,
    /// Query set label (and start).
    set: &'static str,
    /// Queries solved.
    queries: usize,
    /// Exit-flag counts, in words.
    flags: String,
    /// Exits other than optimal.
    non_optimal: usize,
    /// `max |x_daqp - x_gen|_inf` (generated cold solver, same query).
    max_abs: f64,
    /// Largest row violation of a DAQP output.
    max_violation: f64,
}

/// Everything measured on one polytope.
struct Report {
    /// DAQP against the generated solver (f64 modules, when DAQP was built).
    daqp: Vec<DaqpCheckRow>,
    /// Timing rows, main table.
    main: Vec<Row>,
    /// Timing rows, method cross-checks.
    checks: Vec<Row>,
    /// Accuracy rows.
    accuracy: Vec<AccuracyRow>,
    /// Per-class rows.
    classes: Vec<ClassRow>,
    /// A line describing the query sets.
    description: String,
}

/// Status counts of generated solves by name, e.g. `Inside 5000, Solved 15000` (each
/// generated module has its own `Status` type).
fn status_counts<S: std::fmt::Debug>(statuses: impl IntoIterator<Item = S>) -> String {
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for s in statuses {
        *counts.entry(format!("{s:?}")).or_default() += 1;
    }
    counts
        .iter()
        .map(|(s, c)| format!("{s} {c}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Mean and max iterations.
fn iteration_stats<I: std::borrow::Borrow<u32>>(iters: impl Iterator<Item = I>) -> (f64, u32) {
    let (mut sum, mut max, mut count) = (0u64, 0u32, 0usize);
    for i in iters {
        let i = *i.borrow();
        sum += u64::from(i);
        max = max.max(i);
        count += 1;
    }
    (sum as f64 / count.max(1) as f64, max)
}

/// Runs everything on one generated module.
fn bench_subject<S: Subject>(cfg: &Config) -> Report {
    let poly = S::polytope();
    let query_poly = S::query_polytope();
    let sets = make_queries(&query_poly, cfg.queries, cfg.seed);
    let random: Vec<S::Point> = sets.random.iter().map(|(y, _)| S::point(y)).collect();
    let traj: Vec<S::Point> = sets.trajectory.iter().map(|y| S::point(y)).collect();
    let oh = calibrate(&random[0]);

    // Untimed pass: outputs, and the solver state before each trajectory query.
    let cold_random: Vec<_> = random.iter().map(|y| S::unpack(&S::cold(y))).collect();
    let cold_traj: Vec<_> = traj.iter().map(|y| S::unpack(&S::cold(y))).collect();
    let mut solver = S::new_solver();
    let mut warm_inputs = Vec::with_capacity(traj.len());
    let mut warm_traj = Vec::with_capacity(traj.len());
    for y in &traj {
        warm_inputs.push((solver, *y));
        warm_traj.push(S::unpack(&S::warm(&mut solver, y)));
    }

    // Generated solvers.
    let t_cold_random = repeat(|| time_batched(&random, oh, S::cold));
    let t_cold_traj = repeat(|| time_batched(&traj, oh, S::cold));
    let t_warm_traj = repeat(|| {
        time_batched(&warm_inputs, oh, |(s, y)| {
            let mut s = *s;
            S::warm(&mut s, y)
        })
    });
    let t_clamp = S::CLAMP_BOX.map(|_| repeat(|| time_batched(&random, oh, S::clamp)));
    // Cross-checks of the method (raw first pass after a warm-up).
    let unbatched = repeat(|| time_unbatched(&random, oh, S::cold)).raw;
    let stream_cold = repeat(|| time_streaming(&random, oh, S::cold)).raw;
    let stream_cold_traj = repeat(|| time_streaming(&traj, oh, S::cold)).raw;
    let stream_warm = repeat(|| {
        let mut s = S::new_solver();
        time_streaming(&traj, oh, |y| S::warm(&mut s, y))
    })
    .raw;

    // Clarabel, on a prefix of each set.
    let mut clarabel = Clarabel::new(&poly);
    let nc = cfg.clarabel_queries.min(cfg.queries);
    let clar_random: Vec<ClarabelSolve> = random[..nc]
        .iter()
        .map(|y| clarabel.solve(&S::point_f64(y), oh))
        .collect();
    let clar_traj: Vec<ClarabelSolve> = traj[..nc]
        .iter()
        .map(|y| clarabel.solve(&S::point_f64(y), oh))
        .collect();
    let clar_summary = |solves: &[ClarabelSolve]| {
        let mut t: Vec<f64> = solves.iter().map(|s| s.ns).collect();
        let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
        for s in solves {
            *counts.entry(s.status.as_str()).or_default() += 1;
        }
        let statuses = counts
            .iter()
            .map(|(s, c)| format!("{s} {c}"))
            .collect::<Vec<_>>()
            .join(", ");
        let iters = iteration_stats(solves.iter().map(|s| &s.iterations));
        (summarize(&mut t), statuses, iters)
    };
    let (clar_r, clar_r_status, clar_r_iters) = clar_summary(&clar_random);
    let (clar_t, clar_t_status, clar_t_iters) = clar_summary(&clar_traj);

    // DAQP, on the same queries (f64 modules only; the reason it is missing is printed once,
    // in the header of the output).
    let mut daqp_error = None;
    let daqp_run = if S::IS_F64 && cfg!(daqp) {
        let random64: Vec<Vec<f64>> = random.iter().map(S::point_f64).collect();
        let traj64: Vec<Vec<f64>> = traj.iter().map(S::point_f64).collect();
        match run_daqp(&poly, &random64, &traj64, oh) {
            Ok(d) => Some(d),
            Err(e) => {
                daqp_error = Some(e);
                None
            }
        }
    } else {
        None
    };

    let label = S::LABEL;
    let mut main = Vec::new();
    let mut checks = Vec::new();
    let daqp_row = |set, solver: &str, (outs, timed): &(Vec<DaqpOut>, Timed), clar: f64| {
        let time = summarize(&mut timed.raw.clone());
        Row {
            polytope: label,
            set,
            solver: solver.to_owned(),
            time,
            best_max: Some(summarize(&mut timed.best.clone()).max),
            iters: Some(iteration_stats(outs.iter().map(|o| &o.2))),
            statuses: daqp_flag_counts(outs),
            ratio: Some(clar / time.median),
        }
    };
    let generated_row =
        |set, solver: &str, timed: &Timed, outs: &[(Vec<f64>, Status, u32)], clar: f64| {
            let time = summarize(&mut timed.raw.clone());
            let best = summarize(&mut timed.best.clone());
            Row {
                polytope: label,
                set,
                solver: solver.to_owned(),
                time,
                best_max: Some(best.max),
                iters: Some(iteration_stats(outs.iter().map(|o| &o.2))),
                statuses: status_counts(outs.iter().map(|o| o.1)),
                ratio: Some(clar / time.median),
            }
        };
    main.push(generated_row(
        "random",
        "generated, cold `project`",
        &t_cold_random,
        &cold_random,
        clar_r.median,
    ));
    if let (Some(t), Some((lo, hi))) = (&t_clamp, S::CLAMP_BOX) {
        let time = summarize(&mut t.raw.clone());
        main.push(Row {
            polytope: label,
            set: "random",
            solver: format!("clamp to [{lo}, {hi}]^n (floor, not a projection)"),
            time,
            best_max: Some(summarize(&mut t.best.clone()).max),
            iters: None,
            statuses: String::new(),
            // Below the resolution of the method the ratio means nothing.
            ratio: (time.median >= 1.0).then(|| clar_r.median / time.median),
        });
    }
    if let Some(d) = &daqp_run {
        main.push(daqp_row(
            "random",
            "DAQP 0.11, cold (working set reset)",
            &d.cold_random,
            clar_r.median,
        ));
    }
    main.push(Row {
        polytope: label,
        set: "random",
        solver: format!("Clarabel 0.11.1 ({nc} queries)"),
        time: clar_r,
        best_max: None,
        iters: Some(clar_r_iters),
        statuses: clar_r_status,
        ratio: Some(1.0),
    });
    main.push(generated_row(
        "trajectory",
        "generated, cold `project`",
        &t_cold_traj,
        &cold_traj,
        clar_t.median,
    ));
    main.push(generated_row(
        "trajectory",
        "generated, warm `Solver::project`",
        &t_warm_traj,
        &warm_traj,
        clar_t.median,
    ));
    if let Some(d) = &daqp_run {
        main.push(daqp_row(
            "trajectory",
            "DAQP 0.11, cold (working set reset)",
            &d.cold_traj,
            clar_t.median,
        ));
        main.push(daqp_row(
            "trajectory",
            "DAQP 0.11, warm (live workspace, 1 call per timer pair)",
            &d.warm_traj,
            clar_t.median,
        ));
    }
    main.push(Row {
        polytope: label,
        set: "trajectory",
        solver: format!("Clarabel 0.11.1 ({nc} queries)"),
        time: clar_t,
        best_max: None,
        iters: Some(clar_t_iters),
        statuses: clar_t_status,
        ratio: Some(1.0),
    });

    let check_row = |set, solver: &str, mut t: Vec<f64>, clar: f64| {
        let time = summarize(&mut t);
        Row {
            polytope: label,
            set,
            solver: solver.to_owned(),
            time,
            best_max: None,
            iters: None,
            statuses: String::new(),
            ratio: Some(clar / time.median),
        }
    };
    checks.push(check_row(
        "random",
        "cold, unbatched (1 call per timer pair)",
        unbatched,
        clar_r.median,
    ));
    checks.push(check_row(
        "random",
        "cold, streaming (per-chunk mean of 32 consecutive queries)",
        stream_cold,
        clar_r.median,
    ));
    checks.push(check_row(
        "trajectory",
        "cold, streaming (per-chunk mean of 32 consecutive ticks)",
        stream_cold_traj,
        clar_t.median,
    ));
    checks.push(check_row(
        "trajectory",
        "warm, streaming (live solver, per-chunk mean of 32 consecutive ticks)",
        stream_warm,
        clar_t.median,
    ));
    if let Some(d) = &daqp_run {
        for (set, method, t, clar) in [
            (
                "random",
                "DAQP cold, unbatched (1 call per timer pair)",
                &d.unbatched,
                clar_r.median,
            ),
            (
                "random",
                "DAQP cold, streaming (per-chunk mean of 32 consecutive queries)",
                &d.stream_cold,
                clar_r.median,
            ),
            (
                "trajectory",
                "DAQP cold, streaming (per-chunk mean of 32 consecutive ticks)",
                &d.stream_cold_traj,
                clar_t.median,
            ),
            (
                "trajectory",
                "DAQP warm, streaming (live workspace, per-chunk mean of 32 consecutive ticks)",
                &d.stream_warm,
                clar_t.median,
            ),
        ] {
            checks.push(check_row(set, method, t.clone(), clar));
        }
    }

    // Accuracy against Clarabel, feasibility, warm versus cold.
    let compare =
        |set, queries: &[S::Point], outs: &[(Vec<f64>, Status, u32)], clar: &[ClarabelSolve]| {
            let (mut max_abs, mut max_rel) = (0.0f64, 0.0f64);
            for ((y, o), c) in queries.iter().zip(outs).zip(clar) {
                let d = dist_inf(&o.0, &c.x);
                max_abs = max_abs.max(d);
                max_rel = max_rel.max(d / (1.0 + dist_inf(&S::point_f64(y), &poly.centre)));
            }
            let max_violation = outs
                .iter()
                .map(|o| poly.violation(&o.0))
                .fold(f64::NEG_INFINITY, f64::max);
            AccuracyRow {
                polytope: label,
                set,
                compared: clar.len(),
                max_abs,
                max_rel,
                max_violation,
                warm_cold: None,
            }
        };
    let mut accuracy = vec![
        compare("random", &random, &cold_random, &clar_random),
        compare("trajectory (warm)", &traj, &warm_traj, &clar_traj),
    ];
    accuracy[1].warm_cold = Some(
        warm_traj
            .iter()
            .zip(&cold_traj)
            .map(|(w, c)| dist_inf(&w.0, &c.0))
            .fold(0.0, f64::max),
    );

    let classes = Class::ALL
        .iter()
        .map(|&class| {
            let idx: Vec<usize> = (0..random.len())
                .filter(|&i| sets.random[i].1 == class)
                .collect();
            let mut t: Vec<f64> = idx.iter().map(|&i| t_cold_random.raw[i]).collect();
            ClassRow {
                polytope: label,
                class,
                count: idx.len(),
                time: summarize(&mut t),
                iters: iteration_stats(idx.iter().map(|&i| &cold_random[i].2)),
            }
        })
        .collect();

    // DAQP against the generated cold solver, query by query.
    let daqp_check = |set, outs: &[DaqpOut], reference: &[(Vec<f64>, Status, u32)]| DaqpCheckRow {
        polytope: label,
        set,
        queries: outs.len(),
        flags: daqp_flag_counts(outs),
        non_optimal: outs.iter().filter(|o| o.1 != daqp::EXIT_OPTIMAL).count(),
        max_abs: outs
            .iter()
            .zip(reference)
            .map(|(d, g)| dist_inf(&d.0, &g.0))
            .fold(0.0, f64::max),
        max_violation: outs
            .iter()
            .map(|o| poly.violation(&o.0))
            .fold(f64::NEG_INFINITY, f64::max),
    };
    let mut daqp_checks = daqp_run.as_ref().map_or_else(Vec::new, |d| {
        vec![
            daqp_check("random, cold", &d.cold_random.0, &cold_random),
            daqp_check("trajectory, cold", &d.cold_traj.0, &cold_traj),
            daqp_check("trajectory, warm", &d.warm_traj.0, &cold_traj),
        ]
    });
    if let Some(e) = daqp_error {
        daqp_checks.push(DaqpCheckRow {
            polytope: label,
            set: "-",
            queries: 0,
            flags: format!("not run: {e}"),
            non_optimal: 0,
            max_abs: f64::NAN,
            max_violation: f64::NAN,
        });
    }

    let inside_traj = cold_traj.iter().filter(|o| o.1 == Status::Inside).count();
    let description = format!(
        "- {label}: n = {}, m = {}, {} vertices, radius {:.4} (largest vertex distance from the safe point){}; \
         trajectory: {:.1} % of ticks inside, median step {:.4} radii per {} ms tick; \
         timer overhead: empty batch of {K} = {:.1} ns ({:.2} ns per call), `Instant::now()` pair = {:.1} ns",
        poly.n,
        poly.a.len(),
        sets.n_vertices,
        sets.radius,
        if query_poly.b == poly.b {
            ""
        } else {
            " (query sets from the f64 module's data, rounded to f32)"
        },
        100.0 * inside_traj as f64 / traj.len() as f64,
        sets.median_step,
        TICK * 1e3,
        oh.batch,
        oh.batch / K as f64,
        oh.pair,
    );
    Report {
        daqp: daqp_checks,
        main,
        checks,
        accuracy,
        classes,
        description,
    }
}

// ---------------------------------------------------------------------------------------
// Output

/// A duration for the tables (`ns` below 1 us).
fn fmt_ns(ns: f64) -> String {
    if !ns.is_finite() {
        "-".to_owned()
    } else if ns < 1.0 {
        "< 1 ns".to_owned()
    } else if ns < 10.0 {
        format!("{ns:.1} ns")
    } else if ns < 1_000.0 {
        format!("{ns:.0} ns")
    } else if ns < 1_000_000.0 {
        format!("{:.2} us", ns / 1e3)
    } else {
        format!("{:.2} ms", ns / 1e6)
    }
}

/// A timing table.
fn timing_table<'a>(out: &mut String, rows: impl IntoIterator<Item = &'a Row>, with_best: bool) {
    if with_best {
        out.push_str(
            "| polytope | query set | solver | median | p99 | max (raw) | max of per-query best of 3 | mean iter | max iter | statuses | Clarabel median / this median |\n\
             |---|---|---|---:|---:|---:|---:|---:|---:|---|---:|\n",
        );
    } else {
        out.push_str(
            "| polytope | query set | method | median | p99 | max (raw) | Clarabel median / this median |\n\
             |---|---|---|---:|---:|---:|---:|\n",
        );
    }
    for r in rows {
        let ratio = r.ratio.map_or("-".to_owned(), |x| format!("{x:.0}x"));
        if with_best {
            let (mean_it, max_it) = r.iters.map_or(("-".to_owned(), "-".to_owned()), |(a, m)| {
                (format!("{a:.2}"), m.to_string())
            });
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.polytope,
                r.set,
                r.solver,
                fmt_ns(r.time.median),
                fmt_ns(r.time.p99),
                fmt_ns(r.time.max),
                r.best_max.map_or("-".to_owned(), fmt_ns),
                mean_it,
                max_it,
                if r.statuses.is_empty() {
                    "-"
                } else {
                    &r.statuses
                },
                ratio
            );
        } else {
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} |",
                r.polytope,
                r.set,
                r.solver,
                fmt_ns(r.time.median),
                fmt_ns(r.time.p99),
                fmt_ns(r.time.max),
                ratio
            );
        }
    }
}

/// First `model name` of `/proc/cpuinfo`, and other facts about the machine.
fn machine_line() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".to_owned());
    let threads = std::thread::available_parallelism().map_or(0, usize::from);
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
        .map_or_else(|_| "?".to_owned(), |s| s.trim().to_owned());
    let clock =
        std::fs::read_to_string("/sys/devices/system/clocksource/clocksource0/current_clocksource")
            .map_or_else(|_| "?".to_owned(), |s| s.trim().to_owned());
    format!(
        "{cpu}, {threads} hardware threads, Linux {kernel}, clocksource {clock}, {}",
        env!("BENCH_RUSTC_VERSION")
    )
}

fn main() {
    let start = Instant::now();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cfg = match Config::from_args(&args) {
        Ok(c) => c,
        Err(msg) => {
            eprintln!("{msg}");
            std::process::exit(2);
        }
    };
    let command = if args.is_empty() {
        "cargo run --release -p qpgen-bench".to_owned()
    } else {
        format!("cargo run --release -p qpgen-bench -- {}", args.join(" "))
    };

    eprintln!("qpgen-bench: hull28 ...");
    let reports = [
        bench_subject::<Hull28>(&cfg),
        {
            eprintln!("qpgen-bench: hull28_f32 ...");
            bench_subject::<Hull28F32>(&cfg)
        },
        {
            eprintln!("qpgen-bench: box_cut ...");
            bench_subject::<BoxCut>(&cfg)
        },
        {
            eprintln!("qpgen-bench: arm6_velocity ...");
            bench_subject::<Arm6>(&cfg)
        },
    ];

    eprintln!("qpgen-bench: every method on hull28 ...");
    let methods_table = methods::run(&cfg);
    eprintln!("qpgen-bench: rows given at each call (hull28 with a rate box) ...");
    let runtime_table = runtime::run(&cfg);

    let mut out = String::new();
    let _ = writeln!(
        out,
        "## qpgen-bench: generated solvers vs DAQP and Clarabel\n"
    );
    let _ = writeln!(out, "- Command: `{command}`");
    let _ = writeln!(out, "- Machine: {}", machine_line());
    if cfg!(debug_assertions) {
        let _ = writeln!(
            out,
            "- WARNING: debug build; the timings are meaningless. Use --release."
        );
    }
    let _ = writeln!(
        out,
        "- Query sets: seed {:#x}, {} random queries (25 % inside, 25 % near the boundary, 20 % at/near vertices, 30 % at 1-10 radii) \
         and a {}-tick trajectory per polytope; Clarabel on the first {} of each{}",
        cfg.seed,
        cfg.queries,
        cfg.queries,
        cfg.clarabel_queries.min(cfg.queries),
        if cfg.quick { " (--quick)" } else { "" }
    );
    let _ = writeln!(
        out,
        "- Timing: generated solvers and clamp: per query a batch of K = {K} back-to-back calls, minus the empty-batch \
         overhead (measured per polytope, below), divided by K; \
         one untimed warm-up pass, then {REPS} timed passes: median/p99/max are from the first (raw), \
         \"max of per-query best of 3\" takes each query's fastest pass. Warm: each call starts from the solver state \
         left by the previous tick. Clarabel: one `update_q` + `solve` per timer pair (pair overhead subtracted)."
    );
    let _ = writeln!(
        out,
        "- DAQP: {}",
        if cfg!(daqp) {
            format!(
                "0.11 ({}); f64 modules; primal_tol {:e} (the method comparison also has the default, 1e-6); \
                 cold: batched like the generated cold solver; \
                 warm: one live workspace, one call per timer pair in trajectory order",
                daqp::BUILD_NOTE,
                daqp::TIGHT_PRIMAL_TOL
            )
        } else {
            format!("skipped ({})", daqp::BUILD_NOTE)
        }
    );
    for r in &reports {
        let _ = writeln!(out, "{}", r.description);
    }

    let hull = &reports[0].main[0];
    let pass = |ok: bool| if ok { "PASS" } else { "FAIL" };
    let _ = writeln!(out, "\n### Per-solve time\n");
    let _ = writeln!(
        out,
        "Targets (hull28 f64, random set, generated cold): median <= 200 ns: {} ({}); max <= 2 us: {} (raw {}, best of 3 {}); \
         >= 100x faster than Clarabel's median: {} ({:.0}x).\n",
        pass(hull.time.median <= 200.0),
        fmt_ns(hull.time.median),
        pass(hull.time.max <= 2_000.0),
        fmt_ns(hull.time.max),
        hull.best_max.map_or("-".to_owned(), fmt_ns),
        pass(hull.ratio.unwrap_or(0.0) >= 100.0),
        hull.ratio.unwrap_or(f64::NAN),
    );
    timing_table(&mut out, reports.iter().flat_map(|r| &r.main), true);

    let _ = writeln!(
        out,
        "\n### Cross-checks of the timing method (raw, one pass after a warm-up)\n"
    );
    timing_table(&mut out, reports.iter().flat_map(|r| &r.checks), false);

    let _ = writeln!(
        out,
        "\n### Generated cold solver by query class (random set, raw)\n"
    );
    out.push_str(
        "| polytope | class | queries | median | p99 | max (raw) | mean iter | max iter |\n|---|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for c in reports.iter().flat_map(|r| &r.classes) {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {:.2} | {} |",
            c.polytope,
            c.class.label(),
            c.count,
            fmt_ns(c.time.median),
            fmt_ns(c.time.p99),
            fmt_ns(c.time.max),
            c.iters.0,
            c.iters.1
        );
    }

    let _ = writeln!(
        out,
        "\n### Sanity check against Clarabel (tolerances 1e-10)\n"
    );
    out.push_str(
        "| polytope | query set | compared | max abs(x_gen - x_clarabel)_inf | max of that / (1 + abs(y - c)_inf) | max row violation of x_gen | max abs(x_warm - x_cold)_inf |\n\
         |---|---|---:|---:|---:|---:|---:|\n",
    );
    for a in reports.iter().flat_map(|r| &r.accuracy) {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.2e} | {:.2e} | {:.2e} | {} |",
            a.polytope,
            a.set,
            a.compared,
            a.max_abs,
            a.max_rel,
            a.max_violation,
            a.warm_cold.map_or("-".to_owned(), |d| format!("{d:.2e}"))
        );
    }
    let _ = writeln!(
        out,
        "\nClarabel's own error grows with the distance of y (up to ~1e-3 at these tolerances, see \
         spec/reference-solvers.md), so these differences bound the generated solvers' error only loosely. \
         hull28_f32 also carries f32 rounding of the query and the data, and its tolerances are those of f32 \
         (see `TOL_REL` and `FEAS_TOL` in generated/src/hull28_f32.rs); where two facets are nearly parallel, \
         a row tolerance allows a much larger error in x along their common edge, hence also the warm/cold difference."
    );
    if cfg!(daqp) {
        let _ = writeln!(
            out,
            "\n### DAQP against the generated solvers (same queries, f64)\n"
        );
        out.push_str(
            "| polytope | query set, DAQP start | queries | DAQP exit flags | non-optimal exits | max abs(x_daqp - x_gen)_inf | max row violation of x_daqp |\n\
             |---|---|---:|---|---:|---:|---:|\n",
        );
        for d in reports.iter().flat_map(|r| &r.daqp) {
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {:.2e} | {:.2e} |",
                d.polytope, d.set, d.queries, d.flags, d.non_optimal, d.max_abs, d.max_violation
            );
        }
        let _ = writeln!(
            out,
            "\nx_gen is the generated cold solver's point for the same query (for the trajectory too)."
        );
    }
    out.push_str(&methods_table);
    out.push_str(&runtime_table);
    let _ = writeln!(
        out,
        "\nTotal runtime: {:.1} s",
        start.elapsed().as_secs_f64()
    );
    print!("{out}");
}
