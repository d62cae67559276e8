// The status of a call, the same for every generated solver, every method and the in-process
// engine: it names nothing of a module.
//
// Part of the algorithm source that qpgen embeds in every generated module (see the crate
// docs); in this crate it is the module `status`, which every instance and the engine use.

/// What happened in a call to `Solver::project`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    /// The input was already inside the polytope; it is returned unchanged.
    Inside,
    /// The input was outside; the result is its projection.
    Solved,
    /// The iteration limit was reached; the result is a feasible point on the segment
    /// from the safe point towards the last iterate, not the projection.
    MaxIterations,
    /// A numerical problem stopped the solver; the result is a feasible point on the
    /// segment from the safe point towards the last iterate, or the safe point itself.
    NumericalError,
    /// The input had a NaN or infinite entry (or, for `project_with`, a parameter did, or a
    /// rate-box half-width was negative); the result is the safe point.
    InvalidInput,
    /// `project_with` only: the rows given at run time cannot all hold together with the fixed
    /// rows. The result is inside the fixed polytope, violates the runtime rows by the least
    /// amount `t` that some point of it can (the same `t` for every runtime row, a distance in
    /// solver coordinates), and is the projection onto the fixed rows with the runtime rows
    /// loosened by `t` (and a rounding margin).
    Infeasible,
}

impl Status {
    /// True when the result is the exact projection (statuses `Inside` and `Solved`).
    #[must_use]
    pub const fn is_optimal(self) -> bool {
        matches!(self, Status::Inside | Status::Solved)
    }
}
