//! The interior-point method's Newton steps, in the generator, for the worst-case search and
//! `qpgen check`.
//!
//! The row scan, the crossover (the dual active-set iterations) and the feasibility guarantee
//! run through [`super::run`], the runtime's own code. The Newton steps and the polish here
//! still mirror `codegen/interior_point.rs` operation by operation, in the same scalar type
//! (through [`Float`]) and order: on the same input they return the same status, iteration
//! count and output bits as the generated `project` (cold start), which the tests crate
//! checks. They move into `qpgen-runtime` next, as the active-set method did.

// The mirror keeps the generated code's names (`z`, `s`, `l`, `d`, ...) and its loops over
// indices, so that the two read side by side.
#![allow(clippy::many_single_char_names, clippy::needless_range_loop)]

use std::sync::Arc;

use super::run::Engine;
pub use super::run::{Float, Run, Status};
use super::solver_data::SolverData;
use crate::options::{Method, Scalar};

/// Constants of the interior-point method that are not in [`SolverData`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IpmParams {
    /// Stop when the primal residual `N z + s - o` is below this (normalised coordinates,
    /// max norm), ...
    pub tol_primal: f64,
    /// ... the dual residual `z - q + N^T lambda` below this (loose: near degenerate solutions
    /// rounding grows it in `lambda` while `z` keeps converging), ...
    pub tol_dual: f64,
    /// ... and the duality gap `s . lambda` is below this.
    pub tol_gap: f64,
    /// Fraction of the step to the boundary of `s, lambda >= 0` taken.
    pub eta: f64,
    /// Smallest initial slack and multiplier.
    pub floor: f64,
    /// Smallest pivot of the `LDL^T` factorisation accepted (the matrix is `>= I` exactly).
    pub pivot_min: f64,
    /// `1 / eta`: a step to the boundary longer than this is cut to a full step.
    pub step_limit: f64,
    /// Dual tolerance of the polish: multipliers at least `-polish_dual`, stationarity
    /// residual at most `polish_dual` (a polished point is the exact projection of a point
    /// that close to the input, in scaled coordinates).
    pub polish_dual: f64,
    /// Primal tolerance of the polish: every row holds and the kept rows are tight to this
    /// (scaled coordinates; the active-set solver's noise level).
    pub polish_primal: f64,
    /// When no row has `lambda > s`, the polish guesses the rows whose `lambda / s` is at
    /// least this times the largest.
    pub guess_ratio: f64,
}

impl IpmParams {
    /// The parameters for `scalar`, rounded to it.
    #[must_use]
    pub fn for_scalar(scalar: Scalar) -> Self {
        let (tol_primal, tol_dual, tol_gap, eta, floor, polish_dual, polish_primal) = match scalar {
            Scalar::F64 => (1e-13, 1e-4, 1e-18, 0.99, 1e-8, 1e-10, 1.5e-14),
            Scalar::F32 => (1e-5, 1e-2, 1e-8, 0.99, 1e-4, 1e-5, 8e-6),
        };
        let r = |v: f64| super::solver_data::round(scalar, v);
        IpmParams {
            tol_primal: r(tol_primal),
            tol_dual: r(tol_dual),
            tol_gap: r(tol_gap),
            eta: r(eta),
            floor: r(floor),
            pivot_min: r(1.0),
            step_limit: r(1.0 / eta),
            polish_dual: r(polish_dual),
            polish_primal: r(polish_primal),
            guess_ratio: r(0.1),
        }
    }
}

/// `1 / m`, the factor of the mean complementarity (rounded to the scalar when emitted).
#[must_use]
#[allow(clippy::cast_precision_loss)]
pub fn inv_rows(m: usize) -> f64 {
    1.0 / m as f64
}

/// `normals[i][j] * normals[i][k]` of each row `i`, for the pairs `j <= k` in the order (0, 0),
/// (0, 1), ..., (1, 1), ... (the generated `PRODUCTS`, rounded to the scalar when emitted).
#[must_use]
pub fn products(data: &SolverData) -> Vec<Vec<f64>> {
    data.normals
        .iter()
        .map(|row| {
            let mut out = Vec::with_capacity(data.n * (data.n + 1) / 2);
            for j in 0..data.n {
                for k in j..data.n {
                    out.push(row[j] * row[k]);
                }
            }
            out
        })
        .collect()
}

/// The interior-point polish is tried only when at most this many rows have `lambda > s`
/// (the generated `POLISH_MAX_ROWS`): `3 n`.
#[must_use]
pub fn polish_max_rows(n: usize) -> usize {
    3 * n
}

/// The factors of `I + N^T N` (row-major `n x n`, `L` below the diagonal, `D` on it), computed
/// in the solver's scalar exactly as the mirror (and so the generated `factor_pairs`) computes
/// them: the generated `START_FACTORS`.
#[must_use]
pub fn start_factors(data: &SolverData) -> Vec<Vec<f64>> {
    fn rows<R: Float>(data: &SolverData) -> Vec<Vec<f64>> {
        let mirror = Mirror::<R>::new(data);
        let n = data.n;
        let mut k = vec![R::ZERO; n * n];
        mirror.factor(&vec![R::ONE; data.m], &mut k);
        k.chunks(n)
            .map(|row| row.iter().map(|v| v.to_f64()).collect())
            .collect()
    }
    match data.scalar {
        Scalar::F32 => rows::<f32>(data),
        Scalar::F64 => rows::<f64>(data),
    }
}

/// A table of constants, row by row.
pub type Table = Vec<Vec<f64>>;

/// The interior-point method's tables of [`products`] and [`start_factors`], each checked to be
/// finite in the solver's scalar (see [`super::solver_data::check_table`]).
///
/// # Errors
/// A message naming the first entry that is not finite in the scalar.
pub fn checked_tables(data: &SolverData) -> Result<(Table, Table), String> {
    let why = "the rows in solver coordinates are not representable in this scalar type";
    let p = products(data);
    super::solver_data::check_table(data.scalar, "PRODUCTS", &p, why)?;
    let f = start_factors(data);
    super::solver_data::check_table(data.scalar, "START_FACTORS", &f, why)?;
    Ok((p, f))
}

/// Default iteration limit of the interior-point method.
pub const IPM_DEFAULT_ITERATIONS: u32 = 1;

pub use super::run::pullback;

/// The constants of one generated solver in its own type.
#[derive(Clone)]
pub struct Mirror<R: Float> {
    /// The runtime's row scan, crossover and feasibility guarantee on the same constants.
    engine: Arc<dyn Engine>,
    n: usize,
    m: usize,
    normals: Vec<Vec<R>>,
    normals_t: Vec<Vec<R>>,
    products: Vec<Vec<R>>,
    offsets: Vec<R>,
    center: Vec<R>,
    sqrt_w: Option<Vec<R>>,
    inv_sqrt_w: Option<Vec<R>>,
    scale: R,
    tol_dep_sq: R,
    input_limit: R,
    max_iterations: u32,
    /// Limit of the interior-point solver's crossover; `None` stops at the last iterate.
    crossover_iterations: Option<u32>,
    ipm: IpmParamsIn<R>,
}

#[derive(Clone, Copy, Debug)]
struct IpmParamsIn<R> {
    tol_primal: R,
    tol_dual: R,
    tol_gap: R,
    eta: R,
    floor: R,
    pivot_min: R,
    step_limit: R,
    polish_dual: R,
    polish_primal: R,
    guess_ratio: R,
}

fn conv<R: Float>(v: &[f64]) -> Vec<R> {
    v.iter().map(|&x| R::from_f64(x)).collect()
}

fn dot<R: Float>(a: &[R], b: &[R]) -> R {
    let mut acc = R::ZERO;
    for (x, y) in a.iter().zip(b) {
        acc += *x * *y;
    }
    acc
}

fn axpy<R: Float>(y: &mut [R], alpha: R, x: &[R]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * *xi;
    }
}

fn abs<R: Float>(v: R) -> R {
    if v < R::ZERO {
        -v
    } else {
        v
    }
}

impl<R: Float> Mirror<R> {
    /// The mirror of the solver generated from `data` (whose scalar must be `R`'s).
    #[must_use]
    ///
    /// # Panics
    /// For more than `qpgen_runtime::MAX_DIM` variables (see [`super::run::engine`]).
    pub fn new(data: &SolverData) -> Self {
        let s = data.scalar;
        let engine: Arc<dyn Engine> = super::run::engine(data)
            .expect("the mirror covers the runtime's dimensions")
            .into();
        let ipm = IpmParams::for_scalar(s);
        let columns: Vec<Vec<f64>> = (0..data.n)
            .map(|k| data.normals.iter().map(|row| row[k]).collect())
            .collect();
        Mirror {
            engine,
            n: data.n,
            m: data.m,
            normals: data.normals.iter().map(|r| conv(r)).collect(),
            normals_t: columns.iter().map(|r| conv(r)).collect(),
            products: products(data).iter().map(|r| conv(r)).collect(),
            offsets: conv(&data.offsets),
            center: conv(&data.center),
            sqrt_w: data.sqrt_w.as_deref().map(conv),
            inv_sqrt_w: data.inv_sqrt_w.as_deref().map(conv),
            scale: R::from_f64(data.scale),
            tol_dep_sq: R::from_f64(data.tol_dep_sq),
            input_limit: R::from_f64(data.input_limit),
            max_iterations: data.max_iterations,
            crossover_iterations: Some(super::solver_data::active_set_iterations(data.n, data.m)),
            ipm: IpmParamsIn {
                tol_primal: R::from_f64(ipm.tol_primal),
                tol_dual: R::from_f64(ipm.tol_dual),
                tol_gap: R::from_f64(ipm.tol_gap),
                eta: R::from_f64(ipm.eta),
                floor: R::from_f64(ipm.floor),
                pivot_min: R::from_f64(ipm.pivot_min),
                step_limit: R::from_f64(ipm.step_limit),
                polish_dual: R::from_f64(ipm.polish_dual),
                polish_primal: R::from_f64(ipm.polish_primal),
                guess_ratio: R::from_f64(ipm.guess_ratio),
            },
        }
    }

    /// The same mirror with another iteration limit (for accuracy studies).
    #[must_use]
    pub fn with_max_iterations(mut self, limit: u32) -> Self {
        self.max_iterations = limit;
        self
    }

    /// The same mirror with the interior-point crossover off: a call that reaches the
    /// iteration limit returns its last iterate (made feasible), as for accuracy studies of
    /// the iterations alone. The generated solvers always cross over.
    #[must_use]
    pub fn without_crossover(mut self) -> Self {
        self.crossover_iterations = None;
        self
    }

    /// The runtime's row scan.
    fn most_violated(&self, z: &[R]) -> (usize, R) {
        let z: Vec<f64> = z.iter().map(|v| v.to_f64()).collect();
        let (index, v) = self.engine.most_violated(&z);
        (index, R::from_f64(v))
    }

    /// The common start of `project`: `Err` with the finished run (invalid input, inside),
    /// else `z0` (moved to the input limit) and its max norm.
    fn start(&self, y: &[R]) -> Result<(Vec<R>, R), Run> {
        if !y.iter().all(|v| v.is_finite()) {
            return Err(Run {
                x: self.center.iter().map(|v| v.to_f64()).collect(),
                status: Status::InvalidInput,
                iterations: 0,
            });
        }
        let mut z0 = vec![R::ZERO; self.n];
        match &self.sqrt_w {
            Some(w) => {
                for (((z, yi), ci), wi) in z0.iter_mut().zip(y).zip(&self.center).zip(w) {
                    *z = (*yi - *ci) * *wi;
                }
            }
            None => {
                for ((z, yi), ci) in z0.iter_mut().zip(y).zip(&self.center) {
                    *z = *yi - *ci;
                }
            }
        }
        let mut norm = R::ZERO;
        for v in &z0 {
            norm = norm.max(abs(*v));
        }
        if norm > self.input_limit {
            let shrink = self.input_limit / norm;
            for v in &mut z0 {
                *v *= shrink;
            }
            norm = self.input_limit;
        }
        if self.most_violated(&z0).1 <= R::ZERO {
            return Err(Run {
                x: y.iter().map(|v| v.to_f64()).collect(),
                status: Status::Inside,
                iterations: 0,
            });
        }
        Ok((z0, norm))
    }

    fn finish(&self, z: &[R], status: Status, iterations: u32) -> Run {
        let mut out = self.center.clone();
        match &self.inv_sqrt_w {
            Some(inv) => {
                for ((o, zi), wi) in out.iter_mut().zip(z).zip(inv) {
                    *o += *zi * *wi;
                }
            }
            None => {
                for (o, zi) in out.iter_mut().zip(z) {
                    *o += *zi;
                }
            }
        }
        Run {
            x: out.iter().map(|v| v.to_f64()).collect(),
            status,
            iterations,
        }
    }

    /// The runtime's feasibility guarantee.
    fn make_feasible(&self, z: &mut [R], status: Status, violation: Option<R>) -> Status {
        let mut wide: Vec<f64> = z.iter().map(|v| v.to_f64()).collect();
        let status = self
            .engine
            .make_feasible(&mut wide, status, violation.map(Float::to_f64));
        for (o, v) in z.iter_mut().zip(wide) {
            *o = R::from_f64(v);
        }
        status
    }

    /// The runtime's crossover: the dual active-set solve from the unconstrained minimiser
    /// `z`, warm-started from `rows`.
    fn solve_from(
        &self,
        z: &mut [R],
        mag: R,
        first: (usize, R),
        rows: &[usize],
        limit: u32,
    ) -> (Status, u32, Option<R>) {
        let mut wide: Vec<f64> = z.iter().map(|v| v.to_f64()).collect();
        let (status, iterations, last) = self.engine.crossover(
            &mut wide,
            (mag.to_f64(), (first.0, first.1.to_f64())),
            rows,
            limit,
        );
        for (o, v) in z.iter_mut().zip(wide) {
            *o = R::from_f64(v);
        }
        (status, iterations, last.map(R::from_f64))
    }

    /// The generated `guess`: the rows with `l > s`, else those with `l / s` within
    /// `guess_ratio` of the largest; and their number.
    fn guess(&self, s: &[R], l: &[R]) -> (Vec<bool>, usize) {
        let mut in_w: Vec<bool> = l.iter().zip(s).map(|(li, si)| *li > *si).collect();
        let mut count = in_w.iter().filter(|w| **w).count();
        if count == 0 {
            let mut d_max = R::ZERO;
            for (li, si) in l.iter().zip(s) {
                let d = *li / *si;
                d_max = if d > d_max { d } else { d_max };
            }
            let bar = self.ipm.guess_ratio * d_max;
            for ((wi, li), si) in in_w.iter_mut().zip(l).zip(s) {
                *wi = *li >= bar * *si;
            }
            count = in_w.iter().filter(|w| **w).count();
        }
        (in_w, count)
    }

    /// The generated `crossover_rows`: the row of the [`Self::guess`] with the largest `l`, if
    /// any.
    fn crossover_rows(&self, s: &[R], l: &[R]) -> Vec<usize> {
        let (in_w, _) = self.guess(s, l);
        let mut top = R::ZERO;
        let mut pick = None;
        for (i, (w, li)) in in_w.iter().zip(l).enumerate() {
            if *w && *li > top {
                top = *li;
                pick = Some(i);
            }
        }
        pick.into_iter().collect()
    }

    /// The generated interior-point `project`.
    #[must_use]
    pub fn interior_point(&self, y: &[R]) -> Run {
        let (z0, norm) = match self.start(y) {
            Ok(v) => v,
            Err(run) => return run,
        };
        let mag = self.scale + norm;
        let inv = R::ONE / mag;
        let q: Vec<R> = z0.iter().map(|v| *v * inv).collect();
        let o: Vec<R> = self.offsets.iter().map(|v| *v * inv).collect();
        let (status, steps, mut z, rows) = self.ipm(&q, &o);
        let (status, iterations, last) = match self.crossover_iterations {
            Some(limit) if status != Status::Solved => {
                let first = self.most_violated(&z0);
                z.clone_from(&z0);
                let (status, more, last) = self.solve_from(&mut z, mag, first, &rows, limit);
                (status, steps.saturating_add(more), last)
            }
            _ => {
                for v in &mut z {
                    *v *= mag;
                }
                (status, steps, None)
            }
        };
        let status = self.make_feasible(&mut z, status, last);
        self.finish(&z, status, iterations)
    }

    /// `out = N v` (rows), accumulated by columns as the generated code does.
    fn rows_times(&self, v: &[R], out: &mut [R]) {
        out.fill(R::ZERO);
        for (column, vk) in self.normals_t.iter().zip(v) {
            for (o, a) in out.iter_mut().zip(column) {
                *o += *a * *vk;
            }
        }
    }

    /// `out = N^T w`: one dot product over the rows per column.
    fn columns_times(&self, w: &[R], out: &mut [R]) {
        for (o, column) in out.iter_mut().zip(&self.normals_t) {
            *o = dot(column, w);
        }
    }

    /// `I + N^T diag(d) N` by pairs, then [`Self::factor_pairs`] (the generated code has it as
    /// the constant `START_FACTORS`, for `d = 1`).
    fn factor(&self, d: &[R], k: &mut [R]) {
        let mut g = vec![R::ZERO; self.n * (self.n + 1) / 2];
        for (products, di) in self.products.iter().zip(d) {
            for (gp, pp) in g.iter_mut().zip(products) {
                *gp += *pp * *di;
            }
        }
        self.factor_pairs(&g, k);
    }

    /// The generated `factor_pairs`: `I + G = L D L^T` into `k` (row-major `n x n`: `L` below
    /// the diagonal, `D` on it), pivots raised to `pivot_min` (the exact ones are at least 1).
    fn factor_pairs(&self, g: &[R], k: &mut [R]) {
        let n = self.n;
        let pair = |j: usize, i: usize| (0..j).map(|r| n - r).sum::<usize>() + (i - j);
        for j in 0..n {
            let mut dj = R::ONE + g[pair(j, j)];
            for p in 0..j {
                dj -= k[j * n + p] * (k[j * n + p] * k[p * n + p]);
            }
            if dj < self.ipm.pivot_min {
                dj = self.ipm.pivot_min;
            }
            k[j * n + j] = dj;
            if j + 1 < n {
                let inv = R::ONE / dj;
                for i in j + 1..n {
                    let mut c = g[pair(j, i)];
                    for p in 0..j {
                        c -= k[i * n + p] * (k[j * n + p] * k[p * n + p]);
                    }
                    k[i * n + j] = c * inv;
                }
            }
        }
    }

    /// Solves `L D L^T x = b` in place with the factors of [`Self::factor_pairs`].
    fn solve(&self, f: &[R], x: &mut [R]) {
        let n = self.n;
        for i in 0..n {
            let mut acc = x[i];
            for p in 0..i {
                acc -= f[i * n + p] * x[p];
            }
            x[i] = acc;
        }
        for i in 0..n {
            x[i] = x[i] / f[i * n + i];
        }
        for i in (0..n).rev() {
            let mut acc = x[i];
            for p in i + 1..n {
                acc -= f[p * n + i] * x[p];
            }
            x[i] = acc;
        }
    }

    /// The generated `polish`: the KKT point of the active set the iterate points at, when it
    /// passes the checks (see `codegen/interior_point.rs`).
    #[allow(clippy::many_single_char_names, clippy::too_many_lines)]
    fn polish(&self, q: &[R], o: &[R], in_w: &[bool], l: &[R]) -> Option<Vec<R>> {
        let (n, m) = (self.n, self.m);
        let tol = self.ipm.polish_primal;
        let dual_tol = self.ipm.polish_dual;
        let mut base: Vec<R> = (0..m)
            .map(|i| if in_w[i] { l[i] } else { R::ZERO })
            .collect();
        for _ in 0..n {
            let mut key = base.clone();
            let mut others: Vec<bool> = base.iter().map(|b| *b > R::ZERO).collect();
            let mut taken = vec![0usize; n];
            let mut rows = vec![vec![R::ZERO; n]; n];
            let mut offsets = vec![R::ZERO; n];
            let mut v = vec![vec![R::ZERO; n]; n];
            let mut dd = vec![R::ONE; n];
            let mut u = vec![vec![R::ZERO; n]; n];
            for (r, row) in u.iter_mut().enumerate() {
                row[r] = R::ONE;
            }
            let mut rank = 0usize;
            while rank < n {
                let mut pick = None;
                let mut top = R::ZERO;
                for (i, ki) in key.iter().enumerate() {
                    if *ki > top {
                        top = *ki;
                        pick = Some(i);
                    }
                }
                let Some(i) = pick else { break };
                key[i] = R::ZERO;
                let row = &self.normals[i];
                let mut w = row.clone();
                let mut coef = vec![R::ZERO; n];
                for c in 0..rank {
                    coef[c] = dot(&w, &v[c]) / dd[c];
                    for k in 0..n {
                        w[k] -= coef[c] * v[c][k];
                    }
                }
                let norm = dot(&w, &w);
                if norm <= self.tol_dep_sq {
                    continue;
                }
                coef[rank] = R::ONE;
                u[rank] = coef;
                v[rank] = w;
                dd[rank] = norm;
                rows[rank].clone_from(row);
                offsets[rank] = o[i];
                taken[rank] = i;
                others[i] = false;
                rank += 1;
            }
            if rank == 0 {
                return None;
            }
            let mut h = vec![R::ZERO; n];
            for r in 0..n {
                let mut acc = dot(&rows[r], q) - offsets[r];
                for c in 0..r {
                    acc -= u[r][c] * h[c];
                }
                h[r] = acc;
            }
            for r in 0..n {
                h[r] = h[r] / dd[r];
            }
            let mut z = q.to_vec();
            for r in 0..n {
                for k in 0..n {
                    z[k] -= h[r] * v[r][k];
                }
            }
            if !z.iter().all(|x| x.is_finite()) {
                return None;
            }
            let mut dh = vec![R::ZERO; n];
            for r in 0..n {
                let mut acc = dot(&rows[r], &z) - offsets[r];
                for c in 0..r {
                    acc -= u[r][c] * dh[c];
                }
                dh[r] = acc;
            }
            for r in 0..n {
                dh[r] = dh[r] / dd[r];
                h[r] += dh[r];
            }
            for r in 0..n {
                for k in 0..n {
                    z[k] -= dh[r] * v[r][k];
                }
            }
            let back_substitute = |x: &mut [R]| {
                for r in (0..n).rev() {
                    let mut acc = x[r];
                    for c in r + 1..n {
                        acc -= u[c][r] * x[c];
                    }
                    x[r] = acc;
                }
            };
            let mut mu = h;
            back_substitute(&mut mu);
            let mut extra = vec![R::ZERO; n];
            if mu.iter().any(|x| *x < -dual_tol) {
                let mut degenerate = false;
                for i in 0..m {
                    if others[i] {
                        let row = &self.normals[i];
                        let violation = dot(row, &z) - o[i];
                        if abs(violation) <= tol {
                            degenerate = true;
                            for k in 0..n {
                                extra[k] += l[i] * row[k];
                            }
                        }
                    }
                }
                let mut carried = mu.clone();
                if degenerate {
                    let mut e = vec![R::ZERO; n];
                    for r in 0..rank {
                        e[r] = dot(&v[r], &extra) / dd[r];
                    }
                    back_substitute(&mut e);
                    for r in 0..n {
                        carried[r] -= e[r];
                    }
                }
                if !degenerate || carried.iter().any(|x| *x < -dual_tol) {
                    let mut worst = 0;
                    let mut lowest = mu[0];
                    for (r, x) in mu.iter().enumerate().take(rank).skip(1) {
                        if *x < lowest {
                            lowest = *x;
                            worst = r;
                        }
                    }
                    base[taken[worst]] = R::ZERO;
                    continue;
                }
                mu = carried;
            }
            for i in 0..m {
                if dot(&self.normals[i], &z) - o[i] > tol {
                    return None;
                }
            }
            let mut station = extra;
            for r in 0..n {
                if abs(dot(&rows[r], &z) - offsets[r]) > tol {
                    return None;
                }
                for k in 0..n {
                    station[k] += mu[r] * rows[r][k];
                }
            }
            for k in 0..n {
                if abs(z[k] - q[k] + station[k]) > dual_tol {
                    return None;
                }
            }
            return Some(z);
        }
        None
    }

    /// The generated `max_step`: the largest `a <= limit` with `s + a ds, l + a dl >= 0`.
    fn max_step(limit: R, s: &[R], ds: &[R], l: &[R], dl: &[R]) -> R {
        let mut a_s = limit;
        let mut a_l = limit;
        for i in 0..s.len() {
            if s[i] + limit * ds[i] < R::ZERO {
                let t = -s[i] / ds[i];
                a_s = if t < a_s { t } else { a_s };
            }
            if l[i] + limit * dl[i] < R::ZERO {
                let t = -l[i] / dl[i];
                a_l = if t < a_l { t } else { a_l };
            }
        }
        if a_l < a_s {
            a_l
        } else {
            a_s
        }
    }

    /// The generated `steps`: `ds = -r_p - N dz`, `dl = -l - d ds - c`.
    #[allow(clippy::too_many_arguments)]
    fn steps(&self, dz: &[R], r_p: &[R], l: &[R], d: &[R], c: &[R], ds: &mut [R], dl: &mut [R]) {
        for i in 0..self.m {
            ds[i] = -r_p[i] - dot(&self.normals[i], dz);
            dl[i] = -l[i] - d[i] * ds[i] - c[i];
        }
    }

    /// The primal-dual iterations on the normalised problem `min |z - q|^2 / 2`,
    /// `N z + s = o`, `s >= 0`, with the polish before every step. Returns the status, the
    /// iterations and `z` (on failure the iterate closest to the stopping rule).
    #[allow(
        clippy::many_single_char_names,
        clippy::similar_names,
        clippy::too_many_lines
    )]
    fn ipm(&self, q: &[R], o: &[R]) -> (Status, u32, Vec<R>, Vec<usize>) {
        let (n, m) = (self.n, self.m);
        let p = &self.ipm;
        let half = R::from_f64(0.5);
        let one_half = R::from_f64(1.5);
        let mut k = vec![R::ZERO; n * n];
        let mut s = vec![R::ZERO; m];
        let mut l = vec![R::ZERO; m];
        let mut nz = vec![R::ZERO; m];
        // Start: the least-squares point of |z - q|^2 + |N z - o|^2, then slacks and
        // multipliers shifted to be positive and balanced (Mehrotra's heuristic).
        self.factor(&vec![R::ONE; m], &mut k);
        let mut z = vec![R::ZERO; n];
        self.columns_times(o, &mut z);
        for i in 0..n {
            z[i] += q[i];
        }
        self.solve(&k, &mut z);
        self.rows_times(&z, &mut nz);
        for i in 0..m {
            s[i] = o[i] - nz[i];
        }
        let mut lo = R::INFINITY;
        let mut hi = R::NEG_INFINITY;
        for v in &s {
            lo = if *v < lo { *v } else { lo };
            hi = if *v > hi { *v } else { hi };
        }
        let shift_s = if lo < R::ZERO {
            -one_half * lo
        } else {
            R::ZERO
        };
        let shift_l = if hi > R::ZERO { one_half * hi } else { R::ZERO };
        for i in 0..m {
            l[i] = shift_l - s[i];
            s[i] += shift_s;
        }
        let mut sl = R::ZERO;
        let mut sum_s = R::ZERO;
        let mut sum_l = R::ZERO;
        for i in 0..m {
            sl += s[i] * l[i];
            sum_s += s[i];
            sum_l += l[i];
        }
        let grow_s = half * sl / sum_l;
        let grow_l = half * sl / sum_s;
        for i in 0..m {
            s[i] += grow_s;
            l[i] += grow_l;
            if s[i].is_nan() || s[i] < p.floor {
                s[i] = p.floor;
            }
            if l[i].is_nan() || l[i] < p.floor {
                l[i] = p.floor;
            }
        }
        let pairs = n * (n + 1) / 2;
        let mut r_p = vec![R::ZERO; m];
        let mut d = vec![R::ZERO; m];
        let mut inv_s = vec![R::ZERO; m];
        let mut c = vec![R::ZERO; m];
        let mut ds = vec![R::ZERO; m];
        let mut dl = vec![R::ZERO; m];
        let inv_m = R::from_f64(inv_rows(m));
        let mut iterations: u32 = 0;
        // The guess of the last failed polish, skipped when it comes again with at most n rows.
        let mut failed = vec![false; m];
        let mut skip_same = false;
        loop {
            if iterations >= self.max_iterations {
                return (
                    Status::MaxIterations,
                    iterations,
                    z,
                    self.crossover_rows(&s, &l),
                );
            }
            if iterations > 0 {
                let (in_w, count) = self.guess(&s, &l);
                if count <= polish_max_rows(n) && !(skip_same && in_w == failed) {
                    if let Some(exact) = self.polish(q, o, &in_w, &l) {
                        return (Status::Solved, iterations, exact, Vec::new());
                    }
                    failed = in_w;
                    skip_same = count <= n;
                }
            }
            let mut gap = R::ZERO;
            let mut res_p = R::ZERO;
            let mut nl = vec![R::ZERO; n];
            let mut nt = vec![R::ZERO; n];
            let mut g = vec![R::ZERO; pairs];
            for i in 0..m {
                let row = &self.normals[i];
                r_p[i] = dot(row, &z) + s[i] - o[i];
                gap += s[i] * l[i];
                res_p = res_p.max(abs(r_p[i]));
                inv_s[i] = R::ONE / s[i];
                d[i] = l[i] * inv_s[i];
                let t = d[i] * r_p[i] - l[i];
                for kk in 0..n {
                    nl[kk] += row[kk] * l[i];
                    nt[kk] += row[kk] * t;
                }
                for (gp, pp) in g.iter_mut().zip(&self.products[i]) {
                    *gp += *pp * d[i];
                }
            }
            let mut r_d = vec![R::ZERO; n];
            let mut res_d = R::ZERO;
            for kk in 0..n {
                r_d[kk] = z[kk] - q[kk] + nl[kk];
                res_d = res_d.max(abs(r_d[kk]));
            }
            if res_p <= p.tol_primal && res_d <= p.tol_dual && gap <= p.tol_gap {
                return (Status::Solved, iterations, z, Vec::new());
            }
            iterations += 1;
            self.factor_pairs(&g, &mut k);
            // Predictor: the affine-scaling direction.
            let mut dz: Vec<R> = (0..n).map(|kk| -r_d[kk] - nt[kk]).collect();
            self.solve(&k, &mut dz);
            c.fill(R::ZERO);
            self.steps(&dz, &r_p, &l, &d, &c, &mut ds, &mut dl);
            let a = Self::max_step(R::ONE, &s, &ds, &l, &dl);
            let mut gap_aff = R::ZERO;
            for i in 0..m {
                gap_aff += (s[i] + a * ds[i]) * (l[i] + a * dl[i]);
            }
            let mu = gap * inv_m;
            let ratio = gap_aff / gap;
            let sigma = ratio * ratio * ratio;
            // Corrector: centring plus the second-order term, c = (ds dl - sigma mu) / s.
            let target = sigma * mu;
            let mut nc = vec![R::ZERO; n];
            for i in 0..m {
                c[i] = (ds[i] * dl[i] - target) * inv_s[i];
                for kk in 0..n {
                    nc[kk] += self.normals[i][kk] * c[i];
                }
            }
            for kk in 0..n {
                dz[kk] = -r_d[kk] - (nt[kk] - nc[kk]);
            }
            self.solve(&k, &mut dz);
            self.steps(&dz, &r_p, &l, &d, &c, &mut ds, &mut dl);
            let a = p.eta * Self::max_step(p.step_limit, &s, &ds, &l, &dl);
            let step = if a < R::ONE { a } else { R::ONE };
            if !dz.iter().all(|v| v.is_finite()) {
                return (
                    Status::NumericalError,
                    iterations,
                    z,
                    self.crossover_rows(&s, &l),
                );
            }
            axpy(&mut z, step, &dz);
            axpy(&mut s, step, &ds);
            axpy(&mut l, step, &dl);
        }
    }

    /// The generated `project` of `method` (cold start).
    ///
    /// # Panics
    /// Never for the methods with a mirror; `Method` variants without one return `None`.
    #[must_use]
    pub fn run(&self, method: Method, y: &[R]) -> Option<Run> {
        match method {
            Method::ActiveSet => {
                let y: Vec<f64> = y.iter().map(|v| v.to_f64()).collect();
                Some(self.engine.active_set(self.max_iterations, &y))
            }
            Method::InteriorPoint => Some(self.interior_point(y)),
            Method::Explicit => None,
        }
    }
}

/// A mirror in the scalar type of its [`SolverData`], with `f64` inputs.
#[derive(Clone)]
pub enum AnyMirror {
    /// `f32` solver.
    F32(Mirror<f32>),
    /// `f64` solver.
    F64(Mirror<f64>),
}

impl AnyMirror {
    /// The mirror of the solver built from `data`.
    #[must_use]
    pub fn new(data: &SolverData) -> Self {
        match data.scalar {
            Scalar::F32 => AnyMirror::F32(Mirror::new(data)),
            Scalar::F64 => AnyMirror::F64(Mirror::new(data)),
        }
    }

    /// The same mirror with another iteration limit.
    #[must_use]
    pub fn with_max_iterations(self, limit: u32) -> Self {
        match self {
            AnyMirror::F32(m) => AnyMirror::F32(m.with_max_iterations(limit)),
            AnyMirror::F64(m) => AnyMirror::F64(m.with_max_iterations(limit)),
        }
    }

    /// The same mirror with the interior-point crossover off (see [`Mirror::without_crossover`]).
    #[must_use]
    pub fn without_crossover(self) -> Self {
        match self {
            AnyMirror::F32(m) => AnyMirror::F32(m.without_crossover()),
            AnyMirror::F64(m) => AnyMirror::F64(m.without_crossover()),
        }
    }

    /// Runs `method` on `y`, rounded to the solver's type first (as `as` does).
    #[must_use]
    pub fn run(&self, method: Method, y: &[f64]) -> Option<Run> {
        match self {
            AnyMirror::F32(m) => m.run(method, &conv::<f32>(y)),
            AnyMirror::F64(m) => m.run(method, y),
        }
    }
}
