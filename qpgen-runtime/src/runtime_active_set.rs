// The active-set method's part of `project_with` (see `runtime_rows.rs`): the dual active-set
// iterations on the call's offsets, warm-started on the first solve from the rows active at
// the previous call's result, which the `Solver` keeps when that result is the first solve's.
//
// Part of the algorithm source that qpgen embeds in generated active-set modules with runtime
// rows; it uses `dual.rs`, the `Solver` of `active_rows.rs` and `runtime_rows.rs`.

/// The active-set method as `solve_with` runs it.
struct DualRows<'s> {
    /// The solver, whose active rows warm-start the first solve.
    solver: &'s mut Solver,
    /// Iteration limit of one solve.
    limit: u32,
    /// The rows of the last solve's working set (the first `n_active` entries).
    active: [usize; N_VARS],
    /// How many entries of `active` are in use.
    n_active: usize,
}

/// Puts into the empty `ws` the rate box's rows that `z0` violates (at most one per
/// variable) and moves `z` from `z0` to their minimiser, when the row most violated at `z0`
/// (`first`) is one of them.
///
/// The box rows' normals are the axes, so the state is what the dual iterations would reach
/// by adding those rows one at a time, each a full step: the basis is the normals, the
/// Gram-Schmidt coefficients are zero, `z` is `z0` clamped into the box and each multiplier
/// the distance clamped, positive (dual feasible). It saves those iterations, each a scan of
/// every row. Only when a box row is the most violated: a box row that the answer does not
/// keep costs an iteration to drop again, and when the input leaves `P` with the box around
/// the previous command following it, a fixed row is the most violated and the box rows
/// violated at `z0` rarely hold at the answer.
fn seed_box(
    problem: &Problem<'_>,
    first: usize,
    z0: &[Real; N_VARS],
    ws: &mut WorkingSet<N_VARS>,
    z: &mut [Real; N_VARS],
) {
    // The box rows are the last `2 N_VARS`: `z_k <= ..`, then `-z_k <= ..`, per variable.
    let first_box = problem.offsets.len().saturating_sub(2 * N_VARS);
    if first < first_box {
        return;
    }
    let mut rows = problem.normals.get(first_box..).unwrap_or(&[]);
    let mut offsets = problem.offsets.get(first_box..).unwrap_or(&[]);
    let zero = [0.0; N_VARS];
    // Slice patterns, not `chunks_exact`: no panic path where the compiler does not inline.
    for (k, zk) in z0.iter().enumerate() {
        let ([upper, lower, more_rows @ ..], [up, low, more_offsets @ ..]) = (rows, offsets) else {
            break;
        };
        rows = more_rows;
        offsets = more_offsets;
        let (index, normal, offset, violation) = if zk - up > 0.0 {
            (first_box + 2 * k, upper, up, zk - up)
        } else if -zk - low > 0.0 {
            (first_box + 2 * k + 1, lower, low, -zk - low)
        } else {
            continue;
        };
        // `normal` is `+-e_k`: its basis vector is itself, of squared length 1.
        if ws.push(index, normal, *offset, violation, (normal, 1.0, &zero)) {
            axpy(z, -violation, normal);
        }
    }
}

impl SolveRows for DualRows<'_> {
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn solve_rows(
        &mut self,
        problem: &Problem<'_>,
        z0: &[Real; N_VARS],
        mag_first: (Real, Violation),
        first_try: bool,
    ) -> (Status, u32, [Real; N_VARS], Option<Real>) {
        let mut ws = WorkingSet::empty(mag_first.1.index, z0);
        let mut z = *z0;
        let active = if first_try {
            self.solver.active_set()
        } else {
            &[]
        };
        // With a warm start, `warm_start` moves `z` (from `z0`) once it has every row.
        let mut seeded = *z0;
        if problem.axis_box {
            seed_box(problem, mag_first.1.index, z0, &mut ws, &mut seeded);
        }
        if active.is_empty() {
            z = seeded;
        }
        let (status, iterations, last) =
            solve_from(problem, &mut ws, &mut z, mag_first, active, self.limit);
        self.active = ws.index;
        self.n_active = ws.len;
        (status, iterations, z, last)
    }

    fn keep(&mut self) {
        self.solver.active = self.active;
        self.solver.n_active = self.n_active;
    }

    fn forget(&mut self) {
        self.solver.reset();
    }
}

impl Solver {
    /// Projects `y` onto the rows of `base` with the runtime offsets of `parameters` (written
    /// into `offsets`, which holds the fixed offsets first), at most `limit` iterations per
    /// solve, warm-started from the previous call; see `Status::Infeasible` for when the
    /// runtime rows cannot hold.
    fn solve_with(
        &mut self,
        base: &Problem<'_>,
        runtime: &Runtime<'_>,
        limit: u32,
        y: &[Real; N_VARS],
        parameters: Parameters<'_>,
        offsets: &mut [Real],
    ) -> Solution {
        let mut method = DualRows {
            solver: self,
            limit,
            active: [0; N_VARS],
            n_active: 0,
        };
        solve_with(&mut method, base, runtime, y, parameters, offsets)
    }
}
