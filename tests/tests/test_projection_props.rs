//! Property tests of generated solvers against solver-independent references.
//!
//! `tests/build.rs` builds random bounded polytopes of seven families (ellipsoid hulls, planes
//! tangent to a sphere, degenerate vertices, duplicate / zero / redundant / parallel / nearly
//! parallel rows, rows scaled by 1e-6..1e6, coordinates far from the origin, weighted
//! projections) from the seed `QPGEN_TEST_SEED`, runs the real generator on them and compiles
//! every `f64` and `f32` solver into this test. Every query is checked for
//!
//! - status semantics (non-finite input: `InvalidInput` and the safe point; inside: `Inside`
//!   and the input bit for bit; otherwise `Solved`; other statuses only on the [`XFAIL`] list),
//! - feasibility against the file's original, unnormalised rows,
//! - the KKT conditions, independently of any solver ([`kkt_residual`]),
//! - the exact projection by enumeration of active sets (n <= 3),
//! - Clarabel's solution at tight tolerances,
//!
//! and warm-started solvers must agree with cold starts along random walks.
//!
//! Comparisons are made in solver coordinates `z = sqrt(W) (x - c)` (the weighted metric in
//! which the projection is Euclidean), relative to `SCALE + |z0|_inf`, the generated solvers'
//! own accuracy contract, plus the rounding of the output to the solver's type.
//!
//! Replay a failure with the seed it prints: `QPGEN_TEST_SEED=<seed> cargo test ...`
//! (polytopes and queries both derive from it); `QPGEN_PROPTEST_CASES` sets the number of
//! queries, `QPGEN_PROPTEST_WALKS` the warm-start walks, `QPGEN_CLARABEL_TOL` Clarabel's
//! tolerances; `QPGEN_SKIP_CASES=p029,p046` leaves cases out (diagnostics only) and
//! `QPGEN_SHOW=p029` picks which failures the vertex test prints in full. Run with
//! `--nocapture` to see the statistics.

// Generated code and data (random numbers may look like constants to clippy).
#[cfg(not(clippy))]
#[allow(dead_code, clippy::pedantic, clippy::approx_constant)]
mod solvers {
    include!(concat!(env!("OUT_DIR"), "/solvers.rs"));
}

// Under clippy the tests are linted against an empty registry: the generated solvers are
// linted, pedantic included, where they are committed (the `generated` crate), and checking
// the 12 MB of them here again took a third of CI's clippy step.
#[cfg(clippy)]
mod solvers {
    pub const SEED: u64 = 0;
    pub static CASES: &[::qpgen_tests::reference::Case] = &[];
    pub const MODULES: usize = 0;
}

use std::cell::RefCell;
use std::fmt::Write as _;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use qpgen::math::rng::SplitMix64;
use qpgen::math::run::Runner;
use qpgen_tests::reference::{
    dist_inf, dot, enumerate_projection, kkt_residual, norm2, norm_inf, round_to, smallest_sine,
    solve_dd, violation_dd, Case, ClarabelProjector, Constants, EnumTolerances, Outcome, Problem,
    Status, Variant, CLARABEL_TOL,
};

// ---------------------------------------------------------------------------------------------
// Tolerances. All comparisons are `error <= TOL * (SCALE + |z0|_inf) + ROUNDING * |x|_inf`.
// ---------------------------------------------------------------------------------------------

/// f64 solver vs Clarabel. At gap and feasibility tolerances [`CLARABEL_TOL`] = 1e-13
/// Clarabel's own error, measured against exact enumeration, is up to 2e-7 relative (inputs
/// just outside the polytope, where the multipliers are tiny); the f64 solvers agree with
/// enumeration to about 1e-12. So 1e-6 tests the solver, not Clarabel's noise.
const TOL_F64: f64 = 1e-6;
/// f32 solver vs Clarabel and vs enumeration. The f32 solver stops once no row is violated by
/// more than `TOL_REL (SCALE + |z0|)` (`TOL_REL` = 2.5e-7 when this was written), and a point
/// that violates a row by `v` can be `v / sin(angle)` away from the projection, where `angle`
/// is the angle between that row and the face the point is on: the f32 families keep rows at
/// angles >= 1e-2, and weights up to 100:1 skew angles in solver coordinates by up to 10 more.
/// Add the f32 rounding of the rows (6e-8 relative, amplified the same way). That bounds the
/// error by about 1e-4 relative; measured worst: 8e-5 (printed by the test), at a weighted
/// vertex where one multiplier is 1e-5 of the others. 1e-3 keeps a margin of ten while still
/// catching a wrong active set, which is off by a polytope feature (1e-2 relative or more).
const TOL_F32: f64 = 1e-3;
/// f64 solver vs exact enumeration and warm vs cold start (the "exact projection" contract),
/// for well-conditioned active sets. The data are rounded to f64, which moves the exact
/// projection by up to `eps / sin(angle)` relative where rows meet at a small angle (1e-10 at
/// the smallest angle here, 1e-6). The solver stops once no row is violated by more than
/// `TOL_REL (SCALE + |z0|)`, and a point that violates a row by `v` can be `v / sin(angle)`
/// from the projection: so the comparison allows `max(ENUM_TOL_F64, STOP_F64 / sine)`, where
/// `sine` is the smallest angle between rows active at the exact projection ([`smallest_sine`]). Found at a 1e-6
/// rad ridge: 1.07e-9 (a violation of 9.6e-16, under `TOL_REL`, times 1e6). The KKT check is
/// conditioned the same way, on the rows active at the solver's output.
const ENUM_TOL_F64: f64 = 1e-9;
/// Backward error of the f64 solvers' stopping test, relative: a row independent of the working
/// rows stops the iteration once violated by at most `TOL_REL` = 1e-15, a row dependent on them
/// (to `TOL_DEP`) once violated by at most `NOISE_REL` = 1.5e-14 (see docs/methods.md);
/// twice the larger.
const STOP_F64: f64 = 3e-14;
/// The same for f32 (`NOISE_REL` = 8e-6).
const STOP_F32: f64 = 1.6e-5;
/// Feasibility and dual-feasibility tolerance of the exact enumeration (relative): the data
/// are rounded to f64 (a weakly redundant row through a vertex misses it by ~1e-16), and the
/// double-double arithmetic adds far less than that.
const ENUM_FEAS: f64 = 1e-15;
/// Stationarity residual of the KKT check (f64 outputs), relative. Near a well-conditioned
/// active set a point `delta` from the projection has a residual of about `delta`; where
/// active rows meet at a small angle the multipliers absorb part of the error, so this check
/// complements, and does not replace, the comparison with enumeration.
const KKT_TOL_F64: f64 = 1e-9;
/// f32 outputs: stationarity residual (relative), as [`TOL_F32`].
const KKT_TOL_F32: f64 = 1e-3;
/// Rows with slack below this (relative) are candidate active rows in the KKT check.
const ACT_TOL_F64: f64 = 1e-9;
/// Same for f32 outputs (their rows are only satisfied to `FEAS_TOL`, 1e-5 of `SCALE`).
const ACT_TOL_F32: f64 = 1e-4;
/// The solvers guarantee `N z <= o + FEAS_TOL` in their own arithmetic and with their own
/// rounded rows; against the file's rows in f64 we allow `FEAS_FACTOR * FEAS_TOL`, times the
/// row's gain from solver to original coordinates (up to `1/sqrt(min w)` when weighted), ...
const FEAS_FACTOR: f64 = 4.0;
/// ... plus this many units of the solver type's epsilon times the magnitudes involved:
/// `sqrt(n) |x|_inf` (the output `x = c + z / sqrt(w)` is rounded to the type), `|b_i|`
/// (rounding of the normalised offset) and `gain * SCALE` (rounding of the solver's rows).
/// In f32 at coordinates near 1e4 this is about 1e-2 absolute, half an f32 ulp there
/// times a few: no f32 solver can place `x` more precisely.
const ROUNDING_ULPS: f64 = 4.0;
/// An input within this band (relative) of the boundary may be reported as `Inside` or
/// `Solved`: the solver decides with its own rounded rows. f64.
const BAND_F64: f64 = 1e-11;
/// The same for f32.
const BAND_F32: f64 = 2e-6;
/// Clarabel is asked only when `|z0|_inf <= CLARABEL_RANGE * SCALE`: farther, its interior
/// point iterations lose accuracy in absolute terms and the relative comparison is vacuous.
/// Skips are counted and printed.
const CLARABEL_RANGE: f64 = 1e8;

/// Cases whose generation is expected to fail (case, reason); each must fail, so the list
/// cannot go stale. Case names follow the fixed order of `tests/build.rs`, whatever the seed.
const EXPECTED_ERRORS: &[(&str, &str)] = &[];

/// The four solver variants of a case, in the order of [`Prepared::constants`].
const VARIANTS: usize = 4;
/// Their names in reports.
const VARIANT_NAMES: [&str; VARIANTS] = ["f64", "f32", "ipm f64", "ipm f32"];

/// Cases where `MaxIterations` or `NumericalError` are accepted (module, reason). Empty: every
/// solver must return `Solved` for every finite input outside its polytope.
const XFAIL: &[(&str, &str)] = &[];

/// Queries of the main property test (override with `QPGEN_PROPTEST_CASES`); fewer in
/// unoptimised builds, where Clarabel and the enumeration are ~20 times slower.
const DEFAULT_QUERIES: u32 = if cfg!(debug_assertions) { 2000 } else { 4000 };
/// Random walks of the warm-start test (override with `QPGEN_PROPTEST_WALKS`).
const DEFAULT_WALKS: u32 = if cfg!(debug_assertions) { 150 } else { 300 };

#[derive(Clone, Copy, Debug)]
struct Tols {
    clarabel: f64,
    enumeration: f64,
    kkt: f64,
    act: f64,
    band: f64,
    eps: f64,
    /// Backward error of the solver's stopping test, relative (a small multiple of its
    /// `TOL_REL`), for the conditioned comparison with enumeration.
    stop: f64,
}

/// The tolerances of variant `k` (scalar and method).
///
/// The interior-point solvers get the active-set tolerances: with the default single Newton
/// step every call that is not `Inside` ends in the crossover, the active-set solver's own
/// iterations (a polish, which needs at least two steps, would be accurate only to its dual
/// tolerance, 1e-10 f64 relative).
fn tols(k: &Constants) -> Tols {
    if k.scalar == "f32" {
        Tols {
            clarabel: TOL_F32,
            enumeration: TOL_F32,
            kkt: KKT_TOL_F32,
            act: ACT_TOL_F32,
            band: BAND_F32,
            eps: f64::from(f32::EPSILON),
            stop: STOP_F32,
        }
    } else {
        Tols {
            clarabel: TOL_F64,
            enumeration: ENUM_TOL_F64,
            kkt: KKT_TOL_F64,
            act: ACT_TOL_F64,
            band: BAND_F64,
            eps: f64::EPSILON,
            stop: STOP_F64,
        }
    }
}

/// Clarabel's gap and feasibility tolerances (override with `QPGEN_CLARABEL_TOL`).
fn clarabel_tol() -> f64 {
    std::env::var("QPGEN_CLARABEL_TOL")
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(CLARABEL_TOL)
}

fn env_u32(name: &str, default: u32) -> u32 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(default)
}

// ---------------------------------------------------------------------------------------------
// Per-case data
// ---------------------------------------------------------------------------------------------

/// A vertex of the validated polytope and its active rows (indices into the module's `A`).
#[derive(Clone, Debug)]
struct Vertex {
    x: Vec<f64>,
    active: Vec<usize>,
}

/// Clarabel's projection, or why there is none.
type ClarabelAnswer = Result<Vec<f64>, String>;

struct Prepared {
    case: &'static Case,
    /// The file's rows in solver coordinates around the f64 safe point.
    problem: Problem,
    c64: Constants,
    /// Constants of the other variants (f32, interior point f64 and f32), if generated.
    others: [Option<Constants>; 3],
    /// The generator's in-process runs of the variants (same order as [`Prepared::constants`]).
    runners: [Option<Runner>; VARIANTS],
    vertices: Vec<Vertex>,
    /// Length scale in `x` for placing queries.
    extent: f64,
    clarabel: RefCell<Option<Result<ClarabelProjector, String>>>,
    /// The last Clarabel query and its answer.
    last_clarabel: RefCell<Option<(Vec<u64>, ClarabelAnswer)>>,
    /// The last enumeration query (`z0` bits) and its answer.
    last_enumeration: RefCell<Option<(Vec<u64>, Option<qpgen_tests::reference::Enumerated>)>>,
}

impl Prepared {
    fn new(case: &'static Case) -> Option<Self> {
        let c64 = (case.f64?.constants)();
        let others = [case.f32, case.ipm_f64, case.ipm_f32].map(|v| v.map(|v| (v.constants)()));
        let runners = runners(case);
        let problem = Problem::new(case.a, case.b, case.weights, &c64.safe_point);
        let min_sw = problem.sqrt_w.iter().fold(1.0_f64, |m, v| m.min(*v));
        let extent = c64.scale / min_sw;
        let vertices = vertices(&c64.a, &c64.b, &c64.safe_point, case.n, solvers::SEED);
        Some(Prepared {
            case,
            problem,
            c64,
            others,
            runners,
            vertices,
            extent,
            clarabel: RefCell::new(None),
            last_clarabel: RefCell::new(None),
            last_enumeration: RefCell::new(None),
        })
    }

    /// Variant `si`: 0 active set f64, 1 active set f32, 2 interior point f64, 3 interior
    /// point f32.
    fn constants(&self, si: usize) -> Option<(&Variant, &Constants)> {
        match si {
            0 => self.case.f64.as_ref().map(|v| (v, &self.c64)),
            1 => self.case.f32.as_ref().zip(self.others[0].as_ref()),
            2 => self.case.ipm_f64.as_ref().zip(self.others[1].as_ref()),
            _ => self.case.ipm_f32.as_ref().zip(self.others[2].as_ref()),
        }
    }

    /// Clarabel's projection of `y`, `Err` with the reason when it is not usable.
    fn clarabel(&self, y: &[f64]) -> Result<Vec<f64>, String> {
        // The active-set and interior-point variants of one scalar ask for the same input.
        let key: Vec<u64> = y.iter().map(|v| v.to_bits()).collect();
        if let Some((k, r)) = &*self.last_clarabel.borrow() {
            if *k == key {
                return r.clone();
            }
        }
        let r = self.clarabel_uncached(y);
        *self.last_clarabel.borrow_mut() = Some((key, r.clone()));
        r
    }

    fn clarabel_uncached(&self, y: &[f64]) -> Result<Vec<f64>, String> {
        let mut slot = self.clarabel.borrow_mut();
        let projector = slot.get_or_insert_with(|| {
            ClarabelProjector::new(
                self.case.a,
                self.case.b,
                self.case.weights,
                &self.c64.safe_point,
                clarabel_tol(),
            )
        });
        match projector {
            Err(e) => Err(format!("setup: {e}")),
            Ok(p) => {
                let s = p.project(y)?;
                if s.is_solved() {
                    Ok(s.x)
                } else {
                    Err(format!("{:?}", s.status))
                }
            }
        }
    }

    fn describe(&self) -> String {
        let c = self.case;
        format!(
            "case {} ({}, n = {}, {} rows in the file, {} removed by validation): {}\npolytope file: {}\nseed: QPGEN_TEST_SEED={}",
            c.name,
            c.family,
            c.n,
            c.a.len(),
            c.removed,
            c.notes,
            c.json,
            solvers::SEED
        )
    }
}

/// The generator's in-process runs (`qpgen::math::run`, the runtime's code) of the four variants of `case` (see [`Prepared::constants`]),
/// built from the same polytope file through the library.
fn runners(case: &Case) -> [Option<Runner>; VARIANTS] {
    let path = std::path::Path::new("case.json");
    // The explicit method is not run by the generator: its worst case is exact, not searched.
    if case.method == qpgen::Method::Explicit.name() {
        return [None, None, None, None];
    }
    let Ok(poly) = qpgen::parse_str(case.json, path).and_then(|f| qpgen::validate(&f, path)) else {
        return [None, None, None, None];
    };
    let variants = [case.f64, case.f32, case.ipm_f64, case.ipm_f32];
    let kinds = [
        (qpgen::Scalar::F64, qpgen::Method::ActiveSet),
        (qpgen::Scalar::F32, qpgen::Method::ActiveSet),
        (qpgen::Scalar::F64, qpgen::Method::InteriorPoint),
        (qpgen::Scalar::F32, qpgen::Method::InteriorPoint),
    ];
    let mut out = [None, None, None, None];
    for ((slot, variant), (scalar, method)) in out.iter_mut().zip(variants).zip(kinds) {
        if variant.is_none() {
            continue;
        }
        let options = qpgen::Options::default().scalar(scalar).method(method);
        *slot = qpgen::codegen::method_data(&poly, &options)
            .ok()
            .and_then(|d| Runner::new(&d));
    }
    out
}

/// The cases to test: all of them, minus those named in `QPGEN_SKIP_CASES` (comma-separated,
/// e.g. `p029,p046`; a diagnostic aid to see the statistics of the rest while a known failure
/// is open, never a default).
fn prepare() -> Vec<Prepared> {
    let skip = std::env::var("QPGEN_SKIP_CASES").unwrap_or_default();
    let skip: Vec<&str> = skip
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    if !skip.is_empty() {
        println!("QPGEN_SKIP_CASES: skipping {skip:?}");
    }
    solvers::CASES
        .iter()
        .filter(|c| !skip.contains(&c.name))
        .filter_map(Prepared::new)
        .collect()
}

/// Vertices of `{x : a x <= b}` (unit rows) from `n`-subsets of rows: all of them when there
/// are at most 20,000 subsets, else 20,000 random ones. The systems are solved and the rows
/// checked in double-double, with a tight tolerance: at rows meeting at an angle of 1e-6 a
/// point violating a row by `d` can be `d / 1e-6` away from the vertex.
fn vertices(a: &[Vec<f64>], b: &[f64], c: &[f64], n: usize, seed: u64) -> Vec<Vertex> {
    let m = a.len();
    let scale = 1.0
        + a.iter()
            .zip(b)
            .map(|(r, bi)| (bi - dot(r, c)).abs())
            .fold(0.0, f64::max);
    let tol = 1e-14 * scale;
    let mut out: Vec<Vertex> = Vec::new();
    let try_subset = |set: &[usize], out: &mut Vec<Vertex>| {
        let rows: Vec<Vec<f64>> = set.iter().map(|&i| a[i].clone()).collect();
        let rhs: Vec<f64> = set.iter().map(|&i| b[i]).collect();
        let Some(x) = solve_dd(&rows, &rhs) else {
            return;
        };
        // Rounding x to f64 changes each row by up to eps (|a_i| . |x|) (large far from the origin).
        let tol_i: Vec<f64> = a
            .iter()
            .zip(b)
            .map(|(r, bi)| {
                tol + 4.0
                    * f64::EPSILON
                    * (bi.abs() + r.iter().zip(&x).map(|(p, q)| (p * q).abs()).sum::<f64>())
            })
            .collect();
        let slack: Vec<f64> = a
            .iter()
            .zip(b)
            .map(|(r, bi)| -violation_dd(r, &x, *bi))
            .collect();
        if (0..m).all(|i| slack[i] >= -tol_i[i])
            && out.iter().all(|v| dist_inf(&v.x, &x) > 1e-9 * scale)
        {
            let active: Vec<usize> = (0..m).filter(|&i| slack[i] <= tol_i[i]).collect();
            if active.len() < n {
                return;
            }
            out.push(Vertex { x, active });
        }
    };
    let mut total: f64 = 1.0;
    for k in 0..n {
        #[allow(clippy::cast_precision_loss)]
        {
            total *= (m - k) as f64 / (k + 1) as f64;
        }
    }
    if m < n {
        return out;
    }
    if total <= 20_000.0 {
        let mut idx: Vec<usize> = (0..n).collect();
        loop {
            try_subset(&idx, &mut out);
            let mut i = n;
            while i > 0 && idx[i - 1] == m - n + i - 1 {
                i -= 1;
            }
            if i == 0 {
                break;
            }
            idx[i - 1] += 1;
            for j in i..n {
                idx[j] = idx[j - 1] + 1;
            }
        }
    } else {
        let mut rng = SplitMix64::new(seed ^ (m as u64) << 8 ^ n as u64);
        for _ in 0..20_000 {
            let mut set: Vec<usize> = Vec::with_capacity(n);
            while set.len() < n {
                #[allow(clippy::cast_possible_truncation)]
                let i = (rng.next_u64() % m as u64) as usize;
                if !set.contains(&i) {
                    set.push(i);
                }
            }
            try_subset(&set, &mut out);
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Queries
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// A convex combination of the safe point and a boundary point.
    Inside,
    /// A boundary point moved by 1e-9..1e-3 (times the scale) along the facet normal, either way.
    Boundary,
    /// A vertex plus an offset of 1e-12..1e-3 in a random direction.
    NearVertex,
    /// A vertex plus 1e-3..1e2 along its normal cone (projects onto the vertex) or randomly.
    FromVertex,
    /// 1.001 to 10 times as far as the boundary in a random direction.
    Outside,
    /// 10 to 1e6 times the scale away.
    Far,
    /// Coordinates mixed with NaN, infinities, 1e300, f64::MAX, subnormals and -0.
    Special,
}

#[derive(Clone, Debug)]
struct Recipe {
    case: usize,
    kind: Kind,
    d1: Vec<f64>,
    d2: Vec<f64>,
    t1: f64,
    t2: f64,
    pick: usize,
    special: Vec<u8>,
}

fn kind_strategy() -> impl Strategy<Value = Kind> {
    prop_oneof![
        12 => Just(Kind::Inside),
        22 => Just(Kind::Boundary),
        14 => Just(Kind::NearVertex),
        16 => Just(Kind::FromVertex),
        14 => Just(Kind::Outside),
        12 => Just(Kind::Far),
        10 => Just(Kind::Special),
    ]
}

fn recipe_strategy(cases: usize) -> impl Strategy<Value = Recipe> {
    (
        0..cases,
        kind_strategy(),
        prop::collection::vec(-1.0..1.0f64, 6),
        prop::collection::vec(-1.0..1.0f64, 6),
        0.0..1.0f64,
        0.0..1.0f64,
        0..1_000_000usize,
        prop::collection::vec(0u8..12, 6),
    )
        .prop_map(|(case, kind, d1, d2, t1, t2, pick, special)| Recipe {
            case,
            kind,
            d1,
            d2,
            t1,
            t2,
            pick,
            special,
        })
}

fn unit_dir(v: &[f64], n: usize) -> Vec<f64> {
    let d = &v[..n];
    let len = norm2(d);
    if len < 1e-6 {
        let mut e = vec![0.0; n];
        e[0] = 1.0;
        e
    } else {
        d.iter().map(|x| x / len).collect()
    }
}

fn axpy(x: &[f64], t: f64, d: &[f64]) -> Vec<f64> {
    x.iter().zip(d).map(|(a, b)| a + t * b).collect()
}

/// Where the ray from the safe point along `d` leaves the polytope (file rows), and the row.
fn boundary(p: &Prepared, d: &[f64]) -> (Vec<f64>, usize) {
    let c = &p.problem.center;
    let mut best = (f64::INFINITY, 0);
    for i in 0..p.problem.rows() {
        let ad = dot(&p.problem.normals_x[i], d);
        if ad > 0.0 {
            let t = (p.problem.offsets_x[i] - dot(&p.problem.normals_x[i], c)) / ad;
            if t < best.0 {
                best = (t, i);
            }
        }
    }
    (axpy(c, best.0, d), best.1)
}

fn materialise(p: &Prepared, r: &Recipe) -> Vec<f64> {
    let n = p.case.n;
    let c = &p.problem.center;
    let d = unit_dir(&r.d1, n);
    let d2 = unit_dir(&r.d2, n);
    let ext = p.extent;
    match r.kind {
        Kind::Inside => {
            let (b, _) = boundary(p, &d);
            axpy(
                c,
                0.999 * r.t1,
                &b.iter().zip(c).map(|(b, c)| b - c).collect::<Vec<_>>(),
            )
        }
        Kind::Boundary => {
            let (b, row) = boundary(p, &d);
            let s = 10f64.powf(-9.0 + 6.0 * r.t1) * ext;
            let sign = if r.t2 < 0.5 { -1.0 } else { 1.0 };
            let normal = &p.problem.normals_x[row];
            let along = dot(&d2, normal);
            let tangent: Vec<f64> = d2.iter().zip(normal).map(|(a, b)| a - along * b).collect();
            axpy(&axpy(&b, sign * s, normal), 0.3 * s, &tangent)
        }
        Kind::NearVertex | Kind::FromVertex if !p.vertices.is_empty() => {
            let v = &p.vertices[r.pick % p.vertices.len()];
            if r.kind == Kind::NearVertex {
                axpy(&v.x, 10f64.powf(-12.0 + 9.0 * r.t1) * ext, &d2)
            } else {
                let size = 10f64.powf(-3.0 + 5.0 * r.t1) * ext;
                if r.t2 < 0.3 {
                    axpy(&v.x, size, &d2)
                } else {
                    // W^-1 sum lambda_i a_i with lambda >= 0: the projection is the vertex.
                    let mut dir = vec![0.0; n];
                    for (k, &i) in v.active.iter().enumerate() {
                        let l = r.d2[k % 6].abs() + 0.01;
                        for (dj, aj) in dir.iter_mut().zip(&p.c64.a[i]) {
                            *dj += l * aj;
                        }
                    }
                    for (dj, s) in dir.iter_mut().zip(&p.problem.sqrt_w) {
                        *dj /= s * s;
                    }
                    axpy(&v.x, size, &unit_dir(&dir, n))
                }
            }
        }
        Kind::NearVertex | Kind::FromVertex | Kind::Outside => {
            let (b, _) = boundary(p, &d);
            let f = 1.0 + 10f64.powf(-3.0 + 4.0 * r.t1);
            axpy(
                c,
                f,
                &b.iter().zip(c).map(|(b, c)| b - c).collect::<Vec<_>>(),
            )
        }
        Kind::Far => axpy(c, 10f64.powf(1.0 + 5.0 * r.t1) * ext, &d),
        Kind::Special => (0..n)
            .map(|k| {
                let sign = if r.d2[k] < 0.0 { -1.0 } else { 1.0 };
                match r.special[k] {
                    0..=4 => c[k] + 3.0 * ext * r.d1[k],
                    5 => f64::NAN,
                    6 => f64::INFINITY,
                    7 => f64::NEG_INFINITY,
                    8 => sign * 1e300,
                    9 => sign * f64::MAX,
                    #[allow(clippy::cast_possible_truncation)]
                    10 => sign * f64::from_bits(1 + (r.pick % 4096) as u64),
                    _ => {
                        if r.t2 < 0.5 {
                            -0.0
                        } else {
                            sign * 1e-40
                        }
                    }
                }
            })
            .collect(),
    }
}

// ---------------------------------------------------------------------------------------------
// Checks
// ---------------------------------------------------------------------------------------------

/// Worst error seen for one check: relative to `SCALE + |z0|`, and as a fraction of what the
/// check allows (its margin), each with where it happened.
#[derive(Clone, Debug, Default)]
struct Worst {
    rel: f64,
    at: String,
    ratio: f64,
    ratio_at: String,
}

impl Worst {
    fn update(&mut self, err: f64, mag: f64, allowed: f64, at: impl Fn() -> String) {
        if err / mag > self.rel {
            self.rel = err / mag;
            self.at = at();
        }
        if err / allowed > self.ratio {
            self.ratio = err / allowed;
            self.ratio_at = at();
        }
    }

    fn show(&self) -> String {
        format!(
            "worst {:.3e} relative at {}; worst {:.3e} of the tolerance at {}",
            self.rel, self.at, self.ratio, self.ratio_at
        )
    }
}

#[derive(Debug, Default)]
struct Stats {
    queries: usize,
    /// Per scalar (0 = f64, 1 = f32): status counts in [`Status`] order.
    statuses: [[usize; 6]; VARIANTS],
    clarabel: [Worst; VARIANTS],
    enumeration: [Worst; VARIANTS],
    kkt: [Worst; VARIANTS],
    /// Largest violation of a file row, as a fraction of the allowance.
    feasibility: [Worst; VARIANTS],
    /// Distance to the exact projection (enumeration, or Clarabel for n > 3) against the
    /// module's `ACCURACY` (2-norm, relative to `SCALE + |z0|`).
    accuracy: [Worst; VARIANTS],
    /// Queries checked against `ACCURACY`.
    accuracy_checked: [usize; VARIANTS],
    /// Clarabel vs enumeration (Clarabel's own error), n <= 3.
    clarabel_own: Worst,
    clarabel_compared: [usize; VARIANTS],
    clarabel_out_of_range: [usize; VARIANTS],
    clarabel_failed: [usize; VARIANTS],
    clarabel_failures: Vec<String>,
    enumerated: [usize; VARIANTS],
    kkt_checked: [usize; VARIANTS],
    /// Queries whose status, iteration count and output bits were compared with the generator's in-process run.
    compared_runs: [usize; VARIANTS],
    /// Most iterations seen.
    most_iterations: [u32; VARIANTS],
    xfail: usize,
    band: [usize; VARIANTS],
    /// Per family: worst relative error vs enumeration (f64, f32), then vs Clarabel (f64, f32).
    families: Vec<(&'static str, [f64; 2 * VARIANTS])>,
}

fn status_index(s: Status) -> usize {
    match s {
        Status::Inside => 0,
        Status::Solved => 1,
        Status::MaxIterations => 2,
        Status::NumericalError => 3,
        Status::InvalidInput => 4,
        // Only `project_with`, which these tests do not call.
        Status::Infeasible => 5,
    }
}

impl Stats {
    fn family(&mut self, family: &'static str, si: usize, rel: f64) {
        let i = match self.families.iter().position(|(f, _)| *f == family) {
            Some(i) => i,
            None => {
                self.families.push((family, [0.0; 2 * VARIANTS]));
                self.families.len() - 1
            }
        };
        let w = &mut self.families[i].1[si];
        *w = w.max(rel);
    }

    fn report(&self, title: &str) -> String {
        let mut s = format!(
            "== {title}: {} queries (seed {})\n",
            self.queries,
            solvers::SEED
        );
        for (i, name) in VARIANT_NAMES.iter().enumerate() {
            let st = &self.statuses[i];
            let _ = writeln!(
                s,
                "{name}: Inside {} Solved {} MaxIterations {} NumericalError {} InvalidInput {} (in the boundary band: {}); most iterations {}; {} compared with the generator's in-process run",
                st[0], st[1], st[2], st[3], st[4], self.band[i], self.most_iterations[i], self.compared_runs[i]
            );
            let _ = writeln!(
                s,
                "  vs Clarabel ({} compared, {} beyond range, {} Clarabel not solved): {}",
                self.clarabel_compared[i],
                self.clarabel_out_of_range[i],
                self.clarabel_failed[i],
                self.clarabel[i].show()
            );
            let _ = writeln!(
                s,
                "  vs enumeration ({}): {}",
                self.enumerated[i],
                self.enumeration[i].show()
            );
            let _ = writeln!(
                s,
                "  KKT stationarity ({}): {}",
                self.kkt_checked[i],
                self.kkt[i].show()
            );
            let _ = writeln!(
                s,
                "  feasibility (violation / SCALE): {}",
                self.feasibility[i].show()
            );
            let _ = writeln!(
                s,
                "  the contract's ACCURACY ({}; 2-norm): {}",
                self.accuracy_checked[i],
                self.accuracy[i].show()
            );
        }
        let _ = writeln!(
            s,
            "Clarabel itself vs enumeration (f64 ratio to TOL_F64): {}",
            self.clarabel_own.show()
        );
        for (family, worst) in &self.families {
            let _ = writeln!(
                s,
                "  family {family:16}: worst relative error vs enumeration f64 {:.2e} f32 {:.2e} ipm f64 {:.2e} ipm f32 {:.2e}, vs Clarabel f64 {:.2e} f32 {:.2e} ipm f64 {:.2e} ipm f32 {:.2e}",
                worst[0], worst[1], worst[2], worst[3], worst[4], worst[5], worst[6], worst[7]
            );
        }
        let _ = writeln!(s, "XFAIL hits: {}", self.xfail);
        for f in self.clarabel_failures.iter().take(10) {
            let _ = writeln!(s, "  Clarabel not solved: {f}");
        }
        s
    }
}

fn bits_equal(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Checks every output row of the file: `n_i x - o_i <= allowance` (unit rows).
fn check_feasible(
    p: &Prepared,
    k: &Constants,
    x: &[f64],
    st: &mut Stats,
    si: usize,
) -> Result<(), String> {
    let t = tols(k);
    #[allow(clippy::cast_precision_loss)]
    let sqrt_n = (p.case.n as f64).sqrt();
    let xn = norm_inf(x);
    if !x.iter().all(|v| v.is_finite()) {
        return Err(format!("non-finite output {x:?}"));
    }
    for i in 0..p.problem.rows() {
        let v = dot(&p.problem.normals_x[i], x) - p.problem.offsets_x[i];
        let g = p.problem.gain[i];
        let allowed = FEAS_FACTOR * k.feas_tol * g
            + ROUNDING_ULPS * t.eps * (sqrt_n * xn + p.problem.offsets_x[i].abs() + g * k.scale);
        st.feasibility[si].update(v, k.scale, allowed, || {
            format!("{} row {}", p.case.name, p.problem.source[i])
        });
        if v > allowed {
            return Err(format!(
                "infeasible: file row {} violated by {v:e} (unit row), allowed {allowed:e}",
                p.problem.source[i]
            ));
        }
    }
    Ok(())
}

/// The contract's accuracy bound: `|z - z_ref|_2 <= ACCURACY (SCALE + |z0|)` plus the
/// rounding of the output (`allow`, per coordinate) and the reference's own error (`ref_tol`
/// relative). Modules without a stated bound are counted but not checked.
#[allow(clippy::too_many_arguments)]
fn check_accuracy(
    k: &Constants,
    z: &[f64],
    z_ref: &[f64],
    mag: f64,
    allow: f64,
    ref_tol: f64,
    st: &mut Stats,
    si: usize,
) -> Result<(), String> {
    let Some(acc) = k.accuracy else {
        return Ok(());
    };
    let diff: Vec<f64> = z.iter().zip(z_ref).map(|(a, b)| a - b).collect();
    let err = norm2(&diff);
    #[allow(clippy::cast_precision_loss)]
    let allowed = (acc + ref_tol) * mag + allow * (z.len() as f64).sqrt();
    st.accuracy_checked[si] += 1;
    st.accuracy[si].update(err, mag, allowed, || format!("z = {z:?}"));
    if err > allowed {
        return Err(format!(
            "the contract's accuracy: {err:e} from the exact projection {z_ref:?}, more than \
             ACCURACY = {acc:e} times SCALE + |z0| = {mag:e} (allowed {allowed:e})"
        ));
    }
    Ok(())
}

/// Checks one query on one solver variant (0 = f64, 1 = f32). Returns the outcome.
#[allow(clippy::too_many_lines)]
fn check_query(
    p: &Prepared,
    si: usize,
    y_in: &[f64],
    st: &mut Stats,
    clarabel: bool,
) -> Result<Option<Outcome>, String> {
    let Some((variant, k)) = p.constants(si) else {
        return Ok(None);
    };
    let t = tols(k);
    let y = round_to(k.scalar, y_in);
    let out = (variant.project)(&y);
    let fail = |msg: String| -> String {
        format!(
            "{}: {msg}\ninput y = {y:?}\noutput = {out:?}\n{}",
            variant.module,
            p.describe()
        )
    };
    st.statuses[si][status_index(out.status)] += 1;
    st.most_iterations[si] = st.most_iterations[si].max(out.iterations);
    // The generator's in-process run (behind its worst-case report) must reproduce the call exactly:
    // status, iteration count and output bits.
    if let Some(runner) = &p.runners[si] {
        let method = if k.method == "interior-point" {
            qpgen::Method::InteriorPoint
        } else {
            qpgen::Method::ActiveSet
        };
        if let Some(run) = runner.run(method, &y) {
            st.compared_runs[si] += 1;
            if run.iterations != out.iterations
                || run.status != out.status
                || !bits_equal(&run.x, &out.x)
            {
                return Err(fail(format!(
                    "the generator's in-process run differs: {:?} after {} iterations at {:?}",
                    run.status, run.iterations, run.x
                )));
            }
        }
    }
    if out.x.len() != p.case.n {
        return Err(fail("wrong output length".into()));
    }
    if y.iter().any(|v| !v.is_finite()) {
        if out.status != Status::InvalidInput || !bits_equal(&out.x, &k.safe_point) {
            return Err(fail(format!(
                "non-finite input must give InvalidInput and SAFE_POINT {:?}",
                k.safe_point
            )));
        }
        return Ok(Some(out));
    }
    check_feasible(p, k, &out.x, st, si).map_err(&fail)?;
    let z0 = p.problem.to_z(&y);
    let mag0 = k.scale + norm_inf(&z0);
    let viol = p.problem.max_violation(&z0);
    let band = t.band * mag0;
    if viol.abs() <= band {
        st.band[si] += 1;
    }
    match out.status {
        Status::Inside => {
            if viol > band {
                return Err(fail(format!(
                    "Inside, but the input violates a row by {viol:e} (band {band:e})"
                )));
            }
            if !bits_equal(&out.x, &y) {
                return Err(fail("Inside must return the input bit for bit".into()));
            }
            return Ok(Some(out));
        }
        Status::Solved => {
            if viol < -band {
                return Err(fail(format!(
                    "Solved, but the input is inside by {:e} (band {band:e})",
                    -viol
                )));
            }
        }
        Status::MaxIterations | Status::NumericalError => {
            if XFAIL.iter().any(|(m, _)| *m == variant.module) {
                st.xfail += 1;
                return Ok(Some(out));
            }
            return Err(fail(format!("status {:?} for a finite input", out.status)));
        }
        Status::InvalidInput => return Err(fail("InvalidInput for a finite input".into())),
        Status::Infeasible => {
            return Err(fail(
                "Infeasible from project, which has no runtime rows".into(),
            ))
        }
    }

    // The contract: inputs beyond INPUT_LIMIT are first moved radially to it.
    let zm: Vec<f64> = y
        .iter()
        .zip(&k.safe_point)
        .zip(&p.problem.sqrt_w)
        .map(|((y, c), s)| (y - c) * s)
        .collect();
    let nm = norm_inf(&zm);
    let y_eff: Vec<f64> = if nm > k.input_limit {
        let f = k.input_limit / nm;
        y.iter()
            .zip(&k.safe_point)
            .map(|(y, c)| c + (y - c) * f)
            .collect()
    } else {
        y.clone()
    };
    let z0 = p.problem.to_z(&y_eff);
    let mag = k.scale + norm_inf(&z0);
    let z = p.problem.to_z(&out.x);
    let allow = ROUNDING_ULPS * t.eps * norm_inf(&out.x);

    // KKT, independent of every solver.
    let kkt = kkt_residual(&p.problem, &z0, &z, t.act * mag + allow);
    // Conditioned on the angles between the rows active at `z`, as the comparison with the
    // enumeration below (see [`ENUM_TOL_F64`]).
    let active_at_z: Vec<&[f64]> = (0..p.problem.rows())
        .filter(|&i| (dot(&p.problem.normals[i], &z) - p.problem.offsets[i]).abs() <= t.stop * mag)
        .map(|i| &p.problem.normals[i][..])
        .collect();
    let kkt_tol = t.kkt.max(t.stop * smallest_sine(&active_at_z).recip());
    st.kkt_checked[si] += 1;
    st.kkt[si].update(kkt.stationarity, mag, kkt_tol * mag + allow, || {
        format!("{} y = {y:?}", variant.module)
    });
    if kkt.stationarity > kkt_tol * mag + allow {
        return Err(fail(format!(
            "KKT: stationarity residual {:e} > {:e} (active candidates {:?}, lambda {:?})",
            kkt.stationarity,
            kkt_tol * mag + allow,
            kkt.active,
            kkt.lambda
        )));
    }

    // Exact enumeration for n <= 3.
    let mut exact = None;
    if p.case.n <= 3 {
        // Tight: the candidates are computed in double-double (see `enumerate_projection`);
        // a wrong candidate that violates a row by `feas` can be `feas / angle` away from
        // the projection, with angles down to 1e-6 here.
        let tol = EnumTolerances {
            feas: ENUM_FEAS * mag,
            dual: ENUM_FEAS * mag,
        };
        let key: Vec<u64> = z0.iter().map(|v| v.to_bits()).collect();
        let cached = match &*p.last_enumeration.borrow() {
            Some((k, e)) if *k == key => Some(e.clone()),
            _ => None,
        };
        let e = cached.unwrap_or_else(|| {
            let e = enumerate_projection(&p.problem, &z0, tol);
            *p.last_enumeration.borrow_mut() = Some((key, e.clone()));
            e
        });
        let Some(e) = e else {
            return Err(fail("enumeration found no KKT point".into()));
        };
        let err = dist_inf(&z, &e.z);
        // The solver stops on violations (a backward error of `TOL_REL` relative): where rows
        // active at the projection (to that level) meet at a small angle, that becomes
        // `TOL_REL / sine` in `z`.
        let active: Vec<&[f64]> = (0..p.problem.rows())
            .filter(|&i| {
                let slack = dot(&p.problem.normals[i], &e.z) - p.problem.offsets[i];
                slack.abs() <= t.stop * mag
            })
            .map(|i| &p.problem.normals[i][..])
            .collect();
        let conditioned = t.enumeration.max(t.stop * smallest_sine(&active).recip());
        st.enumerated[si] += 1;
        st.enumeration[si].update(err, mag, conditioned * mag + allow, || {
            format!("{} y = {y:?}", variant.module)
        });
        st.family(p.case.family, si, err / mag);
        if err > conditioned * mag + allow {
            return Err(fail(format!(
                "differs from the exact projection x* = {:?} (active rows {:?}, lambda {:?}) by {err:e} > {:e}",
                p.problem.to_x(&e.z),
                e.active,
                e.lambda,
                t.enumeration * mag + allow
            )));
        }
        check_accuracy(k, &z, &e.z, mag, allow, 0.0, st, si).map_err(&fail)?;
        exact = Some(e.z);
    }

    // Clarabel.
    if clarabel {
        if norm_inf(&z0) > CLARABEL_RANGE * k.scale {
            st.clarabel_out_of_range[si] += 1;
        } else {
            match p.clarabel(&y_eff) {
                Err(why) => {
                    st.clarabel_failed[si] += 1;
                    if st.clarabel_failures.len() < 50 {
                        st.clarabel_failures
                            .push(format!("{} ({why}) y = {y_eff:?}", variant.module));
                    }
                }
                Ok(xr) => {
                    let zr = p.problem.to_z(&xr);
                    let err = dist_inf(&z, &zr);
                    st.clarabel_compared[si] += 1;
                    st.clarabel[si].update(err, mag, t.clarabel * mag + allow, || {
                        format!("{} y = {y:?}", variant.module)
                    });
                    st.family(p.case.family, si + VARIANTS, err / mag);
                    if let Some(ez) = &exact {
                        st.clarabel_own
                            .update(dist_inf(ez, &zr), mag, TOL_F64 * mag, || {
                                format!("{} y = {y:?}", variant.module)
                            });
                    }
                    if exact.is_none() {
                        // Clarabel's own error (up to `TOL_F64` relative) is allowed on top.
                        check_accuracy(k, &z, &zr, mag, allow, TOL_F64, st, si).map_err(&fail)?;
                    }
                    if err > t.clarabel * mag + allow {
                        return Err(fail(format!(
                            "differs from Clarabel's x = {xr:?} by {err:e} > {:e}",
                            t.clarabel * mag + allow
                        )));
                    }
                }
            }
        }
    }
    Ok(Some(out))
}

fn seed_bytes(salt: u64) -> [u8; 32] {
    let mut rng = SplitMix64::new(solvers::SEED ^ salt);
    let mut bytes = [0u8; 32];
    for chunk in bytes.chunks_mut(8) {
        chunk.copy_from_slice(&rng.next_u64().to_le_bytes());
    }
    bytes
}

fn runner(cases: u32, salt: u64) -> TestRunner {
    let config = Config {
        cases,
        rng_algorithm: RngAlgorithm::ChaCha,
        failure_persistence: None,
        max_shrink_iters: 200,
        ..Config::default()
    };
    TestRunner::new_with_rng(
        config,
        TestRng::from_seed(RngAlgorithm::ChaCha, &seed_bytes(salt)),
    )
}

// ---------------------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------------------

#[test]
fn every_polytope_generates() {
    let mut errors = Vec::new();
    let mut table = String::new();
    for c in solvers::CASES {
        if EXPECTED_ERRORS.iter().any(|(name, _)| *name == c.name) {
            if c.errors.is_empty() {
                errors.push(format!(
                    "{}: listed in EXPECTED_ERRORS but generated without error",
                    c.name
                ));
            }
            continue;
        }
        for e in c.errors {
            errors.push(format!("{}: {e}\n{}", c.name, c.json));
        }
        if c.f64.is_none() {
            errors.push(format!("{}: no f64 solver", c.name));
        }
        let m = c.f64.map_or(0, |v| (v.constants)().b.len());
        let _ = writeln!(
            table,
            "{} {:16} n={} rows {:3} -> {:3} (removed {:2}) interior_point={} weights={} f32={}",
            c.name,
            c.family,
            c.n,
            c.a.len(),
            m,
            c.removed,
            c.interior_point.is_some(),
            c.weights.is_some(),
            c.f32.is_some()
        );
    }
    println!(
        "{} polytopes, {} solver modules (seed {})\n{table}",
        solvers::CASES.len(),
        solvers::MODULES,
        solvers::SEED
    );
    assert!(errors.is_empty(), "{}", errors.join("\n"));
    for family in [
        "ellipsoid-hull",
        "tangent-sphere",
        "degenerate",
        "duplicates",
        "slab",
        "nearly-parallel",
        "scaled-rows",
        "offset",
        "weighted",
        "regression",
        "example",
    ] {
        assert!(
            solvers::CASES.iter().any(|c| c.family == family),
            "no {family} case"
        );
    }
}

#[test]
fn projections_match_references() {
    let prepared = prepare();
    let queries = env_u32("QPGEN_PROPTEST_CASES", DEFAULT_QUERIES);
    let stats = RefCell::new(Stats::default());
    let mut runner = runner(queries, 1);
    let result = runner.run(&recipe_strategy(prepared.len()), |r| {
        let p = &prepared[r.case];
        let y = materialise(p, &r);
        let mut st = stats.borrow_mut();
        st.queries += 1;
        for si in 0..VARIANTS {
            check_query(p, si, &y, &mut st, true)
                .map_err(|e| TestCaseError::fail(format!("{e}\nrecipe: {r:?}")))?;
        }
        Ok(())
    });
    let report = stats
        .borrow()
        .report("projections vs KKT, enumeration and Clarabel");
    println!("{report}");
    if let Err(e) = result {
        panic!("{e}\n{report}");
    }
}

#[test]
fn special_inputs_every_case() {
    let prepared = prepare();
    let mut st = Stats::default();
    for p in &prepared {
        let n = p.case.n;
        let c = &p.c64.safe_point;
        let mut inputs = vec![
            vec![f64::NAN; n],
            vec![f64::INFINITY; n],
            vec![f64::NEG_INFINITY; n],
            vec![1e300; n],
            vec![-1e300; n],
            vec![f64::MAX; n],
            vec![-f64::MAX; n],
            vec![f64::MIN_POSITIVE / 4.0; n],
            vec![-0.0; n],
            c.clone(),
            c.iter().map(|v| v + 1e-310).collect(),
        ];
        for k in 0..n {
            let mut y = c.clone();
            y[k] = f64::NAN;
            inputs.push(y.clone());
            y[k] = f64::MAX;
            inputs.push(y.clone());
            y[k] = -1e300;
            inputs.push(y);
        }
        for y in &inputs {
            for si in 0..VARIANTS {
                st.queries += 1;
                if let Err(e) = check_query(p, si, y, &mut st, false) {
                    panic!("{e}");
                }
            }
        }
    }
    println!("{}", st.report("special inputs"));
}

/// At most this many vertices per polytope in [`vertex_cones_project_onto_vertices`], spread
/// over the list.
const VERTICES_PER_CASE: usize = if cfg!(debug_assertions) { 32 } else { 64 };

#[test]
fn vertex_cones_project_onto_vertices() {
    // y = v + R W^-1 sum lambda_i a_i over the rows active at v (lambda > 0) projects onto v
    // exactly: the most degenerate solutions. Every failure is collected, then reported.
    let prepared = prepare();
    let mut st = Stats::default();
    let mut rng = SplitMix64::new(solvers::SEED ^ 7);
    let mut worst: [Worst; VARIANTS] = Default::default();
    let mut failures: Vec<(String, String)> = Vec::new();
    for p in &prepared {
        let n = p.case.n;
        let step = p.vertices.len().div_ceil(VERTICES_PER_CASE).max(1);
        for v in p.vertices.iter().step_by(step) {
            for &r in &[1e-7, 1e-3, 1.0, 1e3] {
                let mut dir = vec![0.0; n];
                for &i in &v.active {
                    #[allow(clippy::cast_precision_loss)]
                    let l = 0.05 + (rng.next_u64() % 1000) as f64 / 1000.0;
                    for (dj, aj) in dir.iter_mut().zip(&p.c64.a[i]) {
                        *dj += l * aj;
                    }
                }
                for (dj, s) in dir.iter_mut().zip(&p.problem.sqrt_w) {
                    *dj /= s * s;
                }
                let y = axpy(&v.x, r * p.extent, &unit_dir(&dir, n));
                for (si, worst) in worst.iter_mut().enumerate() {
                    let Some((variant, k)) = p.constants(si) else {
                        continue;
                    };
                    st.queries += 1;
                    let out = match check_query(p, si, &y, &mut st, false) {
                        Ok(Some(out)) => out,
                        Ok(None) => continue,
                        Err(e) => {
                            failures.push((variant.module.to_string(), e));
                            continue;
                        }
                    };
                    let t = tols(k);
                    let z0 = p.problem.to_z(&round_to(k.scalar, &y));
                    let mag = k.scale + norm_inf(&z0);
                    let allow = ROUNDING_ULPS * t.eps * norm_inf(&out.x);
                    let err = dist_inf(&p.problem.to_z(&out.x), &p.problem.to_z(&v.x));
                    worst.update(err, mag, t.enumeration * mag + allow, || {
                        format!("{} vertex {:?} R = {r:e}", variant.module, v.x)
                    });
                    if err > t.enumeration * mag + allow {
                        failures.push((
                            variant.module.to_string(),
                            format!(
                                "{}: y = {y:?} should project onto the vertex {:?} (rows {:?}), got {:?}: error {err:e} = {:.2e} relative > {:e}\n{}",
                                variant.module,
                                v.x,
                                v.active,
                                out,
                                err / mag,
                                t.enumeration,
                                p.describe()
                            ),
                        ));
                    }
                }
            }
        }
    }
    println!("{}", st.report("vertex normal cones"));
    for (name, w) in VARIANT_NAMES.iter().zip(&worst) {
        println!("distance to the vertex: {name} {}", w.show());
    }
    if !failures.is_empty() {
        let mut per_module: Vec<(String, usize)> = Vec::new();
        for (m, _) in &failures {
            match per_module.iter_mut().find(|(name, _)| name == m) {
                Some(entry) => entry.1 += 1,
                None => per_module.push((m.clone(), 1)),
            }
        }
        let first: Vec<&str> = failures
            .iter()
            .filter(|(m, _)| std::env::var("QPGEN_SHOW").map_or(true, |s| m.contains(&s)))
            .take(3)
            .map(|(_, e)| e.as_str())
            .collect();
        panic!(
            "{} of {} vertex queries failed, per module {per_module:?}; the first ones:\n{}",
            failures.len(),
            st.queries,
            first.join("\n\n")
        );
    }
}

#[test]
fn ridge_regression_projects_onto_the_vertex() {
    // Minimal reproducer (case "regression"): rows y <= 1 and sin(t) x + cos(t) y <= cos(t),
    // t = 1e-6, meet at (0, 1); y = (1e-4, 1001) lies in the normal cone there (1e-4 / 1000 is
    // between 0 and tan t), so the projection is (0, 1).
    let Some(case) = solvers::CASES
        .iter()
        .find(|c| c.family == "regression" && c.n == 2)
    else {
        panic!("no regression case");
    };
    let variant = case
        .f64
        .unwrap_or_else(|| panic!("no f64 solver: {:?}", case.errors));
    let k = (variant.constants)();
    for y in [[1e-4, 1001.0], [1e-5, 101.0], [3e-7, 1.5]] {
        let out = (variant.project)(&y);
        let mag = k.scale + norm_inf(&[y[0] - k.safe_point[0], y[1] - k.safe_point[1]]);
        let err = dist_inf(&out.x, &[0.0, 1.0]);
        assert!(
            out.status == Status::Solved && err <= ENUM_TOL_F64 * mag,
            "{}: y = {y:?} must project onto (0, 1), got {out:?}: error {err:e} = {:.2e} relative > {ENUM_TOL_F64:e}\npolytope file: {}",
            variant.module,
            err / mag,
            case.json
        );
    }
}

#[test]
fn warm_start_matches_cold_start() {
    let prepared = prepare();
    let walks = env_u32("QPGEN_PROPTEST_WALKS", DEFAULT_WALKS);
    let steps = (
        0..prepared.len(),
        prop::collection::vec((0u8..4, recipe_strategy(1)), 8..40),
    );
    let mut runner = runner(walks, 2);
    let counts = RefCell::new((0usize, 0usize));
    let result = runner.run(&steps, |(case, steps)| {
        let p = &prepared[case];
        let mut ys: Vec<Vec<f64>> = Vec::new();
        for (mode, r) in &steps {
            let y = match (mode, ys.last()) {
                // Small moves from the previous point: the warm start is most useful there.
                (1 | 2, Some(prev)) if prev.iter().all(|v| v.is_finite()) => {
                    axpy(prev, 10f64.powf(-9.0 + 9.0 * r.t1) * p.extent, &unit_dir(&r.d1, p.case.n))
                }
                _ => materialise(p, r),
            };
            ys.push(y);
        }
        for si in 0..VARIANTS {
            let Some((variant, k)) = p.constants(si) else { continue };
            let t = tols(k);
            let ys: Vec<Vec<f64>> = ys.iter().map(|y| round_to(k.scalar, y)).collect();
            let warm = (variant.walk)(&ys);
            for (i, (y, w)) in ys.iter().zip(&warm).enumerate() {
                let cold = (variant.project)(y);
                let mut c = counts.borrow_mut();
                c.0 += 1;
                let fail = |msg: String| {
                    TestCaseError::fail(format!(
                        "{}: step {i} of a walk: {msg}\ninputs so far: {:?}\nwarm: {w:?}\ncold: {cold:?}\n{}",
                        variant.module,
                        &ys[..=i],
                        p.describe()
                    ))
                };
                if w.active.len() > p.case.n
                    || w.active.iter().any(|&a| a >= k.b.len())
                    || (1..w.active.len()).any(|j| w.active[..j].contains(&w.active[j]))
                {
                    return Err(fail("invalid active set".into()));
                }
                if w.status != Status::Solved && !w.active.is_empty() {
                    return Err(fail("active set must be empty after a non-Solved call".into()));
                }
                if w.status != cold.status {
                    if XFAIL.iter().any(|(m, _)| *m == variant.module) {
                        continue;
                    }
                    return Err(fail("warm and cold statuses differ".into()));
                }
                if w.status == Status::Solved {
                    c.1 += 1;
                    let z0 = p.problem.to_z(y);
                    let mag = k.scale + norm_inf(&z0).min(k.input_limit);
                    let allow = ROUNDING_ULPS * t.eps * norm_inf(&w.x);
                    let err = dist_inf(&p.problem.to_z(&w.x), &p.problem.to_z(&cold.x));
                    if err > t.enumeration * mag + allow {
                        return Err(fail(format!("warm differs from cold by {err:e}")));
                    }
                    let mut st = Stats::default();
                    check_feasible(p, k, &w.x, &mut st, si).map_err(fail)?;
                } else if !bits_equal(&w.x, &cold.x) {
                    return Err(fail("warm and cold differ".into()));
                }
            }
        }
        Ok(())
    });
    let (total, solved) = *counts.borrow();
    println!("warm start: {walks} walks, {total} steps compared ({solved} Solved)");
    if let Err(e) = result {
        panic!("{e}");
    }
}
