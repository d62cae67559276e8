//! The dual active-set solver (Goldfarb-Idnani for the identity Hessian).
//!
//! In solver coordinates `z = sqrt(W) (x - c)` every row is a unit normal and every offset is
//! positive, so `z = 0` (the safe point) is strictly feasible. The method starts from the
//! unconstrained minimiser `z0` (or from the previous call's active set), adds the most violated
//! row, and moves along the part of its normal orthogonal to the working rows, dropping rows
//! whose multiplier reaches zero. Working rows stay linearly independent; their orthogonal
//! basis is kept by Gram-Schmidt with reorthogonalisation, so no square roots are needed.

use proc_macro2::TokenStream;
use quote::quote;

use super::{lit, matrix, show, vector};
use crate::math::solver_data::SolverData;

/// The sentence of the module doc on the iterations of `project_with`.
pub(super) fn runtime_iterations(data: &SolverData) -> String {
    format!(
        " Iterations: at most `MAX_ITERATIONS` = {} per solve (counting every row); the infeasible path solves twice and adds the LP's.",
        data.max_iterations
    )
}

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
        let source = super::embed(qpgen_runtime::source::RUNTIME_ACTIVE_SET);
        super::runtime_items(
            data,
            &super::WithMethod {
                doc: " Projects `y` onto the fixed rows and the rows given by `params`, \
                      warm-started from the previous call (see the module doc for the contract).",
                call: quote! {
                    self.solve_with(&PROBLEM_WITH, &RUNTIME, MAX_ITERATIONS, y, parameters, &mut offsets)
                },
                items: source,
            },
        )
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
