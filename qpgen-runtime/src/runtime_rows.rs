// Rows whose right-hand sides are given at each call ("runtime rows") and the rate box
// `|x - center| <= delta`: the parameters in solver coordinates, the least-violation LP for
// when they cannot hold together with the fixed rows, and `project_with`'s decisions, which
// every method shares (`solve_with`).
//
// The runtime rows and the box rows follow the fixed rows in the problem's tables. Only their
// offsets change between calls, so a method's iterations run on them unchanged; what changes
// is the feasibility guarantee, which needs a point known to satisfy every row (the safe
// point satisfies the fixed rows only). The method-specific part is one projection onto
// given offsets (`SolveRows`): the active-set method's in `runtime_active_set.rs`, the
// interior-point method's in `runtime_interior_point.rs`.
//
// Part of the algorithm source that qpgen embeds in generated modules with runtime rows; it
// uses `common.rs` and `dual.rs`.

/// The rows of a problem after its fixed ones: the runtime rows, then, if the module has one,
/// the rate box (rows `z_k <= ..` and `-z_k <= ..` for each variable `k`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Runtime<'a> {
    /// Number of fixed rows (the polytope `P0`): the first rows of the problem.
    pub fixed: usize,
    /// Per runtime row: its offset in solver coordinates is `b * scale - shift`, for `b` the
    /// right-hand side of the row as the file writes it.
    pub scale: &'a [Real],
    /// See `scale`.
    pub shift: &'a [Real],
    /// Iteration limit of the least-violation LP.
    pub lp_limit: u32,
}

/// `v` limited to `[-limit, limit]`.
fn clamp(v: Real, limit: Real) -> Real {
    if v > limit {
        limit
    } else if v < -limit {
        -limit
    } else {
        v
    }
}

impl Runtime<'_> {
    /// Writes the offsets of the rows after the fixed ones into `offsets` (whose fixed entries
    /// are the problem's), limited to `input_limit` in size. Returns the point most likely to
    /// satisfy every row, in solver coordinates: the box centre when there is a box, else the
    /// safe point; `None` when a parameter is NaN or infinite or a half-width is negative.
    fn set_offsets(
        &self,
        problem: &Problem<'_>,
        b: &[Real],
        rate: Option<(&[Real; N_VARS], &[Real; N_VARS])>,
        offsets: &mut [Real],
    ) -> Option<[Real; N_VARS]> {
        let limit = problem.input_limit;
        let mut rest = offsets.iter_mut().skip(self.fixed);
        // The parameters first in each `zip`: the slots of the box stay untouched.
        for ((bi, (scale, shift)), o) in b
            .iter()
            .zip(self.scale.iter().zip(self.shift))
            .zip(rest.by_ref())
        {
            if !bi.is_finite() {
                return None;
            }
            *o = clamp(bi * scale - shift, limit);
        }
        let Some((center, delta)) = rate else {
            return Some([0.0; N_VARS]);
        };
        let (q, _) = problem.solver_coordinates(center)?;
        for (k, (qk, dk)) in q.iter().zip(delta).enumerate() {
            // Two comparisons, both false for NaN.
            let finite_non_negative = *dk >= 0.0 && *dk <= Real::MAX;
            if !finite_non_negative {
                return None;
            }
            let w = match &problem.weights {
                Some(w) => w.sqrt.get(k).copied().unwrap_or(1.0),
                None => 1.0,
            };
            let e = dk * w;
            for o in [qk + e, e - qk] {
                if let Some(slot) = rest.next() {
                    *slot = clamp(o, limit);
                }
            }
        }
        Some(q)
    }
}

impl Problem<'_> {
    /// [`Problem::make_feasible`] towards `anchor` instead of the safe point, for rows whose
    /// offsets are given at run time (which the safe point may not satisfy): `anchor`
    /// satisfies every row within `feas_tol`. The pulled-back point is always scanned again
    /// (the rounding bound that lets `make_feasible` skip that assumes the safe point); when it
    /// fails, the result is `anchor`, or the safe point if `anchor` does not hold either.
    fn make_feasible_toward(
        &self,
        z: &mut [Real; N_VARS],
        anchor: &[Real; N_VARS],
        status: Status,
        violation: Option<Real>,
    ) -> Status {
        if !z.iter().all(|v| v.is_finite()) {
            *z = self.fallback(anchor);
            return Status::NumericalError;
        }
        let within = match violation {
            Some(v) => v <= self.feas_tol,
            None => self.within(z, self.feas_tol),
        };
        if within {
            return status;
        }
        let mut t: Real = 1.0;
        for (normal, offset) in self.normals.iter().zip(self.offsets) {
            let a = dot(normal, z);
            if a > *offset {
                let at_anchor = dot(normal, anchor);
                let ratio = (offset - at_anchor) / (a - at_anchor);
                if ratio < t {
                    t = ratio;
                }
            }
        }
        // The anchor may itself be outside a row by its tolerance: stop there.
        if t < 0.0 {
            t = 0.0;
        }
        t *= self.pullback;
        for (v, a) in z.iter_mut().zip(anchor) {
            *v = a + t * (*v - a);
        }
        if self.within(z, self.feas_tol) {
            status
        } else {
            *z = self.fallback(anchor);
            Status::NumericalError
        }
    }

    /// `anchor` when it satisfies every row within `feas_tol`, else the safe point.
    fn fallback(&self, anchor: &[Real; N_VARS]) -> [Real; N_VARS] {
        if self.within(anchor, self.feas_tol) {
            *anchor
        } else {
            [0.0; N_VARS]
        }
    }
}

/// The least-violation LP of the rows after the first `fixed`: `min t` over the points `z` of
/// the fixed rows and `t >= 0` with `normal . z - offset <= t` for every later row.
///
/// Primal active-set method on the `N_VARS + 1` variables `(z, t)` (gradient projection: move
/// along the objective's steepest descent within the working rows, add the first row met,
/// drop a row whose multiplier has the wrong sign), from the feasible start
/// `(0, max(0, -offset))`, the smallest row index first on ties (against cycling), at most
/// `limit` iterations. Every iterate is feasible for the LP. Returns the last one and whether
/// it is optimal (not at the limit: its `t` is then only an upper bound).
fn least_violation(
    problem: &Problem<'_>,
    fixed: usize,
    limit: u32,
) -> ([Real; N_VARS], Real, bool) {
    const K: usize = N_VARS + 1;
    let m = problem.normals.len();
    // Row `i` of the LP: a problem row, `t` subtracted after the fixed rows; row `m` is `-t <= 0`.
    let lp_row = |i: usize| -> Option<([Real; K], Real)> {
        let mut g = [0.0; K];
        if i == m {
            if let Some(last) = g.last_mut() {
                *last = -1.0;
            }
            return Some((g, 0.0));
        }
        let (normal, offset) = (problem.normals.get(i)?, problem.offsets.get(i)?);
        for (gk, a) in g.iter_mut().zip(normal) {
            *gk = *a;
        }
        if i >= fixed {
            if let Some(last) = g.last_mut() {
                *last = -1.0;
            }
        }
        Some((g, *offset))
    };
    let mut w = [0.0; K];
    let mut c = [0.0; K];
    if let (Some(t), Some(ct)) = (w.last_mut(), c.last_mut()) {
        for offset in problem.offsets.iter().skip(fixed) {
            if -offset > *t {
                *t = -offset;
            }
        }
        *ct = 1.0;
    }
    let mut ws = WorkingSet::<K>::empty(0, &c);
    let mut optimal = false;
    for _ in 0..limit {
        let (d, h) = ws.split(&c);
        if dot(&d, &d) > problem.tol_dep_sq {
            // Descend along -d: the first row met enters.
            let mut step = Real::INFINITY;
            let mut enter = None;
            for i in 0..=m {
                if ws.index.iter().take(ws.len).any(|&j| j == i) {
                    continue;
                }
                let Some((g, offset)) = lp_row(i) else {
                    continue;
                };
                let rate = -dot(&g, &d);
                if rate > 0.0 {
                    let slack = offset - dot(&g, &w);
                    let s = if slack > 0.0 { slack / rate } else { 0.0 };
                    if s < step {
                        step = s;
                        enter = Some((i, g, offset));
                    }
                }
            }
            // None: unbounded, not for a bounded polytope (the row `-t <= 0` always blocks).
            let Some((i, g, offset)) = enter else {
                break;
            };
            axpy(&mut w, -step, &d);
            if !ws.try_add(problem.tol_dep_sq, i, &g, offset, 0.0) {
                break;
            }
        } else {
            // The objective is in the rows' span, `c = sum r_i g_i`: optimal when every
            // multiplier `-r_i` is non-negative, else the row of smallest index with a
            // positive `r_i` leaves.
            let r = ws.back_substitute(&h);
            let mut leave = None;
            let mut leave_index = usize::MAX;
            for (pos, (ri, index)) in r.iter().zip(&ws.index).enumerate().take(ws.len) {
                if *ri > problem.noise_rel && *index < leave_index {
                    leave = Some(pos);
                    leave_index = *index;
                }
            }
            let Some(pos) = leave else {
                optimal = true;
                break;
            };
            ws.remove(problem.tol_dep_sq, pos);
        }
    }
    let mut z = [0.0; N_VARS];
    for (zk, wk) in z.iter_mut().zip(&w) {
        *zk = *wk;
    }
    (z, w.last().copied().unwrap_or(0.0), optimal)
}

/// The parameters of one `project_with` call.
#[derive(Clone, Copy, Debug)]
struct Parameters<'p> {
    /// Right-hand sides of the runtime rows, as the file writes the rows.
    b: &'p [Real],
    /// The rate box's centre and half-widths, if the problem has one.
    rate: Option<(&'p [Real; N_VARS], &'p [Real; N_VARS])>,
}

/// The method-specific part of `project_with`: the projection onto the rows of a problem
/// whose offsets are set, and what a method keeps between calls.
trait SolveRows {
    /// Projects `z0` (solver coordinates, outside `problem`) onto `problem`; `mag_first` is
    /// `SCALE + |z0|` and the most violated row at `z0`, and `first_try` tells the call's first
    /// solve (the only one a warm start may apply to) from the solve on loosened rows. Returns
    /// the status, the iterations, the point (solver coordinates, not yet made feasible) and
    /// its largest row violation, if known.
    fn solve_rows(
        &mut self,
        problem: &Problem<'_>,
        z0: &[Real; N_VARS],
        mag_first: (Real, Violation),
        first_try: bool,
    ) -> (Status, u32, [Real; N_VARS], Option<Real>);

    /// The first solve's result is returned as it is: keep what the next call may start from.
    fn keep(&mut self);

    /// Any other result: forget it.
    fn forget(&mut self);
}

/// Projects `y` onto the rows of `base` with the runtime offsets of `parameters` (written into
/// `offsets`, which holds the fixed offsets first) by `method`; see `Status::Infeasible` for
/// when the runtime rows cannot hold.
///
/// The usual case first: the method's solve ends with every row holding. Only otherwise is a
/// point known to satisfy every row needed (the guess of `Runtime::set_offsets`, else the
/// least-violation LP's), and with it whether the rows can hold: when they cannot, the runtime
/// rows are loosened by the LP's `t` and solved again. The result is made feasible towards
/// that point.
fn solve_with<S: SolveRows>(
    method: &mut S,
    base: &Problem<'_>,
    runtime: &Runtime<'_>,
    y: &[Real; N_VARS],
    parameters: Parameters<'_>,
    offsets: &mut [Real],
) -> Solution {
    let Some(guess) = runtime.set_offsets(base, parameters.b, parameters.rate, offsets) else {
        method.forget();
        return base.invalid_input();
    };
    let problem = Problem {
        offsets: &*offsets,
        axis_box: parameters.rate.is_some(),
        ..*base
    };
    let (z0, norm, first) = match problem.start(y) {
        Start::Iterate(z0, norm, first) => (z0, norm, first),
        Start::Done(done) => {
            method.forget();
            return done;
        }
    };
    let mag = problem.scale + norm;
    let (status, iterations, z, last) = method.solve_rows(&problem, &z0, (mag, first), true);
    let holds = match last {
        Some(v) => v <= problem.feas_tol,
        None => problem.within(&z, problem.feas_tol),
    };
    if status == Status::Solved && holds {
        method.keep();
        return Solution {
            x: problem.original_coordinates(&z),
            status,
            iterations,
        };
    }
    // A point that satisfies every row: the guess, or the LP's.
    let (anchor, loosen) = if problem.within(&guess, problem.feas_tol) {
        (guess, None)
    } else {
        let (w, t, _) = least_violation(&problem, runtime.fixed, runtime.lp_limit);
        // Relative to the polytope, not to the input: the LP does not depend on it.
        let tol = problem.tol_rel * problem.scale;
        // Loosened a little more than `t`, so that the loosened rows have an interior
        // (at exactly `t` they may meet `P0` in a single point).
        (
            w,
            (t > tol).then_some(t + problem.noise_rel * (problem.scale + t)),
        )
    };
    let (problem, status, iterations, mut z, last) = match loosen {
        None => (problem, status, iterations, z, last),
        Some(t) => {
            for o in offsets.iter_mut().skip(runtime.fixed) {
                *o += t;
            }
            let problem = Problem {
                offsets: &*offsets,
                axis_box: parameters.rate.is_some(),
                ..*base
            };
            let first = problem.most_violated(&z0);
            let (status, more, z, last) = method.solve_rows(&problem, &z0, (mag, first), false);
            (problem, status, iterations.saturating_add(more), z, last)
        }
    };
    let status = problem.make_feasible_toward(&mut z, &anchor, status, last);
    method.forget();
    let status = match (status, loosen) {
        (Status::Solved, Some(_)) => Status::Infeasible,
        (status, _) => status,
    };
    Solution {
        x: problem.original_coordinates(&z),
        status,
        iterations,
    }
}
