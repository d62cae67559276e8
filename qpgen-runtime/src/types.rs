// The result type of every generated solver (its `Status` is in `status.rs`).
//
// Part of the algorithm source that qpgen embeds in every generated module (see the crate
// docs). It names the module's `Real` and `N_VARS`.

/// Result of a projection: always a point of the polytope (within the feasibility tolerance).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solution {
    /// The point.
    pub x: [Real; N_VARS],
    /// How it was obtained.
    pub status: Status,
    /// Solver iterations used.
    pub iterations: u32,
}
