//! The explicit solver: a point-location tree over the regions of the piecewise-affine
//! solution, then the region's affine map (see [`crate::math::explicit`]).

use proc_macro2::{Literal, TokenStream};
use quote::quote;

use super::{lit, matrix, show, vector};
use crate::math::explicit::{Child, Explicit};
use crate::math::solver_data::{location_tol, SolverData};

/// Doc lines: the method, the worst case and the contract.
pub(super) fn doc(data: &SolverData, e: &Explicit, module: &str) -> Vec<String> {
    vec![
        format!(
            " Method: explicit (piecewise-affine), scalar `{}`, no iterations.",
            data.scalar.name()
        ),
        String::new(),
        format!(" Worst case (exact, computed at generation): {}.", e.summary()),
        String::new(),
        " # Contract".into(),
        String::new(),
        format!(" For every input, NaN and infinities included, [`Solver::project`]({module}::Solver::project) returns a point `x`"),
        format!(" that satisfies every row within [`FEAS_TOL`]({module}::FEAS_TOL), and a [`Status`]({module}::Status) (`Inside`, `Solved`,"),
        " `InvalidInput`; `NumericalError` only if a point that rounding left outside could not be pulled back".into(),
        format!(" towards [`SAFE_POINT`]({module}::SAFE_POINT); never `MaxIterations`). The region of the input is found by at most"),
        format!(" [`MAX_ITERATIONS`]({module}::MAX_ITERATIONS) hyperplane tests and its affine map applied: the result is the projection up to"),
        format!(
            " `TOL_REL (SCALE + |z0|)` (`TOL_REL` = {}, `SCALE` = {}, `|z0|` the max-norm distance of the input from the safe point in",
            show(data.scalar, location_tol(data.scalar)),
            show(data.scalar, data.scale)
        ),
        format!(
            " solver coordinates) plus rounding; inputs farther than {} are first moved towards the safe point to that distance.",
            show(data.scalar, data.input_limit)
        ),
        " `Solution::iterations` is the number of hyperplane tests made (0 for `Inside` and `InvalidInput`).".into(),
    ]
}

fn index(v: usize) -> Literal {
    Literal::u32_unsuffixed(u32::try_from(v).unwrap_or(u32::MAX))
}

/// The solver items: the tables and constants in solver coordinates, the algorithm (embedded
/// from `qpgen-runtime`) and the module's `project` functions.
pub(super) fn solver(data: &SolverData, e: &Explicit) -> TokenStream {
    let s = data.scalar;
    let (normals_item, normals_ident) = super::active_set::normals_table(data);
    let offsets = vector(s, &data.offsets);
    let scale = lit(s, data.scale);
    let tol_rel = lit(s, location_tol(s));
    let input_limit = lit(s, data.input_limit);
    let depth = u32::try_from(e.depth).unwrap_or(u32::MAX);
    let n_nodes = e.nodes.len();
    let n_nodes_lit = Literal::usize_unsuffixed(n_nodes);
    let n_regions_lit = Literal::usize_unsuffixed(e.regions.len());
    let pullback = lit(s, crate::math::run::pullback(s));
    let child = |c: Child| match c {
        Child::Node(i) => index(i),
        Child::Region(r) => index(n_nodes + r),
    };
    let nodes = e.nodes.iter().map(|node| {
        let normal = vector(s, &node.normal);
        let offset = lit(s, node.offset);
        let l = child(node.children[0]);
        let r = child(node.children[1]);
        quote! { Node { normal: #normal, offset: #offset, child: [#l, #r] } }
    });
    let regions = e.regions.iter().map(|r| {
        let map = matrix(s, &r.map);
        let offset = vector(s, &r.offset);
        let mut rows = r.basis.clone();
        let rank = Literal::usize_unsuffixed(rows.len());
        rows.resize(data.n, 0);
        let rows = rows.iter().map(|&i| Literal::usize_unsuffixed(i));
        quote! { Region { map: #map, offset: #offset, rows: [#(#rows),*], rank: #rank } }
    });
    let by_dim = e.regions_by_dim();
    let regions_doc = format!(
        " The regions, one per face: {} (by face dimension 0 to n), region 0 the interior.",
        by_dim
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    );
    let weights = super::active_set::weight_consts(data);
    let problem = super::problem_const(data, &normals_ident, false);
    let common = super::embed(qpgen_runtime::source::COMMON);
    let active_rows = super::embed(qpgen_runtime::source::ACTIVE_ROWS);
    let explicit = super::embed(qpgen_runtime::source::EXPLICIT);

    quote! {
        #normals_item
        /// Right-hand sides in solver coordinates: the distances of the safe point to the facets.
        pub const OFFSETS: [Real; N_CONSTRAINTS] = #offsets;
        #weights
        /// The polytope's length scale: the largest distance from the safe point to a facet plane (solver coordinates).
        pub const SCALE: Real = #scale;
        /// Accuracy of the result relative to `SCALE + |z0|` (max norm, solver coordinates).
        pub const TOL_REL: Real = #tol_rel;
        /// Inputs farther than this (max norm, solver coordinates) are moved towards the safe point.
        pub const INPUT_LIMIT: Real = #input_limit;
        /// The exact worst case: the most hyperplane tests of one call (the depth of the tree).
        pub const MAX_ITERATIONS: u32 = #depth;
        /// Number of regions of the piecewise-affine solution (faces of the polytope, the interior included).
        pub const N_REGIONS: usize = #n_regions_lit;
        /// Number of nodes of the point-location tree.
        pub const N_NODES: usize = #n_nodes_lit;
        /// Factor applied when pulling a point back into the polytope, to absorb rounding.
        const PULLBACK: Real = #pullback;
        #problem

        /// The point-location tree; node 0 is the root.
        // Used only as `&NODES` in `TREE`, which the compiler places in one static: never copied.
        #[allow(clippy::large_const_arrays)]
        const NODES: [Node; N_NODES] = [#(#nodes),*];
        #[doc = #regions_doc]
        // Used only as `&REGIONS` in `TREE`, as `NODES`.
        #[allow(clippy::large_const_arrays)]
        const REGIONS: [Region; N_REGIONS] = [#(#regions),*];
        /// This module's piecewise-affine solution, as the algorithm takes it.
        const TREE: Tree<'static> = Tree {
            nodes: &NODES,
            regions: &REGIONS,
            depth: MAX_ITERATIONS,
        };

        impl Solver {
            /// Projects `y` onto the polytope.
            pub fn project(&mut self, y: &[Real; N_VARS]) -> Solution {
                self.solve(&PROBLEM, &TREE, y)
            }
        }

        /// Projects `y` onto the polytope.
        #[must_use]
        pub fn project(y: &[Real; N_VARS]) -> Solution {
            Solver::new().project(y)
        }

        #common
        #active_rows
        #explicit
    }
}
