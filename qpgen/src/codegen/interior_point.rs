//! The primal-dual interior-point solver (Mehrotra predictor-corrector).
//!
//! In solver coordinates `z = sqrt(W) (x - c)` (unit rows `N`, offsets `o > 0`) the projection
//! is `min |z - z0|^2 / 2` subject to `N z + s = o`, `s >= 0`. Each call first scales the
//! problem by `1 / (SCALE + |z0|)`, so that every quantity is at most about 1 and the stopping
//! tolerances are absolute. The Newton system reduces to `(I + N^T diag(lambda / s) N) dz = r`,
//! an `n x n` positive definite system, formed in one pass over the rows (with the residuals and
//! the right-hand side) and factored as `L D L^T` without square roots; its exact pivots are at
//! least 1, so smaller computed ones (cancellation) are raised to 1. Before every step after the
//! first a polish tries the active set the iterate points at and returns its KKT point when it
//! passes the checks to a tolerance. After `MAX_ITERATIONS` steps (a few: the default is 1) the
//! call finishes with a crossover: the active-set solver's dual iterations, warm-started from
//! the guessed row with the largest multiplier. So every call ends exact, and the work per call
//! is bounded by the steps plus the crossover's iterations.
//!
//! The algorithm is written once, in `qpgen-runtime/src/interior_point.rs` (with `common.rs`
//! and `dual.rs` for the crossover): this module emits the tables and constants, embeds that
//! source, and adds the module's `project` functions. The generator runs the same source
//! in-process through [`crate::math::run`].

use proc_macro2::TokenStream;
use quote::quote;

use super::{lit, matrix, show, vector};
use crate::math::run::{pullback, Table};
use crate::math::solver_data::{inv_rows, polish_max_rows, IpmParams, SolverData};
use crate::options::Scalar;

/// Doc lines stating the accuracy contract.
pub(super) fn method_doc(data: &SolverData, module: &str) -> Vec<String> {
    let p = IpmParams::for_scalar(data.scalar);
    let s = data.scalar;
    let crossover = crate::math::solver_data::active_set_iterations(data.n, data.m);
    vec![
        format!(
            " Method: interior-point, scalar `{}`: at most {} Newton steps, then an active-set crossover of at most {crossover} iterations.",
            data.scalar.name(),
            data.max_iterations
        ),
        String::new(),
        " # Contract".into(),
        String::new(),
        format!(" For every input, NaN and infinities included, [`Solver::project`]({module}::Solver::project) returns a point `x`"),
        format!(" that satisfies every row within [`FEAS_TOL`]({module}::FEAS_TOL), and a [`Status`]({module}::Status). With status `Solved`"),
        " the result is a KKT point to a tolerance. Let `|z0|` be the max-norm distance of the input from".into(),
        format!(
            " [`SAFE_POINT`]({module}::SAFE_POINT) in solver coordinates and `SCALE` = {}. Either a polished iterate: every row holds",
            show(s, data.scale)
        ),
        format!(
            " and its active rows are tight to {} (SCALE + |z0|), its multipliers are at least -{} (SCALE + |z0|)",
            show(s, p.polish_primal), show(s, p.polish_dual)
        ),
        " and stationarity holds to the same; or an iterate that met the stopping rule in coordinates scaled by".into(),
        format!(
            " `1 / (SCALE + |z0|)` (primal residual at most {}, dual residual at most {}, gap at most {});",
            show(s, p.tol_primal), show(s, p.tol_dual), show(s, p.tol_gap)
        ),
        format!(
            " or the crossover's point, which violates no row by more than {} (SCALE + |z0|), as the active-set",
            show(s, data.tol_rel)
        ),
        format!(
            " solver's. Inputs farther than {} are first moved towards the safe point to that distance.",
            show(s, data.input_limit)
        ),
    ]
}

/// The sentence of the module doc on the iterations of `project_with`.
pub(super) fn runtime_iterations(data: &SolverData, module: &str) -> String {
    format!(
        " Iterations: at most `MAX_ITERATIONS` = {} Newton steps and [`CROSSOVER_ITERATIONS_WITH`]({module}::CROSSOVER_ITERATIONS_WITH) = {} crossover iterations (counting every row) per solve; the infeasible path solves twice and adds the LP's. Nothing is kept between calls: `Solver::project_with` is `project_with`.",
        data.max_iterations,
        crate::math::run::crossover_with_iterations(data)
    )
}

/// The solver items: constants in solver coordinates, the algorithm (embedded from
/// `qpgen-runtime`) and the module's `project` functions. `tables` are the products and start
/// factors of [`ipm_tables`](crate::math::run::ipm_tables), `with` those of every row of
/// `project_with` ([`ipm_tables_with`](crate::math::run::ipm_tables_with)).
#[allow(clippy::too_many_lines)]
pub(super) fn solver(
    data: &SolverData,
    (products, start_factors): &(Table, Table),
    with: Option<&(Table, Table)>,
) -> TokenStream {
    let s = data.scalar;
    let p = IpmParams::for_scalar(s);
    let normals = matrix(s, &data.normals);
    let offsets = vector(s, &data.offsets);
    let scale = lit(s, data.scale);
    let input_limit = lit(s, data.input_limit);
    let max_iterations = data.max_iterations;
    let tol_primal = lit(s, p.tol_primal);
    let tol_dual = lit(s, p.tol_dual);
    let tol_gap = lit(s, p.tol_gap);
    let eta = lit(s, p.eta);
    let step_limit = lit(s, p.step_limit);
    let floor = lit(s, p.floor);
    let pivot_min = lit(s, p.pivot_min);
    let tol_rel = lit(s, data.tol_rel);
    let noise_rel = lit(s, data.noise_rel);
    let crossover_iterations = crate::math::solver_data::active_set_iterations(data.n, data.m);
    let common = super::embed(qpgen_runtime::source::COMMON);
    let dual = super::embed(qpgen_runtime::source::DUAL);
    let interior_point = super::embed(qpgen_runtime::source::INTERIOR_POINT);
    let problem = super::problem_const(data, &quote::format_ident!("NORMALS"), true);
    let inv_m = lit(s, inv_rows(s, data.m));
    let pullback = lit(s, pullback(s));
    let products = matrix(s, products);
    let start_factors = matrix(s, start_factors);
    let polish_tol = lit(s, p.polish_primal);
    let polish_max_rows = polish_max_rows(data.n);
    let guess_ratio = lit(s, p.guess_ratio);
    let polish_dual_tol = lit(s, p.polish_dual);
    let tol_dep_sq = lit(s, data.tol_dep_sq);
    let real_doc = match s {
        Scalar::F32 => "f32",
        Scalar::F64 => "f64",
    };
    let tol_doc = format!(
        " Stopping rule (scaled coordinates, `{real_doc}`): primal residual `N z + s - o`, max norm."
    );

    let weight_consts = super::active_set::weight_consts(data);
    let runtime = with.map_or_else(TokenStream::new, |tables| runtime_items(data, tables));

    quote! {
        /// Rows in solver coordinates `z = sqrt(W) (x - SAFE_POINT)`, unit length.
        const NORMALS: [[Real; N_VARS]; N_CONSTRAINTS] = #normals;
        /// `NORMALS[i][j] * NORMALS[i][k]` of each row `i`, for the pairs `j <= k` in the order
        /// (0, 0), (0, 1), ..., (1, 1), ...: row `i`'s term of `N^T diag(d) N` is `d[i]` times them.
        const PRODUCTS: [[Real; N_PAIRS]; N_CONSTRAINTS] = #products;
        /// [`factor_pairs`] of `I + N^T N`, the matrix of the starting point (computed at
        /// generation in `Real`).
        const START_FACTORS: [[Real; N_VARS]; N_VARS] = #start_factors;
        /// Right-hand sides in solver coordinates (distances of the safe point to the facets).
        const OFFSETS: [Real; N_CONSTRAINTS] = #offsets;
        #weight_consts
        /// The polytope's length scale: the largest distance from the safe point to a facet plane (solver coordinates).
        pub const SCALE: Real = #scale;
        /// Inputs farther than this (max norm, solver coordinates) are moved towards the safe point.
        pub const INPUT_LIMIT: Real = #input_limit;
        /// Newton steps of one call at most; a call that has not stopped by then finishes
        /// with the crossover.
        pub const MAX_ITERATIONS: u32 = #max_iterations;
        /// Iteration limit of the crossover (the active-set solver's default limit).
        pub const CROSSOVER_ITERATIONS: u32 = #crossover_iterations;
        /// Stopping tolerance of the crossover: no row is violated by more than
        /// `TOL_REL (SCALE + |z0|)` (the active-set solver's).
        pub const TOL_REL: Real = #tol_rel;
        /// Rows dependent on the crossover's working rows are treated as satisfied below this
        /// relative violation (rounding).
        const NOISE_REL: Real = #noise_rel;
        #[doc = #tol_doc]
        pub const TOL_PRIMAL: Real = #tol_primal;
        /// Stopping rule: dual residual `z - q + N^T lambda`, max norm (loose: near degenerate
        /// solutions rounding grows it in the multipliers while `z` keeps converging).
        pub const TOL_DUAL: Real = #tol_dual;
        /// Stopping rule: duality gap `s . lambda` (scaled coordinates).
        pub const TOL_GAP: Real = #tol_gap;
        /// Fraction of the step to the boundary of `s, lambda >= 0` taken.
        const ETA: Real = #eta;
        /// `1 / ETA`: a step to the boundary longer than this is cut to a full Newton step.
        const STEP_LIMIT: Real = #step_limit;
        /// Smallest initial slack and multiplier.
        const FLOOR: Real = #floor;
        /// Smallest pivot of the factorisation (the exact pivots are at least 1).
        const PIVOT_MIN: Real = #pivot_min;
        /// `1 / N_CONSTRAINTS`.
        const INV_M: Real = #inv_m;
        /// Factor applied when pulling a point back into the polytope, to absorb rounding.
        const PULLBACK: Real = #pullback;
        /// Primal tolerance of the polish (scaled coordinates): every row holds and the rows of
        /// the active set are tight to this (the active-set solver's noise level: a violation
        /// `v` of a row at an angle `a` to the others moves `z` by about `v / a`).
        const POLISH_TOL: Real = #polish_tol;
        /// Dual tolerance of the polish: the multipliers are at least `-POLISH_DUAL_TOL` and
        /// `z - q + N^T lambda` is at most this. A polished `z` is then the exact projection of
        /// a point within about this of `q` (scaled), so it is that close to the projection.
        const POLISH_DUAL_TOL: Real = #polish_dual_tol;
        /// When no row has `l > s`, the polish guesses the rows with `l / s` at least this
        /// times the largest.
        const GUESS_RATIO: Real = #guess_ratio;
        /// The polish is tried only when at most this many rows have `l > s` (`3 N_VARS`:
        /// more are an iterate far from converged, whose guess would fail).
        const POLISH_MAX_ROWS: usize = #polish_max_rows;
        /// Rows whose part orthogonal to the rows already taken has a squared norm below this
        /// are dependent on them (an angle of about `sqrt(TOL_DEP_SQ)` radians).
        const TOL_DEP_SQ: Real = #tol_dep_sq;
        #problem
        /// This module's interior-point tables and constants, as the algorithm takes them.
        const IPM: Ipm<'static> = Ipm {
            products: &PRODUCTS,
            start_factors: START_FACTORS,
            inv_m: INV_M,
            max_iterations: MAX_ITERATIONS,
            crossover_iterations: Some(CROSSOVER_ITERATIONS),
            tol_primal: TOL_PRIMAL,
            tol_dual: TOL_DUAL,
            tol_gap: TOL_GAP,
            eta: ETA,
            step_limit: STEP_LIMIT,
            floor: FLOOR,
            pivot_min: PIVOT_MIN,
            polish_tol: POLISH_TOL,
            polish_dual_tol: POLISH_DUAL_TOL,
            guess_ratio: GUESS_RATIO,
            polish_max_rows: POLISH_MAX_ROWS,
        };

        impl Solver {
            /// Projects `y` onto the polytope.
            pub fn project(&mut self, y: &[Real; N_VARS]) -> Solution {
                project(y)
            }
        }

        /// Projects `y` onto the polytope.
        #[must_use]
        pub fn project(y: &[Real; N_VARS]) -> Solution {
            let mut rows = [RowState::ZERO; N_CONSTRAINTS];
            solve(&PROBLEM, &IPM, &mut rows, y)
        }

        #common
        #dual
        #interior_point
        #runtime
    }
}

/// The items of `project_with` ([`super::runtime_items`]) with the method's tables of every
/// row: `PRODUCTS_WITH` and `START_FACTORS_WITH` (`with`), `1 / N_ROWS` and the crossover's
/// limit.
fn runtime_items(data: &SolverData, (products, start_factors): &(Table, Table)) -> TokenStream {
    let s = data.scalar;
    let rows = products.len();
    let inv_m = lit(s, inv_rows(s, rows));
    let crossover = crate::math::run::crossover_with_iterations(data);
    let products = matrix(s, products);
    let start_factors = matrix(s, start_factors);
    let source = super::embed(qpgen_runtime::source::RUNTIME_INTERIOR_POINT);
    let items = quote! {
        /// [`PRODUCTS`] of every row of `project_with` ([`ROWS`]).
        const PRODUCTS_WITH: [[Real; N_PAIRS]; N_ROWS] = #products;
        /// [`START_FACTORS`] of every row of `project_with` (computed at generation in `Real`).
        const START_FACTORS_WITH: [[Real; N_VARS]; N_VARS] = #start_factors;
        /// `1 / N_ROWS`.
        const INV_M_WITH: Real = #inv_m;
        /// Iteration limit of the crossover of `project_with` (the active-set solver's default
        /// limit for every row).
        pub const CROSSOVER_ITERATIONS_WITH: u32 = #crossover;
        /// [`IPM`] for every row of `project_with`.
        const IPM_WITH: Ipm<'static> = Ipm {
            products: &PRODUCTS_WITH,
            start_factors: START_FACTORS_WITH,
            inv_m: INV_M_WITH,
            crossover_iterations: Some(CROSSOVER_ITERATIONS_WITH),
            ..IPM
        };
        #source
    };
    super::runtime_items(
        data,
        &super::WithMethod {
            doc: " Projects `y` onto the fixed rows and the rows given by `params` (see the \
                  module doc for the contract); the same as [`project_with`].",
            call: quote! {
                let mut rows = [RowState::ZERO; N_ROWS];
                solve_with_ipm(&PROBLEM_WITH, &IPM_WITH, &mut rows, &RUNTIME, y, parameters, &mut offsets)
            },
            items,
        },
    )
}
