// The active-set method: the dual active-set iterations of `dual.rs` from the input (cold)
// or from the previous call's active rows (warm), then the feasibility guarantee.
//
// Part of the algorithm source that qpgen embeds in generated modules; it uses `common.rs`
// and `dual.rs`.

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
        Solver {
            active: [0; N_VARS],
            n_active: 0,
        }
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

    /// Projects `y` onto `problem` with at most `limit` iterations, warm-started from the
    /// previous call.
    fn solve(&mut self, problem: &Problem<'_>, limit: u32, y: &[Real; N_VARS]) -> Solution {
        let Some((z0, norm)) = problem.solver_coordinates(y) else {
            self.reset();
            return Solution {
                x: problem.safe_point,
                status: Status::InvalidInput,
                iterations: 0,
            };
        };
        let first = problem.most_violated(&z0);
        if first.violation <= 0.0 {
            self.reset();
            return Solution {
                x: *y,
                status: Status::Inside,
                iterations: 0,
            };
        }
        let mut ws = WorkingSet::EMPTY;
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
