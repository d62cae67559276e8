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

impl SolveRows for DualRows<'_> {
    fn solve_rows(
        &mut self,
        problem: &Problem<'_>,
        z0: &[Real; N_VARS],
        mag_first: (Real, Violation),
        first_try: bool,
    ) -> (Status, u32, [Real; N_VARS], Option<Real>) {
        let mut ws = WorkingSet::EMPTY;
        let mut z = *z0;
        let active = if first_try {
            self.solver.active_set()
        } else {
            &[]
        };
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
