//! The projection algorithms of qpgen, each written once as plain `no_std` Rust.
//!
//! A generated solver is one self-contained module: qpgen parses the source files of this
//! crate (exported as text in [`source`]) with syn and emits their items next to the
//! polytope's constant tables, which it builds itself. The module defines `Real` (the scalar
//! type) and `N_VARS` (the number of variables), the only outside names the files use.
//!
//! The generator also runs these algorithms in-process (the worst-case search and
//! `qpgen check`): this crate compiles the same files once per scalar type and dimension
//! `1..=`[`MAX_DIM`] in the modules [`f64`](mod@f64) and [`f32`](mod@f32), whose functions take the
//! polytope as data. A generated module and an instance of the same scalar and dimension,
//! given the same constants, return the same bits: they are the same code.
//!
//! ```
//! use qpgen_runtime::f64::d2;
//! // The square |x|, |y| <= 1 around the safe point 0.
//! let normals = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]];
//! let offsets = [1.0; 4];
//! let problem = d2::Problem { normals: &normals, offsets: &offsets, ..d2::Problem::template() };
//! let sol = d2::active_set(&problem, 100, &[3.0, 0.5]);
//! assert_eq!(sol.status, d2::Status::Solved);
//! assert_eq!(sol.x, [1.0, 0.5]);
//! ```
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

/// The algorithm source files, as the generator embeds them.
pub mod source {
    /// The result types `Status` and `Solution`: every method uses these.
    pub const TYPES: &str = include_str!("types.rs");
    /// The polytope in solver coordinates, the row scan and the feasibility guarantee: the
    /// active-set and interior-point methods use these.
    pub const COMMON: &str = include_str!("common.rs");
    /// The dual active-set iterations (the active-set method and the interior-point crossover).
    pub const DUAL: &str = include_str!("dual.rs");
    /// The active-set method's `Solver`.
    pub const ACTIVE_SET: &str = include_str!("active_set.rs");
}

/// The largest number of variables the in-process instances cover.
pub const MAX_DIM: usize = 16;

macro_rules! instance {
    ($(#[$doc:meta])* $name:ident, $real:ty, $n:literal) => {
        $(#[$doc])*
        #[allow(dead_code, clippy::trivially_copy_pass_by_ref, clippy::many_single_char_names)]
        pub mod $name {
            /// The scalar type.
            pub type Real = $real;
            /// The number of variables.
            pub const N_VARS: usize = $n;
            include!("types.rs");
            include!("common.rs");
            include!("dual.rs");
            include!("active_set.rs");

            impl Problem<'static> {
                /// A problem with no rows and the default tolerances of this scalar type;
                /// set the rows with struct update syntax.
                #[must_use]
                pub const fn template() -> Self {
                    Problem {
                        safe_point: [0.0; N_VARS],
                        weights: None,
                        normals: &[],
                        offsets: &[],
                        scale: 1.0,
                        tol_rel: <$real>::EPSILON * 4.5,
                        noise_rel: <$real>::EPSILON * 64.0,
                        tol_dep_sq: 1e-20,
                        input_limit: 1e12,
                        feas_tol: 1e-9,
                        pullback: 1.0 - 16.0 * <$real>::EPSILON,
                    }
                }
            }

            /// One call of the active-set method from a cold start, at most `limit` iterations.
            #[must_use]
            pub fn active_set(problem: &Problem<'_>, limit: u32, y: &[Real; N_VARS]) -> Solution {
                Solver::new().solve(problem, limit, y)
            }

            impl Solver {
                /// `Solver::project` of a generated module, on the data `problem`.
                pub fn project_on(&mut self, problem: &Problem<'_>, limit: u32, y: &[Real; N_VARS]) -> Solution {
                    self.solve(problem, limit, y)
                }
            }

            /// The most violated row at `z` (solver coordinates) and its violation.
            #[must_use]
            pub fn most_violated(problem: &Problem<'_>, z: &[Real; N_VARS]) -> (usize, Real) {
                let v = problem.most_violated(z);
                (v.index, v.violation)
            }

            /// The feasibility guarantee on `z` (solver coordinates): the status to return.
            pub fn make_feasible(problem: &Problem<'_>, z: &mut [Real; N_VARS], status: Status, violation: Option<Real>) -> Status {
                problem.make_feasible(z, status, violation)
            }

            /// The dual active-set solve of the projection of the unconstrained minimiser `z`
            /// (solver coordinates), warm-started from the rows `active`, at most `limit`
            /// iterations; `first` is the most violated row at `z`, `mag = scale + |z|`.
            /// Returns the status, the iterations and the largest violation, if known.
            pub fn crossover(
                problem: &Problem<'_>,
                z: &mut [Real; N_VARS],
                (mag, first): (Real, (usize, Real)),
                active: &[usize],
                limit: u32,
            ) -> (Status, u32, Option<Real>) {
                let mut ws = WorkingSet::EMPTY;
                let first = Violation { index: first.0, violation: first.1 };
                solve_from(problem, &mut ws, z, (mag, first), active, limit)
            }
        }
    };
}

macro_rules! instances {
    ($scalar:ident, $real:ty, $($name:ident = $n:literal),*) => {
        $(instance!(
            #[doc = concat!("The algorithms for `", stringify!($real), "` and ", stringify!($n), " variables.")]
            $name, $real, $n
        );)*
    };
}

/// The algorithms in `f64`, one module per dimension.
pub mod f64 {
    instances!(
        f64,
        f64,
        d1 = 1,
        d2 = 2,
        d3 = 3,
        d4 = 4,
        d5 = 5,
        d6 = 6,
        d7 = 7,
        d8 = 8,
        d9 = 9,
        d10 = 10,
        d11 = 11,
        d12 = 12,
        d13 = 13,
        d14 = 14,
        d15 = 15,
        d16 = 16
    );
}

/// The algorithms in `f32`, one module per dimension.
pub mod f32 {
    instances!(
        f32,
        f32,
        d1 = 1,
        d2 = 2,
        d3 = 3,
        d4 = 4,
        d5 = 5,
        d6 = 6,
        d7 = 7,
        d8 = 8,
        d9 = 9,
        d10 = 10,
        d11 = 11,
        d12 = 12,
        d13 = 13,
        d14 = 14,
        d15 = 15,
        d16 = 16
    );
}
