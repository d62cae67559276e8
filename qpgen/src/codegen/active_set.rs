//! The dual active-set solver (Goldfarb-Idnani for the identity Hessian).
//!
//! In solver coordinates `z = sqrt(W) (x - c)` every row is a unit normal and every offset is
//! positive, so `z = 0` (the safe point) is strictly feasible. The method starts from the
//! unconstrained minimiser `z0` (or from the previous call's active set), adds the most violated
//! row, and moves along the part of its normal orthogonal to the working rows, dropping rows
//! whose multiplier reaches zero. Working rows stay linearly independent; their orthogonal
//! basis is kept by Gram-Schmidt with reorthogonalisation, so no square roots are needed.

use proc_macro2::{Literal, TokenStream};
use quote::quote;

use super::{lit, matrix, show, vector};
use crate::math::solver_data::SolverData;

/// Doc lines stating the method and the accuracy contract.
///
/// The lines document the module from outside, so links name the module: `module`.
pub(super) fn method_doc(data: &SolverData, module: &str) -> Vec<String> {
    let mut doc = vec![
        format!(
            " Method: active-set, scalar `{}`, at most {} iterations.",
            data.scalar.name(),
            data.max_iterations
        ),
        String::new(),
        " # Contract".into(),
        String::new(),
    ];
    doc.extend(super::feasibility_doc(data, module));
    doc.extend([
        " With status `Solved` no row is violated by more than `TOL_REL (SCALE + |z0|)` before the final check, where `|z0|` is the max-norm distance of".into(),
        format!(
            " the input from [`SAFE_POINT`]({module}::SAFE_POINT) in solver coordinates, `TOL_REL` = {} and `SCALE` = {}; inputs farther than {}",
            show(data.scalar, data.tol_rel), show(data.scalar, data.scale), show(data.scalar, data.input_limit)
        ),
        " are first moved towards the safe point to that distance (the stated accuracy already exceeds".into(),
        " the polytope's size there).".into(),
    ]);
    doc
}

/// The solver items: the tables and constants in solver coordinates, the algorithm (embedded
/// from `qpgen-runtime`) and the module's `project` functions.
pub(super) fn solver(data: &SolverData) -> TokenStream {
    let s = data.scalar;
    let (normals_item, normals_ident) = normals_table(data);
    let offsets = vector(s, &data.offsets);
    let scale = lit(s, data.scale);
    let tol_rel = lit(s, data.tol_rel);
    let noise_rel = lit(s, data.noise_rel);
    let tol_dep_sq = lit(s, data.tol_dep_sq);
    let tol_dep_doc = format!(
        " A row whose part orthogonal to the working rows has a squared length below this \
         (`{}` squared) is dependent on them.",
        show(s, data.tol_dep)
    );
    let input_limit = lit(s, data.input_limit);
    let max_iterations = data.max_iterations;
    let pullback = lit(s, crate::math::run::pullback(s));
    let weights = weight_consts(data);
    let problem = super::problem_const(data, &normals_ident, true);
    let common = super::embed(qpgen_runtime::source::COMMON);
    let dual = super::embed(qpgen_runtime::source::DUAL);
    let active_rows = super::embed(qpgen_runtime::source::ACTIVE_ROWS);
    let solver = super::embed(qpgen_runtime::source::ACTIVE_SET);
    let runtime = if data.has_runtime_rows() {
        runtime_items(data)
    } else {
        TokenStream::new()
    };
    quote! {
        #normals_item
        /// Right-hand sides in solver coordinates: the distances of the safe point to the facets.
        pub const OFFSETS: [Real; N_CONSTRAINTS] = #offsets;
        #weights
        /// The polytope's length scale: the largest distance from the safe point to a facet plane (solver coordinates).
        pub const SCALE: Real = #scale;
        /// Relative stopping tolerance on the row violations.
        pub const TOL_REL: Real = #tol_rel;
        /// Rounding level of a row violation relative to `SCALE + |z0|`: a row that depends on
        /// the working rows and is violated by less than this counts as satisfied.
        const NOISE_REL: Real = #noise_rel;
        #[doc = #tol_dep_doc]
        const TOL_DEP_SQ: Real = #tol_dep_sq;
        /// Inputs farther than this (max norm, solver coordinates) are moved towards the safe point.
        pub const INPUT_LIMIT: Real = #input_limit;
        /// Iteration limit of one call.
        pub const MAX_ITERATIONS: u32 = #max_iterations;
        /// Factor applied when pulling a point back into the polytope, to absorb rounding.
        const PULLBACK: Real = #pullback;
        #problem

        impl Solver {
            /// Projects `y` onto the polytope, warm-started from the previous call.
            pub fn project(&mut self, y: &[Real; N_VARS]) -> Solution {
                self.solve(&PROBLEM, MAX_ITERATIONS, y)
            }
        }

        /// Projects `y` onto the polytope from a cold start.
        #[must_use]
        pub fn project(y: &[Real; N_VARS]) -> Solution {
            Solver::new().project(y)
        }

        #common
        #dual
        #active_rows
        #solver
        #runtime
    }
}

/// Doc lines of a module with runtime rows: what `project_with` adds to the contract.
pub(super) fn runtime_doc(data: &SolverData, module: &str) -> Vec<String> {
    if !data.has_runtime_rows() {
        return Vec::new();
    }
    let rows: Vec<String> = data
        .runtime
        .iter()
        .map(|r| format!("`A[{}]`", r.source))
        .collect();
    let what = match (rows.is_empty(), data.rate_box.is_some()) {
        (false, true) => format!("the rows {} of the file with right-hand sides [`Params::b`]({module}::Params::b), and the rate box `|x - center| <= delta`", rows.join(", ")),
        (false, false) => format!("the rows {} of the file with right-hand sides [`Params::b`]({module}::Params::b)", rows.join(", ")),
        (true, _) => "the rate box `|x - center| <= delta`".to_string(),
    };
    vec![
        String::new(),
        " # Rows given at each call".into(),
        String::new(),
        format!(" [`Solver::project_with`]({module}::Solver::project_with) projects onto the fixed rows above (`P0`) and {what}, from [`Params`]({module}::Params); `Params::DEFAULT` holds the file's defaults."),
        " The fixed rows always hold within `FEAS_TOL`, whatever the parameters. With status `Inside` or `Solved` the result is the projection onto all rows, and the runtime rows hold within `FEAS_TOL` too (the accuracy bound above counts the fixed rows' conditioning only).".into(),
        " When the runtime rows cannot hold together with `P0`, the status is `Infeasible`: `t`, the least amount by which some point of `P0` violates every runtime row (a distance in solver coordinates, the same for all of them), is found by an LP of at most [`LP_ITERATIONS`](Self::LP_ITERATIONS) iterations, and the result is the projection onto `P0` with the runtime rows loosened by `t` (plus `NOISE_REL (SCALE + t)`, so that they have an interior).".replace("(Self::LP_ITERATIONS)", &format!("({module}::LP_ITERATIONS)")),
        " A NaN or infinite parameter, or a negative half-width, gives `InvalidInput` and the safe point. Offsets beyond `INPUT_LIMIT` (solver coordinates) are limited to it.".into(),
        format!(" Every fallback pulls back towards a point known to satisfy every row: the box centre (without a box, the safe point) when it does, else the LP's point. Iterations: at most `MAX_ITERATIONS` = {} (counting every row), plus the LP's on the infeasible path.", data.max_iterations),
    ]
}

/// The items of `project_with`: the tables of every row, the parameters and the calls.
fn runtime_items(data: &SolverData) -> TokenStream {
    let s = data.scalar;
    let (normals, offsets) = data.all_rows();
    let n_rows = Literal::usize_unsuffixed(normals.len());
    let k = Literal::usize_unsuffixed(data.runtime.len());
    let sources = data
        .runtime
        .iter()
        .map(|r| Literal::usize_unsuffixed(r.source));
    let runtime_a = matrix(
        s,
        &data.runtime.iter().map(|r| r.a.clone()).collect::<Vec<_>>(),
    );
    let inv_norm = vector(
        s,
        &data.runtime.iter().map(|r| r.inv_norm).collect::<Vec<_>>(),
    );
    let scale = vector(s, &data.runtime.iter().map(|r| r.scale).collect::<Vec<_>>());
    let shift = vector(s, &data.runtime.iter().map(|r| r.shift).collect::<Vec<_>>());
    let b_default = vector(s, &data.runtime.iter().map(|r| r.b).collect::<Vec<_>>());
    let rows = matrix(s, &normals);
    let offsets = vector(s, &offsets);
    let lp_iterations = data.lp_iterations;
    let (box_fields, box_default, rate) = match &data.rate_box {
        Some(delta) => {
            let delta = vector(s, delta);
            (
                quote! {
                    /// Centre of the rate box, e.g. the previous command.
                    pub center: [Real; N_VARS],
                    /// Half-widths of the rate box, per variable, non-negative (e.g. the
                    /// largest speed times the control period).
                    pub delta: [Real; N_VARS],
                },
                quote! { center: SAFE_POINT, delta: #delta, },
                quote! { Some((&params.center, &params.delta)) },
            )
        }
        None => (TokenStream::new(), TokenStream::new(), quote! { None }),
    };
    let source = super::embed(qpgen_runtime::source::RUNTIME_ROWS);
    quote! {
        /// Number of rows whose right-hand side is given at each call ([`Params::b`]).
        pub const N_RUNTIME: usize = #k;
        /// Row of the file's `A` of each runtime row.
        pub const RUNTIME_ROWS: [usize; N_RUNTIME] = [#(#sources),*];
        /// The runtime rows, unit normals: row `k` is `RUNTIME_A[k] . x <= b[k] * RUNTIME_INV_NORM[k]`
        /// for the right-hand side `b[k]` of the file's row `RUNTIME_ROWS[k]` as the file writes it.
        pub const RUNTIME_A: [[Real; N_VARS]; N_RUNTIME] = #runtime_a;
        /// `1 / |A[RUNTIME_ROWS[k]]|` of the file's rows.
        pub const RUNTIME_INV_NORM: [Real; N_RUNTIME] = #inv_norm;
        /// Runtime row `k` in solver coordinates: `ROWS[N_CONSTRAINTS + k] . z <= b[k] * RUNTIME_SCALE[k] - RUNTIME_SHIFT[k]`.
        const RUNTIME_SCALE: [Real; N_RUNTIME] = #scale;
        /// See [`RUNTIME_SCALE`].
        const RUNTIME_SHIFT: [Real; N_RUNTIME] = #shift;
        /// Number of rows of `project_with`: the fixed rows, the runtime rows and the rate box's.
        pub const N_ROWS: usize = #n_rows;
        /// Every row of `project_with` in solver coordinates: the fixed rows, the runtime rows,
        /// then the rate box (`z_k <= ..` and `-z_k <= ..` for each variable `k`).
        const ROWS: [[Real; N_VARS]; N_ROWS] = #rows;
        /// Offsets of [`ROWS`] for [`Params::DEFAULT`] (the rate box around the safe point).
        const DEFAULT_OFFSETS: [Real; N_ROWS] = #offsets;
        /// Iteration limit of the least-violation LP (see the module doc).
        pub const LP_ITERATIONS: u32 = #lp_iterations;
        /// The runtime rows as the algorithm takes them.
        const RUNTIME: Runtime<'static> = Runtime {
            fixed: N_CONSTRAINTS,
            scale: &RUNTIME_SCALE,
            shift: &RUNTIME_SHIFT,
            lp_limit: LP_ITERATIONS,
        };
        /// [`PROBLEM`] with every row of `project_with`.
        const PROBLEM_WITH: Problem<'static> = Problem {
            normals: &ROWS,
            offsets: &DEFAULT_OFFSETS,
            ..PROBLEM
        };

        /// The parameters of [`Solver::project_with`].
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Params {
            /// Right-hand sides of the runtime rows, as the file writes the rows
            /// ([`RUNTIME_ROWS`]).
            pub b: [Real; N_RUNTIME],
            #box_fields
        }

        impl Params {
            /// The file's defaults (the rate box around the safe point).
            pub const DEFAULT: Params = Params { b: #b_default, #box_default };
        }

        impl Default for Params {
            fn default() -> Self {
                Self::DEFAULT
            }
        }

        impl Solver {
            /// Projects `y` onto the fixed rows and the rows given by `params`, warm-started
            /// from the previous call (see the module doc for the contract).
            pub fn project_with(&mut self, y: &[Real; N_VARS], params: &Params) -> Solution {
                let mut offsets = DEFAULT_OFFSETS;
                let parameters = Parameters { b: &params.b, rate: #rate };
                self.solve_with(&PROBLEM_WITH, &RUNTIME, MAX_ITERATIONS, y, parameters, &mut offsets)
            }
        }

        /// [`Solver::project_with`] from a cold start.
        #[must_use]
        pub fn project_with(y: &[Real; N_VARS], params: &Params) -> Solution {
            Solver::new().project_with(y, params)
        }

        #source
    }
}

/// The table of rows in solver coordinates and its name: `A` itself when the projection is
/// not weighted (the rows are already unit length around the safe point), else `NORMALS`.
pub(super) fn normals_table(data: &SolverData) -> (TokenStream, proc_macro2::Ident) {
    if data.sqrt_w.is_none() {
        return (TokenStream::new(), quote::format_ident!("A"));
    }
    let normals = matrix(data.scalar, &data.normals);
    (
        quote! {
            /// Rows in solver coordinates `z = sqrt(W) (x - SAFE_POINT)`: the rows of [`A`] scaled by
            /// `1 / sqrt(W)` and normalised.
            pub const NORMALS: [[Real; N_VARS]; N_CONSTRAINTS] = #normals;
        },
        quote::format_ident!("NORMALS"),
    )
}

/// `SQRT_W` and `INV_SQRT_W` of a weighted projection; nothing otherwise.
pub(super) fn weight_consts(data: &SolverData) -> TokenStream {
    match (&data.sqrt_w, &data.inv_sqrt_w) {
        (Some(w), Some(inv)) => {
            let w = vector(data.scalar, w);
            let inv = vector(data.scalar, inv);
            quote! {
                /// `sqrt(W)`, with the weights scaled so that the largest is 1.
                const SQRT_W: [Real; N_VARS] = #w;
                /// `1 / sqrt(W)`.
                const INV_SQRT_W: [Real; N_VARS] = #inv;
            }
        }
        _ => TokenStream::new(),
    }
}
