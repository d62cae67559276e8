// The `Solver` of the active-set and explicit methods: the rows active at its last `Solved`
// result. The active-set method warm-starts from them; the explicit method, whose worst case
// does not depend on history, only reports them.
//
// Part of the algorithm source that qpgen embeds in generated modules of those two methods.

/// Projection solver with the rows active at its last `Solved` result: the active-set method
/// warm-starts from them, the explicit method only reports them ([`Solver::active_set`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Solver {
    /// Independent rows active at the last `Solved` result (the first `n_active` entries).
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
    /// A solver with no active rows remembered.
    #[must_use]
    pub const fn new() -> Self {
        Solver {
            active: [0; N_VARS],
            n_active: 0,
        }
    }

    /// Forgets the active rows (and with them the warm start).
    pub fn reset(&mut self) {
        self.n_active = 0;
    }

    /// Indices of the rows active at the last `Solved` result (empty after any other status).
    #[must_use]
    pub fn active_set(&self) -> &[usize] {
        self.active.get(..self.n_active).unwrap_or(&[])
    }
}
