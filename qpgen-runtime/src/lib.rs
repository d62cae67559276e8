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

#[cfg(feature = "engine")]
extern crate alloc;

/// The status of a call (embedded in every generated module as `Status`).
pub mod status;

#[cfg(feature = "engine")]
#[macro_use]
pub mod engine;

/// Without the `engine` feature the instances have no engine.
#[cfg(not(feature = "engine"))]
macro_rules! instance_engine {
    () => {};
}

/// The algorithm source files, as the generator embeds them.
pub mod source {
    /// The status of a call, `Status`: every method uses it.
    pub const STATUS: &str = include_str!("status.rs");
    /// The result type `Solution`: every method uses it.
    pub const TYPES: &str = include_str!("types.rs");
    /// The polytope in solver coordinates, the row scan and the feasibility guarantee: the
    /// active-set and interior-point methods use these.
    pub const COMMON: &str = include_str!("common.rs");
    /// The dual active-set iterations (the active-set method and the interior-point crossover).
    pub const DUAL: &str = include_str!("dual.rs");
    /// The `Solver` of the active-set and explicit methods: the rows active at its last result.
    pub const ACTIVE_ROWS: &str = include_str!("active_rows.rs");
    /// The active-set method (`Solver::solve`).
    pub const ACTIVE_SET: &str = include_str!("active_set.rs");
    /// Rows with offsets given at each call and the rate box: the parameters, the
    /// least-violation LP and `project_with`'s decisions, which every method shares
    /// (`solve_with`).
    pub const RUNTIME_ROWS: &str = include_str!("runtime_rows.rs");
    /// The active-set method's part of `project_with` (`Solver::solve_with`).
    pub const RUNTIME_ACTIVE_SET: &str = include_str!("runtime_active_set.rs");
    /// The interior-point method's part of `project_with` (`solve_with_ipm`).
    pub const RUNTIME_INTERIOR_POINT: &str = include_str!("runtime_interior_point.rs");
    /// The explicit method: the point-location tree, the regions' affine maps and its `Solver`.
    pub const EXPLICIT: &str = include_str!("explicit.rs");
    /// The interior-point method: the Newton steps, the polish, the factorisation and its
    /// `Solver` (it uses `COMMON` and `DUAL` for the crossover).
    pub const INTERIOR_POINT: &str = include_str!("interior_point.rs");
}

/// The largest number of variables the in-process instances cover.
pub const MAX_DIM: usize = 16;

macro_rules! instance {
    ($(#[$doc:meta])* $name:ident, $real:ty, $n:literal) => {
        $(#[$doc])*
        #[allow(dead_code, clippy::trivially_copy_pass_by_ref, clippy::many_single_char_names)]
        pub mod $name {
            instance_engine!();

            /// The scalar type.
            pub type Real = $real;
            /// The number of variables.
            pub const N_VARS: usize = $n;
            pub use crate::status::Status;
            include!("types.rs");
            include!("common.rs");
            include!("dual.rs");
            include!("active_rows.rs");
            include!("active_set.rs");
            include!("runtime_rows.rs");
            include!("runtime_active_set.rs");

            /// The explicit method, in a module of its own: its `Solver` is not the
            /// active-set method's.
            pub mod explicit {
                #[allow(clippy::wildcard_imports)]
                use super::*;
                include!("active_rows.rs");
                include!("explicit.rs");

                /// One call of the explicit method on the data `problem` and `tree`.
                #[must_use]
                pub fn project<const T: usize, const C: usize>(problem: &Problem<'_>, tree: &Tree<'_, T, C>, y: &[Real; N_VARS]) -> Solution {
                    Solver::new().solve(problem, tree, y)
                }

                impl Solver {
                    /// `Solver::project` of a generated module, on the data `problem` and `tree`.
                    pub fn project_on<const T: usize, const C: usize>(&mut self, problem: &Problem<'_>, tree: &Tree<'_, T, C>, y: &[Real; N_VARS]) -> Solution {
                        self.solve(problem, tree, y)
                    }
                }
            }

            /// The interior-point method, in a module of its own: its `Solver` is not the
            /// active-set method's.
            pub mod interior_point {
                #[allow(clippy::wildcard_imports)]
                use super::*;
                include!("interior_point.rs");
                include!("runtime_interior_point.rs");

                /// One call of the interior-point method on the data `problem` and `ipm`;
                /// `rows` holds one entry per row of `problem`.
                #[must_use]
                pub fn project(problem: &Problem<'_>, ipm: &Ipm<'_>, rows: &mut [RowState], y: &[Real; N_VARS]) -> Solution {
                    solve(problem, ipm, rows, y)
                }

                /// `project_with` of a generated interior-point module with runtime rows, on the
                /// data `problem` (every row, the fixed offsets first), `ipm` (its tables for every
                /// row) and `runtime`; `rows` holds one entry per row, and `b`, `rate` and
                /// `offsets` are as for the active-set method's `Solver::project_with_on`.
                #[must_use]
                #[allow(clippy::too_many_arguments)]
                pub fn project_with(
                    problem: &Problem<'_>,
                    ipm: &Ipm<'_>,
                    rows: &mut [RowState],
                    runtime: &Runtime<'_>,
                    y: &[Real; N_VARS],
                    b: &[Real],
                    rate: Option<(&[Real; N_VARS], &[Real; N_VARS])>,
                    offsets: &mut [Real],
                ) -> Solution {
                    solve_with_ipm(problem, ipm, rows, runtime, y, Parameters { b, rate }, offsets)
                }

                /// The factors of `I + N^T N` from the `products` of its rows (see
                /// `Ipm::start_factors`), computed as the iterations factor their matrices.
                #[must_use]
                pub fn start_factors(products: &[[Real; N_PAIRS]], pivot_min: Real) -> [[Real; N_VARS]; N_VARS] {
                    let mut g = [0.0; N_PAIRS];
                    for row in products {
                        for (gp, pp) in g.iter_mut().zip(row) {
                            *gp += pp;
                        }
                    }
                    let mut k = [[0.0; N_VARS]; N_VARS];
                    factor_pairs(&g, pivot_min, &mut k);
                    k
                }
            }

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
                        axis_box: false,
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

            impl Solver {
                /// `Solver::project_with` of a generated module with runtime rows, on the data
                /// `problem` (every row, the fixed offsets first) and `runtime`: `b` holds the
                /// runtime rows' right-hand sides, `rate` the box's centre and half-widths, and
                /// `offsets` (one entry per row, the fixed offsets first) receives the call's
                /// offsets.
                #[allow(clippy::too_many_arguments)]
                pub fn project_with_on(
                    &mut self,
                    problem: &Problem<'_>,
                    runtime: &Runtime<'_>,
                    limit: u32,
                    y: &[Real; N_VARS],
                    b: &[Real],
                    rate: Option<(&[Real; N_VARS], &[Real; N_VARS])>,
                    offsets: &mut [Real],
                ) -> Solution {
                    self.solve_with(problem, runtime, limit, y, Parameters { b, rate }, offsets)
                }
            }

            /// The least-violation LP of the rows after the first `fixed` (see
            /// `runtime_rows.rs`): the point, its largest violation `t` and whether it is optimal.
            #[must_use]
            pub fn lp_least_violation(problem: &Problem<'_>, fixed: usize, limit: u32) -> ([Real; N_VARS], Real, bool) {
                least_violation(problem, fixed, limit)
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
                let mut ws = WorkingSet::empty(first.0, z);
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

// The square's projections are exact in binary: compared bit for bit.
#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use crate::f64::d2::explicit::{project, Leaf, Node, Region, Solver, Tree};
    use crate::f64::d2::{Problem, Status};

    /// The square `|x|, |y| <= 1` around the safe point 0: rows `x <= 1`, `-x <= 1`, `y <= 1`,
    /// `-y <= 1`.
    const NORMALS: [[f64; 2]; 4] = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]];
    const OFFSETS: [f64; 4] = [1.0; 4];

    const fn node(normal: [f64; 2], below: u32, above: u32) -> Node<1, 2> {
        Node {
            normals: [[normal[0]], [normal[1]]],
            offsets: [1.0],
            child: [below, above],
        }
    }

    const fn region(keep: [f64; 2], offset: [f64; 2], rows: [usize; 2], rank: usize) -> Region {
        Region {
            map: [[keep[0], 0.0], [0.0, keep[1]]],
            offset,
            rows,
            rank,
        }
    }

    /// One leaf per region, each checking every row.
    const LEAVES: [Leaf; 9] = {
        let mut leaves = [Leaf {
            region: 0,
            checks: [0, 4, 4],
        }; 9];
        let mut i: u32 = 0;
        while i < 9 {
            leaves[i as usize].region = i;
            i += 1;
        }
        leaves
    };
    const CHECKS: [u16; 4] = [0, 1, 2, 3];

    /// 8 nodes: leaves start at child 8.
    const R: u32 = 8;
    /// Split on x first (right, middle, left column), then on y.
    const NODES: [Node<1, 2>; 8] = [
        node([1.0, 0.0], 1, 2),          // 0: x <= 1?
        node([-1.0, 0.0], 3, 4),         // 1: x >= -1?
        node([0.0, 1.0], 5, R + 5),      // 2 (x > 1): y <= 1?
        node([0.0, 1.0], 6, R + 3),      // 3 (middle): y <= 1?
        node([0.0, 1.0], 7, R + 7),      // 4 (x < -1): y <= 1?
        node([0.0, -1.0], R + 1, R + 6), // 5: y >= -1?
        node([0.0, -1.0], R, R + 4),     // 6: y >= -1?
        node([0.0, -1.0], R + 2, R + 8), // 7: y >= -1?
    ];
    const REGIONS: [Region; 9] = [
        region([1.0, 1.0], [0.0, 0.0], [0, 0], 0),   // 0: interior
        region([0.0, 1.0], [1.0, 0.0], [0, 0], 1),   // 1: x = 1
        region([0.0, 1.0], [-1.0, 0.0], [1, 0], 1),  // 2: x = -1
        region([1.0, 0.0], [0.0, 1.0], [2, 0], 1),   // 3: y = 1
        region([1.0, 0.0], [0.0, -1.0], [3, 0], 1),  // 4: y = -1
        region([0.0, 0.0], [1.0, 1.0], [0, 2], 2),   // 5: (1, 1)
        region([0.0, 0.0], [1.0, -1.0], [0, 3], 2),  // 6: (1, -1)
        region([0.0, 0.0], [-1.0, 1.0], [1, 2], 2),  // 7: (-1, 1)
        region([0.0, 0.0], [-1.0, -1.0], [1, 3], 2), // 8: (-1, -1)
    ];
    const TREE: Tree<'static, 1, 2> = Tree {
        nodes: &NODES,
        leaves: &LEAVES,
        tests: &[],
        regions: &REGIONS,
        checks: &CHECKS,
        near_norm: 0.0,
        depth: 4,
        unchecked_norm: -1.0,
    };

    fn square() -> Problem<'static> {
        Problem {
            normals: &NORMALS,
            offsets: &OFFSETS,
            ..Problem::template()
        }
    }

    #[test]
    fn projects_onto_the_square() {
        let p = square();
        let cases = [
            ([3.0, 0.5], [1.0, 0.5], 3),
            ([-3.0, 0.5], [-1.0, 0.5], 4),
            ([0.25, 2.0], [0.25, 1.0], 3),
            ([0.25, -2.0], [0.25, -1.0], 4),
            ([2.0, 2.0], [1.0, 1.0], 2),
            ([2.0, -2.0], [1.0, -1.0], 3),
            ([-2.0, 2.0], [-1.0, 1.0], 3),
            ([-2.0, -5.0], [-1.0, -1.0], 4),
            ([1e300, -1e300], [1.0, -1.0], 3),
        ];
        for (y, x, tests) in cases {
            let sol = project(&p, &TREE, &y);
            assert_eq!(sol.status, Status::Solved, "{y:?}");
            assert_eq!(sol.x, x, "{y:?}");
            assert_eq!(sol.iterations, tests, "{y:?}");
        }
    }

    #[test]
    fn inside_invalid_and_active_rows() {
        let p = square();
        let mut solver = Solver::new();
        let sol = solver.project_on(&p, &TREE, &[2.0, -2.0]);
        assert_eq!(sol.x, [1.0, -1.0]);
        assert_eq!(solver.active_set(), &[0, 3]);
        let sol = solver.project_on(&p, &TREE, &[0.5, 1.0]);
        assert_eq!(
            (sol.x, sol.status, sol.iterations),
            ([0.5, 1.0], Status::Inside, 0)
        );
        assert_eq!(solver.active_set(), &[] as &[usize]);
        solver.project_on(&p, &TREE, &[0.0, 3.0]);
        assert_eq!(solver.active_set(), &[2]);
        let sol = solver.project_on(&p, &TREE, &[f64::NAN, 0.0]);
        assert_eq!((sol.x, sol.status), ([0.0, 0.0], Status::InvalidInput));
        assert_eq!(solver.active_set(), &[] as &[usize]);
    }

    #[test]
    fn a_broken_tree_gives_a_feasible_point() {
        let p = square();
        // A walk that ends on a node, and a map that leaves the polytope.
        let short = Tree { depth: 1, ..TREE };
        let sol = project(&p, &short, &[3.0, 0.0]);
        assert_eq!(
            (sol.x, sol.status, sol.iterations),
            ([0.0, 0.0], Status::NumericalError, 1)
        );
        let outside = [region([2.0, 2.0], [0.0, 0.0], [0, 0], 1); 9];
        let bad = Tree {
            regions: &outside,
            ..TREE
        };
        let sol = project(&p, &bad, &[3.0, 0.5]);
        assert_eq!(sol.status, Status::Solved);
        assert!(
            sol.x[0] <= 1.0 + p.feas_tol && sol.x[0] > 0.99,
            "{:?}",
            sol.x
        );
        // A map that overflows: not finite, so the safe point, whatever the rows listed.
        let overflow = [region([f64::MAX, f64::MAX], [0.0, 0.0], [0, 0], 1); 9];
        let unlisted = [Leaf {
            region: 1,
            checks: [0, 0, 0],
        }; 9];
        let infinite = Tree {
            regions: &overflow,
            leaves: &unlisted,
            ..TREE
        };
        let lost = project(&p, &infinite, &[3.0, 0.5]);
        assert_eq!((lost.x, lost.status), ([0.0, 0.0], Status::NumericalError));
        // Below `unchecked_norm` the map is trusted: no scan, so the broken map shows.
        let trusted = Tree {
            unchecked_norm: 4.0,
            ..bad
        };
        assert_eq!(project(&p, &trusted, &[3.0, 0.5]).x, [6.0, 1.0]);
        assert_eq!(project(&p, &trusted, &[5.0, 0.5]).x[0], sol.x[0]);
        // Only the listed rows are checked: a near list without row 0 (`x <= 1`) lets the
        // broken map through up to the near norm; beyond it the full list catches it.
        let leaves = [Leaf {
            region: 1,
            checks: [0, 3, 4],
        }; 9];
        let partial = Tree {
            leaves: &leaves,
            checks: &[1, 2, 3, 0],
            near_norm: 4.0,
            ..bad
        };
        assert_eq!(project(&p, &partial, &[3.0, 0.5]).x, [6.0, 1.0]);
        assert_eq!(project(&p, &partial, &[5.0, 0.5]).x[0], sol.x[0]);
        // A list beyond the table: every row is checked.
        let beyond = Tree {
            checks: &[1, 2],
            ..partial
        };
        assert_eq!(project(&p, &beyond, &[3.0, 0.5]).x[0], sol.x[0]);
    }

    #[test]
    fn the_tree_decides_inside_below_the_unchecked_norm() {
        let p = square();
        let trusted = Tree {
            unchecked_norm: 2.0,
            ..TREE
        };
        // Located in the interior: the input, bit for bit, with no row scan (a point just
        // outside that the tree places inside is taken as inside).
        let sol = project(&p, &trusted, &[0.5, -0.25]);
        assert_eq!(
            (sol.x, sol.status, sol.iterations),
            ([0.5, -0.25], Status::Inside, 4)
        );
        // Beyond it the interior's answer is checked: a wrong tree cannot give `Inside`.
        let wrong = [node([1.0, 0.0], R, R); 8];
        let far = Tree {
            nodes: &wrong,
            unchecked_norm: 2.0,
            ..TREE
        };
        let sol = project(&p, &far, &[3.0, 0.0]);
        assert_eq!(sol.status, Status::Solved);
        assert!(sol.x[0] <= 1.0 + p.feas_tol, "{:?}", sol.x);
        assert_eq!(project(&p, &far, &[1.5, 0.0]).status, Status::Inside);
        // Regions are found and mapped the same way with and without the check.
        for y in [[3.0, 0.5], [2.0, -2.0], [0.25, 1.5]] {
            assert_eq!(project(&p, &trusted, &y), project(&p, &TREE, &y), "{y:?}");
        }
    }
}

// Runtime rows and the rate box on the square: exact cases, compared bit for bit or to 1e-12.
#[cfg(test)]
#[allow(clippy::float_cmp)]
mod runtime_tests {
    use crate::f64::d2::{lp_least_violation, Problem, Runtime, Solver, Status};

    /// The square `|x|, |y| <= 1`, then the runtime row `-x <= -b` (`x >= b`), then the box.
    const NORMALS: [[f64; 2]; 7] = [
        [1.0, 0.0],
        [-1.0, 0.0],
        [0.0, 1.0],
        [0.0, -1.0],
        [-1.0, 0.0],
        [1.0, 0.0],
        [-1.0, 0.0],
    ];
    const OFFSETS: [f64; 7] = [1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
    pub(super) const RUNTIME: Runtime<'static> = Runtime {
        fixed: 4,
        scale: &[-1.0],
        shift: &[0.0],
        lp_limit: 20,
    };

    pub(super) fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= 1e-12)
    }

    /// Runtime row `x >= b` on the square, without a box.
    fn project(b: f64, y: [f64; 2]) -> (crate::f64::d2::Solution, [f64; 5]) {
        let problem = Problem {
            normals: &NORMALS[..5],
            offsets: &OFFSETS[..5],
            ..Problem::template()
        };
        let mut offsets = [1.0, 1.0, 1.0, 1.0, 0.0];
        let sol =
            Solver::new().project_with_on(&problem, &RUNTIME, 50, &y, &[b], None, &mut offsets);
        (sol, offsets)
    }

    #[test]
    fn feasible_runtime_row_gives_the_projection() {
        // The safe point violates x >= 0.5: the LP finds a feasible anchor.
        let (sol, offsets) = project(0.5, [0.0, 0.25]);
        assert_eq!(sol.status, Status::Solved);
        assert!(close(sol.x, [0.5, 0.25]), "{:?}", sol.x);
        assert_eq!(offsets[4], -0.5);
        let (sol, _) = project(0.5, [0.75, 0.25]);
        assert_eq!((sol.status, sol.x), (Status::Inside, [0.75, 0.25]));
    }

    #[test]
    fn infeasible_runtime_row_is_loosened_by_the_least_violation() {
        // x >= 1.5 cannot hold with x <= 1: the least violation is 0.5, at x = 1.
        let (sol, offsets) = project(1.5, [0.0, 0.25]);
        assert_eq!(sol.status, Status::Infeasible);
        assert!(close(sol.x, [1.0, 0.25]), "{:?}", sol.x);
        assert!((offsets[4] + 1.0).abs() <= 1e-12, "{offsets:?}");
        let problem = Problem {
            normals: &NORMALS[..5],
            offsets: &[1.0, 1.0, 1.0, 1.0, -1.5],
            ..Problem::template()
        };
        let (z, t, optimal) = lp_least_violation(&problem, 4, 20);
        assert!(optimal);
        assert!(
            (t - 0.5).abs() <= 1e-12 && (z[0] - 1.0).abs() <= 1e-12,
            "{z:?} {t}"
        );
    }

    #[test]
    fn rate_box_and_invalid_parameters() {
        let problem = Problem {
            normals: &NORMALS[..4],
            offsets: &OFFSETS[..4],
            ..Problem::template()
        };
        let mut box_normals = [[0.0; 2]; 8];
        box_normals[..4].copy_from_slice(&NORMALS[..4]);
        box_normals[4..].copy_from_slice(&[[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]);
        let problem = Problem {
            normals: &box_normals,
            ..problem
        };
        let runtime = Runtime {
            fixed: 4,
            scale: &[],
            shift: &[],
            lp_limit: 20,
        };
        let mut offsets = [1.0; 8];
        let mut solver = Solver::new();
        let centre = [0.875, 0.875];
        let delta = [0.25, 0.25];
        let sol = solver.project_with_on(
            &problem,
            &runtime,
            50,
            &[-3.0, 0.0],
            &[],
            Some((&centre, &delta)),
            &mut offsets,
        );
        assert_eq!(
            (sol.status, sol.x),
            (Status::Solved, [0.625, 0.625]),
            "{offsets:?}"
        );
        assert_eq!(offsets[4..], [1.125, -0.625, 1.125, -0.625]);
        let sol = solver.project_with_on(
            &problem,
            &runtime,
            50,
            &[3.0, 0.0],
            &[],
            Some((&centre, &[-0.25, 0.25])),
            &mut offsets,
        );
        assert_eq!((sol.status, sol.x), (Status::InvalidInput, [0.0, 0.0]));
        let sol = solver.project_with_on(
            &problem,
            &runtime,
            50,
            &[3.0, 0.0],
            &[],
            Some((&[f64::NAN, 0.0], &delta)),
            &mut offsets,
        );
        assert_eq!(sol.status, Status::InvalidInput);
        let (sol, _) = project(f64::INFINITY, [0.0, 0.0]);
        assert_eq!(sol.status, Status::InvalidInput);
    }
}

// The interior-point method's `project_with` on the same square: the same answers.
#[cfg(test)]
#[allow(clippy::float_cmp)]
mod runtime_ipm_tests {
    use super::runtime_tests::{close, RUNTIME};
    use crate::f64::d2::interior_point::{project_with, start_factors, Ipm, RowState, N_PAIRS};
    use crate::f64::d2::{Problem, Status};

    /// The square `|x|, |y| <= 1`, the runtime row `x >= b`, then the box.
    const NORMALS: [[f64; 2]; 9] = [
        [1.0, 0.0],
        [-1.0, 0.0],
        [0.0, 1.0],
        [0.0, -1.0],
        [-1.0, 0.0],
        [1.0, 0.0],
        [-1.0, 0.0],
        [0.0, 1.0],
        [0.0, -1.0],
    ];
    /// `project_with` on the square with the runtime row `x >= b` and the box `rate`.
    fn project(
        b: f64,
        rate: Option<([f64; 2], [f64; 2])>,
        y: [f64; 2],
    ) -> crate::f64::d2::Solution {
        let normals = &NORMALS[..if rate.is_some() { 9 } else { 5 }];
        let products: std::vec::Vec<[f64; N_PAIRS]> = normals
            .iter()
            .map(|r| [r[0] * r[0], r[0] * r[1], r[1] * r[1]])
            .collect();
        #[allow(clippy::cast_precision_loss)]
        let ipm = Ipm {
            products: &products,
            start_factors: start_factors(&products, 1.0),
            inv_m: 1.0 / normals.len() as f64,
            max_iterations: 1,
            crossover_iterations: Some(40),
            tol_primal: 1e-13,
            tol_dual: 1e-4,
            tol_gap: 1e-18,
            eta: 0.99,
            step_limit: 1.0 / 0.99,
            floor: 1e-8,
            pivot_min: 1.0,
            polish_tol: 1.5e-14,
            polish_dual_tol: 1e-10,
            guess_ratio: 0.1,
            polish_max_rows: 6,
        };
        let mut offsets = std::vec![1.0; normals.len()];
        let problem = Problem {
            normals,
            offsets: &offsets.clone(),
            ..Problem::template()
        };
        let mut rows = std::vec![RowState::ZERO; normals.len()];
        let rate = rate.as_ref().map(|(c, d)| (c, d));
        project_with(
            &problem,
            &ipm,
            &mut rows,
            &RUNTIME,
            &y,
            &[b],
            rate,
            &mut offsets,
        )
    }

    extern crate std;

    #[test]
    fn feasible_infeasible_box_and_invalid() {
        // The safe point violates x >= 0.5: the LP finds a feasible anchor.
        let sol = project(0.5, None, [0.0, 0.25]);
        assert_eq!(sol.status, Status::Solved);
        assert!(close(sol.x, [0.5, 0.25]), "{:?}", sol.x);
        let sol = project(0.5, None, [0.75, 0.25]);
        assert_eq!((sol.status, sol.x), (Status::Inside, [0.75, 0.25]));
        // x >= 1.5 cannot hold with x <= 1: loosened by the least violation 0.5, at x = 1.
        let sol = project(1.5, None, [0.0, 0.25]);
        assert_eq!(sol.status, Status::Infeasible);
        assert!(close(sol.x, [1.0, 0.25]), "{:?}", sol.x);
        // The box |x - 0.875| <= 0.25 (and x >= -1): the corner (0.625, 0.625).
        let rate = Some(([0.875, 0.875], [0.25, 0.25]));
        let sol = project(-1.0, rate, [-3.0, 0.0]);
        assert_eq!(sol.status, Status::Solved);
        assert!(close(sol.x, [0.625, 0.625]), "{:?}", sol.x);
        let sol = project(-1.0, Some(([0.875, 0.875], [-0.25, 0.25])), [3.0, 0.0]);
        assert_eq!((sol.status, sol.x), (Status::InvalidInput, [0.0, 0.0]));
        let sol = project(f64::NAN, None, [3.0, 0.0]);
        assert_eq!((sol.status, sol.x), (Status::InvalidInput, [0.0, 0.0]));
    }
}

// The interior-point method against the active-set method on a few small polytopes.
#[cfg(test)]
#[allow(clippy::too_many_lines, clippy::cast_possible_truncation)] // one macro-generated test per instance; f64 constants rounded to f32
mod ipm_tests {
    extern crate std;
    use std::{vec, vec::Vec};

    macro_rules! ipm_test {
        ($name:ident, $real:ident, $d:ident, $tol:expr, $params:expr) => {
            #[test]
            fn $name() {
                use crate::$real::$d as m;
                use m::interior_point::{project, start_factors, Ipm, RowState, N_PAIRS};
                type Real = $real;
                const N: usize = m::N_VARS;
                // The box |x_k| <= 1 plus the cuts sum x_k <= 1 and x_0 - x_1 <= 1.2 (unit
                // rows, safe point 0).
                let mut normals: Vec<[Real; N]> = Vec::new();
                let mut offsets: Vec<Real> = Vec::new();
                for k in 0..N {
                    for sign in [1.0, -1.0] {
                        let mut row = [0.0; N];
                        row[k] = sign;
                        normals.push(row);
                        offsets.push(1.0);
                    }
                }
                #[allow(clippy::cast_precision_loss)]
                let inv_sqrt_n = 1.0 / (N as Real).sqrt();
                normals.push([inv_sqrt_n; N]);
                offsets.push(0.9);
                if N > 1 {
                    let mut row = [0.0; N];
                    if let [first, second, ..] = &mut row[..] {
                        *first = core::f64::consts::FRAC_1_SQRT_2 as Real;
                        *second = -core::f64::consts::FRAC_1_SQRT_2 as Real;
                    }
                    normals.push(row);
                    offsets.push(0.85);
                }
                let problem = m::Problem {
                    normals: &normals,
                    offsets: &offsets,
                    feas_tol: $tol * 0.1,
                    ..m::Problem::template()
                };
                let products: Vec<[Real; N_PAIRS]> = normals
                    .iter()
                    .map(|row| {
                        let mut out = [0.0; N_PAIRS];
                        let mut p = 0;
                        for j in 0..N {
                            for k in j..N {
                                out[p] = row[j] * row[k];
                                p += 1;
                            }
                        }
                        out
                    })
                    .collect();
                let (tol_primal, tol_dual, tol_gap, floor, polish_dual_tol, polish_tol): (
                    Real,
                    Real,
                    Real,
                    Real,
                    Real,
                    Real,
                ) = $params;
                #[allow(clippy::cast_precision_loss)]
                let base = Ipm {
                    products: &products,
                    start_factors: start_factors(&products, 1.0),
                    inv_m: 1.0 / normals.len() as Real,
                    max_iterations: 1,
                    crossover_iterations: Some(100),
                    tol_primal,
                    tol_dual,
                    tol_gap,
                    eta: 0.99,
                    step_limit: 1.0 / 0.99,
                    floor,
                    pivot_min: 1.0,
                    polish_tol,
                    polish_dual_tol,
                    guess_ratio: 0.1,
                    polish_max_rows: 3 * N,
                };
                let mut rows = vec![RowState::ZERO; normals.len()];
                // Seeded queries from just outside to far away.
                let mut state: u64 = 0x5EED;
                let mut next = || {
                    state = state
                        .wrapping_mul(6_364_136_223_846_793_005)
                        .wrapping_add(1);
                    #[allow(clippy::cast_precision_loss)]
                    let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                    2.0 * u - 1.0
                };
                for case in 0..300 {
                    let mut y = [0.0; N];
                    #[allow(clippy::cast_possible_truncation)]
                    for v in &mut y {
                        *v = (next() * [1.5, 4.0, 100.0][case % 3]) as Real;
                    }
                    let exact = m::active_set(&problem, 100, &y);
                    for (limit, crossover) in [(1, Some(100)), (5, Some(100)), (60, None)] {
                        let ipm = Ipm {
                            max_iterations: limit,
                            crossover_iterations: crossover,
                            ..base
                        };
                        let sol = project(&problem, &ipm, &mut rows, &y);
                        let mag = 1.0 + y.iter().fold(0.0 as Real, |a, v| a.max(v.abs()));
                        if exact.status == m::Status::Inside {
                            assert_eq!((sol.status, sol.x), (m::Status::Inside, y));
                            continue;
                        }
                        assert_eq!(sol.status, m::Status::Solved, "{y:?} {limit}");
                        for (a, b) in sol.x.iter().zip(&exact.x) {
                            assert!(
                                (a - b).abs() <= $tol * mag,
                                "{y:?} {limit}: {:?} vs {:?}",
                                sol.x,
                                exact.x
                            );
                        }
                        for (row, o) in normals.iter().zip(&offsets) {
                            let v: Real = row.iter().zip(&sol.x).map(|(a, x)| a * x).sum();
                            // Summed in another order than the solver's: twice the tolerance.
                            assert!(v - o <= 2.0 * problem.feas_tol, "{y:?}");
                        }
                    }
                }
                let sol = project(&problem, &base, &mut rows, &[Real::NAN; N]);
                assert_eq!((sol.status, sol.x), (m::Status::InvalidInput, [0.0; N]));
            }
        };
    }

    const F64: (f64, f64, f64, f64, f64, f64) = (1e-13, 1e-4, 1e-18, 1e-8, 1e-10, 1.5e-14);
    const F32: (f32, f32, f32, f32, f32, f32) = (1e-5, 1e-2, 1e-8, 1e-4, 1e-5, 8e-6);
    ipm_test!(ipm_f64_d1, f64, d1, 1e-9, F64);
    ipm_test!(ipm_f64_d2, f64, d2, 1e-9, F64);
    ipm_test!(ipm_f64_d3, f64, d3, 1e-9, F64);
    ipm_test!(ipm_f64_d5, f64, d5, 1e-9, F64);
    ipm_test!(ipm_f32_d2, f32, d2, 1e-4, F32);
    ipm_test!(ipm_f32_d3, f32, d3, 1e-4, F32);
}
