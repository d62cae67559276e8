//! Solver-independent references for the projection
//! `x* = argmin (x - y)' W (x - y) subject to A x <= b`, used by the property tests and
//! reusable by the benchmarks:
//!
//! - [`Problem`]: the file's rows, normalised, in *solver coordinates* `z = sqrt(W) (x - c)`
//!   (weights scaled so that the largest is 1, `c` a chosen centre), where the weighted
//!   projection is the Euclidean projection onto `{z : N z <= o}` with unit rows `N`.
//! - [`kkt_residual`]: checks the KKT conditions of a candidate `x`, independently of any
//!   solver: the rows with small slack are the candidates, and a non-negative least-squares fit
//!   ([`nnls`]) finds the multipliers `lambda >= 0` that best satisfy stationarity
//!   `z - z0 + N_act' lambda = 0`.
//! - [`enumerate_projection`]: the exact projection by enumerating every set of at most `n`
//!   linearly independent rows (for small `n` and `m`).
//! - [`ClarabelProjector`]: the same projection solved by Clarabel at tight tolerances; the
//!   solver is set up once per polytope and only `q` changes per query.
//!
//! The registry types [`Case`], [`Variant`], [`Constants`], [`Outcome`] and [`Status`] are
//! what `tests/build.rs` writes for each generated solver.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

// ---------------------------------------------------------------------------------------------
// Registry of generated solvers
// ---------------------------------------------------------------------------------------------

/// The scalar types a generated solver can use, converted to and from `f64`.
pub trait Real: Copy {
    /// `"f32"` or `"f64"`.
    const NAME: &'static str;
    /// Rounds an `f64` to this type (`f64::MAX` becomes infinity in `f32`).
    fn from_f64(v: f64) -> Self;
    /// The exact `f64` value.
    fn to_f64(self) -> f64;
}

impl Real for f64 {
    const NAME: &'static str = "f64";
    fn from_f64(v: f64) -> Self {
        v
    }
    fn to_f64(self) -> f64 {
        self
    }
}

impl Real for f32 {
    const NAME: &'static str = "f32";
    #[allow(clippy::cast_possible_truncation)]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

/// Rounds every entry of `y` to the scalar type `scalar` (`"f32"` or `"f64"`), as the
/// adapters of a [`Variant`] do.
#[must_use]
pub fn round_to(scalar: &str, y: &[f64]) -> Vec<f64> {
    if scalar == "f32" {
        y.iter().map(|v| f32::from_f64(*v).to_f64()).collect()
    } else {
        y.to_vec()
    }
}

/// The status of a generated solver, without its module: the runtime's `Status`, which every
/// generated module embeds as its own.
pub use qpgen::math::run::Status;

/// What one call of a generated solver returned, in `f64` (exact for `f32` solvers).
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The point.
    pub x: Vec<f64>,
    /// Its status.
    pub status: Status,
    /// Iterations used.
    pub iterations: u32,
    /// `Solver::active_set()` after the call (only filled in by [`Variant::walk`]).
    pub active: Vec<usize>,
}

/// Public constants of a generated module, in `f64`.
#[derive(Clone, Debug, PartialEq)]
pub struct Constants {
    /// `"f32"` or `"f64"`.
    pub scalar: &'static str,
    /// `"active-set"` or `"interior-point"`.
    pub method: &'static str,
    /// The validated rows `A` (unit normals).
    pub a: Vec<Vec<f64>>,
    /// The validated right-hand sides `B`.
    pub b: Vec<f64>,
    /// `SAFE_POINT`.
    pub safe_point: Vec<f64>,
    /// `FEAS_TOL` (solver coordinates).
    pub feas_tol: f64,
    /// `ACCURACY`: the contract's bound on the distance to the exact projection (2-norm,
    /// solver coordinates, relative to `SCALE + |z0|`), if the module states one.
    pub accuracy: Option<f64>,
    /// `SCALE` (solver coordinates).
    pub scale: f64,
    /// `INPUT_LIMIT` (max norm, solver coordinates).
    pub input_limit: f64,
    /// `MAX_ITERATIONS`.
    pub max_iterations: u32,
}

/// One generated solver module, behind `f64` slices.
#[derive(Clone, Copy, Debug)]
pub struct Variant {
    /// Module name, e.g. `p003_f32`.
    pub module: &'static str,
    /// Cold-start projection (`module::project`); inputs are rounded to the module's type.
    pub project: fn(&[f64]) -> Outcome,
    /// One `Solver` reused along the inputs (warm starts); also reports the active sets.
    pub walk: fn(&[Vec<f64>]) -> Vec<Outcome>,
    /// The module's public constants.
    pub constants: fn() -> Constants,
}

/// One generated polytope and its solvers.
#[derive(Clone, Copy, Debug)]
pub struct Case {
    /// Short name, e.g. `p003` (`p003x` for the explicit solvers of `p003`).
    pub name: &'static str,
    /// The solvers' method, as on the command line (`active-set`, `explicit`).
    pub method: &'static str,
    /// Family, e.g. `degenerate`.
    pub family: &'static str,
    /// How it was built.
    pub notes: &'static str,
    /// Dimension.
    pub n: usize,
    /// The file's `A`, before validation.
    pub a: &'static [&'static [f64]],
    /// The file's `b`.
    pub b: &'static [f64],
    /// The file's `weights`.
    pub weights: Option<&'static [f64]>,
    /// The file's `interior_point`.
    pub interior_point: Option<&'static [f64]>,
    /// Rows removed by validation.
    pub removed: usize,
    /// The polytope file as JSON (for reproducers).
    pub json: &'static str,
    /// The `f64` solver.
    pub f64: Option<Variant>,
    /// The `f32` solver, if generated.
    pub f32: Option<Variant>,
    /// The `f64` interior-point solver.
    pub ipm_f64: Option<Variant>,
    /// The `f32` interior-point solver, if generated.
    pub ipm_f32: Option<Variant>,
    /// Errors of validation or generation (expected empty).
    pub errors: &'static [&'static str],
}

// ---------------------------------------------------------------------------------------------
// Small dense linear algebra
// ---------------------------------------------------------------------------------------------

/// Dot product.
#[must_use]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Max norm.
#[must_use]
pub fn norm_inf(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Max norm of `a - b`.
#[must_use]
pub fn dist_inf(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

/// Euclidean norm, scaled so that it neither overflows nor underflows.
#[must_use]
pub fn norm2(a: &[f64]) -> f64 {
    let big = norm_inf(a);
    if big == 0.0 || !big.is_finite() {
        return big;
    }
    big * a.iter().map(|v| (v / big) * (v / big)).sum::<f64>().sqrt()
}

/// Orthonormal basis of a set of vectors by modified Gram-Schmidt with one reorthogonalisation.
///
/// Vectors whose part orthogonal to the ones before is shorter than `dep_tol` (times their
/// own length) are dependent. Returns the basis `q`, the upper-triangular `r` with
/// `v_j = sum_i r[i][j] q_i` over the independent columns, and the positions of those columns.
struct Qr {
    q: Vec<Vec<f64>>,
    r: Vec<Vec<f64>>,
    kept: Vec<usize>,
}

fn qr(vectors: &[&[f64]], dep_tol: f64) -> Qr {
    let mut out = Qr {
        q: Vec::new(),
        r: Vec::new(),
        kept: Vec::new(),
    };
    for (j, v) in vectors.iter().enumerate() {
        let len = norm2(v);
        let mut d = v.to_vec();
        let mut coef = vec![0.0; vectors.len()];
        for _ in 0..2 {
            for (i, q) in out.q.iter().enumerate() {
                let c = dot(&d, q);
                coef[i] += c;
                for (dk, qk) in d.iter_mut().zip(q) {
                    *dk -= c * qk;
                }
            }
        }
        let rest = norm2(&d);
        if len == 0.0 || rest <= dep_tol * len {
            continue;
        }
        coef[out.q.len()] = rest;
        out.q.push(d.iter().map(|x| x / rest).collect());
        out.r.push(coef);
        out.kept.push(j);
    }
    out
}

impl Qr {
    /// Least-squares coefficients of `t` on the kept vectors.
    fn solve(&self, t: &[f64]) -> Vec<f64> {
        let k = self.q.len();
        let mut s: Vec<f64> = self.q.iter().map(|q| dot(q, t)).collect();
        for i in (0..k).rev() {
            let mut acc = s[i];
            for (rj, sj) in self.r.iter().zip(&s).skip(i + 1) {
                acc -= rj[i] * sj;
            }
            s[i] = acc / self.r[i][i];
        }
        s
    }
}

/// Non-negative least squares `min |sum_j lambda_j cols[j] - t|_2` over `lambda >= 0`
/// (Lawson and Hanson's active-set method; columns that depend on the passive ones are left
/// at zero). Returns `lambda` and the max-norm residual `|sum_j lambda_j cols[j] - t|_inf`.
///
/// Every `lambda` it returns is non-negative, so its residual is an upper bound of the
/// optimal one even if the iteration limit stops it early.
#[must_use]
pub fn nnls(cols: &[Vec<f64>], t: &[f64]) -> (Vec<f64>, f64) {
    let k = cols.len();
    let mut lambda = vec![0.0; k];
    let big = norm_inf(t);
    if big == 0.0 || !big.is_finite() {
        return (lambda, big);
    }
    // Work with |t|_inf = 1 so that huge inputs do not overflow.
    let t: Vec<f64> = t.iter().map(|v| v / big).collect();
    let residual = |lambda: &[f64]| -> Vec<f64> {
        let mut r = t.clone();
        for (l, c) in lambda.iter().zip(cols) {
            for (ri, ci) in r.iter_mut().zip(c) {
                *ri -= l * ci;
            }
        }
        r
    };
    let tol = 1e-14;
    // Passive columns in the order they were added (the QR keeps the earlier ones).
    let mut passive: Vec<usize> = Vec::new();
    let mut banned = vec![false; k];
    for _ in 0..3 * k + 10 {
        let r = residual(&lambda);
        let mut best = None;
        let mut best_w = tol;
        for j in 0..k {
            if !passive.contains(&j) && !banned[j] {
                let w = dot(&cols[j], &r);
                if w > best_w {
                    best_w = w;
                    best = Some(j);
                }
            }
        }
        let Some(j) = best else { break };
        passive.push(j);
        let mut improved = false;
        for _ in 0..=k + 1 {
            let vecs: Vec<&[f64]> = passive.iter().map(|&i| cols[i].as_slice()).collect();
            let f = qr(&vecs, 1e-12);
            let mut s = vec![0.0; k];
            for (pos, v) in f.kept.iter().zip(f.solve(&t)) {
                s[passive[*pos]] = v;
            }
            if passive.iter().all(|&i| s[i] > 0.0) {
                for &i in &passive {
                    lambda[i] = s[i];
                }
                improved = true;
                break;
            }
            // Step from lambda towards s until the first passive multiplier reaches zero.
            let mut alpha: f64 = 1.0;
            for &i in &passive {
                if s[i] <= 0.0 {
                    let d = lambda[i] - s[i];
                    alpha = if d > 0.0 {
                        alpha.min(lambda[i] / d)
                    } else {
                        0.0
                    };
                }
            }
            for &i in &passive {
                lambda[i] += alpha * (s[i] - lambda[i]);
            }
            passive.retain(|&i| {
                if lambda[i] <= 0.0 {
                    lambda[i] = 0.0;
                    false
                } else {
                    true
                }
            });
            if passive.is_empty() {
                break;
            }
        }
        if improved {
            banned.iter_mut().for_each(|b| *b = false);
        }
        if !passive.contains(&j) {
            // Rounding made the new column useless: do not pick it again until something changes.
            banned[j] = true;
        }
    }
    let res = norm_inf(&residual(&lambda)) * big;
    for l in &mut lambda {
        *l *= big;
    }
    (lambda, res)
}

// ---------------------------------------------------------------------------------------------
// The problem in solver coordinates
// ---------------------------------------------------------------------------------------------

/// The file's rows, normalised, in coordinates `z = sqrt(W) (x - c)`.
///
/// Zero rows are dropped (with `b >= 0` every point satisfies them); every other row is kept,
/// duplicates and redundant rows included: nothing here depends on qpgen's validation.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// Dimension.
    pub n: usize,
    /// The centre `c` of the coordinates.
    pub center: Vec<f64>,
    /// `sqrt(w / max w)` (all ones without weights).
    pub sqrt_w: Vec<f64>,
    /// File index of each kept row.
    pub source: Vec<usize>,
    /// Unit normals in `x` coordinates.
    pub normals_x: Vec<Vec<f64>>,
    /// Right-hand sides for [`Problem::normals_x`].
    pub offsets_x: Vec<f64>,
    /// Unit normals in `z` coordinates.
    pub normals: Vec<Vec<f64>>,
    /// Right-hand sides in `z` coordinates: `{z : normals z <= offsets}`.
    pub offsets: Vec<f64>,
    /// A row's violation in `x` (unit normal) is `gain` times its violation in `z`.
    pub gain: Vec<f64>,
}

/// The smallest sine of the angle between two of the given unit normals, ignoring pairs that
/// are parallel to 1e-12 (duplicates); 1 for fewer than two rows.
///
/// This is the conditioning of a set of active rows where two of them are nearly parallel: a
/// point that violates one row by `v` while on the other can be `v / sine` away from their
/// intersection, so a solver whose stopping test is a violation tolerance (a backward error)
/// has a forward error of up to that tolerance over this sine.
#[must_use]
pub fn smallest_sine(normals: &[&[f64]]) -> f64 {
    let mut worst: f64 = 1.0;
    for (i, a) in normals.iter().enumerate() {
        for b in &normals[i + 1..] {
            let c = dot(a, b) / (norm2(a) * norm2(b));
            let sine = (1.0 - c * c).max(0.0).sqrt();
            if sine > 1e-12 {
                worst = worst.min(sine);
            }
        }
    }
    worst
}

/// Scales a row by its largest entry, then to unit length; returns `(unit normal, offset)`.
fn normalise(a: &[f64], b: f64) -> (Vec<f64>, f64) {
    let big = norm_inf(a);
    let s: Vec<f64> = a.iter().map(|v| v / big).collect();
    let len = norm2(&s);
    (s.iter().map(|v| v / len).collect(), b / big / len)
}

impl Problem {
    /// Builds the problem from a file's rows `a x <= b`, its weights and a centre `c`.
    #[must_use]
    pub fn new<R: AsRef<[f64]>>(
        a: &[R],
        b: &[f64],
        weights: Option<&[f64]>,
        center: &[f64],
    ) -> Self {
        let n = center.len();
        let sqrt_w: Vec<f64> = match weights {
            Some(w) => {
                let max = w.iter().fold(0.0_f64, |m, v| m.max(*v));
                w.iter().map(|v| (v / max).sqrt()).collect()
            }
            None => vec![1.0; n],
        };
        let mut p = Problem {
            n,
            center: center.to_vec(),
            sqrt_w,
            source: Vec::new(),
            normals_x: Vec::new(),
            offsets_x: Vec::new(),
            normals: Vec::new(),
            offsets: Vec::new(),
            gain: Vec::new(),
        };
        for (i, (row, &bi)) in a.iter().zip(b).enumerate() {
            let row = row.as_ref();
            if row.iter().all(|v| *v == 0.0) {
                continue;
            }
            let (nx, ox) = normalise(row, bi);
            // x = c + z / sqrt(w):  (nx / sqrt(w)) z <= ox - nx c.
            let zrow: Vec<f64> = nx.iter().zip(&p.sqrt_w).map(|(v, s)| v / s).collect();
            let gain = norm2(&zrow);
            p.normals.push(zrow.iter().map(|v| v / gain).collect());
            p.offsets.push((ox - dot(&nx, center)) / gain);
            p.gain.push(gain);
            p.normals_x.push(nx);
            p.offsets_x.push(ox);
            p.source.push(i);
        }
        p
    }

    /// Number of (non-zero) rows.
    #[must_use]
    pub fn rows(&self) -> usize {
        self.normals.len()
    }

    /// `z = sqrt(W) (x - c)`.
    #[must_use]
    pub fn to_z(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(&self.center)
            .zip(&self.sqrt_w)
            .map(|((x, c), s)| (x - c) * s)
            .collect()
    }

    /// `x = c + z / sqrt(W)`.
    #[must_use]
    pub fn to_x(&self, z: &[f64]) -> Vec<f64> {
        z.iter()
            .zip(&self.center)
            .zip(&self.sqrt_w)
            .map(|((z, c), s)| c + z / s)
            .collect()
    }

    /// Violation `normals[i] . z - offsets[i]` of row `i`.
    #[must_use]
    pub fn violation(&self, i: usize, z: &[f64]) -> f64 {
        dot(&self.normals[i], z) - self.offsets[i]
    }

    /// Largest row violation at `z` (negative inside).
    #[must_use]
    pub fn max_violation(&self, z: &[f64]) -> f64 {
        (0..self.rows())
            .map(|i| self.violation(i, z))
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

// ---------------------------------------------------------------------------------------------
// KKT conditions
// ---------------------------------------------------------------------------------------------

/// The KKT conditions of a candidate projection, measured in `z` coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Kkt {
    /// Largest row violation `normals z - offsets` (primal feasibility).
    pub violation: f64,
    /// The candidate active rows: slack at most `act_tol`.
    pub active: Vec<usize>,
    /// Their multipliers (all `>= 0`).
    pub lambda: Vec<f64>,
    /// `|z - z0 + sum lambda_i normals_i|_inf` (stationarity).
    pub stationarity: f64,
    /// `max lambda_i * slack_i` over the candidates (complementarity).
    pub complementarity: f64,
}

/// Checks the KKT conditions of `z` as the projection of `z0` (both in `z` coordinates) onto
/// `problem`: the rows with slack at most `act_tol` are the candidate active set, and the
/// multipliers are the non-negative least-squares fit of `z0 - z` by their normals.
///
/// At the exact projection the stationarity residual is zero; a small residual together with
/// a small violation certifies a near-optimal point without trusting any solver, up to the
/// conditioning of the active rows: where they meet at an angle `t`, a point `d` away from
/// the projection along their common face can have slack `~ d t` and a small residual.
#[must_use]
pub fn kkt_residual(problem: &Problem, z0: &[f64], z: &[f64], act_tol: f64) -> Kkt {
    let slack: Vec<f64> = (0..problem.rows())
        .map(|i| -problem.violation(i, z))
        .collect();
    let violation = slack.iter().fold(f64::NEG_INFINITY, |m, s| m.max(-s));
    let active: Vec<usize> = (0..problem.rows())
        .filter(|&i| slack[i] <= act_tol)
        .collect();
    let cols: Vec<Vec<f64>> = active.iter().map(|&i| problem.normals[i].clone()).collect();
    let t: Vec<f64> = z0.iter().zip(z).map(|(a, b)| a - b).collect();
    let (lambda, stationarity) = nnls(&cols, &t);
    let complementarity = active
        .iter()
        .zip(&lambda)
        .fold(0.0_f64, |m, (&i, l)| m.max(l * slack[i].abs()));
    Kkt {
        violation,
        active,
        lambda,
        stationarity,
        complementarity,
    }
}

// ---------------------------------------------------------------------------------------------
// Exact enumeration of active sets
// ---------------------------------------------------------------------------------------------

/// Result of [`enumerate_projection`].
#[derive(Clone, Debug, PartialEq)]
pub struct Enumerated {
    /// The projection, `z` coordinates.
    pub z: Vec<f64>,
    /// Its active rows (empty when `z0` is inside).
    pub active: Vec<usize>,
    /// Their multipliers.
    pub lambda: Vec<f64>,
    /// Row subsets solved.
    pub subsets: usize,
}

/// Tolerances of [`enumerate_projection`], all absolute (in `z` units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnumTolerances {
    /// A candidate may violate a row by this much.
    pub feas: f64,
    /// A candidate's multipliers must be at least `-dual`.
    pub dual: f64,
}

/// The exact projection of `z0` onto `problem` by enumeration: for every set `S` of at most
/// `n` rows whose normals are linearly independent, the projection onto the affine set
/// `{z : N_S z = o_S}` is `z = z0 - N_S' lambda` with `N_S N_S' lambda = N_S z0 - o_S`; among
/// the candidates that are feasible (violation at most `tol.feas`) and dual feasible
/// (`lambda >= -tol.dual`), the one nearest to `z0` is the projection.
///
/// The candidates are computed in double-double arithmetic (about 32 digits) from the `f64`
/// data, so that the feasibility test can be much tighter than the `f64` rounding of an
/// ill-conditioned active set (rows at angles down to 1e-6): a loose test would accept a
/// wrong candidate that violates a nearly parallel row by a rounding-sized amount, yet lies
/// `violation / angle` away from the projection.
///
/// Rows whose unit normals agree to 1e-12 are merged first (keeping the smallest offset),
/// which does not change the polytope. Cost: `sum_{k <= n} C(m, k)` small solves; meant for
/// `n <= 3`. Returns `None` when no candidate qualifies (a tolerance too tight).
#[must_use]
pub fn enumerate_projection(
    problem: &Problem,
    z0: &[f64],
    tol: EnumTolerances,
) -> Option<Enumerated> {
    let n = problem.n;
    if problem.max_violation(z0) <= 0.0 {
        return Some(Enumerated {
            z: z0.to_vec(),
            active: Vec::new(),
            lambda: Vec::new(),
            subsets: 0,
        });
    }
    // Merge duplicate rows.
    let mut rows: Vec<usize> = Vec::new();
    for i in 0..problem.rows() {
        match rows
            .iter()
            .position(|&j| dist_inf(&problem.normals[i], &problem.normals[j]) <= 1e-12)
        {
            Some(p) => {
                if problem.offsets[i] < problem.offsets[rows[p]] {
                    rows[p] = i;
                }
            }
            None => rows.push(i),
        }
    }
    let m = rows.len();
    let z0d: Vec<Dd> = z0.iter().map(|v| Dd::from(*v)).collect();
    let mut best: Option<(Dd, Enumerated)> = None;
    let mut subsets = 0;
    let mut idx: Vec<usize> = Vec::with_capacity(n);
    for k in 1..=n.min(m) {
        // All k-subsets in lexicographic order.
        idx.clear();
        idx.extend(0..k);
        loop {
            subsets += 1;
            let set: Vec<usize> = idx.iter().map(|&p| rows[p]).collect();
            if let Some((z, lambda)) = face_projection(problem, &set, &z0d) {
                let mut d = Dd::from(0.0);
                for (a, b) in z.iter().zip(&z0d) {
                    let e = *a - *b;
                    d = d + e * e;
                }
                let better = best.as_ref().is_none_or(|(bd, _)| d.lt(bd));
                if better
                    && lambda.iter().all(|l| l.hi >= -tol.dual)
                    && rows.iter().all(|&i| {
                        let mut v = Dd::from(-problem.offsets[i]);
                        for (a, zk) in problem.normals[i].iter().zip(&z) {
                            v = v + Dd::from(*a) * *zk;
                        }
                        v.hi <= tol.feas
                    })
                {
                    best = Some((
                        d,
                        Enumerated {
                            z: z.iter().map(|v| v.hi + v.lo).collect(),
                            active: set,
                            lambda: lambda.iter().map(|v| v.hi + v.lo).collect(),
                            subsets: 0,
                        },
                    ));
                }
            }
            // Next subset.
            let mut i = k;
            while i > 0 && idx[i - 1] == m - k + i - 1 {
                i -= 1;
            }
            if i == 0 {
                break;
            }
            idx[i - 1] += 1;
            for j in i..k {
                idx[j] = idx[j - 1] + 1;
            }
        }
    }
    best.map(|(_, mut e)| {
        e.subsets = subsets;
        e
    })
}

/// Projection of `z0` onto `{z : N_S z = o_S}` in double-double, or `None` when the Gram
/// matrix `N_S N_S'` is singular to about 1e-24 (relative pivot).
fn face_projection(problem: &Problem, set: &[usize], z0: &[Dd]) -> Option<(Vec<Dd>, Vec<Dd>)> {
    let rows: Vec<Vec<Dd>> = set
        .iter()
        .map(|&i| problem.normals[i].iter().map(|v| Dd::from(*v)).collect())
        .collect();
    let dotd = |a: &[Dd], b: &[Dd]| {
        a.iter()
            .zip(b)
            .fold(Dd::from(0.0), |acc, (x, y)| acc + *x * *y)
    };
    let g: Vec<Vec<Dd>> = rows
        .iter()
        .map(|a| rows.iter().map(|b| dotd(a, b)).collect())
        .collect();
    let rhs: Vec<Dd> = set
        .iter()
        .zip(&rows)
        .map(|(&i, a)| dotd(a, z0) - Dd::from(problem.offsets[i]))
        .collect();
    let lambda = gauss_dd(g, rhs, 1e-24)?;
    let mut z = z0.to_vec();
    for (l, a) in lambda.iter().zip(&rows) {
        for (zk, ak) in z.iter_mut().zip(a) {
            *zk = *zk - *l * *ak;
        }
    }
    Some((z, lambda))
}

/// Solves the square system `a x = b` in double-double arithmetic (Gaussian elimination with
/// partial pivoting) and rounds the solution to `f64`; `None` when a pivot is below `1e-20`
/// times the largest entry. Accurate to `f64` rounding for condition numbers up to ~1e15,
/// e.g. the vertex of rows meeting at an angle of 1e-6.
#[must_use]
pub fn solve_dd(a: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    let big = a.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
    let g: Vec<Vec<Dd>> = a
        .iter()
        .map(|r| r.iter().map(|v| Dd::from(*v)).collect())
        .collect();
    let rhs: Vec<Dd> = b.iter().map(|v| Dd::from(*v)).collect();
    let x = gauss_dd(g, rhs, 1e-20 * big)?;
    Some(x.iter().map(|v| v.hi + v.lo).collect())
}

/// Gaussian elimination with partial pivoting in double-double; `None` when a pivot is at
/// most `min_pivot` in magnitude (or NaN).
fn gauss_dd(mut g: Vec<Vec<Dd>>, mut rhs: Vec<Dd>, min_pivot: f64) -> Option<Vec<Dd>> {
    let k = rhs.len();
    for col in 0..k {
        let piv = (col..k).max_by(|&i, &j| g[i][col].hi.abs().total_cmp(&g[j][col].hi.abs()))?;
        let p = g[piv][col].hi.abs();
        if p.is_nan() || p <= min_pivot {
            return None;
        }
        g.swap(col, piv);
        rhs.swap(col, piv);
        let rc = rhs[col];
        let (top, rest) = g.split_at_mut(col + 1);
        let pivot_row = &top[col];
        for (row, r) in rest.iter_mut().zip(rhs.iter_mut().skip(col + 1)) {
            let f = row[col] / pivot_row[col];
            for (x, p) in row.iter_mut().zip(pivot_row).skip(col) {
                *x = *x - f * *p;
            }
            *r = *r - f * rc;
        }
    }
    let mut x = vec![Dd::from(0.0); k];
    for i in (0..k).rev() {
        let mut acc = rhs[i];
        for (gij, xj) in g[i].iter().zip(&x).skip(i + 1) {
            acc = acc - *gij * *xj;
        }
        x[i] = acc / g[i][i];
    }
    Some(x)
}

/// `a . x - b` in double-double, rounded to `f64` (a row's violation without cancellation error).
#[must_use]
pub fn violation_dd(a: &[f64], x: &[f64], b: f64) -> f64 {
    let v = a.iter().zip(x).fold(Dd::from(-b), |acc, (p, q)| {
        acc + Dd::from(*p) * Dd::from(*q)
    });
    v.hi + v.lo
}

/// A double-double number `hi + lo` with `|lo| <= ulp(hi) / 2`: about 32 significant digits.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Dd {
    hi: f64,
    lo: f64,
}

impl From<f64> for Dd {
    fn from(v: f64) -> Self {
        Dd { hi: v, lo: 0.0 }
    }
}

fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

fn quick_two_sum(a: f64, b: f64) -> Dd {
    let s = a + b;
    Dd {
        hi: s,
        lo: b - (s - a),
    }
}

impl Dd {
    fn lt(&self, other: &Dd) -> bool {
        (*self - *other).hi < 0.0
    }
}

impl std::ops::Add for Dd {
    type Output = Dd;
    fn add(self, o: Dd) -> Dd {
        let (s, e) = two_sum(self.hi, o.hi);
        let (t, f) = two_sum(self.lo, o.lo);
        let r = quick_two_sum(s, e + t);
        quick_two_sum(r.hi, r.lo + f)
    }
}

impl std::ops::Neg for Dd {
    type Output = Dd;
    fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
}

impl std::ops::Sub for Dd {
    type Output = Dd;
    fn sub(self, o: Dd) -> Dd {
        self + (-o)
    }
}

impl std::ops::Mul for Dd {
    type Output = Dd;
    fn mul(self, o: Dd) -> Dd {
        let p = self.hi * o.hi;
        let e = self.hi.mul_add(o.hi, -p);
        quick_two_sum(p, e + (self.hi * o.lo + self.lo * o.hi))
    }
}

impl std::ops::Div for Dd {
    type Output = Dd;
    fn div(self, o: Dd) -> Dd {
        let q1 = self.hi / o.hi;
        let r = self - o * Dd::from(q1);
        let q2 = r.hi / o.hi;
        let r = r - o * Dd::from(q2);
        let q3 = r.hi / o.hi;
        quick_two_sum(q1, q2) + Dd::from(q3)
    }
}

// ---------------------------------------------------------------------------------------------
// Clarabel
// ---------------------------------------------------------------------------------------------

/// Clarabel's gap and feasibility tolerances for [`ClarabelProjector::new`]. At its defaults
/// (1e-8) Clarabel is only accurate to about 1e-5 on these problems. Its error is largest for
/// inputs just outside the polytope (tiny multipliers, so a small complementarity gap still
/// allows a slack of about `sqrt(tol)`): measured against exact enumeration, the worst
/// relative errors were 2e-6 at 1e-10, 5e-7 at 1e-12 and 2e-7 at 1e-13; at 1e-14 Clarabel
/// stops with `AlmostSolved` on about 8% of the queries.
pub const CLARABEL_TOL: f64 = 1e-13;

/// What [`ClarabelProjector::project`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct ClarabelSolution {
    /// The point in `x` coordinates (meaningful when `status` is `Solved`).
    pub x: Vec<f64>,
    /// Clarabel's status.
    pub status: SolverStatus,
    /// Interior-point iterations.
    pub iterations: u32,
}

impl ClarabelSolution {
    /// Whether Clarabel converged at full accuracy.
    #[must_use]
    pub fn is_solved(&self) -> bool {
        self.status == SolverStatus::Solved
    }
}

/// The projection QP solved by Clarabel, set up once per polytope.
///
/// Coordinates are translated so that the centre `c` is the origin (`u = x - c`), which keeps
/// Clarabel's residuals small and improves its accuracy. Rows are normalised, zero rows
/// dropped. The QP is `min 1/2 u' W u - (W (y - c))' u  s.t.  A u + s = b - A c, s >= 0` with
/// `W` scaled so that its largest entry is 1 (the same minimiser). Presolve is off so that
/// only `q` needs to change per query (`update_q`).
pub struct ClarabelProjector {
    solver: DefaultSolver<f64>,
    center: Vec<f64>,
    w: Vec<f64>,
}

impl std::fmt::Debug for ClarabelProjector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClarabelProjector")
            .field("center", &self.center)
            .field("w", &self.w)
            .finish_non_exhaustive()
    }
}

impl ClarabelProjector {
    /// Sets up the QP for rows `a x <= b` (as in the file), weights and centre `c`, with gap
    /// and feasibility tolerances `tol` (e.g. [`CLARABEL_TOL`]).
    ///
    /// # Errors
    /// Clarabel's setup error, as text.
    pub fn new<R: AsRef<[f64]>>(
        a: &[R],
        b: &[f64],
        weights: Option<&[f64]>,
        center: &[f64],
        tol: f64,
    ) -> Result<Self, String> {
        let n = center.len();
        let mut rows = Vec::new();
        let mut rhs = Vec::new();
        for (row, &bi) in a.iter().zip(b) {
            let row = row.as_ref();
            if row.iter().all(|v| *v == 0.0) {
                continue;
            }
            let (nx, ox) = normalise(row, bi);
            rhs.push(ox - dot(&nx, center));
            rows.push(nx);
        }
        let m = rows.len();
        let mut colptr = vec![0];
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        for col in 0..n {
            for (i, r) in rows.iter().enumerate() {
                if r[col] != 0.0 {
                    rowval.push(i);
                    nzval.push(r[col]);
                }
            }
            colptr.push(rowval.len());
        }
        let a_mat = CscMatrix::new(m, n, colptr, rowval, nzval);
        let w: Vec<f64> = match weights {
            Some(w) => {
                let max = w.iter().fold(0.0_f64, |acc, v| acc.max(*v));
                w.iter().map(|v| v / max).collect()
            }
            None => vec![1.0; n],
        };
        let p_mat = CscMatrix::new(n, n, (0..=n).collect(), (0..n).collect(), w.clone());
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .equilibrate_enable(true)
            .tol_gap_abs(tol)
            .tol_gap_rel(tol)
            .tol_feas(tol)
            .tol_ktratio(tol.max(1e-12))
            .max_iter(400)
            .build()
            .map_err(|e| e.to_string())?;
        let cones = [SupportedConeT::NonnegativeConeT(m)];
        let q = vec![0.0; n];
        let solver = DefaultSolver::new(&p_mat, &q, &a_mat, &rhs, &cones, settings)
            .map_err(|e| e.to_string())?;
        Ok(ClarabelProjector {
            solver,
            center: center.to_vec(),
            w,
        })
    }

    /// Projects `y` (finite, `x` coordinates).
    ///
    /// # Errors
    /// Clarabel's data-update error, as text.
    pub fn project(&mut self, y: &[f64]) -> Result<ClarabelSolution, String> {
        let q: Vec<f64> = y
            .iter()
            .zip(&self.center)
            .zip(&self.w)
            .map(|((y, c), w)| -w * (y - c))
            .collect();
        self.solver.update_q(&q).map_err(|e| e.to_string())?;
        self.solver.solve();
        let sol = &self.solver.solution;
        Ok(ClarabelSolution {
            x: sol.x.iter().zip(&self.center).map(|(u, c)| u + c).collect(),
            status: sol.status,
            iterations: sol.iterations,
        })
    }
}

/// The least-violation LP of rows given at run time, solved by Clarabel: the least `t >= 0`
/// such that some `x` satisfies every fixed row `a x <= b` and every runtime row
/// `a x <= b + t s` (`s` > 0 that row's scale, so that `t` is a distance in the solver's
/// coordinates). Rows are `(a, b)` and `(a, b, s)`; `None` when Clarabel does not solve it to
/// full accuracy.
#[must_use]
pub fn least_violation_lp(
    n: usize,
    fixed: &[(Vec<f64>, f64)],
    runtime: &[(Vec<f64>, f64, f64)],
) -> Option<f64> {
    // Variables (x, t); rows: fixed, runtime (with -s t), then -t <= 0.
    let mut rows: Vec<(Vec<f64>, f64)> = fixed
        .iter()
        .map(|(a, b)| {
            let mut r = a.clone();
            r.push(0.0);
            (r, *b)
        })
        .collect();
    for (a, b, s) in runtime {
        let mut r = a.clone();
        r.push(-s);
        rows.push((r, *b));
    }
    let mut last = vec![0.0; n + 1];
    last[n] = -1.0;
    rows.push((last, 0.0));
    let m = rows.len();
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for col in 0..=n {
        for (i, (r, _)) in rows.iter().enumerate() {
            if r[col] != 0.0 {
                rowval.push(i);
                nzval.push(r[col]);
            }
        }
        colptr.push(rowval.len());
    }
    let a_mat = CscMatrix::new(m, n + 1, colptr, rowval, nzval);
    let p_mat = CscMatrix::new(n + 1, n + 1, vec![0; n + 2], Vec::new(), Vec::new());
    let rhs: Vec<f64> = rows.iter().map(|(_, b)| *b).collect();
    let mut q = vec![0.0; n + 1];
    q[n] = 1.0;
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .max_iter(400)
        .build()
        .ok()?;
    let cones = [SupportedConeT::NonnegativeConeT(m)];
    let mut solver = DefaultSolver::new(&p_mat, &q, &a_mat, &rhs, &cones, settings).ok()?;
    solver.solve();
    (solver.solution.status == SolverStatus::Solved).then(|| solver.solution.x[n].max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Problem {
        let a: [&[f64]; 4] = [&[1.0, 0.0], &[-1.0, 0.0], &[0.0, 2.0], &[0.0, -1.0]];
        Problem::new(&a, &[1.0, 1.0, 2.0, 1.0], None, &[0.0, 0.0])
    }

    const TOL: EnumTolerances = EnumTolerances {
        feas: 1e-12,
        dual: 1e-12,
    };

    #[test]
    fn enumeration_projects_onto_the_square() {
        let p = square();
        let e = enumerate_projection(&p, &[3.0, 0.5], TOL).unwrap();
        assert!(dist_inf(&e.z, &[1.0, 0.5]) < 1e-15, "{e:?}");
        assert_eq!(e.active, vec![0]);
        let e = enumerate_projection(&p, &[3.0, -4.0], TOL).unwrap();
        assert!(dist_inf(&e.z, &[1.0, -1.0]) < 1e-15, "{e:?}");
        let e = enumerate_projection(&p, &[0.2, 0.3], TOL).unwrap();
        assert!(e.active.is_empty());
    }

    #[test]
    fn kkt_accepts_the_projection_and_rejects_others() {
        let p = square();
        let k = kkt_residual(&p, &[3.0, -4.0], &[1.0, -1.0], 1e-12);
        assert!(k.stationarity < 1e-14 && k.violation <= 0.0, "{k:?}");
        assert!(k.lambda.iter().all(|l| *l >= 0.0));
        let k = kkt_residual(&p, &[3.0, -4.0], &[1.0, -0.9], 1e-12);
        assert!(k.stationarity > 0.05, "{k:?}");
    }

    #[test]
    fn nnls_handles_dependent_columns() {
        let cols = vec![
            vec![1.0, 0.0],
            vec![1.0, 0.0],
            vec![0.0, 1.0],
            vec![-1.0, 0.0],
        ];
        let (l, r) = nnls(&cols, &[2.0, -1.0]);
        assert!(l.iter().all(|v| *v >= 0.0));
        assert!(
            (l[0] + l[1] - l[3] - 2.0).abs() < 1e-14 && r >= 1.0 - 1e-14,
            "{l:?} {r}"
        );
        let (_, r) = nnls(&cols, &[2.0, 1.0]);
        assert!(r < 1e-14);
    }

    #[test]
    fn weighted_problem_and_clarabel_agree() {
        let a: [&[f64]; 3] = [&[1.0, 1.0], &[-1.0, 0.0], &[0.0, -1.0]];
        let b = [1.0, 0.0, 0.0];
        let w = [4.0, 1.0];
        let c = [0.25, 0.25];
        let p = Problem::new(&a, &b, Some(&w), &c);
        let y = [1.0, 1.0];
        let e = enumerate_projection(&p, &p.to_z(&y), TOL).unwrap();
        // min 4 (x1 - 1)^2 + (x2 - 1)^2 on x1 + x2 = 1: 4 (x1 - 1) = x2 - 1, so x1 = 0.8, x2 = 0.2.
        let x = p.to_x(&e.z);
        assert!(dist_inf(&x, &[0.8, 0.2]) < 1e-14, "{x:?}");
        let mut cl = ClarabelProjector::new(&a, &b, Some(&w), &c, CLARABEL_TOL).unwrap();
        let s = cl.project(&y).unwrap();
        assert!(s.is_solved(), "{s:?}");
        assert!(dist_inf(&s.x, &[0.8, 0.2]) < 1e-8, "{s:?}");
    }
}
