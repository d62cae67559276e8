// Items every generated solver shares: the polytope in solver coordinates with the solver's
// constants, the change of coordinates, the row scan and the final feasibility guarantee.
//
// This file is part of the algorithm source that qpgen embeds in every generated module (see
// the crate docs). It names the module's `Real` and `N_VARS` and the types of `types.rs`.

/// The metric `sqrt(W)` of a weighted projection (weights scaled so that the largest is 1)
/// and its inverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    /// `sqrt(W)`.
    pub sqrt: [Real; N_VARS],
    /// `1 / sqrt(W)`.
    pub inv_sqrt: [Real; N_VARS],
}

/// The polytope in solver coordinates `z = sqrt(W) (x - safe_point)`, rows
/// `normals[i] . z <= offsets[i]` with unit normals and positive offsets, and the constants
/// of the solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Problem<'a> {
    /// The origin of the solver coordinates, strictly inside; returned for invalid input.
    pub safe_point: [Real; N_VARS],
    /// The weighted metric, if the projection is weighted.
    pub weights: Option<Weights>,
    /// Row normals in solver coordinates, unit length.
    pub normals: &'a [[Real; N_VARS]],
    /// Right-hand sides in solver coordinates: the distances of the safe point to the facets.
    pub offsets: &'a [Real],
    /// The largest offset, the polytope's length scale.
    pub scale: Real,
    /// Relative stopping tolerance on the row violations (relative to `scale + |z0|`).
    pub tol_rel: Real,
    /// Rounding level of a row violation relative to `scale + |z0|`: a row that depends on
    /// the working rows and is violated by less than this counts as satisfied.
    pub noise_rel: Real,
    /// A row whose part orthogonal to the working rows has a squared length below this is
    /// dependent on them.
    pub tol_dep_sq: Real,
    /// Inputs farther than this (max norm, solver coordinates) are moved towards the safe
    /// point to this distance.
    pub input_limit: Real,
    /// Every returned point satisfies every row within this.
    pub feas_tol: Real,
    /// Factor applied when pulling a point back into the polytope, to absorb rounding.
    pub pullback: Real,
    /// Whether the last `2 N_VARS` rows are a box, rows `z_k <= ..` and `-z_k <= ..` for each
    /// variable `k` in turn (the rate box of `project_with`): the scan for the most violated
    /// row computes their violations as `z_k - offset` and `-z_k - offset`, the values the
    /// general formula gives for the normals `+-e_k` (its products by zero add zeros) without
    /// the products.
    pub axis_box: bool,
}

/// Absolute value (`core` has no `abs` for floats on every toolchain we support).
fn abs(v: Real) -> Real {
    if v < 0.0 {
        -v
    } else {
        v
    }
}

/// The violation `normal . z - offset` of one row at `z`.
#[allow(clippy::inline_always)]
#[inline(always)]
fn row_violation(normal: &[Real; N_VARS], offset: Real, z: &[Real; N_VARS]) -> Real {
    // From `-offset`, not `0 - offset` after the products: one addition fewer per row.
    let mut violation = -offset;
    for (a, zk) in normal.iter().zip(z) {
        violation += a * zk;
    }
    violation
}

/// Dot product. The sum starts from `-0.0`, the identity of `+` (`-0.0 + x` is `x` for
/// every `x`, `+0.0 + x` is not for `x = -0.0`), so the compiler drops the first addition.
fn dot<const K: usize>(a: &[Real; K], b: &[Real; K]) -> Real {
    let mut acc = -0.0;
    for (x, y) in a.iter().zip(b) {
        acc += x * y;
    }
    acc
}

impl Solution {
    /// The answer to an input already inside the polytope: the input itself, bit for bit.
    const fn inside(y: &[Real; N_VARS]) -> Self {
        Solution {
            x: *y,
            status: Status::Inside,
            iterations: 0,
        }
    }
}

impl Problem<'_> {
    /// The answer to an input with a NaN or infinite entry: the safe point.
    const fn invalid_input(&self) -> Solution {
        Solution {
            x: self.safe_point,
            status: Status::InvalidInput,
            iterations: 0,
        }
    }

    /// The input in solver coordinates, moved towards the safe point to `input_limit` if it is
    /// farther, and its max norm; `None` when an entry is NaN or infinite.
    fn solver_coordinates(&self, y: &[Real; N_VARS]) -> Option<([Real; N_VARS], Real)> {
        if !y.iter().all(|v| v.is_finite()) {
            return None;
        }
        let mut z = [0.0; N_VARS];
        match &self.weights {
            Some(w) => {
                for (((z, yi), ci), wi) in z.iter_mut().zip(y).zip(&self.safe_point).zip(&w.sqrt) {
                    *z = (yi - ci) * wi;
                }
            }
            None => {
                for ((z, yi), ci) in z.iter_mut().zip(y).zip(&self.safe_point) {
                    *z = yi - ci;
                }
            }
        }
        // A comparison, not `Real::max`: the entries are finite here, and `max` is a library call
        // on targets without a max instruction (Cortex-M4F).
        let mut norm: Real = 0.0;
        for v in &z {
            let v = abs(*v);
            if v > norm {
                norm = v;
            }
        }
        if norm > self.input_limit {
            norm = shrink(&mut z, norm, self.input_limit);
        }
        Some((z, norm))
    }

    /// The point of solver coordinates `z` in the original coordinates.
    fn original_coordinates(&self, z: &[Real; N_VARS]) -> [Real; N_VARS] {
        let mut x = self.safe_point;
        match &self.weights {
            Some(w) => {
                for ((xi, zi), wi) in x.iter_mut().zip(z).zip(&w.inv_sqrt) {
                    *xi += zi * wi;
                }
            }
            None => {
                for (xi, zi) in x.iter_mut().zip(z) {
                    *xi += zi;
                }
            }
        }
        x
    }

    /// The row violations `normal . z - offset` at `z`, in row order.
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn violations<'p>(&'p self, z: &'p [Real; N_VARS]) -> impl Iterator<Item = Real> + 'p {
        self.normals
            .iter()
            .zip(self.offsets)
            .map(move |(normal, offset)| row_violation(normal, *offset, z))
    }

    /// Whether every row holds within `tol` at `z` (not when a violation is NaN). It has no
    /// branches, so it vectorises over the rows.
    fn within(&self, z: &[Real; N_VARS], tol: Real) -> bool {
        let mut within = true;
        for violation in self.violations(z) {
            within &= violation <= tol;
        }
        within
    }

    /// Guarantees feasibility: a point violating a row by more than `feas_tol` is pulled back
    /// along the segment to the safe point, and replaced by the safe point when even that
    /// fails. `violation` is the largest row violation at `z`, if known.
    ///
    /// One scan finds both whether every row holds within `feas_tol` and the pull-back's
    /// step `t`, the largest that keeps every violated row's `normal . (t z) <= offset`.
    /// After the scaling by `s = t pullback` a second scan is needed only for a far point.
    /// With `u` the unit roundoff, `eps = 2 u` and `r` the norm of the scaled point `w`,
    /// each row's violation at `w` as [`Problem::violations`] computes it is at most
    /// `(n + 2) eps (offset + r)`:
    ///
    /// * for a row violated at `z` (computed `v > 0`), `t <= offset / (v + offset) (1 + u)^2`,
    ///   so `s (v + offset) <= pullback (1 + u)^3 offset`; for the others
    ///   `s (v + offset) <= s offset`;
    /// * the exact `normal . z` differs from `v + offset` by at most
    ///   `(n + 1) u (offset + |z|)` (unit normals), scaled by `s` with `s |z| <= (1 + u) r`;
    /// * the scaling of `z` adds `u r`, the violation's own evaluation at `w` adds
    ///   `(n + 1) u (offset + r)`;
    /// * `pullback = 1 - 16 eps` absorbs the `(1 + u)^3`.
    ///
    /// So when `(n + 4) eps (scale + r) <= feas_tol` (two units of slack, and the rounding
    /// of `r`), every row holds within `feas_tol` and the scan is skipped; otherwise it runs.
    fn make_feasible(
        &self,
        z: &mut [Real; N_VARS],
        status: Status,
        violation: Option<Real>,
    ) -> Status {
        self.make_feasible_on(z, status, violation, self.normals.iter().zip(self.offsets))
    }

    /// [`Problem::make_feasible`] whose first scan visits only `rows` (normals and offsets of
    /// this problem's rows): the caller guarantees that every other row's violation, as
    /// [`Problem::violations`] computes it at `z`, is at most 0 (the explicit method's check
    /// lists). Such a row neither fails the tolerance nor limits the step in the full scan, so
    /// the result is the same, bit for bit; after the pull-back it holds by convexity (the
    /// safe point satisfies every row strictly: the bound above counts it as a row that
    /// holds), and the second scan, where it runs, visits every row.
    fn make_feasible_on<'r>(
        &self,
        z: &mut [Real; N_VARS],
        status: Status,
        violation: Option<Real>,
        rows: impl Iterator<Item = (&'r [Real; N_VARS], &'r Real)>,
    ) -> Status {
        if !z.iter().all(|v| v.is_finite()) {
            *z = [0.0; N_VARS];
            return Status::NumericalError;
        }
        if violation.is_some_and(|v| v <= self.feas_tol) {
            return status;
        }
        let mut within = true;
        let mut t: Real = 1.0;
        for (normal, offset) in rows {
            let violation = row_violation(normal, *offset, z);
            // One comparison for a row that holds (most rows): only a violated row can fail
            // the tolerance or limit the step.
            if violation > 0.0 {
                within &= violation <= self.feas_tol;
                let ratio = offset / (violation + offset);
                if ratio < t {
                    t = ratio;
                }
            }
        }
        if within {
            return status;
        }
        t *= self.pullback;
        for v in z.iter_mut() {
            *v *= t;
        }
        // `(n + 4) eps` as above; `N_VARS` is small, so the conversion is exact.
        #[allow(clippy::cast_precision_loss)]
        let rounding = (N_VARS as Real + 4.0) * Real::EPSILON;
        let reach = self.feas_tol / rounding - self.scale;
        if (reach > 0.0 && dot(z, z) <= reach * reach) || self.within(z, self.feas_tol) {
            status
        } else {
            *z = [0.0; N_VARS];
            Status::NumericalError
        }
    }
}

/// Scales `z`, of max norm `norm`, to max norm `limit` (below `norm`); returns `limit`.
///
/// Cold: inputs beyond the limit are rare. Without the hint the compiler divides for every
/// input and selects the result (seen on x86-64), which puts the division's latency before
/// the first use of `z`; inlined, not called, so that the caller's registers stay as they are
/// (out of line it cost the Cortex-M4F up to 8% more instructions per explicit call).
#[allow(clippy::inline_always)]
#[cold]
#[inline(always)]
fn shrink(z: &mut [Real; N_VARS], norm: Real, limit: Real) -> Real {
    let factor = limit / norm;
    for v in z {
        *v *= factor;
    }
    limit
}
