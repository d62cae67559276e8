//! Accuracy of the interior-point method against its iteration count, on hull28 (f64).
//!
//! The generated solver's iteration limit is fixed at generation, so the table is computed with
//! the generator's mirror of the algorithm (`qpgen::math::simulate`), limited to `k` Newton
//! steps, for `k` = 1 to the default limit; the property tests check that the mirror reproduces
//! the generated solvers bit for bit, and this test checks it again for the committed
//! `generated::hull28_ipm` at its own limit. The reference is the committed active-set solver
//! `generated::hull28` (exact to rounding; checked against enumeration and Clarabel by the
//! property tests). Run with `--nocapture` to see the table.

use std::path::Path;

use generated::{hull28, hull28_ipm};
use qpgen::math::simulate::{AnyMirror, Status};
use qpgen::{Method, Options};

/// Queries of the table.
const QUERIES: usize = if cfg!(debug_assertions) { 1500 } else { 20_000 };

/// The accuracy the committed solver must reach at its own limit (relative to
/// `SCALE + |y - c|`), as `IPM_TOL_F64` of the property tests.
const IPM_TOL_F64: f64 = 1e-8;

struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    #[allow(clippy::cast_precision_loss)]
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Queries outside hull28: just outside (1e-9 to 1e-2 of the scale), 1 to 10 radii away, and
/// 10 to 1e6 radii away, in random directions from the safe point.
fn queries() -> Vec<[f64; 3]> {
    let mut rng = SplitMix(0x1B28);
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

fn mirror() -> AnyMirror {
    let root = qpgen_tests::workspace_root();
    let path = root.join("polytopes/hull28.json");
    let file = qpgen::read(&path).unwrap();
    let poly = qpgen::validate(&file, Path::new("polytopes/hull28.json")).unwrap();
    let options = Options::default().method(Method::InteriorPoint);
    AnyMirror::new(&qpgen::codegen::method_data(&poly, &options).unwrap())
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
    let full = mirror();
    let limit = hull28_ipm::MAX_ITERATIONS;
    // The mirror at the committed limit is the committed solver, bit for bit.
    for y in &queries {
        let run = full.run(Method::InteriorPoint, y).unwrap();
        let sol = hull28_ipm::project(y);
        assert_eq!(run.iterations, sol.iterations, "y = {y:?}");
        assert_eq!(format!("{:?}", run.status), format!("{:?}", sol.status));
        assert!(
            run.x
                .iter()
                .zip(&sol.x)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "y = {y:?}: mirror {:?}, generated {:?}",
            run.x,
            sol.x
        );
    }
    println!(
        "interior point on hull28 (f64), {} queries outside: max and median error relative to SCALE + |y - c| vs iteration limit",
        queries.len()
    );
    println!("| limit | Solved | max error | median error |");
    println!("|---:|---:|---:|---:|");
    let mut last_max = f64::INFINITY;
    for k in 1..=limit {
        let m = full.clone().with_max_iterations(k);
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
        if k <= 20 || k % 5 == 0 || k == limit {
            println!("| {k} | {solved} | {max:.2e} | {median:.2e} |");
        }
        last_max = max;
        if k == limit {
            assert_eq!(solved, queries.len(), "not every query solved at the limit");
        }
    }
    assert!(
        last_max <= IPM_TOL_F64,
        "max error {last_max:e} at the limit {limit}"
    );
}
