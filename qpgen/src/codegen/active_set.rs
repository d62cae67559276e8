//! The dual active-set solver (Goldfarb-Idnani for the identity Hessian).
//!
//! In solver coordinates `z = sqrt(W) (x - c)` every row is a unit normal and every offset is
//! positive, so `z = 0` (the safe point) is strictly feasible. The method starts from the
//! unconstrained minimiser `z0` (or from the previous call's active set), adds the most violated
//! row, and moves along the part of its normal orthogonal to the working rows, dropping rows
//! whose multiplier reaches zero. Working rows stay linearly independent; their orthogonal
//! basis is kept by Gram-Schmidt with reorthogonalisation, so no square roots are needed.

use proc_macro2::TokenStream;
use quote::quote;

use super::{lit, matrix, show, vector};
use crate::math::solver_data::SolverData;

/// Doc lines stating the method and the accuracy contract.
///
/// The lines document the module from outside, so links name the module: `module`.
pub(super) fn method_doc(data: &SolverData, module: &str) -> Vec<String> {
    vec![
        format!(
            " Method: active-set, scalar `{}`, at most {} iterations.",
            data.scalar.name(),
            data.max_iterations
        ),
        String::new(),
        " # Contract".into(),
        String::new(),
        format!(" For every input, NaN and infinities included, [`Solver::project`]({module}::Solver::project) returns a point `x`"),
        format!(" that satisfies every row within [`FEAS_TOL`]({module}::FEAS_TOL), and a [`Status`]({module}::Status). With status `Solved`"),
        " no row is violated by more than `TOL_REL (SCALE + |z0|)` before the final check, where `|z0|` is the max-norm distance of".into(),
        format!(
            " the input from [`SAFE_POINT`]({module}::SAFE_POINT) in solver coordinates, `TOL_REL` = {} and `SCALE` = {}; inputs farther than {}",
            show(data.scalar, data.tol_rel), show(data.scalar, data.scale), show(data.scalar, data.input_limit)
        ),
        " are first moved towards the safe point to that distance (the stated accuracy already exceeds".into(),
        " the polytope's size there).".into(),
    ]
}

/// The solver items: constants in solver coordinates, `Solver`, `project` and helpers.
#[allow(clippy::too_many_lines)]
pub(super) fn solver(data: &SolverData) -> TokenStream {
    let s = data.scalar;
    let normals = matrix(s, &data.normals);
    let columns: Vec<Vec<f64>> = (0..data.n)
        .map(|k| data.normals.iter().map(|row| row[k]).collect())
        .collect();
    let normals_t = matrix(s, &columns);
    let offsets = vector(s, &data.offsets);
    let neg: Vec<f64> = data.offsets.iter().map(|v| -v).collect();
    let neg_offsets = vector(s, &neg);
    let scale = lit(s, data.scale);
    let tol_rel = lit(s, data.tol_rel);
    let noise_rel = lit(s, data.noise_rel);
    let tol_dep_sq = lit(s, data.tol_dep_sq);
    let tol_dep_doc = format!(
        " A row whose part orthogonal to the working rows has a squared length below this \
         (`{}` squared) is dependent on them.",
        show(s, data.tol_dep)
    );
    let input_limit = lit(s, data.input_limit);
    let max_iterations = data.max_iterations;
    let pullback = lit(
        s,
        match s {
            crate::options::Scalar::F32 => 1.0 - 16.0 * f64::from(f32::EPSILON),
            crate::options::Scalar::F64 => 1.0 - 16.0 * f64::EPSILON,
        },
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

    let shared = shared_items(&quote::format_ident!("MAX_ITERATIONS"));
    quote! {
        /// Rows in solver coordinates `z = sqrt(W) (x - SAFE_POINT)`, unit length.
        const NORMALS: [[Real; N_VARS]; N_CONSTRAINTS] = #normals;
        /// [`NORMALS`] by columns, for the row scan (it vectorises over the rows).
        const NORMALS_T: [[Real; N_CONSTRAINTS]; N_VARS] = #normals_t;
        /// Right-hand sides in solver coordinates (distances of the safe point to the facets).
        const OFFSETS: [Real; N_CONSTRAINTS] = #offsets;
        /// `-OFFSETS`, the start of the row scan.
        const NEG_OFFSETS: [Real; N_CONSTRAINTS] = #neg_offsets;
        #weight_consts
        /// The polytope's length scale: the largest distance from the safe point to a facet plane (solver coordinates).
        pub const SCALE: Real = #scale;
        /// Relative stopping tolerance on the row violations.
        pub const TOL_REL: Real = #tol_rel;
        /// Rounding level of a row violation relative to `SCALE + |z0|`: a row that depends on
        /// the working rows and is violated by less than this counts as satisfied.
        const NOISE_REL: Real = #noise_rel;
        #[doc = #tol_dep_doc]
        const TOL_DEP_SQ: Real = #tol_dep_sq;
        /// Inputs farther than this (max norm, solver coordinates) are moved towards the safe point.
        pub const INPUT_LIMIT: Real = #input_limit;
        /// Iteration limit of one call.
        pub const MAX_ITERATIONS: u32 = #max_iterations;
        /// Factor applied when pulling a point back into the polytope, to absorb rounding.
        const PULLBACK: Real = #pullback;

        /// Projection solver with warm start: it remembers the active rows of its last call.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub struct Solver {
            /// Active rows of the last optimal solution.
            active: [usize; N_VARS],
            /// How many entries of `active` are in use.
            n_active: usize,
        }

        impl Default for Solver {
            fn default() -> Self {
                Self::new()
            }
        }

        impl Solver {
            /// A solver with no warm-start information.
            #[must_use]
            pub const fn new() -> Self {
                Solver { active: [0; N_VARS], n_active: 0 }
            }

            /// Forgets the warm-start information.
            pub fn reset(&mut self) {
                self.n_active = 0;
            }

            /// Indices of the rows active at the last optimal solution (empty after `Inside`).
            #[must_use]
            pub fn active_set(&self) -> &[usize] {
                self.active.get(..self.n_active).unwrap_or(&[])
            }

            /// Projects `y` onto the polytope, warm-started from the previous call.
            pub fn project(&mut self, y: &[Real; N_VARS]) -> Solution {
                if !y.iter().all(|v| v.is_finite()) {
                    self.reset();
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
                let first = most_violated(&z0);
                if first.violation <= 0.0 {
                    self.reset();
                    return Solution { x: *y, status: Status::Inside, iterations: 0 };
                }
                let mut ws = WorkingSet::EMPTY;
                let mut z = z0;
                let (status, iterations, last) =
                    solve_from(&mut ws, &mut z, SCALE + norm, first, &self.active, self.n_active);
                let status = make_feasible(&mut z, status, last);
                if status == Status::Solved {
                    self.active = ws.index;
                    self.n_active = ws.len;
                } else {
                    self.reset();
                }
                #from_solver
                Solution { x: out, status, iterations }
            }
        }

        /// Projects `y` onto the polytope from a cold start.
        #[must_use]
        pub fn project(y: &[Real; N_VARS]) -> Solution {
            Solver::new().project(y)
        }

        /// Absolute value (`core` has no `abs` for floats on every toolchain we support).
        fn abs(v: Real) -> Real {
            if v < 0.0 { -v } else { v }
        }

        /// Dot product.
        fn dot(a: &[Real; N_VARS], b: &[Real; N_VARS]) -> Real {
            let mut acc = 0.0;
            for (x, y) in a.iter().zip(b) {
                acc += x * y;
            }
            acc
        }

        /// `y += alpha x`.
        fn axpy(y: &mut [Real; N_VARS], alpha: Real, x: &[Real; N_VARS]) {
            for (yi, xi) in y.iter_mut().zip(x) {
                *yi += alpha * xi;
            }
        }

        #shared
    }
}

/// The items the active-set solver shares with the interior-point solver's crossover: the row
/// scan, the working set, the warm start, `solve_from`, the dual active-set iterations (at most `limit`, the
/// name of a `u32` constant) and `make_feasible`.
#[allow(clippy::too_many_lines)]
pub(super) fn shared_items(limit: &proc_macro2::Ident) -> TokenStream {
    quote! {
        /// The most violated row at a point (the first one on ties).
        #[derive(Clone, Copy)]
        struct Violation {
            /// Row index.
            index: usize,
            /// `normal . z - offset` (negative infinity when no row compares, e.g. NaN).
            violation: Real,
        }

        /// Finds the most violated row at `z`.
        fn most_violated(z: &[Real; N_VARS]) -> Violation {
            // Both loops run over all rows without branches, so they vectorise.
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
            let index = violations.iter().position(|v| *v == largest).unwrap_or(0);
            Violation { index, violation: largest }
        }

        /// Linearly independent working rows with their multipliers and an orthogonal basis
        /// of their span (Gram-Schmidt without normalisation: `v_i = basis_i + sum_{j<i} mu_ij basis_j`).
        #[derive(Clone, Copy)]
        struct WorkingSet {
            /// Number of rows.
            len: usize,
            /// Row indices.
            index: [usize; N_VARS],
            /// Row normals.
            normal: [[Real; N_VARS]; N_VARS],
            /// Row offsets.
            offset: [Real; N_VARS],
            /// Multipliers (non-negative).
            lambda: [Real; N_VARS],
            /// Orthogonal basis of the span of the rows.
            basis: [[Real; N_VARS]; N_VARS],
            /// Squared lengths of the basis vectors.
            basis_sq: [Real; N_VARS],
            /// Gram-Schmidt coefficients `mu[i][j]`, `j < i`.
            mu: [[Real; N_VARS]; N_VARS],
        }

        impl WorkingSet {
            /// No rows.
            const EMPTY: WorkingSet = WorkingSet {
                len: 0,
                index: [0; N_VARS],
                normal: [[0.0; N_VARS]; N_VARS],
                offset: [0.0; N_VARS],
                lambda: [0.0; N_VARS],
                basis: [[0.0; N_VARS]; N_VARS],
                basis_sq: [0.0; N_VARS],
                mu: [[0.0; N_VARS]; N_VARS],
            };

            /// Splits `v` into `(d, h)`: `d` orthogonal to the rows, and `v - d = sum h_i basis_i`.
            fn split(&self, v: &[Real; N_VARS]) -> ([Real; N_VARS], [Real; N_VARS]) {
                let mut d = *v;
                let mut h = [0.0; N_VARS];
                // Twice is enough: the second pass removes what rounding left of the first.
                for _ in 0..2 {
                    for ((hi, b), bsq) in h.iter_mut().zip(&self.basis).zip(&self.basis_sq).take(self.len) {
                        let c = dot(&d, b) / bsq;
                        *hi += c;
                        axpy(&mut d, -c, b);
                    }
                }
                (d, h)
            }

            /// Solves `M^T r = h` for the unit lower-triangular `M` of Gram-Schmidt
            /// coefficients: the coordinates of `sum h_i basis_i` on the rows.
            fn back_substitute(&self, h: &[Real; N_VARS]) -> [Real; N_VARS] {
                let mut r = *h;
                for i in (0..N_VARS).rev() {
                    if i < self.len {
                        let mut acc = r[i];
                        for (mu_j, rj) in self.mu.iter().zip(&r).take(self.len).skip(i + 1) {
                            acc -= mu_j[i] * rj;
                        }
                        r[i] = acc;
                    }
                }
                r
            }

            /// Appends a row given its split `(d, h)` against the current rows and `dd = |d|^2`.
            fn push(&mut self, index: usize, normal: &[Real; N_VARS], offset: Real, lambda: Real, split: (&[Real; N_VARS], Real, &[Real; N_VARS])) -> bool {
                let k = self.len;
                if k >= N_VARS {
                    return false;
                }
                let (d, dd, h) = split;
                self.index[k] = index;
                self.normal[k] = *normal;
                self.offset[k] = offset;
                self.lambda[k] = lambda;
                self.basis[k] = *d;
                self.basis_sq[k] = dd;
                self.mu[k] = *h;
                self.len = k + 1;
                true
            }

            /// Appends a row unless it is dependent on the current rows.
            fn try_add(&mut self, index: usize, normal: &[Real; N_VARS], offset: Real, lambda: Real) -> bool {
                let (d, h) = self.split(normal);
                let dd = dot(&d, &d);
                dd > TOL_DEP_SQ && self.push(index, normal, offset, lambda, (&d, dd, &h))
            }

            /// Removes the row at position `pos`. The basis of the rows before it stays; the
            /// rows after it are added again.
            fn remove(&mut self, pos: usize) {
                let old = *self;
                self.len = if pos < old.len { pos } else { old.len };
                for i in 0..N_VARS {
                    if i > pos && i < old.len {
                        self.try_add(old.index[i], &old.normal[i], old.offset[i], old.lambda[i]);
                    }
                }
            }

            /// Minimises `|z - z0|^2` on the rows' planes: sets the multipliers, returns `z`.
            fn solve_face(&mut self, z0: &[Real; N_VARS]) -> [Real; N_VARS] {
                // Gram matrix G = M diag(basis_sq) M^T; solve G lambda = normal z0 - offset.
                let mut q = [0.0; N_VARS];
                for i in 0..N_VARS {
                    if i < self.len {
                        let mut acc = dot(&self.normal[i], z0) - self.offset[i];
                        for (mu_ij, qj) in self.mu[i].iter().zip(&q).take(i) {
                            acc -= mu_ij * qj;
                        }
                        q[i] = acc;
                    }
                }
                for (qi, bsq) in q.iter_mut().zip(&self.basis_sq).take(self.len) {
                    *qi /= bsq;
                }
                self.lambda = self.back_substitute(&q);
                let mut z = *z0;
                for (l, normal) in self.lambda.iter().zip(&self.normal).take(self.len) {
                    axpy(&mut z, -l, normal);
                }
                z
            }
        }

        /// Rebuilds the previous active set in the empty `ws` and drops rows with negative
        /// multipliers until the minimiser on the remaining rows is dual feasible; `z` goes from
        /// the unconstrained minimiser to that minimiser (it stays put if nothing is left).
        fn warm_start(ws: &mut WorkingSet, z: &mut [Real; N_VARS], active: &[usize; N_VARS], n_active: usize) {
            let z0 = *z;
            for &index in active.iter().take(n_active) {
                if let (Some(normal), Some(offset)) = (NORMALS.get(index), OFFSETS.get(index)) {
                    ws.try_add(index, normal, *offset, 0.0);
                }
            }
            for _ in 0..=N_VARS {
                if ws.len == 0 {
                    return;
                }
                let face = ws.solve_face(&z0);
                if !face.iter().all(|v| v.is_finite()) {
                    break;
                }
                let mut worst = None;
                let mut most: Real = 0.0;
                for (i, l) in ws.lambda.iter().enumerate().take(ws.len) {
                    if *l < most {
                        most = *l;
                        worst = Some(i);
                    }
                }
                match worst {
                    Some(pos) => ws.remove(pos),
                    None => {
                        *z = face;
                        return;
                    }
                }
            }
            *ws = WorkingSet::EMPTY;
        }

        /// The active-set solve of the projection of `z`, the unconstrained minimiser (`z`
        /// becomes the result): warm-started in the empty `ws` from the rows
        /// `active[..n_active]` (none for a cold start), then [`dual_active_set`].
        /// `first` is the most violated row at `z` and `mag = SCALE + |z|`, the scale of
        /// the tolerances. Returns as [`dual_active_set`]. Inlined: a call costs the
        /// active-set solver about 8 ns of its 143 ns median on hull28.
        #[allow(clippy::inline_always)]
        #[inline(always)]
        fn solve_from(
            ws: &mut WorkingSet,
            z: &mut [Real; N_VARS],
            mag: Real,
            first: Violation,
            active: &[usize; N_VARS],
            n_active: usize,
        ) -> (Status, u32, Option<Real>) {
            let tol = TOL_REL * mag;
            let noise = NOISE_REL * mag;
            // Square of a bound on how far the iterates get from the polytope's rows.
            let reach = 2.0 * mag;
            let reach_sq = reach * reach;
            if n_active > 0 {
                warm_start(ws, z, active, n_active);
            }
            // From a cold start the first scan is `first`.
            let known = if ws.len == 0 { Some(first) } else { None };
            dual_active_set(ws, z, (tol, noise, reach_sq), known)
        }

        /// The dual active-set iterations from a dual-feasible start `(ws, z)`.
        ///
        /// `limits` are the stopping tolerance, the noise level of dependent rows and a bound on
        /// the squared distance of the iterates from the rows' intersections; `known` is the scan
        /// of `z` if the caller has it. Returns the status, the iteration
        /// count and the largest row violation at the returned `z`, if known.
        fn dual_active_set(ws: &mut WorkingSet, z: &mut [Real; N_VARS], limits: (Real, Real, Real), known: Option<Violation>) -> (Status, u32, Option<Real>) {
            let (tol, noise, reach_sq) = limits;
            let mut iterations: u32 = 0;
            let mut known = known;
            while iterations < #limit {
                let add = match known.take() {
                    Some(scan) => scan,
                    None => most_violated(z),
                };
                if add.violation <= tol {
                    return (Status::Solved, iterations, Some(add.violation));
                }
                let (Some(normal), Some(offset)) = (NORMALS.get(add.index), OFFSETS.get(add.index)) else {
                    // NaN: no row compared.
                    return (Status::NumericalError, iterations, None);
                };
                // Multiplier of the row being added.
                let mut u: Real = 0.0;
                loop {
                    iterations += 1;
                    let (d, h) = ws.split(normal);
                    let r = ws.back_substitute(&h);
                    let dd = dot(&d, &d);
                    let violation = dot(normal, z) - offset;
                    let dependent = dd <= TOL_DEP_SQ || dd.is_nan();
                    let excess = violation - tol;
                    if dependent && (violation <= noise || excess * excess <= dd * reach_sq) {
                        // Parallel to the working rows (|d| tiny) and violated at rounding level,
                        // or by no more than |d| times the reach: swapping it in could only trade
                        // places with a working row and back. The final check restores
                        // feasibility.
                        return (Status::Solved, iterations, None);
                    }
                    let full = if dependent { Real::INFINITY } else { violation / dd };
                    // Ratio test: the first working row whose multiplier reaches zero.
                    let mut partial = Real::INFINITY;
                    let mut blocking = None;
                    for (i, (l, ri)) in ws.lambda.iter().zip(&r).enumerate().take(ws.len) {
                        if *ri > 0.0 {
                            let t = l / ri;
                            if t < partial {
                                partial = t;
                                blocking = Some(i);
                            }
                        }
                    }
                    let t = if full <= partial { full } else { partial };
                    if !t.is_finite() {
                        // No step: the rows are inconsistent (rounding), or a NaN appeared.
                        return (Status::NumericalError, iterations, None);
                    }
                    axpy(z, -t, &d);
                    for (l, ri) in ws.lambda.iter_mut().zip(&r).take(ws.len) {
                        *l -= t * ri;
                    }
                    u += t;
                    if full <= partial {
                        if !ws.push(add.index, normal, *offset, u, (&d, dd, &h)) {
                            return (Status::NumericalError, iterations, None);
                        }
                        break;
                    }
                    if let Some(pos) = blocking {
                        ws.remove(pos);
                    }
                    if iterations >= #limit {
                        return (Status::MaxIterations, iterations, None);
                    }
                }
            }
            (Status::MaxIterations, iterations, None)
        }

        /// Guarantees feasibility: a point violating a row by more than [`FEAS_TOL`] is pulled
        /// back along the segment to the safe point, and replaced by the safe point when even
        /// that fails. `violation` is the largest row violation at `z`, if known.
        fn make_feasible(z: &mut [Real; N_VARS], status: Status, violation: Option<Real>) -> Status {
            if !z.iter().all(|v| v.is_finite()) {
                *z = [0.0; N_VARS];
                return Status::NumericalError;
            }
            let violation = match violation {
                Some(v) => v,
                None => most_violated(z).violation,
            };
            if violation <= FEAS_TOL {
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
            if most_violated(z).violation <= FEAS_TOL {
                status
            } else {
                *z = [0.0; N_VARS];
                Status::NumericalError
            }
        }
    }
}
