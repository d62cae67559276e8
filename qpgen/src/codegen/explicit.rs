//! The explicit solver: a point-location tree over the regions of the piecewise-affine
//! solution, then the region's affine map (see [`crate::math::explicit`]).

use proc_macro2::{Literal, TokenStream};
use quote::quote;

use super::{lit, matrix, show, vector};
use crate::math::explicit::{Explicit, Leaf};
use crate::math::solver_data::SolverData;
use crate::options::{Method, Scalar};

/// The largest `|z0|_inf` (solver coordinates) below which the explicit solver trusts its
/// point location and skips every row scan (`Tree::unchecked_norm` of
/// `qpgen-runtime/src/explicit.rs` states the argument); `-1` when no such input exists.
///
/// A returned `z` is within `ACCURACY (SCALE + |z0|_inf)` of a point of `P`; a row's
/// violation as the solver computes it adds `(n + 1) u (offset + |z|_2)` of rounding (`u`
/// the unit roundoff) and the rounding of the row itself to the scalar type, `2 u` more;
/// `|z|_2` is at most the largest vertex distance `R` plus the accuracy bound. The norm
/// solves `ACCURACY (SCALE + g) (1 + k) + k (R + SCALE) = FEAS_TOL` with `k = (n + 4) u`
/// (one `u` of slack), less a thousandth for the rounding of the literal.
#[must_use]
#[allow(clippy::cast_precision_loss)]
pub fn unchecked_norm(data: &SolverData, e: &Explicit) -> f64 {
    let Some(accuracy) = data.accuracy(Method::Explicit) else {
        return -1.0;
    };
    let u = match data.scalar {
        Scalar::F32 => f64::from(f32::EPSILON) / 2.0,
        Scalar::F64 => f64::EPSILON / 2.0,
    };
    let reach = vertex_reach(e);
    let k = (data.n as f64 + 4.0) * u;
    let g = (data.feas_tol - k * (reach + data.scale)) / (accuracy * (1.0 + k)) - data.scale;
    if g > 0.0 {
        g * (1.0 - 1e-3)
    } else {
        -1.0
    }
}

/// The largest distance (2-norm, solver coordinates) from the safe point to a vertex.
fn vertex_reach(e: &Explicit) -> f64 {
    e.regions
        .iter()
        .filter(|r| r.dim == 0)
        .map(|r| r.offset.iter().map(|v| v * v).sum::<f64>().sqrt())
        .fold(0.0_f64, f64::max)
}

/// Whether `make_feasible`'s second scan can run after a pull-back (`qpgen-runtime`'s
/// `common.rs`): it is skipped when `(n + 4) eps (SCALE + |z'|_2) <= FEAS_TOL`, and a
/// pulled-back point is within the polytope (to rounding), so `|z'|_2` is at most the vertex
/// reach (a hundredth of slack).
#[allow(clippy::cast_precision_loss)]
fn second_scan_possible(data: &SolverData, e: &Explicit) -> bool {
    let eps = match data.scalar {
        Scalar::F32 => f64::from(f32::EPSILON),
        Scalar::F64 => f64::EPSILON,
    };
    (data.n as f64 + 4.0) * eps * (data.scale + 1.01 * vertex_reach(e)) > data.feas_tol
}

/// Instructions of the steps of the explicit solver on a Cortex-M4F: `f32`, `n = 3`, built
/// as the firmware is (release, fat LTO, one codegen unit, `opt-level = 3`).
///
/// Measured under QEMU (`mps2-an386`, `-icount shift=5`, which counts instructions) on
/// `agile_wrist_f32_explicit` (25 rows), and read off its disassembly
/// (`arm-none-eabi-objdump -d` of the firmware, function `Solver::project`): a tree node is
/// a straight 20-instruction loop body; a row of the check list's scan (`make_feasible_on`:
/// the index, its range check, the violation) 21 instructions when it holds and 33 when it
/// is violated (the step's division and minimum); a row of a plain scan (`within`) 13 to 14.
/// The firmware times its `HARD_INPUTS` and prints a `hard <i> proj=<instructions>
/// tests=<hyperplane tests> <status>` line each: an input answered without a scan costs at
/// most `133 + 20 tests` for the interior and `172 + 20 tests` for a map (the leaf, its
/// region and its list looked up); a checked map costs `210` to `218 + 20 tests + 21` per
/// listed row, `+ 12` per violated row and about 18 for the pull-back. The constants below
/// are those figures with a margin (the clamp of a far input adds about 5), and count every
/// listed row as violated. To re-measure (another compiler, another layout of the runtime):
/// `cargo run --release -p spm-firmware --config firmware/.cargo/config.toml | grep -E
/// '^(hard|summary)'`, fit `proj` against `tests` and the leaf's list length per status, and
/// check the loop bodies in the disassembly; the QEMU test (`firmware/tests/test_qemu.rs`)
/// fails when a count exceeds the bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct M4fCosts {
    /// Every call: the input check, the change of coordinates (with the clamp of far
    /// inputs), the walk's start, the leaf's region and list, the result in the original
    /// coordinates.
    pub base: u32,
    /// One hyperplane test of the walk.
    pub node: u32,
    /// A region's affine map.
    pub map: u32,
    /// One row of a plain row scan (`within`): the second scan of the feasibility guarantee,
    /// where it can run.
    pub scan_row: u32,
    /// One row of the feasibility guarantee's scan of a check list (`make_feasible_on`: the
    /// index, the check and the pull-back's step), every listed row violated.
    pub pull_row: u32,
    /// The fixed part of `make_feasible_on` (the finite check, the scaling, the norm).
    pub feasible: u32,
}

/// The measured costs (see [`M4fCosts`]).
pub const M4F_COSTS: M4fCosts = M4fCosts {
    base: 140,
    node: 20,
    map: 40,
    scan_row: 15,
    pull_row: 35,
    feasible: 80,
};

impl M4fCosts {
    /// The most instructions of a call whose walk ends at `leaf`, for `m` rows: an input
    /// whose cell reaches beyond `unchecked` may take the feasibility guarantee's path (the
    /// scan of the leaf's check list and the pull-back, and the second scan of every row if
    /// `second_scan`).
    #[must_use]
    pub fn leaf(
        &self,
        leaf: &Leaf,
        interior: bool,
        m: usize,
        unchecked: f64,
        second_scan: bool,
    ) -> u64 {
        let m = m as u64;
        let listed = leaf.checks.len() as u64;
        let walk = u64::from(self.base) + leaf.depth as u64 * u64::from(self.node);
        // The cell's reach, widened for the rounding of the walk's tests.
        let checked = leaf.reach * (1.0 + 1e-4) > unchecked;
        let guarantee = u64::from(self.feasible)
            + listed * u64::from(self.pull_row)
            + u64::from(second_scan) * m * u64::from(self.scan_row);
        let map = if interior { 0 } else { u64::from(self.map) };
        walk + map + if checked { guarantee } else { 0 }
    }
}

/// The stated worst case on a Cortex-M4F and the leaves that attain the most of it: `Some`
/// only for the scalar, dimension and layout the costs were measured for (`f32`, `n = 3`, the
/// binary tree: one level per node).
#[must_use]
pub fn m4f_worst_case(data: &SolverData, e: &Explicit) -> Option<(u32, Vec<usize>)> {
    if data.scalar != Scalar::F32 || data.n != 3 || e.packed.levels != 1 {
        return None;
    }
    let unchecked = unchecked_norm(data, e);
    let second = second_scan_possible(data, e);
    let costs: Vec<u64> = e
        .paths
        .iter()
        .map(|leaf| {
            let interior = e.regions[leaf.region].dim == data.n;
            M4F_COSTS.leaf(leaf, interior, data.m, unchecked, second)
        })
        .collect();
    let worst = costs.iter().copied().max()?;
    // The hard inputs: every leaf of the deepest paths and of the highest costs, at most
    // `HARD_LEAVES` (the costliest first).
    let deepest = e.paths.iter().map(|l| l.depth).max()?;
    let mut order: Vec<usize> = (0..e.paths.len()).collect();
    order.sort_by_key(|&i| {
        (
            std::cmp::Reverse(costs[i]),
            std::cmp::Reverse(e.paths[i].depth),
            i,
        )
    });
    let mut chosen: Vec<usize> = order.iter().copied().take(HARD_LEAVES / 2).collect();
    for &i in &order {
        if chosen.len() >= HARD_LEAVES {
            break;
        }
        if e.paths[i].depth == deepest && !chosen.contains(&i) {
            chosen.push(i);
        }
    }
    // One of each kind of leaf, so that every step's cost is measured.
    for interior in [true, false] {
        for checked in [true, false] {
            let kind = |l: &Leaf| {
                (e.regions[l.region].dim == data.n) == interior
                    && (l.reach * (1.0 + 1e-4) > unchecked) == checked
            };
            if !chosen.iter().any(|&i| kind(&e.paths[i])) {
                if let Some(&i) = order.iter().find(|&&i| kind(&e.paths[i])) {
                    chosen.push(i);
                }
            }
        }
    }
    chosen.sort_unstable();
    Some((u32::try_from(worst).unwrap_or(u32::MAX), chosen))
}

/// Most leaves whose witnesses become `HARD_INPUTS`.
const HARD_LEAVES: usize = 64;

/// Doc lines: the method, the worst case and the contract.
pub(super) fn doc(data: &SolverData, e: &Explicit, module: &str) -> Vec<String> {
    let mut lines = vec![
        format!(
            " Method: explicit (piecewise-affine), scalar `{}`, no iterations.",
            data.scalar.name()
        ),
        String::new(),
        format!(
            " Worst case (exact, computed at generation): {}.",
            e.summary()
        ),
        String::new(),
        format!(
            " The tree is stored and walked {} per node ([`NODE_LEVELS`]({module}::NODE_LEVELS)): {} nodes, at most {} on a path ([`TREE_DEPTH`]({module}::TREE_DEPTH)){}.",
            match e.packed.levels {
                1 => "one level (one test)".to_string(),
                k => format!("{k} levels ({} independent tests, padded below leaves)", (1 << k) - 1),
            },
            e.packed.nodes.len(),
            e.packed.depth,
            if e.packed.levels == 1 { "" } else { "; every input reaches the leaf of the binary tree" },
        ),
        String::new(),
        format!(
            " Each leaf checks only the rows its answer can violate (computed at generation): at most {} of the {} rows for inputs within [`NEAR_NORM`]({module}::NEAR_NORM) of the safe point, at most {} beyond.",
            e.paths.iter().map(|l| l.near).max().unwrap_or(0),
            data.m,
            e.paths.iter().map(|l| l.checks.len()).max().unwrap_or(0),
        ),
        String::new(),
    ];
    if let Some((bound, _)) = m4f_worst_case(data, e) {
        lines.extend([
            format!(" On a Cortex-M4F: at most {bound} instructions per call ([`WORST_CASE_INSTRUCTIONS_CORTEX_M4F`]({module}::WORST_CASE_INSTRUCTIONS_CORTEX_M4F)),"),
            " the most over the tree's root-to-leaf paths of the measured cost of each step of the path (`qpgen::codegen::M4fCosts`);".into(),
            format!(" [`HARD_INPUTS`]({module}::HARD_INPUTS) end on the costliest and deepest paths, for timing on the target."),
            String::new(),
        ]);
    }
    lines.extend([
        " # Contract".into(),
        String::new(),
        format!(" For every input, NaN and infinities included, [`Solver::project`]({module}::Solver::project) returns a point `x`"),
        format!(" that satisfies every row within [`FEAS_TOL`]({module}::FEAS_TOL), and a [`Status`]({module}::Status) (`Inside`, `Solved`,"),
        " `InvalidInput`; `NumericalError` only if a point that rounding left outside could not be pulled back".into(),
        format!(" towards [`SAFE_POINT`]({module}::SAFE_POINT); never `MaxIterations`). The region of the input is found by at most"),
        format!(" [`MAX_ITERATIONS`]({module}::MAX_ITERATIONS) hyperplane tests and its affine map applied: the result is the projection up to"),
        format!(
            " `TOL_REL (SCALE + |z0|)` (`TOL_REL` = {}, `SCALE` = {}, `|z0|` the max-norm distance of the input from the safe point in",
            show(data.scalar, data.explicit_location_tol),
            show(data.scalar, data.scale)
        ),
        format!(
            " solver coordinates) plus rounding; inputs farther than {} are first moved towards the safe point to that distance.",
            show(data.scalar, data.input_limit)
        ),
        " `Solution::iterations` is the number of hyperplane tests made (0 for `InvalidInput`).".into(),
    ]);
    lines
}

fn index(v: usize) -> Literal {
    Literal::u32_unsuffixed(u32::try_from(v).unwrap_or(u32::MAX))
}

/// `WORST_CASE_INSTRUCTIONS_CORTEX_M4F` and `HARD_INPUTS` (the witnesses of the chosen leaves,
/// in the original coordinates), where the worst case on the target can be stated.
fn m4f_items(data: &SolverData, e: &Explicit) -> Option<TokenStream> {
    let s = data.scalar;
    m4f_worst_case(data, e).map(|(bound, leaves)| {
        let bound = Literal::u32_suffixed(bound);
        let inputs = leaves.iter().map(|&i| {
            let z = &e.paths[i].witness;
            let x: Vec<f64> = match &data.inv_sqrt_w {
                Some(w) => z
                    .iter()
                    .zip(w)
                    .zip(&data.center)
                    .map(|((z, w), c)| c + z * w)
                    .collect(),
                None => z.iter().zip(&data.center).map(|(z, c)| c + z).collect(),
            };
            vector(s, &x)
        });
        let n_inputs = Literal::usize_unsuffixed(leaves.len());
        quote! {
            /// The most instructions of one call on a Cortex-M4F (this module built for
            /// `thumbv7em-none-eabihf` at `opt-level = 3` with LTO): the most over the tree's
            /// root-to-leaf paths of the measured cost of each step (see the module doc).
            pub const WORST_CASE_INSTRUCTIONS_CORTEX_M4F: u32 = #bound;
            /// Inputs whose walks end on the costliest and the deepest paths of the tree (a
            /// point inside each such leaf's cell), to time the worst case on the target.
            pub const HARD_INPUTS: [[Real; N_VARS]; #n_inputs] = [#(#inputs),*];
        }
    })
}

/// The `LEAVES` entries (each leaf's region and the range of its check list) and the
/// `CHECKS` table (the lists one after the other).
fn leaf_tables(e: &Explicit) -> (Vec<TokenStream>, Vec<Literal>) {
    let mut checks: Vec<Literal> = Vec::new();
    let leaves: Vec<TokenStream> = e
        .paths
        .iter()
        .map(|leaf| {
            let start = checks.len();
            checks.extend(
                leaf.checks
                    .iter()
                    .map(|&j| Literal::u16_unsuffixed(u16::try_from(j).unwrap_or(u16::MAX))),
            );
            let region = index(leaf.region);
            let bounds = [start, start + leaf.near, checks.len()].map(index);
            quote! { Leaf { region: #region, checks: [#(#bounds),*] } }
        })
        .collect();
    (leaves, checks)
}

/// The `NODES` entries (each node's tests by coordinate, offsets and children), and where
/// padding makes a leaf's tests fewer than the levels per node, the `LEAF_TESTS` item and the
/// reference to it (`&[]` without).
fn node_tables(data: &SolverData, e: &Explicit) -> (Vec<TokenStream>, TokenStream, TokenStream) {
    let s = data.scalar;
    let packed = &e.packed;
    let nodes = packed.nodes.iter().map(|node| {
        let (columns, offsets) = packed.columns(node, data.n);
        let normals = columns.iter().map(|column| vector(s, column));
        let offsets = vector(s, &offsets);
        let children = node.children.iter().map(|&c| index(packed.child_index(c)));
        quote! { Node { normals: [#(#normals),*], offsets: #offsets, child: [#(#children),*] } }
    });
    let nodes = nodes.collect();
    // The tests on each leaf's path, where padding makes them fewer than `levels` per node.
    let (tests_item, tests_ref) = match packed.leaf_tests(&e.paths) {
        Some(tests) => {
            let tests = tests.iter().map(|&t| Literal::u8_unsuffixed(t));
            (
                quote! {
                    /// The hyperplane tests on the path to each leaf (padding tests not counted).
                    const LEAF_TESTS: [u8; N_LEAVES] = [#(#tests),*];
                },
                quote! { &LEAF_TESTS },
            )
        }
        None => (TokenStream::new(), quote! { &[] }),
    };
    (nodes, tests_item, tests_ref)
}

/// The solver items: the tables and constants in solver coordinates, the algorithm (embedded
/// from `qpgen-runtime`) and the module's `project` functions.
pub(super) fn solver(data: &SolverData, e: &Explicit) -> TokenStream {
    let s = data.scalar;
    let (normals_item, normals_ident) = super::active_set::normals_table(data);
    let offsets = vector(s, &data.offsets);
    let scale = lit(s, data.scale);
    let tol_rel = lit(s, data.explicit_location_tol);
    let input_limit = lit(s, data.input_limit);
    let depth = u32::try_from(e.depth).unwrap_or(u32::MAX);
    let packed = &e.packed;
    let width = 1usize << packed.levels;
    let lanes = Literal::usize_unsuffixed(packed.lanes());
    let arity = Literal::usize_unsuffixed(width);
    let levels = u32::try_from(packed.levels).unwrap_or(u32::MAX);
    let node_depth = u32::try_from(packed.depth).unwrap_or(u32::MAX);
    let n_nodes_lit = Literal::usize_unsuffixed(packed.nodes.len());
    let n_regions_lit = Literal::usize_unsuffixed(e.regions.len());
    let pullback = lit(s, crate::math::run::pullback(s));
    let (leaves, checks) = leaf_tables(e);
    let n_leaves_lit = Literal::usize_unsuffixed(leaves.len());
    let n_checks_lit = Literal::usize_unsuffixed(checks.len());
    let near_norm = lit(s, e.near_norm);
    let (nodes, tests_item, tests_ref) = node_tables(data, e);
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
    let unchecked = lit(s, unchecked_norm(data, e));
    let m4f = m4f_items(data, e);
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
        /// Levels of the binary point-location tree that one node tests at once (its
        /// `2^NODE_LEVELS - 1` tests independent of each other).
        pub const NODE_LEVELS: u32 = #levels;
        /// Number of nodes of the point-location tree.
        pub const N_NODES: usize = #n_nodes_lit;
        /// The most nodes on the path to a leaf.
        pub const TREE_DEPTH: u32 = #node_depth;
        /// Number of leaves of the point-location tree.
        pub const N_LEAVES: usize = #n_leaves_lit;
        /// Inputs with `|z0|_inf` at most this (max norm, solver coordinates) check the rows of
        /// their leaf's near list, the others those of its full list.
        pub const NEAR_NORM: Real = #near_norm;
        /// Inputs with `|z0|_inf` at most this (max norm, solver coordinates) are answered
        /// without a row scan: the accuracy bound keeps them within `FEAS_TOL` (negative: every
        /// input is checked).
        pub const UNCHECKED_NORM: Real = #unchecked;
        #m4f
        /// Factor applied when pulling a point back into the polytope, to absorb rounding.
        const PULLBACK: Real = #pullback;
        #problem

        /// The point-location tree; node 0 is the root.
        // Used only as `&NODES` in `TREE`, which the compiler places in one static: never copied.
        #[allow(clippy::large_const_arrays)]
        const NODES: [Node<#lanes, #arity>; N_NODES] = [#(#nodes),*];
        #[doc = #regions_doc]
        // Used only as `&REGIONS` in `TREE`, as `NODES`.
        #[allow(clippy::large_const_arrays)]
        const REGIONS: [Region; N_REGIONS] = [#(#regions),*];
        /// The leaves of the tree: each one's region and check list in `CHECKS`.
        // Used only as `&LEAVES` in `TREE`, as `NODES`.
        #[allow(clippy::large_const_arrays)]
        const LEAVES: [Leaf; N_LEAVES] = [#(#leaves),*];
        /// The leaves' check lists, one after the other: the rows that the answer for an input
        /// walking to the leaf can violate (every other row is computed as satisfied there).
        // Used only as `&CHECKS` in `TREE`, as `NODES`.
        #[allow(clippy::large_const_arrays)]
        const CHECKS: [u16; #n_checks_lit] = [#(#checks),*];
        #tests_item
        /// This module's piecewise-affine solution, as the algorithm takes it.
        const TREE: Tree<'static, #lanes, #arity> = Tree {
            nodes: &NODES,
            leaves: &LEAVES,
            tests: #tests_ref,
            regions: &REGIONS,
            checks: &CHECKS,
            near_norm: NEAR_NORM,
            depth: TREE_DEPTH,
            unchecked_norm: UNCHECKED_NORM,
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

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::options::Options;

    /// A cube of half-width 10 cut at one corner, around the origin.
    fn polytope() -> crate::Polytope {
        let text = r#"{"A": [[1,0,0],[-1,0,0],[0,1,0],[0,-1,0],[0,0,1],[0,0,-1],[1,1,1]],
                       "b": [10,10,10,10,10,10,20]}"#;
        let file = crate::parse_str(text, Path::new("cut.json")).unwrap();
        crate::validate(&file, Path::new("cut.json")).unwrap()
    }

    fn solver(scalar: Scalar) -> (SolverData, Explicit) {
        let poly = polytope();
        let options = Options::default().method(Method::Explicit).scalar(scalar);
        let data = super::super::method_data(&poly, &options).unwrap();
        let e = super::super::explicit_regions(&poly, &data, &options).unwrap();
        (data.for_tree(&e), e)
    }

    /// The leaf each point (solver coordinates) walks to in the runtime's walk
    /// (`qpgen-runtime/src/explicit.rs`) over `e`'s tree packed `levels` levels per node, in
    /// `T` lanes and `C` children as the generated tables hold it, and the tests counted. Each
    /// leaf answers with its own index: leaf `l`'s region maps every input to `(l, 0, 0)`,
    /// trusted without a scan.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_precision_loss,
        clippy::cast_sign_loss
    )]
    fn walk<const T: usize, const C: usize>(
        e: &Explicit,
        levels: usize,
        points: &[[f64; 3]],
    ) -> Vec<(usize, u32)> {
        use qpgen_runtime::f64::d3::explicit::{self as runtime, Node, Region, Tree};
        use qpgen_runtime::f64::d3::{Problem, Status};
        let packed = e.pack(levels);
        assert_eq!((packed.lanes(), 1 << packed.levels), (T, C));
        let nodes: Vec<Node<T, C>> = packed
            .nodes
            .iter()
            .map(|node| {
                let (columns, offsets) = packed.columns(node, 3);
                Node {
                    normals: std::array::from_fn(|k| std::array::from_fn(|j| columns[k][j])),
                    offsets: std::array::from_fn(|j| offsets[j]),
                    child: std::array::from_fn(|c| packed.child_index(node.children[c]) as u32),
                }
            })
            .collect();
        let leaves: Vec<runtime::Leaf> = (0..e.paths.len())
            .map(|l| runtime::Leaf {
                region: l as u32,
                checks: [0; 3],
            })
            .collect();
        let regions: Vec<Region> = (0..e.paths.len())
            .map(|l| Region {
                map: [[0.0; 3]; 3],
                offset: [l as f64, 0.0, 0.0],
                rows: [0; 3],
                rank: 1,
            })
            .collect();
        let tests = packed.leaf_tests(&e.paths).unwrap_or_default();
        let tree = Tree {
            nodes: &nodes,
            leaves: &leaves,
            tests: &tests,
            regions: &regions,
            checks: &[],
            near_norm: 0.0,
            depth: packed.depth as u32,
            unchecked_norm: f64::MAX,
        };
        let problem = Problem::template();
        points
            .iter()
            .map(|z| {
                let s = runtime::project(&problem, &tree, z);
                assert_eq!(s.status, Status::Solved, "{z:?}");
                (s.x[0] as usize, s.iterations)
            })
            .collect()
    }

    /// A point inside every leaf's cell, random points, and points on and next to every
    /// node's hyperplane (moved along its normal by tiny steps, and by one unit in the last
    /// place per coordinate).
    #[allow(clippy::many_single_char_names)]
    fn walk_points(e: &Explicit, scale: f64) -> Vec<[f64; 3]> {
        let mut rng = crate::math::rng::SplitMix64::new(0x001a_7e57);
        let mut random =
            |r: f64| -> [f64; 3] { std::array::from_fn(|_| r * rng.uniform(-1.0, 1.0)) };
        let mut points: Vec<[f64; 3]> = e
            .paths
            .iter()
            .map(|l| std::array::from_fn(|j| l.witness[j]))
            .collect();
        for i in 0..20_000 {
            points.push(random(scale * [0.3, 1.0, 3.0, 30.0, 1e4][i % 5]));
        }
        let ulp = |v: f64, up: bool| {
            let bits = v.to_bits();
            let away = (v > 0.0) == up;
            f64::from_bits(if v == 0.0 {
                1
            } else if away {
                bits + 1
            } else {
                bits - 1
            })
        };
        for node in &e.nodes {
            let g = &node.normal;
            for k in 0..4 {
                let w = random(scale * [0.5, 1.0, 2.0, 10.0][k]);
                let t = g.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() - node.offset;
                let on: [f64; 3] = std::array::from_fn(|j| w[j] - t * g[j]);
                points.push(on);
                for step in [1e-15, 1e-12, 1e-9, 1e-6] {
                    for sign in [-1.0, 1.0] {
                        points.push(std::array::from_fn(|j| on[j] + sign * step * scale * g[j]));
                    }
                }
                for j in 0..3 {
                    for up in [false, true] {
                        let mut p = on;
                        p[j] = ulp(p[j], up);
                        points.push(p);
                    }
                }
            }
        }
        points
    }

    /// Every layout walks every input to the same leaf with the same count of hyperplane
    /// tests, that of the binary tree: on the cut cube and on hull28, every number of levels
    /// per node.
    #[test]
    fn every_layout_walks_to_the_same_leaf() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../polytopes/hull28.json");
        let hull28 = crate::read(&path).unwrap();
        let hull28 = crate::validate(&hull28, &path).unwrap();
        for poly in [polytope(), hull28] {
            let options = Options::default().method(Method::Explicit);
            let data = super::super::method_data(&poly, &options).unwrap();
            let e = super::super::explicit_regions(&poly, &data, &options).unwrap();
            let points = walk_points(&e, data.scale);
            let binary = walk::<1, 2>(&e, 1, &points);
            for &(leaf, tests) in &binary {
                assert_eq!(tests as usize, e.paths[leaf].depth);
            }
            let packed = [
                walk::<4, 4>(&e, 2, &points),
                walk::<8, 8>(&e, 3, &points),
                walk::<16, 16>(&e, 4, &points),
                walk::<32, 32>(&e, 5, &points),
            ];
            for (levels, leaves) in (2..).zip(&packed) {
                for ((z, a), b) in points.iter().zip(&binary).zip(leaves) {
                    assert_eq!(a, b, "{levels} levels, {z:?}");
                }
            }
            // Nearly every leaf is reached (a few cells are slivers, thinner than the tree's
            // side tolerance, whose witness rounds into a neighbour: 8 of hull28's 395).
            let reached: std::collections::BTreeSet<usize> = binary.iter().map(|l| l.0).collect();
            assert!(
                reached.len() * 100 >= e.paths.len() * 97,
                "{} of {} leaves",
                reached.len(),
                e.paths.len()
            );
        }
    }

    #[test]
    fn node_levels_beyond_the_range_are_an_error() {
        let poly = polytope();
        for levels in [0, crate::MAX_NODE_LEVELS + 1] {
            let options = Options::default()
                .method(Method::Explicit)
                .node_levels(levels);
            let err = crate::generate(&poly, &options).unwrap_err().to_string();
            assert!(err.contains("--node-levels"), "{err}");
        }
    }

    #[test]
    fn the_worst_case_is_the_costliest_path() {
        let (data, e) = solver(Scalar::F32);
        let unchecked = unchecked_norm(&data, &e);
        // Positive in f32, and below the polytope's reach (so some leaves are checked).
        assert!(
            unchecked > 0.0 && unchecked < vertex_reach(&e),
            "{unchecked}"
        );
        let (bound, hard) = m4f_worst_case(&data, &e).unwrap();
        let c = M4F_COSTS;
        let deepest = u32::try_from(e.depth).unwrap();
        // A checked leaf pays at most the deepest walk, the map and the longest check list.
        let m = u32::try_from(data.m).unwrap();
        let longest = e.paths.iter().map(|l| l.checks.len()).max().unwrap();
        let longest = u32::try_from(longest).unwrap();
        assert!(longest <= m, "{longest} of {m} rows");
        let listed = c.base + deepest * c.node + c.map + c.feasible + longest * c.pull_row;
        assert!(bound <= listed, "{bound} > {listed}");
        assert!(bound >= c.base + deepest * c.node);
        // The hard inputs cover every kind of leaf the tree has and the deepest ones, each
        // leaf once.
        assert!(hard.iter().any(|&i| e.paths[i].depth == e.depth));
        assert!(hard.windows(2).all(|w| w[0] < w[1]));
        let kinds = |leaves: &mut dyn Iterator<Item = &Leaf>| {
            leaves
                .map(|l| {
                    let checked = l.reach * (1.0 + 1e-4) > unchecked;
                    (e.regions[l.region].dim == data.n, checked)
                })
                .collect::<std::collections::BTreeSet<(bool, bool)>>()
        };
        let all = kinds(&mut e.paths.iter());
        assert!(all.len() >= 2, "{all:?}");
        assert_eq!(kinds(&mut hard.iter().map(|&i| &e.paths[i])), all);
        // Every leaf of the tree is one path.
        assert_eq!(e.paths.len(), e.leaves);
    }

    /// In f64 the tight tolerances let inputs near the safe point skip every scan; the loose
    /// ones (the fallback for rows at tiny angles) check every input.
    #[test]
    fn f64_skips_scans_only_with_the_tight_tolerances_and_states_no_instructions() {
        use crate::math::explicit::{build, solver_rows, Tolerances};
        let (data, e) = solver(Scalar::F64);
        assert_eq!(e.tolerances, Tolerances::TIGHT);
        let unchecked = unchecked_norm(&data, &e);
        assert!(unchecked > data.scale, "{unchecked}");
        assert!(m4f_worst_case(&data, &e).is_none());
        assert!(!second_scan_possible(&data, &e));
        let (normals, offsets) = solver_rows(&polytope(), &data);
        let loose = build(
            &normals,
            &offsets,
            data.input_limit,
            2000,
            Tolerances::LOOSE,
        )
        .unwrap();
        assert!(unchecked_norm(&data.for_tree(&loose), &loose) < 0.0);
    }
}
