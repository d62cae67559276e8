//! The explicit solver: a point-location tree over the regions of the piecewise-affine
//! solution, then the region's affine map (see [`crate::math::explicit`]).

use proc_macro2::{Literal, TokenStream};
use quote::quote;

use super::{lit, matrix, show, vector};
use crate::math::explicit::{Child, Explicit};
use crate::math::solver_data::SolverData;
use crate::options::Scalar;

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
            show(data.scalar, tol_rel(data.scalar)),
            show(data.scalar, data.scale)
        ),
        format!(
            " solver coordinates) plus rounding; inputs farther than {} are first moved towards the safe point to that distance.",
            show(data.scalar, data.input_limit)
        ),
        " `Solution::iterations` is the number of hyperplane tests made (0 for `Inside` and `InvalidInput`).".into(),
    ]
}

/// Accuracy of the point location, relative to `SCALE + |z0|`: the tree's side tolerance
/// (f64) or the rounding of the hyperplane tests (f32).
fn tol_rel(scalar: Scalar) -> f64 {
    match scalar {
        Scalar::F64 => 1e-9,
        Scalar::F32 => 2e-6,
    }
}

fn index(v: usize) -> Literal {
    Literal::u32_unsuffixed(u32::try_from(v).unwrap_or(u32::MAX))
}

/// The solver items.
#[allow(clippy::too_many_lines)]
pub(super) fn solver(data: &SolverData, e: &Explicit) -> TokenStream {
    let s = data.scalar;
    let columns: Vec<Vec<f64>> = (0..data.n)
        .map(|k| data.normals.iter().map(|row| row[k]).collect())
        .collect();
    let normals = matrix(s, &data.normals);
    let normals_t = matrix(s, &columns);
    let offsets = vector(s, &data.offsets);
    let neg: Vec<f64> = data.offsets.iter().map(|v| -v).collect();
    let neg_offsets = vector(s, &neg);
    let scale = lit(s, data.scale);
    let tol_rel = lit(s, tol_rel(s));
    let input_limit = lit(s, data.input_limit);
    let depth = u32::try_from(e.depth).unwrap_or(u32::MAX);
    let n_nodes = e.nodes.len();
    let n_regions = e.regions.len();
    let n_nodes_lit = Literal::usize_unsuffixed(n_nodes);
    let n_regions_lit = Literal::usize_unsuffixed(n_regions);
    let pullback = lit(
        s,
        match s {
            Scalar::F32 => 1.0 - 16.0 * f64::from(f32::EPSILON),
            Scalar::F64 => 1.0 - 16.0 * f64::EPSILON,
        },
    );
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

    let (weight_consts, to_solver, from_solver) = match (&data.sqrt_w, &data.inv_sqrt_w) {
        (Some(w), Some(inv)) => {
            let w = vector(s, w);
            let inv = vector(s, inv);
            (
                quote! {
                    /// `sqrt(W)`, with the weights scaled so that the largest is 1.
                    const SQRT_W: [Real; N_VARS] = #w;
                    /// `1 / sqrt(W)`.
                    const INV_SQRT_W: [Real; N_VARS] = #inv;
                },
                quote! {
                    for (((z, yi), ci), wi) in z0.iter_mut().zip(y).zip(&SAFE_POINT).zip(&SQRT_W) {
                        *z = (yi - ci) * wi;
                    }
                },
                quote! {
                    let mut out = SAFE_POINT;
                    for ((o, zi), wi) in out.iter_mut().zip(&z).zip(&INV_SQRT_W) {
                        *o += zi * wi;
                    }
                },
            )
        }
        _ => (
            TokenStream::new(),
            quote! {
                for ((z, yi), ci) in z0.iter_mut().zip(y).zip(&SAFE_POINT) {
                    *z = yi - ci;
                }
            },
            quote! {
                let mut out = SAFE_POINT;
                for (o, zi) in out.iter_mut().zip(&z) {
                    *o += zi;
                }
            },
        ),
    };

    quote! {
        /// Rows in solver coordinates `z = sqrt(W) (x - SAFE_POINT)`, unit length.
        const NORMALS: [[Real; N_VARS]; N_CONSTRAINTS] = #normals;
        /// [`NORMALS`] by columns, for the row scan (it vectorises over the rows).
        const NORMALS_T: [[Real; N_CONSTRAINTS]; N_VARS] = #normals_t;
        /// Right-hand sides in solver coordinates (distances of the safe point to the facets).
        const OFFSETS: [Real; N_CONSTRAINTS] = #offsets;
        /// `-OFFSETS`, the start of the row scan.
        const NEG_OFFSETS: [Real; N_CONSTRAINTS] = #neg_offsets;
        #weight_consts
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

        /// A node of the point-location tree.
        struct Node {
            /// Unit normal of the hyperplane (solver coordinates).
            normal: [Real; N_VARS],
            /// Its offset.
            offset: Real,
            /// Where to go when `normal . z <= offset` and otherwise: a node below `N_NODES`,
            /// else the region `child - N_NODES`.
            child: [u32; 2],
        }

        /// The affine solution on one region: `z* = map z + offset`.
        struct Region {
            /// `I - U U'`, `U` an orthonormal basis of the face's normal space.
            map: [[Real; N_VARS]; N_VARS],
            /// The offset.
            offset: [Real; N_VARS],
            /// Independent rows tight on the face (the first `rank` entries).
            rows: [usize; N_VARS],
            /// How many entries of `rows` are used.
            rank: usize,
        }

        /// The point-location tree; node 0 is the root.
        static TREE: [Node; N_NODES] = [#(#nodes),*];
        #[doc = #regions_doc]
        static REGIONS: [Region; N_REGIONS] = [#(#regions),*];

        /// Explicit projection solver. It keeps no warm-start state (the worst case does not
        /// depend on history), only the region of its last call for [`Solver::active_set`].
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub struct Solver {
            /// Region of the last `Solved` call, or `N_REGIONS` for none.
            region: usize,
        }

        impl Default for Solver {
            fn default() -> Self {
                Self::new()
            }
        }

        impl Solver {
            /// A solver.
            #[must_use]
            pub const fn new() -> Self {
                Solver { region: N_REGIONS }
            }

            /// Forgets the last region.
            pub fn reset(&mut self) {
                self.region = N_REGIONS;
            }

            /// Independent rows active at the last `Solved` result (empty otherwise).
            #[must_use]
            pub fn active_set(&self) -> &[usize] {
                match REGIONS.get(self.region) {
                    Some(r) => r.rows.get(..r.rank).unwrap_or(&[]),
                    None => &[],
                }
            }

            /// Projects `y` onto the polytope.
            pub fn project(&mut self, y: &[Real; N_VARS]) -> Solution {
                let (solution, region) = locate_and_map(y);
                self.region = region;
                solution
            }
        }

        /// Projects `y` onto the polytope.
        #[must_use]
        pub fn project(y: &[Real; N_VARS]) -> Solution {
            locate_and_map(y).0
        }

        /// Absolute value (`core` has no `abs` for floats on every toolchain we support).
        fn abs(v: Real) -> Real {
            if v < 0.0 { -v } else { v }
        }

        /// Dot product.
        fn dot(a: &[Real; N_VARS], b: &[Real; N_VARS]) -> Real {
            let mut acc = 0.0;
            for (x, y) in a.iter().zip(b) {
                acc += x * y;
            }
            acc
        }

        /// Whether some row is violated by more than `tol` at `z` (or a NaN appeared). Both
        /// loops run over all rows without branches, so they vectorise.
        fn violates(z: &[Real; N_VARS], tol: Real) -> bool {
            let mut violations = NEG_OFFSETS;
            for (column, zk) in NORMALS_T.iter().zip(z) {
                for (v, a) in violations.iter_mut().zip(column) {
                    *v += a * zk;
                }
            }
            let mut within = true;
            for v in &violations {
                within &= *v <= tol;
            }
            !within
        }

        /// The projection and the region it came from (`N_REGIONS` when none).
        fn locate_and_map(y: &[Real; N_VARS]) -> (Solution, usize) {
            if !y.iter().all(|v| v.is_finite()) {
                return (Solution { x: SAFE_POINT, status: Status::InvalidInput, iterations: 0 }, N_REGIONS);
            }
            let mut z0 = [0.0; N_VARS];
            #to_solver
            let mut norm: Real = 0.0;
            for v in &z0 {
                norm = norm.max(abs(*v));
            }
            if norm > INPUT_LIMIT {
                let shrink = INPUT_LIMIT / norm;
                for v in &mut z0 {
                    *v *= shrink;
                }
            }
            if !violates(&z0, 0.0) {
                return (Solution { x: *y, status: Status::Inside, iterations: 0 }, N_REGIONS);
            }
            // Point location: at most MAX_ITERATIONS tests.
            let mut next: usize = 0;
            let mut iterations: u32 = 0;
            while iterations < MAX_ITERATIONS {
                let Some(node) = TREE.get(next) else { break };
                iterations += 1;
                let go = if dot(&node.normal, &z0) <= node.offset { node.child[0] } else { node.child[1] };
                next = go as usize;
            }
            let region = next.wrapping_sub(N_NODES);
            let Some(r) = REGIONS.get(region) else {
                // Unreachable: every path of the tree ends in a region.
                return (Solution { x: SAFE_POINT, status: Status::NumericalError, iterations }, N_REGIONS);
            };
            let mut z = r.offset;
            for (zi, row) in z.iter_mut().zip(&r.map) {
                *zi += dot(row, &z0);
            }
            // Rounding can leave the mapped point just outside: pull it back.
            let status = if !violates(&z, FEAS_TOL) || pull_back(&mut z) {
                Status::Solved
            } else {
                Status::NumericalError
            };
            #from_solver
            let region = if status == Status::Solved { region } else { N_REGIONS };
            (Solution { x: out, status, iterations }, region)
        }

        /// Moves `z` along the segment to the safe point until every row holds within
        /// [`FEAS_TOL`]; the safe point itself (and `false`) when that fails.
        fn pull_back(z: &mut [Real; N_VARS]) -> bool {
            if !z.iter().all(|v| v.is_finite()) {
                *z = [0.0; N_VARS];
                return false;
            }
            let mut t: Real = 1.0;
            for (normal, offset) in NORMALS.iter().zip(&OFFSETS) {
                let a = dot(normal, z);
                if a > *offset {
                    let ratio = offset / a;
                    if ratio < t {
                        t = ratio;
                    }
                }
            }
            t *= PULLBACK;
            for v in z.iter_mut() {
                *v *= t;
            }
            if violates(z, FEAS_TOL) {
                *z = [0.0; N_VARS];
                false
            } else {
                true
            }
        }
    }
}
