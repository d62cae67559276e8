// The active-set method: the dual active-set iterations of `dual.rs` from the input (cold)
// or from the previous call's active rows (warm), then the feasibility guarantee.
//
// Part of the algorithm source that qpgen embeds in generated modules; it uses `common.rs`,
// `dual.rs` and the `Solver` of `active_rows.rs`.

impl Solver {
    /// Projects `y` onto `problem` with at most `limit` iterations, warm-started from the
    /// previous call.
    fn solve(&mut self, problem: &Problem<'_>, limit: u32, y: &[Real; N_VARS]) -> Solution {
        let (z0, norm, first) = match problem.start(y) {
            Start::Iterate(z0, norm, first) => (z0, norm, first),
            Start::Done(done) => {
                self.reset();
                return done;
            }
        };
        let mut ws = WorkingSet::empty(first.index, &z0);
        let mut z = z0;
        let (status, iterations, last) = solve_from(
            problem,
            &mut ws,
            &mut z,
            (problem.scale + norm, first),
            self.active_set(),
            limit,
        );
        let status = problem.make_feasible(&mut z, status, last);
        if status == Status::Solved {
            self.active = ws.index;
            self.n_active = ws.len;
        } else {
            self.reset();
        }
        Solution {
            x: problem.original_coordinates(&z),
            status,
            iterations,
        }
    }
}
