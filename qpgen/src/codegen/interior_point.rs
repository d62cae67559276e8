//! The primal-dual interior-point solver (Mehrotra predictor-corrector).
//!
//! In solver coordinates `z = sqrt(W) (x - c)` (unit rows `N`, offsets `o > 0`) the projection
//! is `min |z - z0|^2 / 2` subject to `N z + s = o`, `s >= 0`. Each call first scales the
//! problem by `1 / (SCALE + |z0|)`, so that every quantity is at most about 1 and the stopping
//! tolerances are absolute. The Newton system reduces to `(I + N^T diag(lambda / s) N) dz = r`,
//! an `n x n` positive definite system, factored as `L D L^T` (no square roots) by one rank-one
//! update of the identity per row: every update adds a positive term, so the pivots stay exact
//! to rounding however large `lambda / s` grows. For `n <= 8` the factorisation and the
//! triangular solves are emitted as straight-line code.
//!
//! [`crate::math::simulate::Mirror::interior_point`] is the same algorithm in the generator:
//! keep the two in step.

use proc_macro2::TokenStream;
use quote::quote;

use super::{lit, matrix, show, vector};
use crate::math::simulate::{inv_rows, pullback, IpmParams};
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
    vec![
        format!(
            " Method: interior-point, scalar `{}`, at most {} iterations.",
            data.scalar.name(),
            data.max_iterations
        ),
        String::new(),
        " # Contract".into(),
        String::new(),
        format!(" For every input, NaN and infinities included, [`Solver::project`]({module}::Solver::project) returns a point `x`"),
        format!(" that satisfies every row within [`FEAS_TOL`]({module}::FEAS_TOL), and a [`Status`]({module}::Status). With status `Solved`"),
        " the iterate met the stopping rule in coordinates scaled by `1 / (SCALE + |z0|)`, where `|z0|` is the max-norm distance of".into(),
        format!(
            " the input from [`SAFE_POINT`]({module}::SAFE_POINT) in solver coordinates and `SCALE` = {}: primal residual at most {},",
            show(s, data.scale), show(s, p.tol_primal)
        ),
        format!(
            " dual residual at most {} and duality gap at most {}. Inputs farther than {} are first moved towards",
            show(s, p.tol_dual), show(s, p.tol_gap), show(s, data.input_limit)
        ),
        " the safe point to that distance. An interior-point method is accurate to a tolerance, not".into(),
        " exact: see the worst-case and accuracy figures of the generator.".into(),
    ]
}

/// `L D L^T` of `I + N^T diag(d) N` by rank-one updates, into `k` (`L` below the diagonal, `D`
/// on it), as straight-line code over the columns for each row.
fn factor_body(n: usize) -> TokenStream {
    if n > UNROLL_MAX {
        return quote! {
            for (row, di) in NORMALS.iter().zip(d) {
                let mut w = *row;
                let mut alpha = *di;
                for j in 0..N_VARS {
                    let p = w[j];
                    let dj = k[j][j];
                    let dnew = dj + alpha * p * p;
                    let t = alpha / dnew;
                    let beta = p * t;
                    alpha = dj * t;
                    k[j][j] = dnew;
                    for r in j + 1..N_VARS {
                        w[r] -= p * k[r][j];
                        k[r][j] += beta * w[r];
                    }
                }
            }
        };
    }
    let columns = (0..n).map(|jj| {
        let j = idx(jj);
        let rows = (jj + 1..n).map(|r| {
            let r = idx(r);
            quote! {
                w[#r] -= p * k[#r][#j];
                k[#r][#j] += beta * w[#r];
            }
        });
        if jj + 1 == n {
            // The last column: only its pivot changes.
            return quote! {
                {
                    let p = w[#j];
                    k[#j][#j] += alpha * p * p;
                }
            };
        }
        quote! {
            {
                let p = w[#j];
                let dj = k[#j][#j];
                let dnew = dj + alpha * p * p;
                let t = alpha / dnew;
                let beta = p * t;
                alpha = dj * t;
                k[#j][#j] = dnew;
                #(#rows)*
            }
        }
    });
    let mutable_w = if n > 1 {
        quote! { let mut w = *row; }
    } else {
        quote! { let w = *row; }
    };
    let mutable_alpha = if n > 1 {
        quote! { let mut alpha = *di; }
    } else {
        quote! { let alpha = *di; }
    };
    quote! {
        for (row, di) in NORMALS.iter().zip(d) {
            #mutable_w
            #mutable_alpha
            #(#columns)*
        }
    }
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
#[allow(clippy::too_many_lines)]
pub(super) fn solver(data: &SolverData) -> TokenStream {
    let s = data.scalar;
    let p = IpmParams::for_scalar(s);
    let normals = matrix(s, &data.normals);
    let columns: Vec<Vec<f64>> = (0..data.n)
        .map(|k| data.normals.iter().map(|row| row[k]).collect())
        .collect();
    let normals_t = matrix(s, &columns);
    let offsets = vector(s, &data.offsets);
    let neg: Vec<f64> = data.offsets.iter().map(|v| -v).collect();
    let neg_offsets = vector(s, &neg);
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
    let inv_tol = vector(s, &p.inv_tol);
    let inv_m = lit(s, crate::math::solver_data::round(s, inv_rows(data.m)));
    let pullback = lit(s, pullback(s));
    let factor = factor_body(data.n);
    let solve = solve_body(data.n);
    let real_doc = match s {
        Scalar::F32 => "f32",
        Scalar::F64 => "f64",
    };
    let tol_doc = format!(
        " Stopping rule (scaled coordinates, `{real_doc}`): primal residual `N z + s - o`, max norm."
    );

    let (weight_consts, to_solver, from_solver) = match (&data.sqrt_w, &data.inv_sqrt_w) {
        (Some(w), Some(inv)) => {
            let w = vector(s, w);
            let inv = vector(s, inv);
            (
                quote! {
                    /// `sqrt(W)`, with the weights scaled so that the largest is 1.
                    const SQRT_W: [Real; N_VARS] = #w;
                    /// `1 / sqrt(W)`.
                    const INV_SQRT_W: [Real; N_VARS] = #inv;
                },
                quote! {
                    for (((z, yi), ci), wi) in z0.iter_mut().zip(y).zip(&SAFE_POINT).zip(&SQRT_W) {
                        *z = (yi - ci) * wi;
                    }
                },
                quote! {
                    let mut out = SAFE_POINT;
                    for ((o, zi), wi) in out.iter_mut().zip(&z).zip(&INV_SQRT_W) {
                        *o += zi * wi;
                    }
                },
            )
        }
        _ => (
            TokenStream::new(),
            quote! {
                for ((z, yi), ci) in z0.iter_mut().zip(y).zip(&SAFE_POINT) {
                    *z = yi - ci;
                }
            },
            quote! {
                let mut out = SAFE_POINT;
                for (o, zi) in out.iter_mut().zip(&z) {
                    *o += zi;
                }
            },
        ),
    };

    quote! {
        /// Rows in solver coordinates `z = sqrt(W) (x - SAFE_POINT)`, unit length.
        const NORMALS: [[Real; N_VARS]; N_CONSTRAINTS] = #normals;
        /// [`NORMALS`] by columns (the products with `N` run over the rows and vectorise).
        const NORMALS_T: [[Real; N_CONSTRAINTS]; N_VARS] = #normals_t;
        /// Right-hand sides in solver coordinates (distances of the safe point to the facets).
        const OFFSETS: [Real; N_CONSTRAINTS] = #offsets;
        /// `-OFFSETS`, the start of the row scan.
        const NEG_OFFSETS: [Real; N_CONSTRAINTS] = #neg_offsets;
        #weight_consts
        /// The polytope's length scale: the largest distance from the safe point to a facet plane (solver coordinates).
        pub const SCALE: Real = #scale;
        /// Inputs farther than this (max norm, solver coordinates) are moved towards the safe point.
        pub const INPUT_LIMIT: Real = #input_limit;
        /// Iteration limit of one call (Newton steps).
        pub const MAX_ITERATIONS: u32 = #max_iterations;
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
        /// `1 / TOL_PRIMAL`, `1 / TOL_DUAL`, `1 / TOL_GAP`: an iterate's stopping-rule ratio
        /// (at most 1 when it stops) is the largest of its three measures times these.
        const INV_TOL: [Real; 3] = #inv_tol;
        /// `1 / N_CONSTRAINTS`.
        const INV_M: Real = #inv_m;
        /// Factor applied when pulling a point back into the polytope, to absorb rounding.
        const PULLBACK: Real = #pullback;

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
            if !y.iter().all(|v| v.is_finite()) {
                return Solution { x: SAFE_POINT, status: Status::InvalidInput, iterations: 0 };
            }
            let mut z0 = [0.0; N_VARS];
            #to_solver
            let mut norm: Real = 0.0;
            for v in &z0 {
                norm = norm.max(abs(*v));
            }
            if norm > INPUT_LIMIT {
                let shrink = INPUT_LIMIT / norm;
                for v in &mut z0 {
                    *v *= shrink;
                }
                norm = INPUT_LIMIT;
            }
            if most_violated(&z0) <= 0.0 {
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
            let (status, iterations, mut z) = interior_point(&q, &o);
            for v in &mut z {
                *v *= mag;
            }
            let status = make_feasible(&mut z, status);
            #from_solver
            Solution { x: out, status, iterations }
        }

        /// Absolute value (`core` has no `abs` for floats on every toolchain we support).
        fn abs(v: Real) -> Real {
            if v < 0.0 { -v } else { v }
        }

        /// Dot product of two vectors of length `N_VARS`.
        fn dot(a: &[Real; N_VARS], b: &[Real; N_VARS]) -> Real {
            let mut acc = 0.0;
            for (x, y) in a.iter().zip(b) {
                acc += x * y;
            }
            acc
        }

        /// Dot product of two vectors of length `N_CONSTRAINTS`.
        fn dot_rows(a: &[Real; N_CONSTRAINTS], b: &[Real; N_CONSTRAINTS]) -> Real {
            let mut acc = 0.0;
            for (x, y) in a.iter().zip(b) {
                acc += x * y;
            }
            acc
        }

        /// `y += alpha x` (any length).
        fn axpy<const K: usize>(y: &mut [Real; K], alpha: Real, x: &[Real; K]) {
            for (yi, xi) in y.iter_mut().zip(x) {
                *yi += alpha * xi;
            }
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

        /// `N^T w`.
        fn columns_times(w: &[Real; N_CONSTRAINTS]) -> [Real; N_VARS] {
            let mut out = [0.0; N_VARS];
            for (o, column) in out.iter_mut().zip(&NORMALS_T) {
                *o = dot_rows(column, w);
            }
            out
        }

        /// The largest row violation `normal . z - offset` (negative inside; negative
        /// infinity when no row compares, e.g. NaN).
        fn most_violated(z: &[Real; N_VARS]) -> Real {
            let mut violations = NEG_OFFSETS;
            for (column, zk) in NORMALS_T.iter().zip(z) {
                for (v, a) in violations.iter_mut().zip(column) {
                    *v += a * zk;
                }
            }
            let mut largest = Real::NEG_INFINITY;
            for v in &violations {
                largest = if *v > largest { *v } else { largest };
            }
            largest
        }

        /// Factors `I + N^T diag(d) N = L D L^T` into `k` (`L` below the diagonal, `D` on it)
        /// by one rank-one update of the identity per row (no square roots; every update adds a
        /// positive term, so no pivot loses accuracy to cancellation). False on NaN.
        fn factor(d: &[Real; N_CONSTRAINTS], k: &mut [[Real; N_VARS]; N_VARS]) -> bool {
            *k = [[0.0; N_VARS]; N_VARS];
            for (i, row) in k.iter_mut().enumerate() {
                if let Some(v) = row.get_mut(i) {
                    *v = 1.0;
                }
            }
            #factor
            let mut ok = true;
            for (i, row) in k.iter().enumerate() {
                ok &= row.get(i).is_some_and(|v| *v >= PIVOT_MIN);
            }
            ok
        }

        /// Solves `L D L^T x = b` in place with the factors of [`factor`].
        fn solve(k: &[[Real; N_VARS]; N_VARS], x: &mut [Real; N_VARS]) {
            #solve
        }

        /// The iterate and the scratch of the Newton steps (all in scaled coordinates).
        struct Work {
            /// Slacks `s = o - N z` (kept positive).
            s: [Real; N_CONSTRAINTS],
            /// Multipliers (kept positive).
            l: [Real; N_CONSTRAINTS],
            /// `1 / s`.
            inv_s: [Real; N_CONSTRAINTS],
            /// Primal residual `N z + s - o`.
            r_p: [Real; N_CONSTRAINTS],
            /// Dual residual `z - q + N^T l`.
            r_d: [Real; N_VARS],
            /// Complementarity target of the step.
            rc: [Real; N_CONSTRAINTS],
            /// Factors of the reduced Newton matrix.
            k: [[Real; N_VARS]; N_VARS],
            /// Step in `z`.
            dz: [Real; N_VARS],
            /// Step in `s`.
            ds: [Real; N_CONSTRAINTS],
            /// Step in `l`.
            dl: [Real; N_CONSTRAINTS],
        }

        impl Work {
            /// The Newton step for the complementarity target `rc`, from the reduced system
            /// `(I + N^T diag(l / s) N) dz = -r_d - N^T ((l r_p - rc) / s)`.
            fn direction(&mut self) {
                let mut t = [0.0; N_CONSTRAINTS];
                for ((((ti, li), rpi), rci), isi) in t.iter_mut().zip(&self.l).zip(&self.r_p).zip(&self.rc).zip(&self.inv_s) {
                    *ti = (li * rpi - rci) * isi;
                }
                let mut dz = columns_times(&t);
                for (v, rd) in dz.iter_mut().zip(&self.r_d) {
                    *v = -rd - *v;
                }
                solve(&self.k, &mut dz);
                self.dz = dz;
                let ndz = rows_times(&self.dz);
                for ((dsi, rpi), ni) in self.ds.iter_mut().zip(&self.r_p).zip(&ndz) {
                    *dsi = -rpi - ni;
                }
                for ((((dli, rci), li), dsi), isi) in self.dl.iter_mut().zip(&self.rc).zip(&self.l).zip(&self.ds).zip(&self.inv_s) {
                    *dli = -(rci + li * dsi) * isi;
                }
            }

            /// Largest step (at most `limit`) that keeps `s` and `l` non-negative.
            fn max_step(&self, limit: Real) -> Real {
                let mut a = limit;
                for (v, dv) in self.s.iter().zip(&self.ds).chain(self.l.iter().zip(&self.dl)) {
                    if *dv < 0.0 {
                        let t = -v / dv;
                        if t < a {
                            a = t;
                        }
                    }
                }
                a
            }
        }

        /// Mehrotra's predictor-corrector iterations for `min |z - q|^2 / 2` subject to
        /// `N z + s = o`, `s >= 0`. Returns the status, the Newton steps taken and `z`: the last iterate when it stops, else the one closest to the stopping rule.
        fn interior_point(q: &[Real; N_VARS], o: &[Real; N_CONSTRAINTS]) -> (Status, u32, [Real; N_VARS]) {
            let mut w = Work {
                s: [0.0; N_CONSTRAINTS],
                l: [0.0; N_CONSTRAINTS],
                inv_s: [0.0; N_CONSTRAINTS],
                r_p: [0.0; N_CONSTRAINTS],
                r_d: [0.0; N_VARS],
                rc: [0.0; N_CONSTRAINTS],
                k: [[0.0; N_VARS]; N_VARS],
                dz: [0.0; N_VARS],
                ds: [0.0; N_CONSTRAINTS],
                dl: [0.0; N_CONSTRAINTS],
            };
            // Start: the least-squares point of |z - q|^2 + |N z - o|^2, then slacks and
            // multipliers shifted to be positive and balanced (Mehrotra's heuristic).
            if !factor(&[1.0; N_CONSTRAINTS], &mut w.k) {
                return (Status::NumericalError, 0, [0.0; N_VARS]);
            }
            let mut z = columns_times(o);
            for (zk, qk) in z.iter_mut().zip(q) {
                *zk += qk;
            }
            solve(&w.k, &mut z);
            let nz = rows_times(&z);
            for ((si, oi), ni) in w.s.iter_mut().zip(o).zip(&nz) {
                *si = oi - ni;
            }
            let mut lo = Real::INFINITY;
            let mut hi = Real::NEG_INFINITY;
            for v in &w.s {
                lo = if *v < lo { *v } else { lo };
                hi = if *v > hi { *v } else { hi };
            }
            let shift_s = if lo < 0.0 { -1.5 * lo } else { 0.0 };
            let shift_l = if hi > 0.0 { 1.5 * hi } else { 0.0 };
            for (si, li) in w.s.iter_mut().zip(&mut w.l) {
                *li = shift_l - *si;
                *si += shift_s;
            }
            let mut sl: Real = 0.0;
            let mut sum_s: Real = 0.0;
            let mut sum_l: Real = 0.0;
            for (si, li) in w.s.iter().zip(&w.l) {
                sl += si * li;
                sum_s += si;
                sum_l += li;
            }
            let grow_s = 0.5 * sl / sum_l;
            let grow_l = 0.5 * sl / sum_s;
            for (si, li) in w.s.iter_mut().zip(&mut w.l) {
                *si += grow_s;
                *li += grow_l;
                if si.is_nan() || *si < FLOOR {
                    *si = FLOOR;
                }
                if li.is_nan() || *li < FLOOR {
                    *li = FLOOR;
                }
            }
            let mut iterations: u32 = 0;
            // The iterate closest to the stopping rule, returned when the iterations fail.
            let mut best = Real::INFINITY;
            let mut best_z = z;
            loop {
                // Residuals r_d = z - q + N^T l and r_p = N z + s - o, and the gap s . l.
                w.r_d = columns_times(&w.l);
                for ((rd, zk), qk) in w.r_d.iter_mut().zip(&z).zip(q) {
                    *rd += zk - qk;
                }
                let nz = rows_times(&z);
                for (((rp, ni), si), oi) in w.r_p.iter_mut().zip(&nz).zip(&w.s).zip(o) {
                    *rp = ni + si - oi;
                }
                let mut gap: Real = 0.0;
                let mut res_p: Real = 0.0;
                let mut res_d: Real = 0.0;
                for ((si, li), rp) in w.s.iter().zip(&w.l).zip(&w.r_p) {
                    gap += si * li;
                    res_p = res_p.max(abs(*rp));
                }
                for v in &w.r_d {
                    res_d = res_d.max(abs(*v));
                }
                if res_p <= TOL_PRIMAL && res_d <= TOL_DUAL && gap <= TOL_GAP {
                    return (Status::Solved, iterations, z);
                }
                let ratio = (res_p * INV_TOL[0]).max(res_d * INV_TOL[1]).max(gap * INV_TOL[2]);
                if ratio < best {
                    best = ratio;
                    best_z = z;
                }
                if iterations >= MAX_ITERATIONS {
                    return (Status::MaxIterations, iterations, best_z);
                }
                iterations += 1;
                let mut d = [0.0; N_CONSTRAINTS];
                for (((isi, di), si), li) in w.inv_s.iter_mut().zip(&mut d).zip(&w.s).zip(&w.l) {
                    *isi = 1.0 / si;
                    *di = li * *isi;
                }
                if !factor(&d, &mut w.k) {
                    return (Status::NumericalError, iterations, best_z);
                }
                // Predictor: the affine-scaling direction.
                for ((rc, si), li) in w.rc.iter_mut().zip(&w.s).zip(&w.l) {
                    *rc = si * li;
                }
                w.direction();
                let a = w.max_step(1.0);
                let mut gap_aff: Real = 0.0;
                for (((si, dsi), li), dli) in w.s.iter().zip(&w.ds).zip(&w.l).zip(&w.dl) {
                    gap_aff += (si + a * dsi) * (li + a * dli);
                }
                let mu = gap * INV_M;
                let ratio = gap_aff / gap;
                let sigma = ratio * ratio * ratio;
                // Corrector: centring plus the second-order term.
                let target = sigma * mu;
                for ((((rc, si), li), dsi), dli) in w.rc.iter_mut().zip(&w.s).zip(&w.l).zip(&w.ds).zip(&w.dl) {
                    *rc = si * li + dsi * dli - target;
                }
                w.direction();
                let a = ETA * w.max_step(STEP_LIMIT);
                let step = if a < 1.0 { a } else { 1.0 };
                if !w.dz.iter().all(|v| v.is_finite()) {
                    return (Status::NumericalError, iterations, best_z);
                }
                axpy(&mut z, step, &w.dz);
                axpy(&mut w.s, step, &w.ds);
                axpy(&mut w.l, step, &w.dl);
            }
        }

        /// Guarantees feasibility: a point violating a row by more than [`FEAS_TOL`] is pulled
        /// back along the segment to the safe point, and replaced by the safe point when even
        /// that fails.
        fn make_feasible(z: &mut [Real; N_VARS], status: Status) -> Status {
            if !z.iter().all(|v| v.is_finite()) {
                *z = [0.0; N_VARS];
                return Status::NumericalError;
            }
            if most_violated(z) <= FEAS_TOL {
                return status;
            }
            let mut t: Real = 1.0;
            for (normal, offset) in NORMALS.iter().zip(&OFFSETS) {
                let a = dot(normal, z);
                if a > *offset {
                    let ratio = offset / a;
                    if ratio < t {
                        t = ratio;
                    }
                }
            }
            t *= PULLBACK;
            for v in z.iter_mut() {
                *v *= t;
            }
            if most_violated(z) <= FEAS_TOL {
                status
            } else {
                *z = [0.0; N_VARS];
                Status::NumericalError
            }
        }
    }
}
