// The dual active-set iterations (Goldfarb-Idnani for the identity Hessian), shared by the
// active-set solver and the interior-point solver's crossover.
//
// In solver coordinates every row is a unit normal and every offset is positive, so `z = 0`
// (the safe point) is strictly feasible. The iterations start from the unconstrained
// minimiser (or from a warm-started face), add the most violated row, and move along the part
// of its normal orthogonal to the working rows, dropping rows whose multiplier reaches zero.
// Working rows stay linearly independent; their orthogonal basis is kept by Gram-Schmidt with
// reorthogonalisation, so no square roots are needed.
//
// Part of the algorithm source that qpgen embeds in generated modules; it uses `common.rs`.

/// The most violated row at a point (the first one on ties).
#[derive(Clone, Copy, Debug)]
struct Violation {
    /// Row index.
    index: usize,
    /// `normal . z - offset` (negative infinity when no row compares, e.g. NaN).
    violation: Real,
}

/// How a call of an iterative method starts.
enum Start {
    /// The answer, without iterations: the safe point for an invalid input, the input itself
    /// when it is inside.
    Done(Solution),
    /// The input in solver coordinates, its max norm and the most violated row there.
    Iterate([Real; N_VARS], Real, Violation),
}

impl Problem<'_> {
    /// The start of the iterative methods (see [`Start`]).
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn start(&self, y: &[Real; N_VARS]) -> Start {
        let Some((z0, norm)) = self.solver_coordinates(y) else {
            return Start::Done(self.invalid_input());
        };
        let first = self.most_violated(&z0);
        if first.violation <= 0.0 {
            return Start::Done(Solution::inside(y));
        }
        Start::Iterate(z0, norm, first)
    }

    /// Finds the most violated row at `z`. Inlined, so that in a generated module, where the
    /// problem is a constant, the rows' data are constants too.
    ///
    /// The rows are scanned as two halves, each with its own running maximum (the first row
    /// on ties), and the halves' maxima are compared at the end, the first half winning ties:
    /// the row of the single running maximum over all rows in order. Two maxima are two
    /// independent chains of comparisons, half as long, and a compiler can keep them in one
    /// SIMD register; each loop pass takes two rows of each half, which halves the loop's own
    /// instructions per row. The rows of an axis box (`Problem::axis_box`) come last, with a
    /// maximum of their own, without products.
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn most_violated(&self, z: &[Real; N_VARS]) -> Violation {
        /// Makes `most` the row `index` if it is more violated (the first on ties).
        #[allow(clippy::inline_always)]
        #[inline(always)]
        fn visit(most: &mut Violation, index: usize, violation: Real) {
            if violation > most.violation {
                *most = Violation { index, violation };
            }
        }
        /// Rows of each half per loop pass (the slice patterns below).
        const ROWS_PER_HALF_PASS: usize = 2;
        const NONE: Violation = Violation {
            index: 0,
            violation: Real::NEG_INFINITY,
        };
        let general = if self.axis_box {
            self.offsets.len().saturating_sub(2 * N_VARS)
        } else {
            self.offsets.len()
        };
        let normals = self.normals.get(..general).unwrap_or(self.normals);
        let offsets = self.offsets.get(..general).unwrap_or(self.offsets);
        let mut box_offsets = self.offsets.get(general..).unwrap_or(&[]);
        // The second half starts at row `half`.
        let half = general / 2;
        let (mut first_normals, mut second_normals) =
            normals.split_at_checked(half).unwrap_or((&[], normals));
        let (mut first_offsets, mut second_offsets) =
            offsets.split_at_checked(half).unwrap_or((&[], offsets));
        let mut first = NONE;
        let mut second = NONE;
        // Slice patterns, not `chunks_exact`: no division by the chunk size and no panic path
        // where the compiler does not inline (opt-level "s").
        let mut base = 0;
        while let (
            ([n0, n1, more_first_normals @ ..], [o0, o1, more_first_offsets @ ..]),
            ([m0, m1, more_second_normals @ ..], [p0, p1, more_second_offsets @ ..]),
        ) = (
            (first_normals, first_offsets),
            (second_normals, second_offsets),
        ) {
            visit(&mut first, base, row_violation(n0, *o0, z));
            visit(&mut second, half + base, row_violation(m0, *p0, z));
            visit(&mut first, base + 1, row_violation(n1, *o1, z));
            visit(&mut second, half + base + 1, row_violation(m1, *p1, z));
            (first_normals, first_offsets) = (more_first_normals, more_first_offsets);
            (second_normals, second_offsets) = (more_second_normals, more_second_offsets);
            base += ROWS_PER_HALF_PASS;
        }
        for (j, (normal, offset)) in first_normals.iter().zip(first_offsets).enumerate() {
            visit(&mut first, base + j, row_violation(normal, *offset, z));
        }
        for (j, (normal, offset)) in second_normals.iter().zip(second_offsets).enumerate() {
            visit(
                &mut second,
                half + base + j,
                row_violation(normal, *offset, z),
            );
        }
        // The box rows, after both halves: a running maximum of their own, so that the halves'
        // loop stays the same as without a box (a compiler pairs its two chains in one SIMD
        // register only when they do the same operations).
        let mut boxed = NONE;
        for (k, zk) in z.iter().enumerate() {
            let [upper, lower, more @ ..] = box_offsets else {
                break;
            };
            visit(&mut boxed, general + 2 * k, zk - upper);
            visit(&mut boxed, general + 2 * k + 1, -zk - lower);
            box_offsets = more;
        }
        // The earlier row on ties: the first half, then the second, then the box.
        let most = if second.violation > first.violation {
            second
        } else {
            first
        };
        if boxed.violation > most.violation {
            boxed
        } else {
            most
        }
    }
}

/// `y += alpha x`.
fn axpy<const K: usize>(y: &mut [Real; K], alpha: Real, x: &[Real; K]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Linearly independent working rows in `K` dimensions (the projection's `N_VARS`, or one more
/// for the least-violation LP of runtime rows) with their multipliers and an orthogonal basis
/// of their span (Gram-Schmidt without normalisation: `v_i = basis_i + sum_{j<i} mu_ij basis_j`),
/// kept with the reciprocals of the basis vectors' squared lengths.
#[derive(Clone, Copy)]
struct WorkingSet<const K: usize> {
    /// Number of rows.
    len: usize,
    /// Row indices.
    index: [usize; K],
    /// Row normals.
    normal: [[Real; K]; K],
    /// Row offsets.
    offset: [Real; K],
    /// Multipliers (non-negative).
    lambda: [Real; K],
    /// Orthogonal basis of the span of the rows.
    basis: [[Real; K]; K],
    /// Reciprocals of the squared lengths of the basis vectors.
    basis_inv_sq: [Real; K],
    /// Gram-Schmidt coefficients `mu[i][j]`, `j < i`.
    mu: [[Real; K]; K],
}

impl<const K: usize> WorkingSet<K> {
    /// No rows, with `index` and `z` in every slot: the values past `len` never matter, and
    /// filling them from values at hand is a few stores where zeroing the set is a call of
    /// `memset` (160 bytes in `f32` for three variables, 320 in `f64`).
    fn empty(index: usize, z: &[Real; K]) -> Self {
        WorkingSet {
            len: 0,
            index: [index; K],
            normal: [*z; K],
            offset: *z,
            lambda: *z,
            basis: [*z; K],
            basis_inv_sq: *z,
            mu: [*z; K],
        }
    }

    /// Splits `v` into `(d, h)`: `d` orthogonal to the rows, and `v - d = sum h_i basis_i`.
    fn split(&self, v: &[Real; K]) -> ([Real; K], [Real; K]) {
        let mut d = *v;
        let mut h = [0.0; K];
        // Twice is enough: the second pass removes what rounding left of the first.
        for _ in 0..2 {
            for ((hi, b), inv_sq) in h
                .iter_mut()
                .zip(&self.basis)
                .zip(&self.basis_inv_sq)
                .take(self.len)
            {
                let c = dot(&d, b) * inv_sq;
                *hi += c;
                axpy(&mut d, -c, b);
            }
        }
        (d, h)
    }

    /// Solves `M^T r = h` for the unit lower-triangular `M` of Gram-Schmidt
    /// coefficients: the coordinates of `sum h_i basis_i` on the rows.
    fn back_substitute(&self, h: &[Real; K]) -> [Real; K] {
        let mut r = *h;
        for i in (0..K).rev() {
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
    fn push(
        &mut self,
        index: usize,
        normal: &[Real; K],
        offset: Real,
        lambda: Real,
        split: (&[Real; K], Real, &[Real; K]),
    ) -> bool {
        let k = self.len;
        if k >= K {
            return false;
        }
        let (d, dd, h) = split;
        self.index[k] = index;
        self.normal[k] = *normal;
        self.offset[k] = offset;
        self.lambda[k] = lambda;
        self.basis[k] = *d;
        self.basis_inv_sq[k] = 1.0 / dd;
        self.mu[k] = *h;
        self.len = k + 1;
        true
    }

    /// Appends a row unless it is dependent on the current rows (`tol_dep_sq`).
    fn try_add(
        &mut self,
        tol_dep_sq: Real,
        index: usize,
        normal: &[Real; K],
        offset: Real,
        lambda: Real,
    ) -> bool {
        let (d, h) = self.split(normal);
        let dd = dot(&d, &d);
        dd > tol_dep_sq && self.push(index, normal, offset, lambda, (&d, dd, &h))
    }

    /// Removes the row at position `pos`. The basis of the rows before it stays; the
    /// rows after it are added again.
    fn remove(&mut self, tol_dep_sq: Real, pos: usize) {
        let old = *self;
        self.len = if pos < old.len { pos } else { old.len };
        for i in 0..K {
            if i > pos && i < old.len {
                self.try_add(
                    tol_dep_sq,
                    old.index[i],
                    &old.normal[i],
                    old.offset[i],
                    old.lambda[i],
                );
            }
        }
    }

    /// Minimises `|z - z0|^2` on the rows' planes: sets the multipliers, returns `z`.
    fn solve_face(&mut self, z0: &[Real; K]) -> [Real; K] {
        // Gram matrix G = M diag(|basis_i|^2) M^T; solve G lambda = normal z0 - offset.
        let mut q = [0.0; K];
        for i in 0..K {
            if i < self.len {
                let mut acc = dot(&self.normal[i], z0) - self.offset[i];
                for (mu_ij, qj) in self.mu[i].iter().zip(&q).take(i) {
                    acc -= mu_ij * qj;
                }
                q[i] = acc;
            }
        }
        for (qi, inv_sq) in q.iter_mut().zip(&self.basis_inv_sq).take(self.len) {
            *qi *= inv_sq;
        }
        self.lambda = self.back_substitute(&q);
        let mut z = *z0;
        for (l, normal) in self.lambda.iter().zip(&self.normal).take(self.len) {
            axpy(&mut z, -l, normal);
        }
        z
    }
}

/// Rebuilds the rows `active` of a previous solution in the empty `ws` and drops rows with
/// negative multipliers until the minimiser on the remaining rows is dual feasible; `z` goes
/// from the unconstrained minimiser to that minimiser (it stays put if nothing is left).
fn warm_start(
    problem: &Problem<'_>,
    ws: &mut WorkingSet<N_VARS>,
    z: &mut [Real; N_VARS],
    active: &[usize],
) {
    let z0 = *z;
    for &index in active {
        if let (Some(normal), Some(offset)) =
            (problem.normals.get(index), problem.offsets.get(index))
        {
            ws.try_add(problem.tol_dep_sq, index, normal, *offset, 0.0);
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
        if let Some(pos) = worst {
            ws.remove(problem.tol_dep_sq, pos);
        } else {
            *z = face;
            return;
        }
    }
    // No rows (the slots past `len` never matter).
    ws.len = 0;
}

/// The active-set solve of the projection of `z`, the unconstrained minimiser (`z` becomes
/// the result): warm-started in the empty `ws` from the rows `active` (none for a cold
/// start), then at most `limit` dual active-set iterations. `first` is the most violated row
/// at `z` and `mag = scale + |z|`, the scale of the tolerances. Returns the status, the
/// iteration count and the largest row violation at the returned `z`, if known.
#[allow(clippy::inline_always)]
#[inline(always)]
fn solve_from(
    problem: &Problem<'_>,
    ws: &mut WorkingSet<N_VARS>,
    z: &mut [Real; N_VARS],
    (mag, first): (Real, Violation),
    active: &[usize],
    limit: u32,
) -> (Status, u32, Option<Real>) {
    let tol = problem.tol_rel * mag;
    let noise = problem.noise_rel * mag;
    // Square of a bound on how far the iterates get from the polytope's rows.
    let reach = 2.0 * mag;
    let reach_sq = reach * reach;
    if !active.is_empty() {
        warm_start(problem, ws, z, active);
    }
    // From a cold start the first scan is `first`.
    let known = if ws.len == 0 { Some(first) } else { None };
    dual_active_set(problem, ws, z, (tol, noise, reach_sq), known, limit)
}

/// At most `limit` dual active-set iterations from a dual-feasible start `(ws, z)`.
///
/// `limits` are the stopping tolerance, the noise level of dependent rows and a bound on
/// the squared distance of the iterates from the rows' intersections; `known` is the scan
/// of `z` if the caller has it. Returns as `solve_from`.
#[allow(clippy::inline_always)]
#[inline(always)]
fn dual_active_set(
    problem: &Problem<'_>,
    ws: &mut WorkingSet<N_VARS>,
    z: &mut [Real; N_VARS],
    limits: (Real, Real, Real),
    known: Option<Violation>,
    limit: u32,
) -> (Status, u32, Option<Real>) {
    let (tol, noise, reach_sq) = limits;
    let tol_dep_sq = problem.tol_dep_sq;
    let mut iterations: u32 = 0;
    let mut known = known;
    while iterations < limit {
        let add = match known.take() {
            Some(scan) => scan,
            None => problem.most_violated(z),
        };
        if add.violation <= tol {
            return (Status::Solved, iterations, Some(add.violation));
        }
        let (Some(normal), Some(offset)) = (
            problem.normals.get(add.index),
            problem.offsets.get(add.index),
        ) else {
            // NaN: no row compared.
            return (Status::NumericalError, iterations, None);
        };
        // Multiplier of the row being added.
        let mut u: Real = 0.0;
        // Its violation at `z`, as the scan computes it.
        let mut violation = add.violation;
        loop {
            iterations += 1;
            let (d, h) = ws.split(normal);
            let r = ws.back_substitute(&h);
            let dd = dot(&d, &d);
            let dependent = dd <= tol_dep_sq || dd.is_nan();
            let excess = violation - tol;
            if dependent && (violation <= noise || excess * excess <= dd * reach_sq) {
                // Parallel to the working rows (|d| tiny) and violated at rounding level,
                // or by no more than |d| times the reach: swapping it in could only trade
                // places with a working row and back. The final check restores
                // feasibility.
                return (Status::Solved, iterations, None);
            }
            let full = if dependent {
                Real::INFINITY
            } else {
                violation / dd
            };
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
                ws.remove(tol_dep_sq, pos);
            }
            if iterations >= limit {
                return (Status::MaxIterations, iterations, None);
            }
            // The drop moved `z`: the violation again, for the next step.
            violation = row_violation(normal, *offset, z);
        }
    }
    (Status::MaxIterations, iterations, None)
}
