//! `project_with`: rows given at each call and the rate box, against Clarabel.
//!
//! Both methods that support them, the active set and the interior point, in `f64` and `f32`.
//! The solvers run in-process (`qpgen::math::run::Runner`: the runtime's source on the
//! generated constants, which the committed `arm6_velocity` and `arm6_velocity_ipm` modules
//! are checked to match bit for bit). Random inputs and random parameters: right-hand sides from the defaults to values that
//! exclude the safe point or cannot hold with the fixed rows, box centres inside and outside
//! the fixed polytope. Every result is checked to be inside the fixed polytope; then
//!
//! - when Clarabel's least-violation LP finds the rows can hold (`t* = 0`): status `Inside` or
//!   `Solved`, the runtime rows hold, and `x` is Clarabel's projection onto all rows;
//! - when they cannot (`t* > 0`): status `Infeasible`, the largest runtime violation of `x` is
//!   `t*`, and `x` is Clarabel's projection onto the fixed rows and the runtime rows loosened
//!   by that violation.

use qpgen::math::rng::SplitMix64;
use qpgen::math::run::{Runner, Status};
use qpgen::math::solver_data::SolverData;
use qpgen::{Method, Options, PolytopeFile, Scalar};
use qpgen_tests::reference::{least_violation_lp, ClarabelProjector, CLARABEL_TOL};
use qpgen_tests::workspace_root;

fn read(path: &str) -> PolytopeFile {
    let path = workspace_root().join(path);
    qpgen::parse_str(&std::fs::read_to_string(&path).unwrap(), &path).unwrap()
}

/// The test polytopes: the committed example with runtime rows, and committed polytopes with
/// a runtime row or two and a rate box added.
fn files() -> Vec<(&'static str, PolytopeFile)> {
    let arm6 = read("polytopes/arm6_velocity.json");
    let mut hull = read("polytopes/hull28.json");
    let (a, b) = (hull.a.as_mut().unwrap(), hull.b.as_mut().unwrap());
    a.push(vec![2.0, 0.0, 0.0]);
    b.push(300.0);
    a.push(vec![0.0, -1.0, 1.0]);
    b.push(10.0);
    hull.runtime_rows = Some(vec![28, 29]);
    hull.rate_box = Some(qpgen::model::RateBox {
        delta: vec![4.0, 4.0, 4.0],
    });
    let mut wrist = read("polytopes/agile_wrist.json");
    wrist.rate_box = Some(qpgen::model::RateBox {
        delta: vec![7.5, 7.5, 7.5],
    });
    vec![
        ("arm6_velocity", arm6),
        ("hull28+rows+box", hull),
        ("agile_wrist+box", wrist),
    ]
}

/// A file row `a x <= b` in the solver's scaled sense: `(a, b, |a W^-1/2|)`.
fn scaled_row(data: &SolverData, a: &[f64], b: f64) -> (Vec<f64>, f64, f64) {
    let s = match &data.inv_sqrt_w {
        Some(inv) => a.iter().zip(inv).map(|(x, w)| (x * w).powi(2)).sum::<f64>(),
        None => a.iter().map(|x| x * x).sum::<f64>(),
    }
    .sqrt();
    (a.to_vec(), b, s)
}

struct Query {
    y: Vec<f64>,
    b: Vec<f64>,
    rate: Option<(Vec<f64>, Vec<f64>)>,
}

/// Random input and parameters; `inside` is a sampler of points of the fixed polytope.
fn query(
    rng: &mut SplitMix64,
    data: &SolverData,
    file: &PolytopeFile,
    inside: &dyn Fn(&[f64]) -> Vec<f64>,
) -> Query {
    let span = data.scale;
    let around = |rng: &mut SplitMix64, r: f64| -> Vec<f64> {
        data.center
            .iter()
            .map(|c| c + r * span * rng.uniform(-1.0, 1.0))
            .collect()
    };
    let y = match rng.below(4) {
        0 => around(rng, 0.5),
        1 => around(rng, 1.5),
        2 => around(rng, 6.0),
        _ => inside(&around(rng, 2.0)),
    };
    let fa = file.a.as_ref().unwrap();
    let fb = file.b.as_ref().unwrap();
    let b = file
        .runtime_rows
        .iter()
        .flatten()
        .map(|&i| {
            let len = fa[i].iter().map(|v| v * v).sum::<f64>().sqrt();
            match rng.below(3) {
                0 => fb[i],
                1 => fb[i] - len * span * rng.uniform(0.0, 0.6),
                _ => fb[i] - len * span * rng.uniform(0.0, 3.0),
            }
        })
        .collect();
    let rate = data.rate_box.as_ref().map(|delta| {
        let center = if rng.below(5) == 0 {
            around(rng, 3.0)
        } else {
            inside(&around(rng, 1.5))
        };
        let f = rng.uniform(0.05, 2.0);
        (center, delta.iter().map(|d| d * f).collect::<Vec<f64>>())
    });
    Query { y, b, rate }
}

#[derive(Default, Debug)]
struct Counts {
    feasible: usize,
    infeasible: usize,
    unsure: usize,
}

/// The methods with `project_with`.
const METHODS: [Method; 2] = [Method::ActiveSet, Method::InteriorPoint];

/// The constants of `method`'s solver in `scalar`, with its default iteration limit.
fn method_data(poly: &qpgen::Polytope, method: Method, scalar: Scalar) -> SolverData {
    let options = Options::default().method(method).scalar(scalar);
    qpgen::codegen::method_data(poly, &options).unwrap()
}

/// `method`'s `project_with` on `runner`.
fn run_with(
    runner: &Runner,
    method: Method,
    y: &[f64],
    b: &[f64],
    rate: Option<(&[f64], &[f64])>,
) -> qpgen::math::run::Run {
    runner.run_with_method(method, y, b, rate).unwrap()
}

fn check(
    name: &str,
    file: &PolytopeFile,
    (method, scalar): (Method, Scalar),
    queries: usize,
    counts: &mut Counts,
) {
    let path = std::path::Path::new(name);
    let poly = qpgen::validate(file, path).unwrap();
    let data = method_data(&poly, method, scalar);
    let runner = Runner::new(&data).unwrap();
    let n = data.n;
    let fa = file.a.as_ref().unwrap();
    let fb = file.b.as_ref().unwrap();
    let runtime_rows: Vec<usize> = file.runtime_rows.clone().unwrap_or_default();
    let fixed: Vec<(Vec<f64>, f64)> = (0..fa.len())
        .filter(|i| !runtime_rows.contains(i))
        .map(|i| (fa[i].clone(), fb[i]))
        .collect();
    let weights = file.weights.as_deref();
    // Points of the fixed polytope: the fixed projection (any exact one would do).
    let mut p0 = ClarabelProjector::new(
        &fixed.iter().map(|r| r.0.clone()).collect::<Vec<_>>(),
        &fixed.iter().map(|r| r.1).collect::<Vec<_>>(),
        weights,
        &data.center,
        CLARABEL_TOL,
    )
    .unwrap();
    let inside = std::cell::RefCell::new(move |y: &[f64]| p0.project(y).unwrap().x);
    let inside = |y: &[f64]| (inside.borrow_mut())(y);
    let (tol_rel, feas) = match scalar {
        Scalar::F64 => (2e-6, 2.0 * data.feas_tol),
        Scalar::F32 => (2e-3, 4.0 * data.feas_tol),
    };
    let mut rng = SplitMix64::new(0x5EED_0014 ^ name.len() as u64);
    for q in 0..queries {
        let Query { y, b, rate } = query(&mut rng, &data, file, &inside);
        let rate_ref = rate.as_ref().map(|(c, d)| (&c[..], &d[..]));
        let run = run_with(&runner, method, &y, &b, rate_ref);
        let what = format!(
            "{name} {} {} query {q}: y {y:?} b {b:?} rate {rate:?} -> {run:?}",
            method.name(),
            scalar.name()
        );
        // The runtime rows of this call, in the file's form (the box as 2 n rows).
        let mut rows: Vec<(Vec<f64>, f64, f64)> = runtime_rows
            .iter()
            .zip(&b)
            .map(|(&i, &bi)| scaled_row(&data, &fa[i], bi))
            .collect();
        if let Some((c, d)) = &rate {
            for k in 0..n {
                let mut e = vec![0.0; n];
                e[k] = 1.0;
                rows.push(scaled_row(&data, &e, c[k] + d[k]));
                e[k] = -1.0;
                rows.push(scaled_row(&data, &e, d[k] - c[k]));
            }
        }
        // Always inside the fixed polytope.
        for (a, bi) in &fixed {
            let (a, bi, s) = scaled_row(&data, a, *bi);
            let v = (a.iter().zip(&run.x).map(|(p, x)| p * x).sum::<f64>() - bi) / s;
            assert!(v <= feas, "{what}: fixed row violated by {v:e}");
        }
        let violation = |x: &[f64]| {
            rows.iter()
                .map(|(a, bi, s)| (a.iter().zip(x).map(|(p, x)| p * x).sum::<f64>() - bi) / s)
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let Some(t) = least_violation_lp(n, &fixed, &rows) else {
            counts.unsure += 1;
            continue;
        };
        let mag = data.scale
            + y.iter()
                .zip(&data.center)
                .map(|(a, c)| (a - c).abs())
                .fold(0.0, f64::max);
        let loosen = if t <= 1e-9 * data.scale {
            assert!(
                matches!(run.status, Status::Inside | Status::Solved),
                "{what}: feasible (LP t = {t:e})"
            );
            assert!(
                violation(&run.x) <= feas,
                "{what}: runtime row violated by {:e}",
                violation(&run.x)
            );
            counts.feasible += 1;
            0.0
        } else if t >= 1e-6 * data.scale {
            assert_eq!(run.status, Status::Infeasible, "{what}: LP t = {t:e}");
            let v = violation(&run.x);
            assert!(
                (v - t).abs() <= tol_rel * mag,
                "{what}: violation {v:e}, least {t:e}"
            );
            counts.infeasible += 1;
            // Compared with the projection for the loosening the solver used: near a single
            // point of contact the projection moves much faster than the loosening.
            v.max(t)
        } else {
            counts.unsure += 1;
            continue;
        };
        // The projection onto the fixed rows and the (loosened) runtime rows.
        let mut a_all: Vec<Vec<f64>> = fixed.iter().map(|r| r.0.clone()).collect();
        let mut b_all: Vec<f64> = fixed.iter().map(|r| r.1).collect();
        for (a, bi, s) in &rows {
            a_all.push(a.clone());
            b_all.push(bi + loosen * s);
        }
        let Ok(mut reference) =
            ClarabelProjector::new(&a_all, &b_all, weights, &run.x, CLARABEL_TOL)
        else {
            counts.unsure += 1;
            continue;
        };
        let exact = reference.project(&y).unwrap();
        if !exact.is_solved() {
            counts.unsure += 1;
            continue;
        }
        let dist = exact
            .x
            .iter()
            .zip(&run.x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            dist <= tol_rel * mag,
            "{what}: {dist:e} from Clarabel's {:?}",
            exact.x
        );
    }
}

#[test]
fn project_with_matches_clarabel_feasible_and_infeasible() {
    for method in METHODS {
        let mut counts = Counts::default();
        for (name, file) in files() {
            for scalar in [Scalar::F64, Scalar::F32] {
                check(name, &file, (method, scalar), 400, &mut counts);
            }
        }
        eprintln!("{}: {counts:?}", method.name());
        // Both cases must have been met, and the comparisons must have run on most queries.
        assert!(
            counts.feasible >= 500 && counts.infeasible >= 300,
            "{}: {counts:?}",
            method.name()
        );
        assert!(
            counts.unsure * 10 <= counts.feasible + counts.infeasible,
            "{}: {counts:?}",
            method.name()
        );
    }
}

#[test]
fn invalid_and_huge_parameters() {
    for ((name, file), method) in files()
        .into_iter()
        .flat_map(|f| METHODS.map(|m| (f.clone(), m)))
    {
        let poly = qpgen::validate(&file, std::path::Path::new(name)).unwrap();
        let data = method_data(&poly, method, Scalar::F64);
        let runner = Runner::new(&data).unwrap();
        let name = format!("{name} {}", method.name());
        let run_with = |y: &[f64], b: &[f64], rate: Option<(&[f64], &[f64])>| {
            run_with(&runner, method, y, b, rate)
        };
        let k = data.runtime.len();
        let n = data.n;
        let y = vec![1e3; n];
        let ok_b: Vec<f64> = data.runtime.iter().map(|r| r.b).collect();
        let ok_rate = data.rate_box.clone().map(|d| (data.center.clone(), d));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            if k > 0 {
                let mut b = ok_b.clone();
                b[k - 1] = bad;
                let rate = ok_rate.as_ref().map(|(c, d)| (&c[..], &d[..]));
                let run = run_with(&y, &b, rate);
                assert_eq!(
                    (run.status, &run.x),
                    (Status::InvalidInput, &data.center),
                    "{name} b {bad}"
                );
            }
            if let Some((c, d)) = &ok_rate {
                let mut c2 = c.clone();
                c2[0] = bad;
                let run = run_with(&y, &ok_b, Some((&c2, d)));
                assert_eq!(run.status, Status::InvalidInput, "{name} centre {bad}");
                let mut d2 = d.clone();
                d2[n - 1] = bad;
                let run = run_with(&y, &ok_b, Some((c, &d2)));
                assert_eq!(run.status, Status::InvalidInput, "{name} delta {bad}");
            }
        }
        if let Some((c, d)) = &ok_rate {
            let negative: Vec<f64> = d.iter().map(|v| -v).collect();
            let run = run_with(&y, &ok_b, Some((c, &negative)));
            assert_eq!(run.status, Status::InvalidInput, "{name} negative delta");
        }
        // Huge but finite parameters: a defined answer inside the fixed polytope.
        for huge in [1e300, -1e300] {
            let b = vec![huge; k];
            let rate = ok_rate.as_ref().map(|(_, d)| (vec![huge; n], d.clone()));
            let run = run_with(&y, &b, rate.as_ref().map(|(c, d)| (&c[..], &d[..])));
            assert!(
                matches!(
                    run.status,
                    Status::Solved | Status::Inside | Status::Infeasible
                ),
                "{name} {huge}: {run:?}"
            );
            for (a, o) in data.a.iter().zip(&data.b) {
                let v: f64 = a.iter().zip(&run.x).map(|(p, x)| p * x).sum::<f64>() - o;
                assert!(v <= 2.0 * data.feas_tol, "{name} {huge}: {v:e}");
            }
        }
    }
}

/// A committed module (`$m`, generated with `$method`) is the engine's code on the same
/// constants: the same bits, status and iteration count on random parameters (feasible and
/// infeasible, every status at least three kinds); `$warm` checks `Solver::project_with`
/// against the cold call.
macro_rules! committed_module_matches_the_engine {
    ($name:ident, $m:path, $method:expr, $seed:expr, $warm:expr) => {
        #[test]
        fn $name() {
            use $m as m;
            let file = read("polytopes/arm6_velocity.json");
            let poly = qpgen::validate(&file, std::path::Path::new("arm6")).unwrap();
            let data = method_data(&poly, $method, Scalar::F64);
            let runner = Runner::new(&data).unwrap();
            let inside = |y: &[f64]| y.to_vec();
            let mut rng = SplitMix64::new($seed);
            let mut solver = m::Solver::new();
            let mut statuses = std::collections::BTreeMap::new();
            for q in 0..2000 {
                let Query { y, b, .. } = query(&mut rng, &data, &file, &inside);
                let ya: [f64; m::N_VARS] = core::array::from_fn(|k| y[k]);
                let params = m::Params {
                    b: core::array::from_fn(|k| b[k]),
                };
                let cold = m::project_with(&ya, &params);
                let run = run_with(&runner, $method, &y, &b, None);
                assert_eq!(cold.x.to_vec(), run.x, "query {q}");
                assert_eq!(
                    format!("{:?}", cold.status),
                    format!("{:?}", run.status),
                    "query {q}"
                );
                assert_eq!(cold.iterations, run.iterations, "query {q}");
                *statuses.entry(format!("{:?}", cold.status)).or_insert(0) += 1;
                let warm = solver.project_with(&ya, &params);
                let check: fn(&m::Solution, &m::Solution, f64) = $warm;
                check(
                    &warm,
                    &cold,
                    data.scale + ya.iter().fold(0.0_f64, |a, v| a.max(v.abs())),
                );
            }
            assert!(statuses.len() >= 3, "{statuses:?}");
        }
    };
}

// The active set's warm start may end on another face of the same answer: the same status,
// within the accuracy bound.
committed_module_matches_the_engine!(
    committed_module_matches_the_engine_and_warm_matches_cold,
    generated::arm6_velocity,
    Method::ActiveSet,
    0x5EED_0015,
    |warm, cold, mag| {
        assert_eq!(warm.status, cold.status);
        let bound = 4.0 * generated::arm6_velocity::ACCURACY.unwrap() * mag;
        let dist = warm
            .x
            .iter()
            .zip(&cold.x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(dist <= bound, "warm {:?} cold {:?}", warm.x, cold.x);
    }
);

// The interior-point `Solver` keeps nothing between calls: the same bits.
committed_module_matches_the_engine!(
    committed_ipm_module_matches_the_engine,
    generated::arm6_velocity_ipm,
    Method::InteriorPoint,
    0x5EED_0016,
    |warm, cold, _| assert_eq!(warm, cold)
);
