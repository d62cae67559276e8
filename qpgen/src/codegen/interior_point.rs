//! The primal-dual interior-point solver (Mehrotra predictor-corrector).
//!
//! In solver coordinates `z = sqrt(W) (x - c)` (unit rows `N`, offsets `o > 0`) the projection
//! is `min |z - z0|^2 / 2` subject to `N z + s = o`, `s >= 0`. Each call first scales the
//! problem by `1 / (SCALE + |z0|)`, so that every quantity is at most about 1 and the stopping
//! tolerances are absolute. The Newton system reduces to `(I + N^T diag(lambda / s) N) dz = r`,
//! an `n x n` positive definite system, formed in one pass over the rows (with the residuals and
//! the right-hand side) and factored as `L D L^T` without square roots; its exact pivots are at
//! least 1, so smaller computed ones (cancellation) are raised to 1. For `n <= 8` the
//! factorisation is straight-line code. Before every step after the first a polish tries the
//! active set the iterate points at and returns its KKT point when it passes the checks to a
//! tolerance. After
//! `MAX_ITERATIONS` steps (a few: the default is 1) the call finishes with a crossover: the
//! active-set solver's dual iterations, warm-started from the guessed row with the largest
//! multiplier. So every call ends exact, and the work per call is bounded by the steps plus
//! the crossover's iterations.
//!
//! [`crate::math::simulate::Mirror::interior_point`] is the same algorithm in the generator:
//! keep the two in step.

use proc_macro2::TokenStream;
use quote::quote;

use super::{lit, matrix, show, vector};
use crate::math::simulate::{inv_rows, polish_max_rows, pullback, IpmParams};
use crate::math::solver_data::SolverData;
use crate::options::Scalar;

/// An index literal without a suffix (`k[2][0]`, not `k[2usize][0usize]`).
fn idx(i: usize) -> proc_macro2::Literal {
    proc_macro2::Literal::usize_unsuffixed(i)
}

/// Largest `n` for which the factorisation is emitted as straight-line code.
const UNROLL_MAX: usize = 8;

/// Doc lines stating the accuracy contract.
pub(super) fn method_doc(data: &SolverData, module: &str) -> Vec<String> {
    let p = IpmParams::for_scalar(data.scalar);
    let s = data.scalar;
    let crossover = crate::math::solver_data::active_set_iterations(data.n, data.m);
    vec![
        format!(
            " Method: interior-point, scalar `{}`: at most {} Newton steps, then an active-set crossover of at most {crossover} iterations.",
            data.scalar.name(),
            data.max_iterations
        ),
        String::new(),
        " # Contract".into(),
        String::new(),
        format!(" For every input, NaN and infinities included, [`Solver::project`]({module}::Solver::project) returns a point `x`"),
        format!(" that satisfies every row within [`FEAS_TOL`]({module}::FEAS_TOL), and a [`Status`]({module}::Status). With status `Solved`"),
        " the result is a KKT point to a tolerance. Let `|z0|` be the max-norm distance of the input from".into(),
        format!(
            " [`SAFE_POINT`]({module}::SAFE_POINT) in solver coordinates and `SCALE` = {}. Either a polished iterate: every row holds",
            show(s, data.scale)
        ),
        format!(
            " and its active rows are tight to {} (SCALE + |z0|), its multipliers are at least -{} (SCALE + |z0|)",
            show(s, p.polish_primal), show(s, p.polish_dual)
        ),
        " and stationarity holds to the same; or an iterate that met the stopping rule in coordinates scaled by".into(),
        format!(
            " `1 / (SCALE + |z0|)` (primal residual at most {}, dual residual at most {}, gap at most {});",
            show(s, p.tol_primal), show(s, p.tol_dual), show(s, p.tol_gap)
        ),
        format!(
            " or the crossover's point, which violates no row by more than {} (SCALE + |z0|), as the active-set",
            show(s, data.tol_rel)
        ),
        format!(
            " solver's. Inputs farther than {} are first moved towards the safe point to that distance.",
            show(s, data.input_limit)
        ),
    ]
}

/// `L D L^T` of `K = I + N^T diag(d) N` into `k` (`L` below the diagonal, `D` on it), from the
/// entries `g` of `N^T diag(d) N` (upper triangle by rows, see `PRODUCTS`). Every exact pivot
/// of `K` is at least 1 (`K >= I`), so a computed pivot below [`PIVOT_MIN`] is rounding and is
/// raised to it. Straight-line code for small `n`.
fn factor_body(n: usize) -> TokenStream {
    if n > UNROLL_MAX {
        return quote! {
            let mut pair = 0usize;
            for j in 0..N_VARS {
                for i in j..N_VARS {
                    if let Some(v) = g.get(pair) {
                        k[i][j] = if i == j { 1.0 + v } else { *v };
                    }
                    pair += 1;
                }
            }
            for j in 0..N_VARS {
                let mut dj = k[j][j];
                for p in 0..j {
                    dj -= k[j][p] * (k[j][p] * k[p][p]);
                }
                if dj < PIVOT_MIN {
                    dj = PIVOT_MIN;
                }
                k[j][j] = dj;
                let inv = 1.0 / dj;
                for i in j + 1..N_VARS {
                    let mut c = k[i][j];
                    for p in 0..j {
                        c -= k[i][p] * (k[j][p] * k[p][p]);
                    }
                    k[i][j] = c * inv;
                }
            }
        };
    }
    // Index of entry (j, i), j <= i, in the upper triangle by rows.
    let pair_index =
        |j: usize, i: usize| -> usize { (0..j).map(|r| n - r).sum::<usize>() + (i - j) };
    let columns = (0..n).map(|jj| {
        let j = idx(jj);
        let gjj = idx(pair_index(jj, jj));
        let pivot_terms = (0..jj).map(|pp| {
            let p = idx(pp);
            quote! { dj -= k[#j][#p] * (k[#j][#p] * k[#p][#p]); }
        });
        let below = (jj + 1..n).map(|ii| {
            let i = idx(ii);
            let gij = idx(pair_index(jj, ii));
            let terms = (0..jj).map(|pp| {
                let p = idx(pp);
                quote! { c -= k[#i][#p] * (k[#j][#p] * k[#p][#p]); }
            });
            if jj == 0 {
                quote! { k[#i][#j] = g[#gij] * inv; }
            } else {
                quote! {
                    {
                        let mut c = g[#gij];
                        #(#terms)*
                        k[#i][#j] = c * inv;
                    }
                }
            }
        });
        let inv = if jj + 1 < n {
            quote! { let inv = 1.0 / dj; #(#below)* }
        } else {
            TokenStream::new()
        };
        quote! {
            {
                let mut dj = 1.0 + g[#gjj];
                #(#pivot_terms)*
                if dj < PIVOT_MIN {
                    dj = PIVOT_MIN;
                }
                k[#j][#j] = dj;
                #inv
            }
        }
    });
    quote! { #(#columns)* }
}

/// Solves `L D L^T x = b` in place: straight-line code for small `n`.
fn solve_body(n: usize) -> TokenStream {
    if n > UNROLL_MAX {
        return quote! {
            for i in 0..N_VARS {
                let mut acc = x[i];
                for p in 0..i {
                    acc -= k[i][p] * x[p];
                }
                x[i] = acc;
            }
            for i in 0..N_VARS {
                x[i] /= k[i][i];
            }
            for i in (0..N_VARS).rev() {
                let mut acc = x[i];
                for p in i + 1..N_VARS {
                    acc -= k[p][i] * x[p];
                }
                x[i] = acc;
            }
        };
    }
    let forward = (1..n).map(|ii| {
        let i = idx(ii);
        let terms = (0..ii).map(|p| {
            let p = idx(p);
            quote! { acc -= k[#i][#p] * x[#p]; }
        });
        quote! { { let mut acc = x[#i]; #(#terms)* x[#i] = acc; } }
    });
    let diagonal = (0..n).map(|i| {
        let i = idx(i);
        quote! { x[#i] /= k[#i][#i]; }
    });
    let backward = (0..n.saturating_sub(1)).rev().map(|ii| {
        let i = idx(ii);
        let terms = (ii + 1..n).map(|p| {
            let p = idx(p);
            quote! { acc -= k[#p][#i] * x[#p]; }
        });
        quote! { { let mut acc = x[#i]; #(#terms)* x[#i] = acc; } }
    });
    quote! {
        #(#forward)*
        #(#diagonal)*
        #(#backward)*
    }
}

/// The solver items: constants in solver coordinates, `Solver`, `project` and helpers.
/// `products` and `start_factors` are the tables of
/// [`checked_tables`](crate::math::simulate::checked_tables).
#[allow(clippy::too_many_lines)]
pub(super) fn solver(
    data: &SolverData,
    products: &[Vec<f64>],
    start_factors: &[Vec<f64>],
) -> TokenStream {
    let s = data.scalar;
    let p = IpmParams::for_scalar(s);
    let normals = matrix(s, &data.normals);
    let columns: Vec<Vec<f64>> = (0..data.n)
        .map(|k| data.normals.iter().map(|row| row[k]).collect())
        .collect();
    let normals_t = matrix(s, &columns);
    let offsets = vector(s, &data.offsets);
    let scale = lit(s, data.scale);
    let input_limit = lit(s, data.input_limit);
    let max_iterations = data.max_iterations;
    let tol_primal = lit(s, p.tol_primal);
    let tol_dual = lit(s, p.tol_dual);
    let tol_gap = lit(s, p.tol_gap);
    let eta = lit(s, p.eta);
    let step_limit = lit(s, p.step_limit);
    let floor = lit(s, p.floor);
    let pivot_min = lit(s, p.pivot_min);
    let tol_rel = lit(s, data.tol_rel);
    let noise_rel = lit(s, data.noise_rel);
    let crossover_iterations = crate::math::solver_data::active_set_iterations(data.n, data.m);
    let common = super::embed(qpgen_runtime::source::COMMON);
    let dual = super::embed(qpgen_runtime::source::DUAL);
    let problem = super::problem_const(data, &quote::format_ident!("NORMALS"), true);
    let inv_m = lit(s, crate::math::solver_data::round(s, inv_rows(data.m)));
    let pullback = lit(s, pullback(s));
    let factor = factor_body(data.n);
    let n_pairs = data.n * (data.n + 1) / 2;
    let products = matrix(s, products);
    let start_factors = matrix(s, start_factors);
    let polish_tol = lit(s, p.polish_primal);
    let polish_max_rows = polish_max_rows(data.n);
    let guess_ratio = lit(s, p.guess_ratio);
    let polish_dual_tol = lit(s, p.polish_dual);
    let tol_dep_sq = lit(s, data.tol_dep_sq);
    let solve = solve_body(data.n);
    let real_doc = match s {
        Scalar::F32 => "f32",
        Scalar::F64 => "f64",
    };
    let tol_doc = format!(
        " Stopping rule (scaled coordinates, `{real_doc}`): primal residual `N z + s - o`, max norm."
    );

    let weight_consts = super::active_set::weight_consts(data);

    quote! {
        /// Rows in solver coordinates `z = sqrt(W) (x - SAFE_POINT)`, unit length.
        const NORMALS: [[Real; N_VARS]; N_CONSTRAINTS] = #normals;
        /// [`NORMALS`] by columns (the products with `N` run over the rows and vectorise).
        const NORMALS_T: [[Real; N_CONSTRAINTS]; N_VARS] = #normals_t;
        /// Number of entries `(j, k)`, `j <= k`, of a symmetric `N_VARS x N_VARS` matrix.
        const N_PAIRS: usize = #n_pairs;
        /// `NORMALS[i][j] * NORMALS[i][k]` of each row `i`, for the pairs `j <= k` in the order
        /// (0, 0), (0, 1), ..., (1, 1), ...: row `i`'s term of `N^T diag(d) N` is `d[i]` times them.
        const PRODUCTS: [[Real; N_PAIRS]; N_CONSTRAINTS] = #products;
        /// [`factor_pairs`] of `I + N^T N`, the matrix of the starting point (computed at
        /// generation in `Real`).
        const START_FACTORS: [[Real; N_VARS]; N_VARS] = #start_factors;
        /// Right-hand sides in solver coordinates (distances of the safe point to the facets).
        const OFFSETS: [Real; N_CONSTRAINTS] = #offsets;
        #weight_consts
        /// The polytope's length scale: the largest distance from the safe point to a facet plane (solver coordinates).
        pub const SCALE: Real = #scale;
        /// Inputs farther than this (max norm, solver coordinates) are moved towards the safe point.
        pub const INPUT_LIMIT: Real = #input_limit;
        /// Newton steps of one call at most; a call that has not stopped by then finishes
        /// with the crossover.
        pub const MAX_ITERATIONS: u32 = #max_iterations;
        /// Iteration limit of the crossover (the active-set solver's default limit).
        pub const CROSSOVER_ITERATIONS: u32 = #crossover_iterations;
        /// Stopping tolerance of the crossover: no row is violated by more than
        /// `TOL_REL (SCALE + |z0|)` (the active-set solver's).
        pub const TOL_REL: Real = #tol_rel;
        /// Rows dependent on the crossover's working rows are treated as satisfied below this
        /// relative violation (rounding).
        const NOISE_REL: Real = #noise_rel;
        #[doc = #tol_doc]
        pub const TOL_PRIMAL: Real = #tol_primal;
        /// Stopping rule: dual residual `z - q + N^T lambda`, max norm (loose: near degenerate
        /// solutions rounding grows it in the multipliers while `z` keeps converging).
        pub const TOL_DUAL: Real = #tol_dual;
        /// Stopping rule: duality gap `s . lambda` (scaled coordinates).
        pub const TOL_GAP: Real = #tol_gap;
        /// Fraction of the step to the boundary of `s, lambda >= 0` taken.
        const ETA: Real = #eta;
        /// `1 / ETA`: a step to the boundary longer than this is cut to a full Newton step.
        const STEP_LIMIT: Real = #step_limit;
        /// Smallest initial slack and multiplier.
        const FLOOR: Real = #floor;
        /// Smallest pivot of the factorisation (the exact pivots are at least 1).
        const PIVOT_MIN: Real = #pivot_min;
        /// `1 / N_CONSTRAINTS`.
        const INV_M: Real = #inv_m;
        /// Factor applied when pulling a point back into the polytope, to absorb rounding.
        const PULLBACK: Real = #pullback;
        /// Primal tolerance of the polish (scaled coordinates): every row holds and the rows of
        /// the active set are tight to this (the active-set solver's noise level: a violation
        /// `v` of a row at an angle `a` to the others moves `z` by about `v / a`).
        const POLISH_TOL: Real = #polish_tol;
        /// Dual tolerance of the polish: the multipliers are at least `-POLISH_DUAL_TOL` and
        /// `z - q + N^T lambda` is at most this. A polished `z` is then the exact projection of
        /// a point within about this of `q` (scaled), so it is that close to the projection.
        const POLISH_DUAL_TOL: Real = #polish_dual_tol;
        /// When no row has `l > s`, the polish guesses the rows with `l / s` at least this
        /// times the largest.
        const GUESS_RATIO: Real = #guess_ratio;
        /// The polish is tried only when at most this many rows have `l > s` (`3 N_VARS`:
        /// more are an iterate far from converged, whose guess would fail).
        const POLISH_MAX_ROWS: usize = #polish_max_rows;
        /// Rows whose part orthogonal to the rows already taken has a squared norm below this
        /// are dependent on them (an angle of about `sqrt(TOL_DEP_SQ)` radians).
        const TOL_DEP_SQ: Real = #tol_dep_sq;

        /// Projection solver. An interior-point method keeps nothing between calls, so this is
        /// the same as [`project`]; it exists for the same API as the other methods.
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
        pub struct Solver {}

        impl Solver {
            /// A solver.
            #[must_use]
            pub const fn new() -> Self {
                Solver {}
            }

            /// Does nothing (there is no state to forget).
            pub fn reset(&mut self) {}

            /// Projects `y` onto the polytope.
            pub fn project(&mut self, y: &[Real; N_VARS]) -> Solution {
                project(y)
            }
        }

        /// Projects `y` onto the polytope.
        #[must_use]
        pub fn project(y: &[Real; N_VARS]) -> Solution {
            let Some((z0, norm)) = PROBLEM.solver_coordinates(y) else {
                return Solution { x: SAFE_POINT, status: Status::InvalidInput, iterations: 0 };
            };
            let first = PROBLEM.most_violated(&z0);
            if first.violation <= 0.0 {
                return Solution { x: *y, status: Status::Inside, iterations: 0 };
            }
            // Scale the problem so that every quantity is at most about 1.
            let mag = SCALE + norm;
            let inv = 1.0 / mag;
            let mut q = [0.0; N_VARS];
            for (qk, zk) in q.iter_mut().zip(&z0) {
                *qk = zk * inv;
            }
            let mut o = [0.0; N_CONSTRAINTS];
            for (oi, bi) in o.iter_mut().zip(&OFFSETS) {
                *oi = bi * inv;
            }
            let (status, steps, mut z, (rows, len)) = interior_point(&q, &o);
            let (status, iterations, last) = if status == Status::Solved {
                for v in &mut z {
                    *v *= mag;
                }
                (status, steps, None)
            } else {
                // Crossover: the active-set solver, warm-started from the rows the last iterate
                // points at, on the unscaled problem.
                let mut ws = WorkingSet::EMPTY;
                z = z0;
                let rows = rows.get(..len).unwrap_or(&[]);
                let (status, more, last) =
                    solve_from(&PROBLEM, &mut ws, &mut z, (mag, first), rows, CROSSOVER_ITERATIONS);
                (status, steps.saturating_add(more), last)
            };
            let status = PROBLEM.make_feasible(&mut z, status, last);
            Solution { x: PROBLEM.original_coordinates(&z), status, iterations }
        }

        /// `N v`, accumulated by columns.
        fn rows_times(v: &[Real; N_VARS]) -> [Real; N_CONSTRAINTS] {
            let mut out = [0.0; N_CONSTRAINTS];
            for (column, vk) in NORMALS_T.iter().zip(v) {
                for (o, a) in out.iter_mut().zip(column) {
                    *o += a * vk;
                }
            }
            out
        }

        /// `N^T w`, by rows: the `N_VARS` sums run side by side, each in row order.
        fn columns_times(w: &[Real; N_CONSTRAINTS]) -> [Real; N_VARS] {
            let mut out = [0.0; N_VARS];
            for (row, wi) in NORMALS.iter().zip(w) {
                for (o, a) in out.iter_mut().zip(row) {
                    *o += a * wi;
                }
            }
            out
        }

        /// Factors `I + G = L D L^T` into `k` (`L` below the diagonal, `D` on it), where `g`
        /// holds `G = N^T diag(d) N` by pairs (see [`PRODUCTS`]), without square roots. The
        /// exact pivots are at least 1, so a smaller computed pivot (cancellation when `d`
        /// spans many orders of magnitude) is raised to [`PIVOT_MIN`]. NaN gives NaN factors.
        fn factor_pairs(g: &[Real; N_PAIRS], k: &mut [[Real; N_VARS]; N_VARS]) {
            #factor
        }

        /// Solves `L D L^T x = b` in place with the factors of [`factor`].
        fn solve(k: &[[Real; N_VARS]; N_VARS], x: &mut [Real; N_VARS]) {
            #solve
        }

        /// Tries to finish exactly from an iterate (a one-shot guess of the active set it points
        /// at; the crossover after the last step is the full active-set iterations).
        ///
        /// `in_w` marks the guessed active set `W` (the rows with `l > s`). An independent subset `B` of
        /// them (largest `l` first) defines `z`, the projection of `q` onto the intersection of
        /// their planes, with multipliers `mu`. `z` is returned when it is a KKT point to
        /// [`POLISH_TOL`] and [`POLISH_DUAL_TOL`]: every row holds, the rows of `B` are tight,
        /// the multipliers are non-negative and `z - q + N^T lambda` vanishes. When `mu` has a
        /// negative entry and other rows of `W` are tight at `z` too (a degenerate vertex, where
        /// the multipliers are not unique), the multipliers tried are the iterate's `l` on those
        /// rows and the rest on `B`. Failing that, the row of the most negative multiplier is
        /// dropped and the rest tried again, at most `N_VARS` times. `None` when nothing passes.
        #[allow(clippy::needless_range_loop, clippy::too_many_lines)]
        fn polish(
            q: &[Real; N_VARS],
            o: &[Real; N_CONSTRAINTS],
            in_w: &[bool; N_CONSTRAINTS],
            l: &[Real; N_CONSTRAINTS],
        ) -> Option<[Real; N_VARS]> {
            // The rows of `W` in increasing order with their `l` (`l > s > 0` there), the
            // first `len` entries; a dropped row's `l` is set to 0.
            let mut base = [(0usize, 0.0); N_CONSTRAINTS];
            let mut len = 0usize;
            for (i, (wi, li)) in in_w.iter().zip(l).enumerate() {
                if *wi {
                    if let Some(entry) = base.get_mut(len) {
                        *entry = (i, *li);
                        len += 1;
                    }
                }
            }
            for _ in 0..N_VARS {
                // `key` is `base` less the rows taken; `in_b` marks the entries of `B`.
                let mut key = base;
                let mut in_b = [false; N_CONSTRAINTS];
                // The rows of `B` (entries `taken` of `base`) and their offsets, an orthogonal
                // basis `v` of their span (squared norms `dd`) and the unit lower triangular `u`
                // with `rows[r] = sum_c u[r][c] v[c]` (Gram-Schmidt without square roots). Unused
                // entries stay those of the identity, so the solves below run over every index.
                let mut taken = [0usize; N_VARS];
                let mut rows = [[0.0; N_VARS]; N_VARS];
                let mut offsets = [0.0; N_VARS];
                let mut v = [[0.0; N_VARS]; N_VARS];
                let mut dd = [1.0; N_VARS];
                let mut u = [[0.0; N_VARS]; N_VARS];
                for (r, row) in u.iter_mut().enumerate() {
                    if let Some(x) = row.get_mut(r) {
                        *x = 1.0;
                    }
                }
                let mut rank = 0usize;
                while rank < N_VARS {
                    let mut pick = None;
                    let mut top: Real = 0.0;
                    for (j, (i, kj)) in key.iter().take(len).enumerate() {
                        if *kj > top {
                            top = *kj;
                            pick = Some((j, *i));
                        }
                    }
                    let Some((j, i)) = pick else { break };
                    if let Some(entry) = key.get_mut(j) {
                        entry.1 = 0.0;
                    }
                    let (Some(row), Some(oi)) = (NORMALS.get(i), o.get(i)) else { break };
                    let mut w = *row;
                    let mut coef = [0.0; N_VARS];
                    for ((cc, vc), dc) in coef.iter_mut().zip(&v).zip(&dd).take(rank) {
                        *cc = dot(&w, vc) / dc;
                        for (wk, vk) in w.iter_mut().zip(vc) {
                            *wk -= *cc * vk;
                        }
                    }
                    let norm = dot(&w, &w);
                    if norm <= TOL_DEP_SQ {
                        // Dependent on `B`: stays in `others` (it may carry a multiplier).
                        continue;
                    }
                    coef[rank] = 1.0;
                    u[rank] = coef;
                    v[rank] = w;
                    dd[rank] = norm;
                    rows[rank] = *row;
                    offsets[rank] = *oi;
                    taken[rank] = j;
                    if let Some(flag) = in_b.get_mut(j) {
                        *flag = true;
                    }
                    rank += 1;
                }
                if rank == 0 {
                    return None;
                }
                // `h = D^-1 U^-1 (rows q - offsets)`, `z = q - sum_r h_r v_r`, `mu = U^-T h`.
                let mut h = [0.0; N_VARS];
                for r in 0..N_VARS {
                    let mut acc = dot(&rows[r], q) - offsets[r];
                    for c in 0..r {
                        acc -= u[r][c] * h[c];
                    }
                    h[r] = acc;
                }
                for r in 0..N_VARS {
                    h[r] /= dd[r];
                }
                let mut z = *q;
                for r in 0..N_VARS {
                    for k in 0..N_VARS {
                        z[k] -= h[r] * v[r][k];
                    }
                }
                if !z.iter().all(|x| x.is_finite()) {
                    return None;
                }
                // One step of iterative refinement: the rows of `B` miss their offsets at `z` by
                // rounding, amplified where they are nearly parallel.
                let mut dh = [0.0; N_VARS];
                for r in 0..N_VARS {
                    let mut acc = dot(&rows[r], &z) - offsets[r];
                    for c in 0..r {
                        acc -= u[r][c] * dh[c];
                    }
                    dh[r] = acc;
                }
                for r in 0..N_VARS {
                    dh[r] /= dd[r];
                    h[r] += dh[r];
                }
                for r in 0..N_VARS {
                    for k in 0..N_VARS {
                        z[k] -= dh[r] * v[r][k];
                    }
                }
                let mut mu = h;
                back_substitute(&u, &mut mu);
                let mut extra = [0.0; N_VARS];
                if mu.iter().any(|m| *m < -POLISH_DUAL_TOL) {
                    // `extra` = sum of `l_j a_j` over the rows of `W` neither in `B` nor dropped
                    // that are tight at `z`.
                    let mut degenerate = false;
                    for ((i, li), inb) in base.iter().zip(&in_b).take(len) {
                        if *li > 0.0 && !*inb {
                            let (Some(row), Some(oi)) = (NORMALS.get(*i), o.get(*i)) else { continue };
                            let violation = dot(row, &z) - oi;
                            if abs(violation) <= POLISH_TOL {
                                degenerate = true;
                                for k in 0..N_VARS {
                                    extra[k] += li * row[k];
                                }
                            }
                        }
                    }
                    let mut carried = mu;
                    if degenerate {
                        // `mu - U^-T D^-1 V extra`: the multipliers of `B` once `extra` is carried.
                        let mut e = [0.0; N_VARS];
                        for ((er, vr), dr) in e.iter_mut().zip(&v).zip(&dd).take(rank) {
                            *er = dot(vr, &extra) / dr;
                        }
                        back_substitute(&u, &mut e);
                        for r in 0..N_VARS {
                            carried[r] -= e[r];
                        }
                    }
                    if !degenerate || carried.iter().any(|m| *m < -POLISH_DUAL_TOL) {
                        // Drop the row of the most negative multiplier and try again.
                        let mut worst = 0;
                        let mut lowest = mu[0];
                        for (r, m) in mu.iter().enumerate().take(rank).skip(1) {
                            if *m < lowest {
                                lowest = *m;
                                worst = r;
                            }
                        }
                        if let Some(entry) = taken.get(worst).and_then(|j| base.get_mut(*j)) {
                            entry.1 = 0.0;
                        }
                        continue;
                    }
                    mu = carried;
                }
                // Every row holds, the rows of `B` are tight, stationarity.
                for (row, oi) in NORMALS.iter().zip(o) {
                    if dot(row, &z) - oi > POLISH_TOL {
                        return None;
                    }
                }
                let mut station = extra;
                for r in 0..N_VARS {
                    if abs(dot(&rows[r], &z) - offsets[r]) > POLISH_TOL {
                        return None;
                    }
                    for k in 0..N_VARS {
                        station[k] += mu[r] * rows[r][k];
                    }
                }
                for k in 0..N_VARS {
                    if abs(z[k] - q[k] + station[k]) > POLISH_DUAL_TOL {
                        return None;
                    }
                }
                return Some(z);
            }
            None
        }

        /// `x = U^-T x` for the unit lower triangular `u` of [`polish`].
        #[allow(clippy::needless_range_loop)]
        fn back_substitute(u: &[[Real; N_VARS]; N_VARS], x: &mut [Real; N_VARS]) {
            for r in (0..N_VARS).rev() {
                let mut acc = x[r];
                for c in r + 1..N_VARS {
                    acc -= u[c][r] * x[c];
                }
                x[r] = acc;
            }
        }

        /// Largest step `a <= limit` with `s + a ds >= 0` and `l + a dl >= 0` (`s, l > 0`): the
        /// smallest `-v / dv` over the entries with `v + limit dv < 0` (so `dv < 0`), else
        /// `limit`. The two running minima are independent, so the divisions overlap.
        fn max_step(
            limit: Real,
            s: &[Real; N_CONSTRAINTS],
            ds: &[Real; N_CONSTRAINTS],
            l: &[Real; N_CONSTRAINTS],
            dl: &[Real; N_CONSTRAINTS],
        ) -> Real {
            let mut a_s = limit;
            let mut a_l = limit;
            for (((si, dsi), li), dli) in s.iter().zip(ds).zip(l).zip(dl) {
                if si + limit * dsi < 0.0 {
                    let t = -si / dsi;
                    a_s = if t < a_s { t } else { a_s };
                }
                if li + limit * dli < 0.0 {
                    let t = -li / dli;
                    a_l = if t < a_l { t } else { a_l };
                }
            }
            if a_l < a_s { a_l } else { a_s }
        }

        /// The steps `ds = -r_p - N dz` and `dl = -(rc + l ds) / s` of one Newton direction,
        /// with `rc` given as `l + (rc - s l) / s`'s parts: `dl = -l - d ds - c`, where `c` is
        /// `(rc - s l) / s` (zero for the predictor).
        fn steps(
            dz: &[Real; N_VARS],
            r_p: &[Real; N_CONSTRAINTS],
            l: &[Real; N_CONSTRAINTS],
            d: &[Real; N_CONSTRAINTS],
            c: &[Real; N_CONSTRAINTS],
            ds: &mut [Real; N_CONSTRAINTS],
            dl: &mut [Real; N_CONSTRAINTS],
        ) {
            for ((((((row, rpi), li), di), ci), dsi), dli) in NORMALS
                .iter()
                .zip(r_p)
                .zip(l)
                .zip(d)
                .zip(c)
                .zip(ds.iter_mut())
                .zip(dl.iter_mut())
            {
                *dsi = -rpi - dot(row, dz);
                *dli = -li - di * *dsi - ci;
            }
        }

        /// Mehrotra's predictor-corrector iterations for `min |z - q|^2 / 2` subject to
        /// `N z + s = o`, `s >= 0`, with a polish (see [`polish`]) before every step after the
        /// first, at most [`MAX_ITERATIONS`] steps. Returns
        /// the status, the Newton steps taken, `z` (the polished point or the iterate that met
        /// the stopping rule, with status `Solved`) and, for the other statuses, the rows
        /// the crossover starts from.
        #[allow(clippy::too_many_lines)]
        fn interior_point(q: &[Real; N_VARS], o: &[Real; N_CONSTRAINTS]) -> (Status, u32, [Real; N_VARS], ([usize; N_VARS], usize)) {
            let mut k = START_FACTORS;
            let mut s = [0.0; N_CONSTRAINTS];
            let mut l = [0.0; N_CONSTRAINTS];
            // Start: the least-squares point of |z - q|^2 + |N z - o|^2, then slacks and
            // multipliers shifted to be positive and balanced (Mehrotra's heuristic).
            let mut z = columns_times(o);
            for (zk, qk) in z.iter_mut().zip(q) {
                *zk += qk;
            }
            solve(&k, &mut z);
            let nz = rows_times(&z);
            for ((si, oi), ni) in s.iter_mut().zip(o).zip(&nz) {
                *si = oi - ni;
            }
            let mut lo = Real::INFINITY;
            let mut hi = Real::NEG_INFINITY;
            for v in &s {
                lo = if *v < lo { *v } else { lo };
                hi = if *v > hi { *v } else { hi };
            }
            let shift_s = if lo < 0.0 { -1.5 * lo } else { 0.0 };
            let shift_l = if hi > 0.0 { 1.5 * hi } else { 0.0 };
            for (si, li) in s.iter_mut().zip(&mut l) {
                *li = shift_l - *si;
                *si += shift_s;
            }
            let mut sl: Real = 0.0;
            let mut sum_s: Real = 0.0;
            let mut sum_l: Real = 0.0;
            for (si, li) in s.iter().zip(&l) {
                sl += si * li;
                sum_s += si;
                sum_l += li;
            }
            let grow_s = 0.5 * sl / sum_l;
            let grow_l = 0.5 * sl / sum_s;
            for (si, li) in s.iter_mut().zip(&mut l) {
                *si += grow_s;
                *li += grow_l;
                if si.is_nan() || *si < FLOOR {
                    *si = FLOOR;
                }
                if li.is_nan() || *li < FLOOR {
                    *li = FLOOR;
                }
            }
            let mut r_p = [0.0; N_CONSTRAINTS];
            let mut d = [0.0; N_CONSTRAINTS];
            let mut inv_s = [0.0; N_CONSTRAINTS];
            let mut c;
            let mut ds = [0.0; N_CONSTRAINTS];
            let mut dl = [0.0; N_CONSTRAINTS];
            let mut iterations: u32 = 0;
            // The guessed active set of the last polish that failed, when it had at most
            // `N_VARS` rows: the same guess again gives the same point (up to rounding), so it
            // is not tried again.
            let mut failed = [false; N_CONSTRAINTS];
            let mut skip_same = false;
            loop {
                // The last step's guess goes to the crossover, whose warm start does what the
                // polish would.
                if iterations >= MAX_ITERATIONS {
                    return (Status::MaxIterations, iterations, z, crossover_rows(&s, &l));
                }
                // The polish runs after the first step: at the start the guess is rarely right.
                if iterations > 0 {
                    let (in_w, count) = guess(&s, &l);
                    if count <= POLISH_MAX_ROWS && !(skip_same && in_w == failed) {
                        if let Some(exact) = polish(q, o, &in_w, &l) {
                            return (Status::Solved, iterations, exact, ([0; N_VARS], 0));
                        }
                        failed = in_w;
                        skip_same = count <= N_VARS;
                    }
                }
                // One pass over the rows: r_p = N z + s - o, the gap s . l, N^T l, d = l / s,
                // the entries of N^T diag(d) N and N^T t for the predictor's t = d r_p - l.
                let mut gap: Real = 0.0;
                let mut res_p: Real = 0.0;
                let mut nl = [0.0; N_VARS];
                let mut nt = [0.0; N_VARS];
                let mut g = [0.0; N_PAIRS];
                for (((((((row, products), si), li), oi), rpi), di), isi) in NORMALS
                    .iter()
                    .zip(&PRODUCTS)
                    .zip(&s)
                    .zip(&l)
                    .zip(o)
                    .zip(&mut r_p)
                    .zip(&mut d)
                    .zip(&mut inv_s)
                {
                    *rpi = dot(row, &z) + si - oi;
                    gap += si * li;
                    res_p = res_p.max(abs(*rpi));
                    *isi = 1.0 / si;
                    *di = li * *isi;
                    let t = *di * *rpi - li;
                    for ((nlk, ntk), a) in nl.iter_mut().zip(&mut nt).zip(row) {
                        *nlk += a * li;
                        *ntk += a * t;
                    }
                    for (gp, pp) in g.iter_mut().zip(products) {
                        *gp += pp * *di;
                    }
                }
                // r_d = z - q + N^T l.
                let mut r_d = [0.0; N_VARS];
                let mut res_d: Real = 0.0;
                for (((rd, zk), qk), nlk) in r_d.iter_mut().zip(&z).zip(q).zip(&nl) {
                    *rd = zk - qk + nlk;
                    res_d = res_d.max(abs(*rd));
                }
                if res_p <= TOL_PRIMAL && res_d <= TOL_DUAL && gap <= TOL_GAP {
                    return (Status::Solved, iterations, z, ([0; N_VARS], 0));
                }
                iterations += 1;
                factor_pairs(&g, &mut k);
                // Predictor: the affine-scaling direction.
                let mut dz = [0.0; N_VARS];
                for ((v, rd), ntk) in dz.iter_mut().zip(&r_d).zip(&nt) {
                    *v = -rd - ntk;
                }
                solve(&k, &mut dz);
                c = [0.0; N_CONSTRAINTS];
                steps(&dz, &r_p, &l, &d, &c, &mut ds, &mut dl);
                let a = max_step(1.0, &s, &ds, &l, &dl);
                let mut gap_aff: Real = 0.0;
                for (((si, dsi), li), dli) in s.iter().zip(&ds).zip(&l).zip(&dl) {
                    gap_aff += (si + a * dsi) * (li + a * dli);
                }
                let mu = gap * INV_M;
                let ratio = gap_aff / gap;
                let sigma = ratio * ratio * ratio;
                // Corrector: centring plus the second-order term, c = (ds dl - sigma mu) / s.
                let target = sigma * mu;
                let mut nc = [0.0; N_VARS];
                for ((((row, ci), dsi), dli), isi) in NORMALS.iter().zip(&mut c).zip(&ds).zip(&dl).zip(&inv_s) {
                    *ci = (dsi * dli - target) * isi;
                    for (nck, a) in nc.iter_mut().zip(row) {
                        *nck += a * *ci;
                    }
                }
                for ((v, rd), (ntk, nck)) in dz.iter_mut().zip(&r_d).zip(nt.iter().zip(&nc)) {
                    *v = -rd - (ntk - nck);
                }
                solve(&k, &mut dz);
                steps(&dz, &r_p, &l, &d, &c, &mut ds, &mut dl);
                let a = ETA * max_step(STEP_LIMIT, &s, &ds, &l, &dl);
                let step = if a < 1.0 { a } else { 1.0 };
                if !dz.iter().all(|v| v.is_finite()) {
                    return (Status::NumericalError, iterations, z, crossover_rows(&s, &l));
                }
                axpy(&mut z, step, &dz);
                axpy(&mut s, step, &ds);
                axpy(&mut l, step, &dl);
            }
        }

        /// The active set the iterate points at, and its size: the rows with `l > s` or, when
        /// there are none (every multiplier below its slack: the input is barely outside `P`,
        /// near a face whose multipliers are all about zero), the rows whose `l / s` is within
        /// [`GUESS_RATIO`] of the largest.
        fn guess(s: &[Real; N_CONSTRAINTS], l: &[Real; N_CONSTRAINTS]) -> ([bool; N_CONSTRAINTS], usize) {
            let mut in_w = [false; N_CONSTRAINTS];
            let mut count = 0usize;
            for ((wi, si), li) in in_w.iter_mut().zip(s).zip(l) {
                *wi = li > si;
                count += usize::from(*wi);
            }
            if count == 0 {
                let mut d_max: Real = 0.0;
                for (si, li) in s.iter().zip(l) {
                    let d = li / si;
                    d_max = if d > d_max { d } else { d_max };
                }
                let bar = GUESS_RATIO * d_max;
                for ((wi, si), li) in in_w.iter_mut().zip(s).zip(l) {
                    *wi = *li >= bar * si;
                    count += usize::from(*wi);
                }
            }
            (in_w, count)
        }

        /// The working set the crossover starts from: the row of the [`guess`] with the largest
        /// multiplier, if any (one row: the other rows guessed after a step are often wrong,
        /// and the dual iterations would spend an iteration dropping each).
        fn crossover_rows(s: &[Real; N_CONSTRAINTS], l: &[Real; N_CONSTRAINTS]) -> ([usize; N_VARS], usize) {
            let (in_w, _) = guess(s, l);
            let mut top: Real = 0.0;
            let mut pick = None;
            for (i, (wi, li)) in in_w.iter().zip(l).enumerate() {
                if *wi && *li > top {
                    top = *li;
                    pick = Some(i);
                }
            }
            let mut rows = [0usize; N_VARS];
            match (pick, rows.first_mut()) {
                (Some(i), Some(first)) => {
                    *first = i;
                    (rows, 1)
                }
                _ => (rows, 0),
            }
        }

        #problem
        #common
        #dual
    }
}
