//! Accuracy of the interior-point method against its iteration count, on hull28 (f64).
//!
//! The generated solver's step limit is fixed at generation, so the tables are computed with
//! the generator's in-process run of the algorithm (`qpgen::math::run`: the runtime's code,
//! which the generated modules embed), limited to `k` Newton steps: without the crossover (the
//! accuracy of the steps alone) and with it (the iterations it adds). The property tests check
//! that the in-process run reproduces the generated solvers bit for bit, and this test checks it
//! again for the committed `generated::hull28_ipm`. The reference is the committed active-set solver
//! `generated::hull28` (exact to rounding; checked against enumeration and Clarabel by the
//! property tests). Run with `--nocapture` to see the table.

use std::path::Path;

use generated::{hull28, hull28_ipm};
use qpgen::math::rng::SplitMix64;
use qpgen::math::run::{Runner, Status};
use qpgen::{Method, Options};

/// Queries of the table.
const QUERIES: usize = if cfg!(debug_assertions) { 1500 } else { 20_000 };

/// The accuracy the Newton steps alone must reach after [`ALONE_LIMIT`] steps (relative to
/// `SCALE + |y - c|`): what the property tests asked of the interior-point solvers before the
/// crossover.
const IPM_TOL_F64: f64 = 1e-8;

/// Newton steps of the table without the crossover (the limit before the crossover existed).
const ALONE_LIMIT: u32 = 50;

/// The accuracy of every call with the crossover: the active-set solver's level.
const EXACT_TOL_F64: f64 = 1e-12;

/// Queries outside hull28: just outside (1e-9 to 1e-2 of the scale), 1 to 10 radii away, and
/// 10 to 1e6 radii away, in random directions from the safe point.
fn queries() -> Vec<[f64; 3]> {
    let mut rng = SplitMix64::new(0x1B28);
    let mut out = Vec::new();
    while out.len() < QUERIES {
        let mut d = [0.0; 3];
        for v in &mut d {
            *v = 2.0 * rng.unit() - 1.0;
        }
        let len = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        if len < 1e-3 {
            continue;
        }
        // Distance to the boundary along d.
        let mut t = f64::INFINITY;
        for (a, b) in hull28::A.iter().zip(hull28::B) {
            let ad: f64 = a.iter().zip(&d).map(|(x, y)| x * y).sum();
            let ac: f64 = a.iter().zip(&hull28::SAFE_POINT).map(|(x, y)| x * y).sum();
            if ad > 0.0 {
                t = t.min((b - ac) / ad);
            }
        }
        let u = rng.unit();
        let f = match out.len() % 3 {
            0 => 1.0 + 10f64.powf(-9.0 + 7.0 * u),
            1 => 1.0 + 9.0 * u,
            _ => 10f64.powf(1.0 + 5.0 * u),
        };
        out.push([
            hull28::SAFE_POINT[0] + f * t * d[0],
            hull28::SAFE_POINT[1] + f * t * d[1],
            hull28::SAFE_POINT[2] + f * t * d[2],
        ]);
    }
    out
}

fn runner() -> Runner {
    let root = qpgen_tests::workspace_root();
    let path = root.join("polytopes/hull28.json");
    let file = qpgen::read(&path).unwrap();
    let poly = qpgen::validate(&file, Path::new("polytopes/hull28.json")).unwrap();
    let options = Options::default().method(Method::InteriorPoint);
    Runner::new(&qpgen::codegen::method_data(&poly, &options).unwrap()).unwrap()
}

fn relative_error(x: &[f64], reference: &[f64; 3], y: &[f64; 3]) -> f64 {
    let dist = y
        .iter()
        .zip(&hull28::SAFE_POINT)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let err = x
        .iter()
        .zip(reference)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    err / (hull28::SCALE + dist)
}

#[test]
fn accuracy_against_iterations_on_hull28() {
    let queries = queries();
    let exact: Vec<[f64; 3]> = queries.iter().map(|y| hull28::project(y).x).collect();
    let full = runner();
    // The committed solver has the generator's default number of steps.
    assert_eq!(
        hull28_ipm::MAX_ITERATIONS,
        qpgen::math::solver_data::IPM_DEFAULT_ITERATIONS
    );
    // The in-process run at the committed limit is the committed solver, bit for bit; with its
    // crossover, every query ends exact.
    let mut worst = 0.0f64;
    for (y, x) in queries.iter().zip(&exact) {
        let run = full.run(Method::InteriorPoint, y).unwrap();
        let sol = hull28_ipm::project(y);
        assert_eq!(run.iterations, sol.iterations, "y = {y:?}");
        assert_eq!(format!("{:?}", run.status), format!("{:?}", sol.status));
        assert!(
            run.x
                .iter()
                .zip(&sol.x)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "y = {y:?}: in-process {:?}, generated {:?}",
            run.x,
            sol.x
        );
        assert_eq!(sol.status, hull28_ipm::Status::Solved, "y = {y:?}");
        worst = worst.max(relative_error(&sol.x, x, y));
    }
    assert!(
        worst <= EXACT_TOL_F64,
        "committed solver: max error {worst:e} relative to SCALE + |y - c|"
    );
    println!(
        "interior point on hull28 (f64), {} queries outside; errors relative to SCALE + |y - c|",
        queries.len()
    );
    // The Newton steps alone: the last iterate, made feasible, after k steps.
    println!("without the crossover (last iterate after k Newton steps):");
    println!("| k | Solved | max error | median error |");
    println!("|---:|---:|---:|---:|");
    let mut last_max = f64::INFINITY;
    let mut all_solved = false;
    for k in 1..=ALONE_LIMIT {
        let m = full.clone().without_crossover().with_max_iterations(k);
        let mut errors = Vec::with_capacity(queries.len());
        let mut solved = 0;
        for (y, x) in queries.iter().zip(&exact) {
            let run = m.run(Method::InteriorPoint, y).unwrap();
            if run.status == Status::Solved {
                solved += 1;
            }
            errors.push(relative_error(&run.x, x, y));
        }
        errors.sort_by(f64::total_cmp);
        let max = errors.last().copied().unwrap_or(0.0);
        let median = errors[errors.len() / 2];
        if k <= 20 || k % 5 == 0 {
            println!("| {k} | {solved} | {max:.2e} | {median:.2e} |");
        }
        last_max = max;
        all_solved = solved == queries.len();
    }
    assert!(
        all_solved,
        "the Newton steps alone did not solve every query in {ALONE_LIMIT}"
    );
    assert!(
        last_max <= IPM_TOL_F64,
        "Newton steps alone: max error {last_max:e} after {ALONE_LIMIT}"
    );
    // With the crossover after k steps (the generated solvers' behaviour).
    println!(
        "with the crossover after k Newton steps (iterations = steps + crossover iterations):"
    );
    println!("| k | no crossover iteration | max iterations | mean iterations | max error |");
    println!("|---:|---:|---:|---:|---:|");
    let cold: Vec<u32> = queries
        .iter()
        .map(|y| hull28::project(y).iterations)
        .collect();
    #[allow(clippy::cast_precision_loss)]
    let cold_mean = cold.iter().map(|v| f64::from(*v)).sum::<f64>() / cold.len() as f64;
    println!(
        "| active-set solver alone (reference) | - | {} | {cold_mean:.2} | - |",
        cold.iter().max().copied().unwrap_or(0)
    );
    for k in 0..=6 {
        let m = full.clone().with_max_iterations(k);
        let mut most = 0;
        let mut sum = 0u64;
        let mut by_steps = 0;
        let mut max = 0.0f64;
        for (y, x) in queries.iter().zip(&exact) {
            let run = m.run(Method::InteriorPoint, y).unwrap();
            assert_eq!(run.status, Status::Solved, "k = {k}, y = {y:?}");
            most = most.max(run.iterations);
            sum += u64::from(run.iterations);
            if run.iterations <= k {
                by_steps += 1;
            }
            max = max.max(relative_error(&run.x, x, y));
        }
        #[allow(clippy::cast_precision_loss)]
        let mean = sum as f64 / queries.len() as f64;
        println!("| {k} | {by_steps} | {most} | {mean:.2} | {max:.2e} |");
        assert!(max <= EXACT_TOL_F64, "k = {k}: max error {max:e}");
    }
}
