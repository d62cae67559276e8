//! The explicit (piecewise-affine) solution of the projection, and a point-location tree.
//!
//! In solver coordinates `z` (unit rows `N z <= o`, the safe point at the origin) the
//! projection `z*(z)` is affine on each of finitely many polyhedral *regions*, one per face `F`
//! of the polytope `P`:
//!
//! ```text
//! R_F = F + cone{N_i : i in I(F)},      z*(z) = z - U U' (z - p_F)   on R_F,
//! ```
//!
//! where `I(F)` are all rows tight on `F` (more than the codimension at a degenerate face),
//! `U` an orthonormal basis of their span (the normal space of `F`, from an independent
//! subset of the rows) and `p_F` a point of `F`. The map is the orthogonal projection onto the
//! affine hull of `F`; it is the same for every independent subset spanning the normal space.
//! `z` is in `R_F` exactly when `z*` lies in `F` and `z - z*` lies in the normal cone of `F`
//! (the cone of the normals of *all* rows tight on `F`), which gives the region's inequalities:
//! the facets of `F` inside its affine hull, and the facets of the normal cone.
//!
//! Faces are enumerated from the vertices: the row set of a face is the intersection of the
//! row sets of its vertices, and the row sets of all faces are the closure of the vertices'
//! row sets under intersection (the intersection of two faces' row sets is the row set of the
//! smallest face containing both). The empty row set is `P` itself.
//!
//! The regions tile the space. A binary tree over their boundary hyperplanes locates the
//! region of a query: built greedily (at each node the hyperplane that minimises the larger
//! child's number of candidate regions), with every candidate held as its exact piece (the
//! region clipped to the node's cell and to the box `|z|_inf <= limit` the solver clamps its
//! inputs into), as a vertex list. A piece goes to a side when one of its vertices is
//! beyond the hyperplane by more than the tolerance; pieces thinner than the tolerance are
//! dropped. The tree's depth is the exact worst-case number of hyperplane tests.
//!
//! Boundary ties are harmless: the projection is continuous and every region's map is the
//! projection onto an affine subspace (1-Lipschitz), so evaluating the map of a region `R_G`
//! at a point `z` within `d` of `R_G` gives `z*(z)` to within `2 d`. A query that rounding (or
//! a dropped sliver) sends across a boundary is within rounding of the region it lands in.

// Maths notation: z, g, c, u, d for points, normals, offsets, bases and dimensions.
#![allow(clippy::many_single_char_names)]

use std::collections::BTreeSet;

use crate::math::solver_data::{round, SolverData};
use crate::math::{dense, geometry};
use crate::options::Scalar;
use crate::validate::Polytope;

/// Default of the region limit (`--max-regions`).
pub const DEFAULT_MAX_REGIONS: usize = 2000;

/// Feasibility, activity and merge tolerance of vertices, times `SCALE`.
const VERTEX_TOL: f64 = 1e-11;
/// A pivot at most this times the largest entry makes an `n x n` system singular (rows have
/// unit length; [`dense::Lu::new`]).
const PIVOT_TOL: f64 = 1e-12;
/// A row whose part orthogonal to the previous rows is shorter than this is dependent.
const RANK_TOL: f64 = 1e-9;
/// Deepest tree built; a node deeper than this becomes a leaf (its regions merged, see
/// `Tolerances::merge`).
const MAX_DEPTH: usize = 64;

/// The tolerances of one build of the tree.
///
/// `side`: the side tolerance of the tree, times `SCALE + |v|_inf` at a piece vertex `v`.
/// `merge`: the largest error of a merge, times `SCALE`: the most by which the map kept for
/// regions that no hyperplane separates (faces of near-copies of rows, thinner than the side
/// tolerance) may differ from the other regions' maps on their pieces of the leaf's cell.
/// A query then gets, from a merged leaf, at most `2 side + merge` (misplaced by
/// `side (SCALE + |z|)` across a boundary, the map 1-Lipschitz, then the merge error), which
/// is at most `2 merge`: twice the location tolerance that `ACCURACY` counts
/// ([`Explicit::location_tol`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Side tolerance, relative to `SCALE + |v|_inf`.
    pub side: f64,
    /// Merge budget, relative to `SCALE`.
    pub merge: f64,
    /// The location accuracy that `ACCURACY` counts, relative to `SCALE + |z0|`: at least
    /// `side + merge / 2`, and for the tight tolerances the rows' own geometry error too
    /// ([`Tolerances::tight_fits`]).
    pub location: f64,
}

impl Tolerances {
    /// Tried first for `f64` solvers: a location accurate to `2e-12 (SCALE + |z0|)`, which
    /// puts `ACCURACY` below `FEAS_TOL` for inputs up to a few `SCALE`, so that those skip
    /// every row scan. Still far above the rounding of an `f64` test (`n eps |z|`).
    pub const TIGHT: Tolerances = Tolerances {
        side: 1e-13,
        merge: 1e-12,
        location: 2e-12,
    };
    /// For `f32` solvers (whose own rounding, `2e-6`, dominates the location), and for `f64`
    /// where the tight build fails: rows meeting at tiny angles need merges of up to `1e-9`.
    pub const LOOSE: Tolerances = Tolerances {
        side: 1e-10,
        merge: 1e-9,
        location: 1e-9,
    };

    /// Whether the tight tolerances may be used for rows of conditioning `k`
    /// ([`SolverData::conditioning`](crate::math::solver_data::SolverData::conditioning)) in
    /// `n` variables: the generator's vertices and boundary planes are computed to about
    /// `n eps k (SCALE + |z|)` (solves with the rows), which a query can meet on both sides of
    /// a boundary, so `2 side + merge + 2 n eps k` must stay within `2 location`. A square
    /// whose edge meets a second row at 1e-6 rad (`k` about 1e6) fails it, and its tight tree
    /// missed the projection by 2.6e-10 (a property test's regression case); `hull28`
    /// (`k` about 700) passes.
    #[must_use]
    #[allow(clippy::cast_precision_loss)]
    pub fn tight_fits(n: usize, k: f64) -> bool {
        let t = Tolerances::TIGHT;
        2.0 * t.side + t.merge + 2.0 * n as f64 * f64::EPSILON * k <= 2.0 * t.location
    }
}

/// One region: a face of the polytope with its affine solution map `z* = map z + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// Dimension of the face (`n` for the interior, 0 for a vertex).
    pub dim: usize,
    /// All rows tight on the face.
    pub rows: Vec<usize>,
    /// An independent subset of `rows` spanning the face's normal space.
    pub basis: Vec<usize>,
    /// `I - U U'`, `n x n`.
    pub map: Vec<Vec<f64>>,
    /// `U U' p_F`.
    pub offset: Vec<f64>,
    /// The region's inequalities `g . z <= c`, as indices into [`Explicit::planes`] with the
    /// side: `false` for `g . z <= c`, `true` for `g . z >= c`.
    pub bounds: Vec<(usize, bool)>,
}

/// A child of a tree node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Child {
    /// Another node.
    Node(usize),
    /// A leaf: an index into [`Explicit::paths`].
    Leaf(usize),
}

/// A tree node: go to `children[0]` when `normal . z <= offset`, else to `children[1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    /// Unit normal of the hyperplane.
    pub normal: Vec<f64>,
    /// Its offset.
    pub offset: f64,
    /// Left (`<=`) and right children.
    pub children: [Child; 2],
}

/// A leaf of the point-location tree: where a root-to-leaf path ends.
#[derive(Clone, Debug, PartialEq)]
pub struct Leaf {
    /// Hyperplane tests on the path to it.
    pub depth: usize,
    /// Its region.
    pub region: usize,
    /// The largest `|z|_inf` over its cell (the vertices of its region's piece, inside the box
    /// `|z|_inf <= limit`).
    pub reach: f64,
    /// A point inside its cell: the mean of the piece's vertices.
    pub witness: Vec<f64>,
    /// The tests on the path to it, root first: the node and the side taken (`false` for
    /// `normal . z <= offset`).
    pub path: Vec<(usize, bool)>,
    /// The rows its answers can violate ([`check_lists`]): the first `near` for inputs with
    /// `|z0|_inf <= Explicit::near_norm`, all of them beyond; empty until computed.
    pub checks: Vec<usize>,
    /// How many of `checks` hold for inputs within the near norm.
    pub near: usize,
}

/// The explicit solution and its point-location tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Explicit {
    /// Number of variables.
    pub n: usize,
    /// Regions; region 0 is the interior (identity map).
    pub regions: Vec<Region>,
    /// Distinct boundary hyperplanes `(g, c)` of the regions, unit `g`.
    pub planes: Vec<(Vec<f64>, f64)>,
    /// Tree nodes; node 0 is the root.
    pub nodes: Vec<Node>,
    /// Depth of the deepest leaf: the most hyperplane tests of one query.
    pub depth: usize,
    /// Number of leaves.
    pub leaves: usize,
    /// The leaves, in the order the tree was built (depth first, `<=` side first).
    pub paths: Vec<Leaf>,
    /// Leaves whose cell still held more than one region when no hyperplane could separate
    /// them and one map for them would miss by more than `Tolerances::merge` (0 in a built solver:
    /// [`build`] then fails).
    pub inexact_leaves: usize,
    /// Leaves whose cell holds regions that no hyperplane separates, all answered by one
    /// region's map (its error on the others' pieces at most `Tolerances::merge` `SCALE`).
    pub merged_leaves: usize,
    /// The largest error of those merges, relative to `SCALE` (0 without merges).
    pub merge_error: f64,
    /// The tolerances the tree was built with.
    pub tolerances: Tolerances,
    /// Number of vertices, and of degenerate ones (more than `n` rows tight).
    pub vertices: (usize, usize),
    /// Inputs with `|z0|_inf` at most this use the leaves' near check lists (0 until
    /// [`check_lists`] ran).
    pub near_norm: f64,
    /// The tree as the solver walks it: [`Explicit::nodes`] packed a number of levels per
    /// node ([`Explicit::pack`]; one level, the binary tree itself, from [`build`]).
    pub packed: Packed,
}

/// A node of the packed tree: `levels` levels of the binary tree ([`Explicit::nodes`]) whose
/// tests the solver makes at once (the `Node` of `qpgen-runtime/src/explicit.rs`).
#[derive(Clone, Debug, PartialEq)]
pub struct PackedNode {
    /// The `2^levels - 1` tests `normal . z <= offset` in heap order: test `j`'s sides are the
    /// tests `2 j + 1` (`<=`) and `2 j + 2`. A test below a leaf of the binary tree is padding,
    /// normal and offset zero: always `<=` for a finite `z`.
    pub tests: Vec<(Vec<f64>, f64)>,
    /// The `2^levels` children, by outcome (`<=` sides first): packed nodes or leaves.
    pub children: Vec<Child>,
}

/// The point-location tree with `levels` levels of the binary tree per node: the same tests
/// on every path, so every input walks to the same leaf.
#[derive(Clone, Debug, PartialEq)]
pub struct Packed {
    /// Levels of the binary tree per node (1: the binary tree).
    pub levels: usize,
    /// The nodes, in preorder (node 0 the root; for one level the order of
    /// [`Explicit::nodes`]).
    pub nodes: Vec<PackedNode>,
    /// The most nodes on a root-to-leaf path: the walk's exact worst case in nodes.
    pub depth: usize,
    /// The nodes on each leaf's path.
    pub leaf_nodes: Vec<usize>,
}

impl Packed {
    /// Test lanes per node in the solver's table: one for the binary tree, else `2^levels`
    /// (the `2^levels - 1` tests and one lane of padding: whole pairs of `f64` lanes for the
    /// vector units, measured faster than odd lanes).
    #[must_use]
    pub fn lanes(&self) -> usize {
        if self.levels == 1 {
            1
        } else {
            1 << self.levels
        }
    }

    /// `node`'s tests as the solver's table holds them: the normals by coordinate (`n`
    /// columns of [`Packed::lanes`] entries) and the offsets, padded with zeros.
    #[must_use]
    pub fn columns(&self, node: &PackedNode, n: usize) -> (Vec<Vec<f64>>, Vec<f64>) {
        let lanes = self.lanes();
        let columns = (0..n)
            .map(|k| {
                (0..lanes)
                    .map(|j| node.tests.get(j).map_or(0.0, |(g, _)| g[k]))
                    .collect()
            })
            .collect();
        let offsets = (0..lanes)
            .map(|j| node.tests.get(j).map_or(0.0, |&(_, c)| c))
            .collect();
        (columns, offsets)
    }

    /// A child as the solver's table names it: a node's index, or the number of nodes plus
    /// a leaf's.
    #[must_use]
    pub fn child_index(&self, child: Child) -> usize {
        match child {
            Child::Node(i) => i,
            Child::Leaf(l) => self.nodes.len() + l,
        }
    }

    /// The hyperplane tests on each leaf's path ([`Leaf::depth`]) where some path passes
    /// padding tests, so that a walk cannot count them as `levels` per node; `None` when none
    /// does (always for the binary tree).
    #[must_use]
    pub fn leaf_tests(&self, paths: &[Leaf]) -> Option<Vec<u8>> {
        let padded = paths
            .iter()
            .zip(&self.leaf_nodes)
            .any(|(leaf, &nodes)| leaf.depth != nodes * self.levels);
        padded.then(|| {
            paths
                .iter()
                .map(|l| u8::try_from(l.depth).unwrap_or(u8::MAX))
                .collect()
        })
    }
}

impl Explicit {
    /// Accuracy of the point location of a `scalar` solver with this tree, relative to
    /// `SCALE + |z0|`: the merge budget of its tolerances (at least the side tolerance, see
    /// [`Tolerances`]), and for `f32` at least the rounding of its hyperplane tests
    /// ([`location_tol`](crate::math::solver_data::location_tol)).
    #[must_use]
    pub fn location_tol(&self, scalar: Scalar) -> f64 {
        match scalar {
            Scalar::F64 => self.tolerances.location,
            Scalar::F32 => {
                crate::math::solver_data::location_tol(Scalar::F32).max(self.tolerances.location)
            }
        }
    }

    /// The binary tree packed `levels` levels per node (at least 1): each node tests the
    /// complete subtree of `2^levels - 1` tests below it, padded below leaves; the children
    /// are the nodes (in preorder, as the binary tree's) and leaves below that subtree.
    #[must_use]
    pub fn pack(&self, levels: usize) -> Packed {
        let levels = levels.max(1);
        let mut packed = Packed {
            levels,
            nodes: Vec::new(),
            depth: 0,
            leaf_nodes: vec![0; self.paths.len()],
        };
        if !self.nodes.is_empty() {
            self.pack_from(0, 1, &mut packed);
        }
        packed
    }

    /// Packs the subtree of binary node `root`, whose packed node is the `level`-th on its
    /// paths, and those below it; returns its index.
    fn pack_from(&self, root: usize, level: usize, packed: &mut Packed) -> usize {
        let width = 1usize << packed.levels;
        let id = packed.nodes.len();
        packed.nodes.push(PackedNode {
            tests: vec![(vec![0.0; self.n], 0.0); width - 1],
            children: vec![Child::Leaf(0); width],
        });
        // Heap positions 0..width - 1 are tests, width - 1.. the children.
        let mut children = vec![Child::Leaf(0); width];
        let mut stack = vec![(0usize, Child::Node(root))];
        while let Some((pos, child)) = stack.pop() {
            if pos + 1 >= width {
                children[pos + 1 - width] = child;
                continue;
            }
            let below = match child {
                Child::Node(i) => {
                    let node = &self.nodes[i];
                    packed.nodes[id].tests[pos] = (node.normal.clone(), node.offset);
                    node.children
                }
                Child::Leaf(_) => [child, child],
            };
            stack.push((2 * pos + 2, below[1]));
            stack.push((2 * pos + 1, below[0]));
        }
        for child in &mut children {
            *child = match *child {
                Child::Node(i) => Child::Node(self.pack_from(i, level + 1, packed)),
                Child::Leaf(l) => {
                    if let Some(nodes) = packed.leaf_nodes.get_mut(l) {
                        *nodes = level;
                    }
                    packed.depth = packed.depth.max(level);
                    Child::Leaf(l)
                }
            };
        }
        packed.nodes[id].children = children;
        id
    }

    /// Number of regions per face dimension, from 0 (vertices) to `n` (the interior).
    #[must_use]
    pub fn regions_by_dim(&self) -> Vec<usize> {
        let mut counts = vec![0; self.n + 1];
        for r in &self.regions {
            if let Some(c) = counts.get_mut(r.dim) {
                *c += 1;
            }
        }
        counts
    }

    /// The one-line worst-case report.
    #[must_use]
    pub fn summary(&self) -> String {
        let by_dim = self.regions_by_dim();
        let names = ["vertices", "edges", "2-faces"];
        let parts: Vec<String> = by_dim
            .iter()
            .enumerate()
            .take(self.n)
            .map(|(d, c)| {
                if d + 1 == self.n {
                    format!("{c} facets")
                } else if let Some(name) = names.get(d) {
                    format!("{c} {name}")
                } else {
                    format!("{c} {d}-faces")
                }
            })
            .collect();
        let mut notes = Vec::new();
        if self.merged_leaves > 0 {
            notes.push(format!(
                " ({} leaves merge regions thinner than the tolerance, error at most {:.1e} SCALE)",
                self.merged_leaves, self.merge_error
            ));
        }
        if self.inexact_leaves > 0 {
            notes.push(format!(
                " ({} leaves hold regions not separated to the tolerance)",
                self.inexact_leaves
            ));
        }
        let inexact = notes.concat();
        format!(
            "{} regions (the interior, {}; {} degenerate vertices), tree of {} nodes and {} leaves{inexact}, depth {}: at most {} hyperplane tests per query",
            self.regions.len(),
            parts.join(", "),
            self.vertices.1,
            self.nodes.len(),
            self.leaves,
            self.depth,
            self.depth
        )
    }
}

/// The rows of `poly` in the solver coordinates of `data` (its rounded safe point and
/// weights), normalised but not rounded to the target type: the explicit solution is computed
/// for the polytope as given, then rounded once.
#[must_use]
pub fn solver_rows(poly: &Polytope, data: &SolverData) -> (Vec<Vec<f64>>, Vec<f64>) {
    let mut normals = Vec::with_capacity(poly.rows.len());
    let mut offsets = Vec::with_capacity(poly.rows.len());
    for row in &poly.rows {
        let scaled: Vec<f64> = match &data.inv_sqrt_w {
            Some(inv) => row.normal.iter().zip(inv).map(|(a, s)| a * s).collect(),
            None => row.normal.clone(),
        };
        let norm = dot(&scaled, &scaled).sqrt();
        normals.push(scaled.iter().map(|v| v / norm).collect());
        offsets.push((row.offset - dot(&row.normal, &data.center)) / norm);
    }
    (normals, offsets)
}

/// Computes the regions and the tree for `{z : normals z <= offsets}` (unit rows, the origin
/// strictly inside), for queries in the box `|z|_inf <= limit`.
///
/// # Errors
/// A message when there are more than `max_regions` regions, when the vertices cannot be
/// enumerated (unbounded, flat, or beyond the hull's work limit), or no vertex.
#[allow(clippy::too_many_lines)]
pub fn build(
    normals: &[Vec<f64>],
    offsets: &[f64],
    limit: f64,
    max_regions: usize,
    tol: Tolerances,
) -> Result<Explicit, String> {
    let n = normals.first().map_or(0, Vec::len);
    let m = normals.len();
    let scale = offsets.iter().fold(0.0_f64, |a, v| a.max(*v));
    if n == 0 || m <= n || scale.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err("the explicit method needs a bounded polytope with an interior".into());
    }
    let vertices = enumerate_vertices(normals, offsets, scale)?;
    if vertices.is_empty() {
        return Err("no vertex found (numerical problem)".into());
    }
    let degenerate = vertices.iter().filter(|(_, rows)| rows.len() > n).count();

    // Faces: closure of the vertices' row sets under intersection, plus the interior.
    let mut faces: BTreeSet<Vec<usize>> = BTreeSet::new();
    faces.insert(Vec::new());
    let mut work: Vec<Vec<usize>> = Vec::new();
    for (_, rows) in &vertices {
        if faces.insert(rows.clone()) {
            work.push(rows.clone());
        }
    }
    while let Some(f) = work.pop() {
        let existing: Vec<Vec<usize>> = faces.iter().cloned().collect();
        for g in existing {
            let both: Vec<usize> = f.iter().copied().filter(|i| g.contains(i)).collect();
            if !both.is_empty() && faces.insert(both.clone()) {
                work.push(both);
                if faces.len() > max_regions {
                    return Err(too_many(n, faces.len(), max_regions));
                }
            }
        }
        if faces.len() > max_regions {
            return Err(too_many(n, faces.len(), max_regions));
        }
    }
    if faces.len() > max_regions {
        return Err(too_many(n, faces.len(), max_regions));
    }
    // Interior first, then by decreasing dimension (fewer rows first), then by rows.
    let mut faces: Vec<Vec<usize>> = faces.into_iter().collect();
    faces.sort_by(|a, b| a.len().cmp(&b.len()).then_with(|| a.cmp(b)));

    // Per face: basis, dimension, a point (centroid of its vertices), the map.
    let mut data: Vec<FaceData> = Vec::with_capacity(faces.len());
    for rows in &faces {
        let (basis, u) = independent(normals, rows);
        let on: Vec<&Vec<f64>> = vertices
            .iter()
            .filter(|(_, vr)| rows.iter().all(|i| vr.contains(i)))
            .map(|(v, _)| v)
            .collect();
        let mut point = vec![0.0; n];
        if !rows.is_empty() {
            for v in &on {
                axpy(&mut point, 1.0, v);
            }
            #[allow(clippy::cast_precision_loss)]
            let k = on.len().max(1) as f64;
            for p in &mut point {
                *p /= k;
            }
        }
        data.push(FaceData {
            rows: rows.clone(),
            dim: n - u.len(),
            basis,
            u,
            point,
        });
    }

    // Region inequalities.
    let mut planes = Planes::default();
    let mut regions = Vec::with_capacity(data.len());
    for f in &data {
        let mut map = vec![vec![0.0; n]; n];
        for (i, row) in map.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        for u in &f.u {
            for (i, row) in map.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v -= u[i] * u[j];
                }
            }
        }
        let mut offset = vec![0.0; n];
        for u in &f.u {
            axpy(&mut offset, dot(u, &f.point), u);
        }
        if f.dim == 0 {
            // A vertex: the map is the constant vertex, exactly.
            offset.clone_from(&f.point);
            for row in &mut map {
                row.fill(0.0);
            }
        }
        let mut bounds = Vec::new();
        // Normal cone facets: c . (z - p) >= 0 for unit c in span(U).
        for c in cone_facets(normals, &f.rows, &f.u) {
            let (idx, flip) = planes.add(&c, dot(&c, &f.point), scale);
            bounds.push((idx, !flip));
        }
        // Facets of F within its affine hull: faces G covered by F (one dimension lower).
        // Of the rows that make a facet G of F, the one least orthogonal to aff(F).
        let along = |k: usize| -> f64 {
            let g: Vec<f64> = (0..n).map(|j| dot(&map[j], &normals[k])).collect();
            dot(&g, &g)
        };
        // Of each facet `G` of `F`, the first one found that gives the row.
        let mut facet_rows: std::collections::BTreeMap<usize, &FaceData> =
            std::collections::BTreeMap::new();
        // An edge is bounded by its two vertices: the planes through each, normal to the
        // edge, from the vertices themselves. (From the rows, `map a_k` cancels badly when
        // the edge's rows and a_k meet at tiny angles: the error is eps / angle^2, while the
        // vertex region computes the same plane to eps / angle.)
        let ends: Vec<&FaceData> = data
            .iter()
            .filter(|g| g.dim == 0 && f.dim == 1 && f.rows.iter().all(|i| g.rows.contains(i)))
            .collect();
        let mut by_ends = false;
        if let [v, w] = ends[..] {
            let d: Vec<f64> = v.point.iter().zip(&w.point).map(|(a, b)| a - b).collect();
            let len = dot(&d, &d).sqrt();
            if len > RANK_TOL * scale {
                let d: Vec<f64> = d.iter().map(|x| x / len).collect();
                for (end, sign) in [(v, 1.0), (w, -1.0)] {
                    let g: Vec<f64> = d.iter().map(|x| x * sign).collect();
                    let c = dot(&g, &end.point);
                    let (g, c) = shared_plane(normals, f, end, g, c, scale);
                    let (idx, flip) = planes.add(&g, c, scale);
                    bounds.push((idx, flip));
                }
                by_ends = true;
            }
        }
        for g in &data {
            if by_ends {
                break;
            }
            if g.dim + 1 == f.dim && f.rows.iter().all(|i| g.rows.contains(i)) {
                let k = g
                    .rows
                    .iter()
                    .copied()
                    .filter(|k| !f.rows.contains(k))
                    .max_by(|&a, &b| along(a).total_cmp(&along(b)));
                if let Some(k) = k {
                    facet_rows.entry(k).or_insert(g);
                }
            }
        }
        for (k, facet) in facet_rows {
            // normal_k . (map z + offset) <= offset_k.
            let g: Vec<f64> = (0..n).map(|j| dot(&map[j], &normals[k])).collect();
            let c = offsets[k] - dot(&normals[k], &offset);
            let len = dot(&g, &g).sqrt();
            if len > RANK_TOL {
                let g: Vec<f64> = g.iter().map(|v| v / len).collect();
                let (g, c) = shared_plane(normals, f, facet, g, c / len, scale);
                let (idx, flip) = planes.add(&g, c, scale);
                bounds.push((idx, flip));
            }
        }
        bounds.sort_unstable();
        bounds.dedup();
        regions.push(Region {
            dim: f.dim,
            rows: f.rows.clone(),
            basis: f.basis.clone(),
            map,
            offset,
            bounds,
        });
    }

    let mut tree = Tree::new(
        n,
        scale,
        tol,
        &planes.list,
        &regions,
        box_constraints(n, limit),
    );
    let mut pieces = Vec::with_capacity(regions.len());
    for r in 0..regions.len() {
        let cons = tree.region_constraints(r);
        if let Some(p) = tree.piece(r, cons) {
            pieces.push(p);
        }
    }
    let root = tree.grow(pieces, 0);
    if let Child::Leaf(l) = root {
        // A single region (cannot happen for a bounded polytope): a one-test tree.
        tree.nodes.push(Node {
            normal: vec![0.0; n],
            offset: 0.0,
            children: [Child::Leaf(l), Child::Leaf(l + 1)],
        });
        tree.depth = 1;
    }
    let (nodes, depth, leaves, inexact) = (tree.nodes, tree.depth, tree.leaves, tree.inexact);
    let (merged_leaves, merge_error, unmerged) = (tree.merged, tree.merge_error, tree.unmerged);
    let mut paths = tree.paths;
    if depth == 1 && paths.len() == 1 {
        // The one-test tree above: both children are the leaf.
        for leaf in &mut paths {
            leaf.depth = 1;
            leaf.path = vec![(0, false)];
        }
        paths.extend(paths.clone());
        if let Some(leaf) = paths.last_mut() {
            leaf.path = vec![(0, true)];
        }
    }
    if inexact > 0 {
        let named: Vec<String> = unmerged
            .iter()
            .take(3)
            .map(|(sets, err)| {
                let sets: Vec<String> = sets.iter().map(|r| format!("{r:?}")).collect();
                format!(
                    "the faces of rows {} (one map for them misses by {err:.1e} SCALE)",
                    sets.join(", ")
                )
            })
            .collect();
        let more = if unmerged.len() > named.len() {
            format!(" and {} more", unmerged.len() - named.len())
        } else {
            String::new()
        };
        return Err(format!(
            "--method explicit: {inexact} leaves of the point-location tree hold regions that could not be \
             separated to the tolerance (rows meeting at very small angles make the regions' boundaries \
             ill-conditioned), nor merged within {:e} SCALE: {}{more} (rows of A after \
             validation); the solver would not be exact; use --method active-set",
            tol.merge,
            named.join("; ")
        ));
    }
    let mut e = Explicit {
        n,
        regions,
        planes: planes.list,
        nodes,
        depth,
        leaves,
        paths,
        inexact_leaves: inexact,
        merged_leaves,
        merge_error,
        tolerances: tol,
        vertices: (vertices.len(), degenerate),
        near_norm: 0.0,
        packed: Packed {
            levels: 1,
            nodes: Vec::new(),
            depth: 0,
            leaf_nodes: Vec::new(),
        },
    };
    e.packed = e.pack(1);
    Ok(e)
}

/// Slack of [`check_lists`], times `SCALE + |z|_inf` at a cell vertex `z`: the generator's own
/// `f64` error, that of the cells' vertices (kept, merged and placed to the side tolerance,
/// and the bounds are at most 2-Lipschitz in the max norm) above all.
const LIST_SLACK: f64 = 4.0 * Tolerances::LOOSE.side;

/// The near norm of the check lists, times `SCALE` plus the largest vertex norm (max norm).
const NEAR_FACTOR: f64 = 1e3;

/// The rows of `normals . z <= offsets` (the solver's rows, as rounded to `scalar`) that the
/// point the solver returns for an input walking to each leaf can violate, for inputs within
/// the near norm (`NEAR_FACTOR (SCALE + |vertex|_inf)`, at most half of `limit`) and for all
/// inputs (`|z0|_inf` within `limit`, the clamp): fills every leaf's `checks` and `near`, and
/// `near_norm`.
///
/// The argument, with `u` the unit roundoff of `scalar` and `g_k = k u / (1 - k u)`; every
/// table is taken as rounded to `scalar`, so the solver's constants are exact here:
///
/// * The walk: the computed test `normal . z0 <= offset` errs by at most
///   `g_n |normal|_1 |z0|_inf`, so an input with `|z0|_inf <= R` that walks to a leaf lies in
///   the leaf's cell with every test's offset moved outwards by `g_n |normal|_1 R`, within
///   the box `|z|_inf <= R`: a polytope `E`, whose vertices are computed here.
/// * The map `w = map z0 + offset` (the identity for the interior, whose input is returned)
///   is computed to `g_{n+1} h_k` per entry, `h = |map| |z0| + |offset|`; row `j`'s violation
///   `-b_j + a_j . w` as the solver computes it (`Problem::violations`) is then at most
///   `B_j(z0) = a_j . (map z0 + offset) - b_j + g_{n+2} (|b_j| + 2.01 |a_j| . h)`, the slack
///   `LIST_SLACK` added.
/// * `B_j` is convex, so its largest value on `E` is at a vertex of `E`. A row whose largest
///   value is at most 0 is computed as satisfied (violation `<= 0`) at every such input: the
///   feasibility scan skips it and decides the same, bit for bit, as if it had scanned it.
///   Every other row is in the list.
///
/// A cell that comes out thinner than the tree's side tolerance checks every row (its far
/// list, for the near one); a leaf that no input beyond the near norm reaches (`E` for
/// `R = limit` within the near box) uses its near list for all inputs.
#[allow(clippy::cast_precision_loss)]
pub fn check_lists(
    e: &mut Explicit,
    normals: &[Vec<f64>],
    offsets: &[f64],
    scalar: Scalar,
    limit: f64,
) {
    let n = e.n;
    let m = normals.len();
    let u = match scalar {
        Scalar::F32 => f64::from(f32::EPSILON) / 2.0,
        Scalar::F64 => f64::EPSILON / 2.0,
    };
    let gamma = |k: usize| (k as f64 * u) / (1.0 - k as f64 * u);
    let scale = offsets.iter().fold(0.0_f64, |a, v| a.max(*v));
    let reach = e
        .regions
        .iter()
        .filter(|r| r.dim == 0)
        .fold(0.0_f64, |a, r| a.max(norm_inf(&r.offset)));
    let r = |v: f64| round(scalar, v);
    // As the solver holds it (the solver compares the norm with the rounded constant).
    let near_norm = r((NEAR_FACTOR * (scale + reach)).min(limit / 2.0));
    // The clamp leaves every entry within `limit (1 + u)^2`.
    let far_norm = limit * (1.0 + 4.0 * u);
    let nodes: Vec<(Vec<f64>, f64, f64)> = e
        .nodes
        .iter()
        .map(|node| {
            let g: Vec<f64> = node.normal.iter().map(|&v| r(v)).collect();
            let l1 = g.iter().map(|v| v.abs()).sum();
            (g, r(node.offset), l1)
        })
        .collect();
    let cells = Cells {
        n,
        scale,
        tol: e.tolerances,
        nodes: &nodes,
        walk: gamma(n),
    };
    let mut vertices = vec![(None, None); e.paths.len()];
    if !e.nodes.is_empty() {
        cells.descend(
            &e.nodes,
            Child::Node(0),
            [Some(cells.cube(near_norm)), Some(cells.cube(far_norm))],
            [near_norm, far_norm],
            &mut vertices,
        );
    }
    let g = gamma(n + 2);
    let all: Vec<usize> = (0..m).collect();
    for (leaf, (near, far)) in e.paths.iter_mut().zip(vertices) {
        let region = &e.regions[leaf.region];
        // The map as the solver holds it; the interior's input is returned as it is.
        let (map, offset): (Vec<Vec<f64>>, Vec<f64>) = if region.dim == n {
            let eye = (0..n)
                .map(|i| (0..n).map(|k| f64::from(u8::from(i == k))).collect())
                .collect();
            (eye, vec![0.0; n])
        } else {
            (
                region
                    .map
                    .iter()
                    .map(|row| row.iter().map(|&v| r(v)).collect())
                    .collect(),
                region.offset.iter().map(|&v| r(v)).collect(),
            )
        };
        let rows_of = |points: &[Vec<f64>]| -> Vec<usize> {
            let bound = |j: usize, z: &[f64]| -> f64 {
                let a = &normals[j];
                let mut value = -offsets[j];
                let mut size = 0.0;
                for (k, (row, o)) in map.iter().zip(&offset).enumerate() {
                    let w = dot(row, z) + o;
                    let h = row.iter().zip(z).map(|(p, q)| (p * q).abs()).sum::<f64>() + o.abs();
                    value += a[k] * w;
                    size += a[k].abs() * h;
                }
                value + g * (offsets[j].abs() + 2.01 * size) + LIST_SLACK * (scale + norm_inf(z))
            };
            (0..m)
                .filter(|&j| points.iter().any(|z| bound(j, z) > 0.0))
                .collect()
        };
        let far_rows = far.as_ref().map_or_else(|| all.clone(), |v| rows_of(v));
        let near_rows = near
            .as_ref()
            .map_or_else(|| far_rows.clone(), |v| rows_of(v));
        let reaches_beyond = far
            .as_ref()
            .is_none_or(|v| v.iter().any(|z| norm_inf(z) > near_norm));
        let mut checks = near_rows.clone();
        if reaches_beyond {
            checks.extend(far_rows.iter().filter(|j| !near_rows.contains(j)));
        }
        leaf.near = near_rows.len();
        leaf.checks = checks;
    }
    e.near_norm = near_norm;
}

/// The cells of the tree's leaves, widened for the walk's rounding (see [`check_lists`]).
struct Cells<'a> {
    n: usize,
    scale: f64,
    tol: Tolerances,
    /// The nodes' normals and offsets as the solver holds them, and the normals' 1-norms.
    nodes: &'a [(Vec<f64>, f64, f64)],
    /// `g_n`: a computed test errs by at most this times `|normal|_1 |z|_inf`.
    walk: f64,
}

impl Cells<'_> {
    /// The clipping of [`Tree`] with the tree's side tolerance.
    fn tree(&self) -> Tree<'static> {
        Tree::new(self.n, self.scale, self.tol, &[], &[], Vec::new())
    }

    /// The box `|z|_inf <= radius` as a piece.
    fn cube(&self, radius: f64) -> Piece {
        let n = self.n;
        let tree = self.tree();
        let vertices: Vec<Vec<f64>> = (0..1_usize << n)
            .map(|bits| {
                (0..n)
                    .map(|k| if bits >> k & 1 == 1 { radius } else { -radius })
                    .collect()
            })
            .collect();
        let tols = vertices.iter().map(|v| tree.tol(v)).collect();
        Piece {
            region: 0,
            cons: box_constraints(n, radius),
            vertices,
            tols,
        }
    }

    /// Walks the subtree `child` with the pieces of its cell for the radii `radii`, and
    /// stores each leaf's vertices (`None` for a piece thinner than the tolerance).
    #[allow(clippy::type_complexity)]
    fn descend(
        &self,
        tree_nodes: &[Node],
        child: Child,
        pieces: [Option<Piece>; 2],
        radii: [f64; 2],
        out: &mut [(Option<Vec<Vec<f64>>>, Option<Vec<Vec<f64>>>)],
    ) {
        let tree = self.tree();
        match child {
            Child::Leaf(l) => {
                if let Some(slot) = out.get_mut(l) {
                    let [near, far] = pieces;
                    *slot = (near.map(|p| p.vertices), far.map(|p| p.vertices));
                }
            }
            Child::Node(i) => {
                let (Some(node), Some((g, c, l1))) = (tree_nodes.get(i), self.nodes.get(i)) else {
                    return;
                };
                for (side, &next) in node.children.iter().enumerate() {
                    let mut parts = [None, None];
                    for (part, (piece, radius)) in parts.iter_mut().zip(pieces.iter().zip(radii)) {
                        let widen = self.walk * l1 * radius;
                        let (h, d): (Vec<f64>, f64) = if side == 0 {
                            (g.clone(), c + widen)
                        } else {
                            (g.iter().map(|v| -v).collect(), widen - c)
                        };
                        *part = piece.as_ref().and_then(|p| match Tree::sides(p, &h, d) {
                            (_, false) => Some(Piece {
                                region: p.region,
                                cons: p.cons.clone(),
                                vertices: p.vertices.clone(),
                                tols: p.tols.clone(),
                            }),
                            (false, true) => None,
                            (true, true) => tree.clip(p, &h, d),
                        });
                    }
                    self.descend(tree_nodes, next, parts, radii, out);
                }
            }
        }
    }
}

fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |a, x| a.max(x.abs()))
}

/// What the region computation needs of a face.
struct FaceData {
    /// All rows tight on the face.
    rows: Vec<usize>,
    /// An independent subset spanning their span.
    basis: Vec<usize>,
    /// Orthonormal basis of the normal space.
    u: Vec<Vec<f64>>,
    /// A point of the face (the centroid of its vertices).
    point: Vec<f64>,
    /// Dimension of the face.
    dim: usize,
}

/// The boundary `g . z <= c` of `F`'s region towards the region of its facet `G`, as `G`'s
/// region computes it: the facet of `G`'s normal cone orthogonal to `F`'s normal space
/// (`c' . z >= c' . p_G`, the same bits as `G`'s bound) when `(g, c)` differs from it by more
/// than [`SAME_PLANE`], else `(g, c)` unchanged.
///
/// Both describe one hyperplane; computed from different rows they differ by about
/// `eps / angle` where rows meet at tiny angles (near-copies of a row), which can exceed
/// [`SAME_PLANE`]: two planes then stand for one boundary, the sliver between them straddles
/// both out to the input limit, and no hyperplane separates the two regions. One plane from
/// one computation keeps their common boundary exact for the tree.
fn shared_plane(
    normals: &[Vec<f64>],
    f: &FaceData,
    g: &FaceData,
    old: Vec<f64>,
    c: f64,
    scale: f64,
) -> (Vec<f64>, f64) {
    let off_normal = |v: &[f64]| f.u.iter().map(|u| dot(u, v).abs()).fold(0.0, f64::max);
    let facing = cone_facets(normals, &g.rows, &g.u)
        .into_iter()
        .map(|h| (off_normal(&h), h))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let Some((residual, h)) = facing else {
        return (old, c);
    };
    let d = dot(&h, &g.point);
    // `h` points into `G`'s cone, away from `F`'s region.
    let same = dist_inf(&h, &old) <= SAME_PLANE && (d - c).abs() <= SAME_PLANE * (scale + c.abs());
    if same || residual > 1e-6 {
        (old, c)
    } else {
        (h, d)
    }
}

/// A vertex and the rows tight on it.
type Vertex = (Vec<f64>, Vec<usize>);

fn too_many(n: usize, found: usize, limit: usize) -> String {
    format!(
        "--method explicit: the polytope (n = {n}) has more than {limit} faces, each a region of the \
         piecewise-affine solution ({found} found before stopping); the limit is --max-regions {limit}: \
         raise it or use --method active-set"
    )
}

/// Vertices with their tight rows (slack at most [`VERTEX_TOL`] times `scale`), sorted by
/// rows; the vertices come from [`geometry::vertices_with_rows`] (output-sensitive, by polar
/// duality), the origin of the solver coordinates being interior.
fn enumerate_vertices(
    normals: &[Vec<f64>],
    offsets: &[f64],
    scale: f64,
) -> Result<Vec<Vertex>, String> {
    let n = normals[0].len();
    let m = normals.len();
    let Some(vertices) = geometry::vertices_with_rows(normals, offsets, &vec![0.0; n]) else {
        return Err(format!(
            "the explicit method could not enumerate the vertices of the {m} rows (the polytope \
             is unbounded or flat, or its vertices take more than {:e} point-plane tests); use \
             --method active-set",
            geometry::HULL_WORK_LIMIT
        ));
    };
    let tol = VERTEX_TOL * scale;
    let mut found: Vec<Vertex> = vertices
        .into_iter()
        .map(|(x, _)| {
            let tight: Vec<usize> = (0..m)
                .filter(|&i| offsets[i] - dot(&normals[i], &x) <= tol)
                .collect();
            (x, tight)
        })
        .collect();
    found.sort_by(|a, b| a.1.cmp(&b.1));
    Ok(found)
}

/// Greedy independent subset of `rows` (in order) and an orthonormal basis of its span.
fn independent(normals: &[Vec<f64>], rows: &[usize]) -> (Vec<usize>, Vec<Vec<f64>>) {
    let mut basis = Vec::new();
    let mut u: Vec<Vec<f64>> = Vec::new();
    for &i in rows {
        if let Some(d) = orthogonal_part(&normals[i], &u) {
            basis.push(i);
            u.push(d);
        }
    }
    (basis, u)
}

/// The unit part of `v` orthogonal to the orthonormal `u`, if longer than [`RANK_TOL`].
fn orthogonal_part(v: &[f64], u: &[Vec<f64>]) -> Option<Vec<f64>> {
    let mut d = v.to_vec();
    for _ in 0..2 {
        for w in u {
            let c = dot(&d, w);
            axpy(&mut d, -c, w);
        }
    }
    let len = dot(&d, &d).sqrt();
    (len > RANK_TOL * dot(v, v).sqrt()).then(|| d.iter().map(|x| x / len).collect())
}

/// Unit normals `c` (in the span of `u`) of the facets of the cone of `normals[rows]`,
/// pointing into the cone.
fn cone_facets(normals: &[Vec<f64>], rows: &[usize], u: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let d = u.len();
    if d == 0 {
        return Vec::new();
    }
    let mut out: Vec<Vec<f64>> = Vec::new();
    let mut idx: Vec<usize> = (0..d - 1).collect();
    loop {
        // Orthonormal basis of the span of the chosen d-1 generators.
        let mut w: Vec<Vec<f64>> = Vec::new();
        for &k in &idx {
            if let Some(p) = orthogonal_part(&normals[rows[k]], &w) {
                w.push(p);
            }
        }
        if w.len() + 1 == d {
            // The direction of span(u) orthogonal to w: the longest remainder of u's vectors.
            let best = u
                .iter()
                .filter_map(|b| {
                    let mut r = b.clone();
                    for _ in 0..2 {
                        for x in &w {
                            let c = dot(&r, x);
                            axpy(&mut r, -c, x);
                        }
                    }
                    let len = dot(&r, &r).sqrt();
                    (len > 1e-6).then_some((len, r))
                })
                .max_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((len, r)) = best {
                let c: Vec<f64> = r.iter().map(|x| x / len).collect();
                let s: Vec<f64> = rows.iter().map(|&i| dot(&c, &normals[i])).collect();
                let sign = if s.iter().all(|v| *v >= -RANK_TOL) {
                    Some(1.0)
                } else if s.iter().all(|v| *v <= RANK_TOL) {
                    Some(-1.0)
                } else {
                    None
                };
                if let Some(sign) = sign {
                    let c: Vec<f64> = c.iter().map(|x| x * sign).collect();
                    if !out.iter().any(|o| dist_inf(o, &c) < 1e-9) {
                        out.push(c);
                    }
                }
            }
        }
        if d == 1 || !next_combination(&mut idx, rows.len()) {
            break;
        }
    }
    out
}

/// The distinct hyperplanes, with a canonical sign (first non-zero entry positive).
///
/// The boundary between two neighbouring regions is computed from both sides (a facet of one
/// face, a facet of the other's normal cone), with different rounding: where rows meet at tiny
/// angles the two copies differ by far more than `eps`. Planes whose normals and offsets
/// agree to [`SAME_PLANE`] are therefore one plane.
#[derive(Default)]
struct Planes {
    list: Vec<(Vec<f64>, f64)>,
}

/// Two planes are the same when their unit normals and their offsets (relative to
/// `SCALE + |offset|`) agree to this.
const SAME_PLANE: f64 = 1e-9;

impl Planes {
    /// Index of the plane `g . z = c` (unit `g`), and whether it was stored with `-g, -c`.
    fn add(&mut self, g: &[f64], c: f64, scale: f64) -> (usize, bool) {
        let flip = g.iter().find(|v| v.abs() > 1e-6).is_some_and(|v| *v < 0.0);
        let s = if flip { -1.0 } else { 1.0 };
        let g: Vec<f64> = g.iter().map(|v| v * s).collect();
        let c = c * s;
        let close = |(h, d): &(Vec<f64>, f64)| {
            dist_inf(h, &g) <= SAME_PLANE && (d - c).abs() <= SAME_PLANE * (scale + c.abs())
        };
        if let Some(i) = self.list.iter().position(close) {
            return (i, flip);
        }
        self.list.push((g, c));
        (self.list.len() - 1, flip)
    }
}

/// A half-space `g . z <= c`.
type Constraint = (Vec<f64>, f64);

/// A region clipped to a cell: its constraints and vertices.
struct Piece {
    region: usize,
    cons: Vec<Constraint>,
    vertices: Vec<Vec<f64>>,
    /// The side tolerance at each vertex.
    tols: Vec<f64>,
}

struct Tree<'a> {
    n: usize,
    scale: f64,
    tol: Tolerances,
    planes: &'a [(Vec<f64>, f64)],
    regions: &'a [Region],
    nodes: Vec<Node>,
    depth: usize,
    leaves: usize,
    paths: Vec<Leaf>,
    inexact: usize,
    /// Of each leaf that could not be merged: its regions' rows, and the least error of one map.
    unmerged: Vec<(Vec<Vec<usize>>, f64)>,
    merged: usize,
    merge_error: f64,
    bx: Vec<Constraint>,
    /// The tests from the root to the node being grown.
    stack: Vec<(usize, bool)>,
}

fn box_constraints(n: usize, limit: f64) -> Vec<Constraint> {
    let mut out = Vec::with_capacity(2 * n);
    for k in 0..n {
        for s in [1.0, -1.0] {
            let mut g = vec![0.0; n];
            g[k] = s;
            out.push((g, limit));
        }
    }
    out
}

impl<'a> Tree<'a> {
    /// A tree with no nodes yet over `regions`, whose bounds index `planes`, inside `bx`.
    fn new(
        n: usize,
        scale: f64,
        tol: Tolerances,
        planes: &'a [(Vec<f64>, f64)],
        regions: &'a [Region],
        bx: Vec<Constraint>,
    ) -> Self {
        Tree {
            n,
            scale,
            tol,
            planes,
            regions,
            nodes: Vec::new(),
            depth: 0,
            leaves: 0,
            paths: Vec::new(),
            inexact: 0,
            unmerged: Vec::new(),
            merged: 0,
            merge_error: 0.0,
            bx,
            stack: Vec::new(),
        }
    }

    fn region_constraints(&self, r: usize) -> Vec<Constraint> {
        let mut cons: Vec<Constraint> = self.regions[r]
            .bounds
            .iter()
            .map(|&(p, ge)| {
                let (g, c) = &self.planes[p];
                if ge {
                    (g.iter().map(|v| -v).collect(), -c)
                } else {
                    (g.clone(), *c)
                }
            })
            .collect();
        cons.extend(self.bx.iter().cloned());
        cons
    }

    fn tol(&self, v: &[f64]) -> f64 {
        self.tol.side * (self.scale + v.iter().fold(0.0_f64, |a, x| a.max(x.abs())))
    }

    /// The piece with these constraints, or `None` when it is empty or thinner than the
    /// tolerance. Constraints tight at no vertex are dropped.
    fn piece(&self, region: usize, cons: Vec<Constraint>) -> Option<Piece> {
        let n = self.n;
        let k = cons.len();
        if k < n {
            return None;
        }
        let mut vertices: Vec<Vec<f64>> = Vec::new();
        let mut tight = vec![false; k];
        let mut idx: Vec<usize> = (0..n).collect();
        loop {
            let rows = idx.iter().map(|&i| (cons[i].0.as_slice(), cons[i].1));
            if let Some(x) = dense::solve(rows, PIVOT_TOL) {
                let t = self.tol(&x);
                if cons.iter().all(|(g, c)| dot(g, &x) - c <= t) {
                    for (j, (g, c)) in cons.iter().enumerate() {
                        if c - dot(g, &x) <= t {
                            tight[j] = true;
                        }
                    }
                    if !vertices.iter().any(|v| dist_inf(v, &x) <= t) {
                        vertices.push(x);
                    }
                }
            }
            if !next_combination(&mut idx, k) {
                break;
            }
        }
        if vertices.len() <= n || self.flat(&vertices) {
            return None;
        }
        let cons = cons
            .into_iter()
            .zip(tight)
            .filter_map(|(c, t)| t.then_some(c))
            .collect();
        let tols = vertices.iter().map(|v| self.tol(v)).collect();
        Some(Piece {
            region,
            cons,
            vertices,
            tols,
        })
    }

    /// The part of `p` with `g . z <= c`: the parent's vertices on that side and the new
    /// ones on the plane (the plane with `n - 1` of the parent's constraints); `None` when it
    /// is empty or thinner than the tolerance.
    fn clip(&self, p: &Piece, g: &[f64], c: f64) -> Option<Piece> {
        let n = self.n;
        let mut vertices: Vec<Vec<f64>> = p
            .vertices
            .iter()
            .filter(|v| dot(g, v) - c <= self.tol(v))
            .cloned()
            .collect();
        let k = p.cons.len();
        if n >= 2 && k >= n - 1 {
            let mut idx: Vec<usize> = (0..n - 1).collect();
            loop {
                let rows = idx
                    .iter()
                    .map(|&i| (p.cons[i].0.as_slice(), p.cons[i].1))
                    .chain([(g, c)]);
                if let Some(x) = dense::solve(rows, PIVOT_TOL) {
                    let t = self.tol(&x);
                    if p.cons.iter().all(|(h, d)| dot(h, &x) - d <= t)
                        && !vertices.iter().any(|v| dist_inf(v, &x) <= t)
                    {
                        vertices.push(x);
                    }
                }
                if !next_combination(&mut idx, k) {
                    break;
                }
            }
        } else if n == 1 {
            let x = vec![c / g[0]];
            let t = self.tol(&x);
            if p.cons.iter().all(|(h, d)| dot(h, &x) - d <= t) {
                vertices.push(x);
            }
        }
        if vertices.len() <= n || self.flat(&vertices) {
            return None;
        }
        let mut cons: Vec<Constraint> = p
            .cons
            .iter()
            .filter(|(h, d)| vertices.iter().any(|v| d - dot(h, v) <= self.tol(v)))
            .cloned()
            .collect();
        cons.push((g.to_vec(), c));
        let tols = vertices.iter().map(|v| self.tol(v)).collect();
        Some(Piece {
            region: p.region,
            cons,
            vertices,
            tols,
        })
    }

    /// Whether the points span less than `n` dimensions (to the tolerance), measured from
    /// the point nearest the origin outwards.
    fn flat(&self, v: &[Vec<f64>]) -> bool {
        let norm = |p: &Vec<f64>| p.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        let mut order: Vec<&Vec<f64>> = v.iter().collect();
        order.sort_by(|a, b| norm(a).total_cmp(&norm(b)));
        let o = order[0];
        let mut u: Vec<Vec<f64>> = Vec::new();
        for p in &order[1..] {
            let mut d: Vec<f64> = p.iter().zip(o).map(|(a, b)| a - b).collect();
            for _ in 0..2 {
                for w in &u {
                    let c = dot(&d, w);
                    axpy(&mut d, -c, w);
                }
            }
            let len = dot(&d, &d).sqrt();
            if len > self.tol(p) {
                u.push(d.iter().map(|x| x / len).collect());
                if u.len() == self.n {
                    return false;
                }
            }
        }
        true
    }

    /// Which sides of `g . z = c` a piece reaches: (left, right).
    fn sides(p: &Piece, g: &[f64], c: f64) -> (bool, bool) {
        let (mut left, mut right) = (false, false);
        for (v, &t) in p.vertices.iter().zip(&p.tols) {
            let s = dot(g, v) - c;
            left |= s < -t;
            right |= s > t;
            if left && right {
                break;
            }
        }
        (left, right)
    }

    /// A leaf for `region` at `depth`, whose cell holds `pieces` (the region's own piece, or
    /// those that could not be separated).
    fn leaf(&mut self, region: usize, depth: usize, pieces: &[Piece]) -> Child {
        self.leaves += 1;
        self.depth = self.depth.max(depth);
        let norm = |v: &Vec<f64>| v.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        let reach = pieces
            .iter()
            .flat_map(|p| &p.vertices)
            .fold(0.0_f64, |a, v| a.max(norm(v)));
        let mut witness = vec![0.0; self.n];
        if let Some(p) = pieces
            .iter()
            .find(|p| p.region == region)
            .or(pieces.first())
        {
            for v in &p.vertices {
                axpy(&mut witness, 1.0, v);
            }
            #[allow(clippy::cast_precision_loss)]
            let k = p.vertices.len().max(1) as f64;
            for w in &mut witness {
                *w /= k;
            }
        }
        self.paths.push(Leaf {
            depth,
            region,
            reach,
            witness,
            path: self.stack.clone(),
            checks: Vec::new(),
            near: 0,
        });
        Child::Leaf(self.paths.len() - 1)
    }

    /// A leaf for `pieces` that no hyperplane separates: the region whose map is nearest the
    /// others' on their pieces answers for all of them.
    ///
    /// The error of region `r`'s map at a point `z` of region `j`'s piece is
    /// `|(M_r - M_j) z + o_r - o_j|`, a convex function of `z`, so its largest value on the
    /// (convex) piece is at one of the piece's vertices: the measured error is exact for the
    /// pieces as clipped (their vertices are computed to the side tolerance). The merge is
    /// kept when that error is at most `Tolerances::merge` `SCALE` on every piece; otherwise the
    /// leaf counts as inexact and [`build`] names its rows.
    fn merge(&mut self, depth: usize, pieces: &[Piece]) -> Child {
        let gap = |r: &Region, j: &Region, v: &[f64]| -> f64 {
            let d: Vec<f64> = (0..self.n)
                .map(|i| dot(&r.map[i], v) + r.offset[i] - dot(&j.map[i], v) - j.offset[i])
                .collect();
            dot(&d, &d).sqrt()
        };
        let mut candidates: Vec<usize> = pieces.iter().map(|p| p.region).collect();
        candidates.sort_unstable();
        candidates.dedup();
        // Each piece split where each `s z_k` is `|z|_inf`: on such a part the error less
        // `merge s z_k` is convex, so the relative error's largest value is at a vertex.
        let parts: Vec<Piece> = pieces
            .iter()
            .flat_map(|p| self.by_max_coordinate(p))
            .collect();
        let error_of = |r: usize| -> f64 {
            parts
                .iter()
                .flat_map(|p| p.vertices.iter().map(move |v| (p.region, v)))
                .map(|(j, v)| {
                    let norm = v.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
                    gap(&self.regions[r], &self.regions[j], v) / (self.scale + norm)
                })
                .fold(0.0, f64::max)
        };
        // Ties go to the region listed first (lower dimension last: faces are sorted by
        // their number of rows).
        let (error, r) = candidates
            .iter()
            .map(|&r| (error_of(r), r))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap_or((f64::INFINITY, 0));
        if error <= self.tol.merge {
            self.merged += 1;
            self.merge_error = self.merge_error.max(error);
        } else {
            self.inexact += 1;
            let rows = candidates
                .iter()
                .map(|&j| self.regions[j].rows.clone())
                .collect();
            self.unmerged.push((rows, error));
        }
        self.leaf(r, depth, pieces)
    }

    /// The parts of `p` on which one signed coordinate `s z_k` is `|z|_inf` (at most `2 n`).
    fn by_max_coordinate(&self, p: &Piece) -> Vec<Piece> {
        let n = self.n;
        let mut out = Vec::new();
        for k in 0..n {
            for s in [1.0, -1.0] {
                // s z_k >= |z_l|: -s z_k + z_l <= 0 and -s z_k - z_l <= 0.
                let mut part = Some(Piece {
                    region: p.region,
                    cons: p.cons.clone(),
                    vertices: p.vertices.clone(),
                    tols: p.tols.clone(),
                });
                for l in 0..n {
                    for t in [1.0, -1.0] {
                        if l == k && t > 0.0 {
                            continue;
                        }
                        let mut g = vec![0.0; n];
                        g[k] = -s;
                        g[l] += t;
                        let len = dot(&g, &g).sqrt();
                        let g: Vec<f64> = g.iter().map(|x| x / len).collect();
                        part = part.and_then(|q| match Self::sides(&q, &g, 0.0) {
                            (_, false) => Some(q),
                            (false, true) => None,
                            (true, true) => self.clip(&q, &g, 0.0),
                        });
                    }
                }
                out.extend(part);
            }
        }
        out
    }

    fn grow(&mut self, pieces: Vec<Piece>, depth: usize) -> Child {
        if pieces.len() == 1 {
            return self.leaf(pieces[0].region, depth, &pieces);
        }
        if pieces.is_empty() {
            // Unreachable: a split never leaves a side without pieces.
            self.inexact += 1;
            return self.leaf(0, depth, &pieces);
        }
        // Candidate hyperplanes: every bound of every candidate region.
        let mut cand: BTreeSet<usize> = BTreeSet::new();
        for p in &pieces {
            for &(i, _) in &self.regions[p.region].bounds {
                cand.insert(i);
            }
        }
        let total = pieces.len();
        let mut best: Option<(usize, usize, usize)> = None;
        for &h in &cand {
            let (g, c) = &self.planes[h];
            let (mut l, mut r) = (0, 0);
            for p in &pieces {
                let (a, b) = Self::sides(p, g, *c);
                l += usize::from(a);
                r += usize::from(b);
            }
            if l == 0 || r == 0 || l.max(r) >= total {
                continue;
            }
            let key = (l.max(r), l + r, h);
            if best.is_none_or(|b| key < b) {
                best = Some(key);
            }
        }
        let Some((_, _, h)) = best else {
            return self.merge(depth, &pieces);
        };
        if depth >= MAX_DEPTH {
            return self.merge(depth, &pieces);
        }
        let (g, c) = self.planes[h].clone();
        let mut left = Vec::new();
        let mut right = Vec::new();
        for p in pieces {
            match Self::sides(&p, &g, c) {
                (true, false) => left.push(p),
                (false, true) => right.push(p),
                (true, true) => {
                    let minus: Vec<f64> = g.iter().map(|v| -v).collect();
                    if let Some(q) = self.clip(&p, &g, c) {
                        left.push(q);
                    }
                    if let Some(q) = self.clip(&p, &minus, -c) {
                        right.push(q);
                    }
                }
                (false, false) => {}
            }
        }
        let id = self.nodes.len();
        self.nodes.push(Node {
            normal: g,
            offset: c,
            children: [Child::Leaf(0), Child::Leaf(0)],
        });
        let fallback = |v: &Vec<Piece>| v.first().map(|p| p.region);
        let lf = fallback(&left);
        let rf = fallback(&right);
        self.stack.push((id, false));
        let a = if left.is_empty() {
            self.inexact += 1;
            self.leaf(rf.unwrap_or(0), depth + 1, &right)
        } else {
            self.grow(left, depth + 1)
        };
        self.stack.pop();
        self.stack.push((id, true));
        let b = if right.is_empty() {
            self.inexact += 1;
            self.leaf(lf.unwrap_or(0), depth + 1, &[])
        } else {
            self.grow(right, depth + 1)
        };
        self.stack.pop();
        self.nodes[id].children = [a, b];
        Child::Node(id)
    }
}

fn next_combination(idx: &mut [usize], m: usize) -> bool {
    let k = idx.len();
    let mut i = k;
    while i > 0 {
        i -= 1;
        if idx[i] < m - k + i {
            idx[i] += 1;
            for j in i + 1..k {
                idx[j] = idx[j - 1] + 1;
            }
            return true;
        }
    }
    false
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

fn dist_inf(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The projection by the explicit solution: locate, then map.
    fn project(e: &Explicit, z: &[f64]) -> Vec<f64> {
        let mut child = Child::Node(0);
        let mut tests = 0;
        while let Child::Node(i) = child {
            let node = &e.nodes[i];
            tests += 1;
            child = node.children[usize::from(dot(&node.normal, z) > node.offset)];
        }
        assert!(tests <= e.depth);
        let Child::Leaf(l) = child else {
            unreachable!()
        };
        let r = &e.regions[e.paths[l].region];
        (0..e.n).map(|i| dot(&r.map[i], z) + r.offset[i]).collect()
    }

    fn cube(n: usize) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut a = Vec::new();
        for k in 0..n {
            for s in [1.0, -1.0] {
                let mut g = vec![0.0; n];
                g[k] = s;
                a.push(g);
            }
        }
        (a, vec![1.0; 2 * n])
    }

    #[test]
    fn cube_has_one_region_per_face_and_clamps() {
        let (a, b) = cube(3);
        let e = build(&a, &b, 1e6, 2000, Tolerances::LOOSE).unwrap();
        // 27 faces: 1 interior, 6 facets, 12 edges, 8 vertices.
        assert_eq!(e.regions_by_dim(), vec![8, 12, 6, 1]);
        assert_eq!(e.inexact_leaves, 0);
        for z in [
            [0.5, -0.2, 0.1],
            [3.0, 0.5, -0.5],
            [3.0, -4.0, 0.5],
            [3.0, -4.0, 7.0],
            [1.0, 1.0, 1.0],
            [-1e5, 2.0, 0.999],
        ] {
            let x = project(&e, &z);
            let want: Vec<f64> = z.iter().map(|v| v.clamp(-1.0, 1.0)).collect();
            assert!(dist_inf(&x, &want) < 1e-12, "{z:?}: {x:?} vs {want:?}");
        }
    }

    #[test]
    fn degenerate_apex_uses_all_its_rows() {
        // Square pyramid: 4 facets meet at the apex (0, 0, 1); base z >= -1.
        let s = 1.0 / 2f64.sqrt();
        let a = vec![
            vec![s, 0.0, s],
            vec![-s, 0.0, s],
            vec![0.0, s, s],
            vec![0.0, -s, s],
            vec![0.0, 0.0, -1.0],
        ];
        let b = vec![s, s, s, s, 1.0];
        let e = build(&a, &b, 1e6, 2000, Tolerances::LOOSE).unwrap();
        assert_eq!(e.vertices, (5, 1));
        // Straight above the apex and inside its normal cone: the apex.
        for z in [[0.0, 0.0, 5.0], [0.3, -0.2, 3.0]] {
            let x = project(&e, &z);
            assert!(dist_inf(&x, &[0.0, 0.0, 1.0]) < 1e-12, "{z:?}: {x:?}");
        }
    }

    #[test]
    fn too_many_regions_is_a_clear_error() {
        let (a, b) = cube(3);
        let err = build(&a, &b, 1e6, 10, Tolerances::LOOSE).unwrap_err();
        assert!(err.contains("more than 10 faces"), "{err}");
    }
}

#[cfg(test)]
#[allow(clippy::unreadable_literal, clippy::cast_precision_loss)] // a seeded LCG's constants
mod hull28 {
    use super::tests_support::*;
    use super::*;

    #[test]
    fn hull28_matches_enumeration() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../polytopes/hull28.json");
        let file = crate::read(&path).unwrap();
        let poly = crate::validate(&file, &path).unwrap();
        let data = crate::math::solver_data::solver_data(&poly, crate::Scalar::F64, None).unwrap();
        let (a, b) = solver_rows(&poly, &data);
        let t0 = std::time::Instant::now();
        let e = build(&a, &b, data.input_limit, 2000, Tolerances::LOOSE).unwrap();
        eprintln!("{} in {:?}", e.summary(), t0.elapsed());
        assert_eq!(e.inexact_leaves, 0);
        let mut rng = 12345u64;
        let mut next = move || {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((rng >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for i in 0..400 {
            let r = data.scale * [0.5, 1.0, 2.0, 10.0, 1e4][i % 5];
            let z = vec![r * next(), r * next(), r * next()];
            let x = project_tree(&e, &z);
            let want = brute(&a, &b, &z);
            let err = dist_inf(&x, &want);
            assert!(err <= 1e-10 * (data.scale + r), "{z:?}: {x:?} vs {want:?}");
        }
    }
}

#[cfg(test)]
mod tests_support {
    use super::*;

    pub fn project_tree(e: &Explicit, z: &[f64]) -> Vec<f64> {
        let mut child = Child::Node(0);
        while let Child::Node(i) = child {
            let node = &e.nodes[i];
            child = node.children[usize::from(dot(&node.normal, z) > node.offset)];
        }
        let Child::Leaf(l) = child else {
            unreachable!()
        };
        let r = &e.regions[e.paths[l].region];
        (0..e.n).map(|i| dot(&r.map[i], z) + r.offset[i]).collect()
    }

    /// Projection by trying every set of at most `n` rows (KKT check to `1e-9 (1 + |z|)`).
    pub fn brute(a: &[Vec<f64>], b: &[f64], z: &[f64]) -> Vec<f64> {
        brute_to(a, b, z, 1e-9)
    }

    /// [`brute`] with the KKT check to `tol (1 + |z|_inf)`.
    pub fn brute_to(a: &[Vec<f64>], b: &[f64], z: &[f64], tol: f64) -> Vec<f64> {
        let n = z.len();
        let m = a.len();
        let tol = tol * (1.0 + z.iter().fold(0.0_f64, |s, v| s.max(v.abs())));
        if a.iter().zip(b).all(|(r, c)| dot(r, z) <= *c) {
            return z.to_vec();
        }
        for k in 1..=n {
            let mut idx: Vec<usize> = (0..k).collect();
            loop {
                let rows: Vec<usize> = idx.clone();
                let (basis, _) = independent(a, &rows);
                if basis.len() == k {
                    // Solve G lambda = A_S z - b_S.
                    let g: Vec<Vec<f64>> = rows
                        .iter()
                        .map(|&i| rows.iter().map(|&j| dot(&a[i], &a[j])).collect())
                        .collect();
                    let sys = g
                        .iter()
                        .zip(&rows)
                        .map(|(gr, &i)| (gr.as_slice(), dot(&a[i], z) - b[i]));
                    if let Some(l) = dense::solve(sys, PIVOT_TOL) {
                        if l.iter().all(|v| *v >= -tol) {
                            let mut x = z.to_vec();
                            for (li, &i) in l.iter().zip(&rows) {
                                axpy(&mut x, -li, &a[i]);
                            }
                            if a.iter().zip(b).all(|(r, c)| dot(r, &x) - c <= tol) {
                                return x;
                            }
                        }
                    }
                }
                if !next_combination(&mut idx, m) {
                    break;
                }
            }
        }
        vec![f64::NAN; n]
    }
}

#[cfg(test)]
#[allow(clippy::unreadable_literal)] // the reproducer's coordinates, every digit
mod ridge {
    use super::tests_support::*;
    use super::*;

    #[test]
    fn ridge_at_1e_6_projects_onto_the_vertex() {
        let t: f64 = 1e-6;
        let a = vec![
            vec![0.0, 1.0],
            vec![t.sin(), t.cos()],
            vec![1.0, 0.0],
            vec![-1.0, 0.0],
            vec![0.0, -1.0],
        ];
        let b = vec![1.0, t.cos(), 1.0, 1.0, 1.0];
        let e = build(&a, &b, 1e15, 2000, Tolerances::LOOSE).unwrap();
        assert_eq!(e.inexact_leaves, 0);
        let z = [5.098253275108957e-7, 1.99999999999987];
        let x = project_tree(&e, &z);
        assert!(dist_inf(&x, &[0.0, 1.0]) < 1e-12, "{x:?}");
    }
}

#[cfg(test)]
#[allow(clippy::unreadable_literal, clippy::cast_precision_loss)] // a seeded LCG's constants
mod near_copies {
    use std::path::Path;

    use super::tests_support::*;
    use super::*;
    use crate::math::run::{engine, Runner, Status};
    use crate::math::solver_data::location_tol;
    use crate::options::{Method, Scalar};

    /// A square pyramid (apex `(0, 0, 1)`, base `z >= -1`) whose four side facets each have
    /// a copy rotated by `angle` about the horizontal axis through the apex along the facet's
    /// outward direction: the copy holds one half of the facet, the original the other, and
    /// the two meet along the facet's centre line at `angle`.
    fn pyramid(angle: f64) -> crate::Polytope {
        let s = 0.5_f64.sqrt();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for (hx, hy) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
            let row = [s * hx, s * hy, s];
            // Rotation about the unit axis k = (hx, hy, 0), k . row = s (Rodrigues).
            let (sin, cos) = angle.sin_cos();
            let cross = [hy * row[2], -hx * row[2], hx * row[1] - hy * row[0]];
            let copy: Vec<f64> = (0..3)
                .map(|i| row[i] * cos + cross[i] * sin + [hx, hy, 0.0][i] * s * (1.0 - cos))
                .collect();
            b.push(row[2]);
            a.push(row.to_vec());
            // Through the apex.
            b.push(copy[2]);
            a.push(copy);
        }
        a.push(vec![0.0, 0.0, -1.0]);
        b.push(1.0);
        let text = format!(r#"{{"A": {a:?}, "b": {b:?}, "interior_point": [0, 0, 0]}}"#);
        let file = crate::parse_str(&text, Path::new("near_copies.json")).unwrap();
        crate::validate(&file, Path::new("near_copies.json")).unwrap()
    }

    /// The merge budget fits in the location term of `ACCURACY` (see `Tolerances::merge`).
    #[test]
    fn merge_tolerance_fits_in_the_stated_accuracy() {
        for tol in [Tolerances::TIGHT, Tolerances::LOOSE] {
            assert!(2.0 * tol.side + tol.merge <= 2.0 * tol.location);
            assert!(tol.merge <= location_tol(Scalar::F32));
        }
        assert!((Tolerances::LOOSE.location - location_tol(Scalar::F64)).abs() < 1e-24);
    }

    /// Builds the explicit solution of [`pyramid`]`(angle)` and checks it, as the generated
    /// f64 solver runs it, on random inputs and on every leaf's witness: feasible to
    /// `FEAS_TOL`, within `ACCURACY` of an exact enumeration and of the active-set method.
    /// Returns the number of merged leaves and the tolerances of the build.
    fn check(angle: f64) -> (usize, Tolerances) {
        let poly = pyramid(angle);
        // Nothing is redundant: every copy holds half of its facet.
        assert_eq!(poly.rows.len(), 9);
        // As the generator builds it: the tight tolerances, else the loose ones.
        let options = crate::Options::default().method(Method::Explicit);
        let data = crate::codegen::method_data(&poly, &options).unwrap();
        let e = crate::codegen::explicit_regions(&poly, &data, &options).unwrap();
        let data = data.for_tree(&e);
        let (a, b) = solver_rows(&poly, &data);
        assert_eq!(e.inexact_leaves, 0);
        // The interior, 9 facets, 16 edges (8 of the base, 4 where a copy meets its
        // original, 4 between neighbouring sides), 9 vertices (the apex, 8 on the base).
        assert_eq!(e.regions_by_dim(), vec![9, 16, 9, 1]);
        assert!(e.merge_error <= e.tolerances.merge);
        let accuracy = data.accuracy(Method::Explicit).unwrap();
        let active_accuracy = data.accuracy(Method::ActiveSet).unwrap();
        let runner = Runner::new(&data).unwrap();
        let engine = engine(&data).unwrap();
        let mut rng = 2718u64;
        let mut next = move || {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((rng >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut queries: Vec<Vec<f64>> = e.paths.iter().map(|l| l.witness.clone()).collect();
        for i in 0..4000 {
            let r = data.scale * [0.5, 1.0, 2.0, 10.0, 1e4][i % 5];
            let z = vec![r * next(), r * next(), r * next()];
            queries.push(if i % 4 == 0 {
                // Near the centre lines of the side facets, where the copies meet theirs.
                vec![1e-3 * z[0], z[1], 1.0 + z[2].abs()]
            } else {
                z
            });
        }
        let (mut worst, mut worst_active) = (0.0_f64, 0.0_f64);
        for z in &queries {
            // The generated f64 solver: inside first, else locate, map, make feasible.
            let (_, before) = engine.most_violated(z);
            let mut x = if before <= 0.0 {
                z.clone()
            } else {
                project_tree(&e, z)
            };
            if before > 0.0 {
                assert_eq!(
                    engine.make_feasible(&mut x, Status::Solved, None),
                    Status::Solved
                );
            }
            let (row, violation) = engine.most_violated(&x);
            assert!(
                violation <= data.feas_tol,
                "{z:?}: row {row} violated by {violation:e}"
            );
            let size = data.scale + z.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            // Rows that meet at tiny angles need a tight KKT check: within 1e-9 a point of
            // the wrong half of a facet passes (it misses a copy by `angle` times the
            // distance along the facet).
            let want = brute_to(&a, &b, z, 1e-15);
            let err = dist_2(&x, &want) / size;
            assert!(err <= accuracy, "{z:?}: {x:?} vs {want:?}, {err:e}");
            worst = worst.max(err);
            let active = runner.run(Method::ActiveSet, z).unwrap();
            let inside = if before <= 0.0 {
                Status::Inside
            } else {
                Status::Solved
            };
            assert_eq!(active.status, inside, "{z:?}");
            let err = dist_2(&x, &active.x) / size;
            assert!(
                err <= accuracy + active_accuracy,
                "{z:?}: {x:?} vs {:?}",
                active.x
            );
            worst_active = worst_active.max(err);
        }
        eprintln!(
            "angle {angle:e}: {}; {} queries, worst error {worst:e} (enumeration), \
             {worst_active:e} (active set); ACCURACY {accuracy:e} (active set's \
             {active_accuracy:e})",
            e.summary(),
            queries.len()
        );
        (e.merged_leaves, e.tolerances)
    }

    #[test]
    fn pyramid_with_near_copies_is_exact_to_its_accuracy() {
        // The case of the issue: no leaf needs a merge (the boundary planes are shared).
        // Rows at such angles are too ill-conditioned for the tight tolerances.
        assert_eq!(check(1e-7), (0, Tolerances::LOOSE));
        assert_eq!(check(1e-8), (0, Tolerances::LOOSE));
        // At 1e-6 some cells hold slivers no plane separates: merged, within the merge budget.
        let (merged, tol) = check(1e-6);
        assert!(merged > 0 && tol == Tolerances::LOOSE, "{merged} {tol:?}");
        // The rule: hull28's conditioning (about 700) fits, a row at 1e-6 rad (about 1e6)
        // does not.
        assert!(Tolerances::tight_fits(3, 700.0));
        assert!(!Tolerances::tight_fits(2, 1e6));
    }

    #[test]
    fn copies_too_close_to_merge_are_named() {
        // At 1e-9 the validation keeps some copies and the regions of the rest cannot be
        // separated nor answered by one map: the error names their rows.
        let poly = pyramid(1e-9);
        let data = crate::math::solver_data::solver_data(&poly, Scalar::F64, None).unwrap();
        let (a, b) = solver_rows(&poly, &data);
        let err = build(&a, &b, data.input_limit, 2000, Tolerances::LOOSE).unwrap_err();
        assert!(
            err.contains("nor merged within 1e-9 SCALE: the faces of rows ["),
            "{err}"
        );
    }

    fn dist_2(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            .sqrt()
    }
}

/// The check lists against the solver's own arithmetic: every row computed as violated at
/// the point returned for an input is in the list of the input's leaf.
#[cfg(test)]
#[allow(
    clippy::unreadable_literal,
    clippy::cast_precision_loss,
    clippy::cast_possible_truncation
)]
mod lists {
    use std::ops::{Add, Mul, Neg};
    use std::path::Path;

    use super::*;
    use crate::options::{Method, Options};

    /// The scalar types of the generated solvers.
    trait Real:
        Copy + PartialOrd + Add<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
    {
        fn of(v: f64) -> Self;
        fn abs(self) -> Self;
    }
    impl Real for f32 {
        fn of(v: f64) -> Self {
            v as f32
        }
        fn abs(self) -> Self {
            f32::abs(self)
        }
    }
    impl Real for f64 {
        fn of(v: f64) -> Self {
            v
        }
        fn abs(self) -> Self {
            f64::abs(self)
        }
    }

    /// The dot product as `common.rs` computes it: from `-0.0`, in order.
    fn dot_as<T: Real>(a: &[T], b: &[T]) -> T {
        let mut acc = T::of(-0.0);
        for (x, y) in a.iter().zip(b) {
            acc = acc + *x * *y;
        }
        acc
    }

    /// The rows computed as violated (`> 0`) at the point the solver's walk and map give for
    /// `z0`, in `T`, that the leaf's list for `z0`'s norm omits: `(leaf, row, violation)`.
    fn misses<T: Real + Into<f64>>(
        e: &Explicit,
        normals: &[Vec<f64>],
        offsets: &[f64],
        z0: &[f64],
    ) -> Vec<(usize, usize, f64)> {
        let z: Vec<T> = z0.iter().map(|&v| T::of(v)).collect();
        let norm: f64 = z.iter().fold(0.0, |a, v| a.max(v.abs().into()));
        let mut child = Child::Node(0);
        while let Child::Node(i) = child {
            let node = &e.nodes[i];
            let g: Vec<T> = node.normal.iter().map(|&v| T::of(v)).collect();
            child = node.children[usize::from(dot_as(&g, &z) > T::of(node.offset))];
        }
        let Child::Leaf(l) = child else {
            unreachable!()
        };
        let leaf = &e.paths[l];
        let region = &e.regions[leaf.region];
        let x: Vec<T> = if region.dim == e.n {
            z.clone()
        } else {
            region
                .map
                .iter()
                .zip(&region.offset)
                .map(|(row, o)| {
                    let row: Vec<T> = row.iter().map(|&v| T::of(v)).collect();
                    T::of(*o) + dot_as(&row, &z)
                })
                .collect()
        };
        let near_norm: f64 = T::of(e.near_norm).into();
        let list = if norm <= near_norm {
            &leaf.checks[..leaf.near]
        } else {
            &leaf.checks[..]
        };
        let mut out = Vec::new();
        for (j, (a, b)) in normals.iter().zip(offsets).enumerate() {
            let mut v = -T::of(*b);
            for (ak, xk) in a.iter().zip(&x) {
                v = v + T::of(*ak) * *xk;
            }
            if v > T::of(0.0) && !list.contains(&j) {
                out.push((l, j, v.into()));
            }
        }
        out
    }

    /// Inputs: each leaf's witness, scaled; random points of many radii; points of the
    /// tree's planes and of the facets, moved by tiny amounts; far points.
    fn inputs(e: &Explicit, normals: &[Vec<f64>], offsets: &[f64], limit: f64) -> Vec<Vec<f64>> {
        let n = e.n;
        let scale = offsets.iter().fold(0.0_f64, |a, v| a.max(*v));
        let mut rng = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((rng >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut out: Vec<Vec<f64>> = Vec::new();
        for leaf in &e.paths {
            for s in [1.0, 0.5, 1e-3, 1e-6] {
                out.push(leaf.witness.iter().map(|v| v * s).collect());
            }
        }
        let radii = [0.5, 1.0, 2.0, 4.0, 10.0, 100.0, 1e4, 1e6];
        for i in 0..20_000 {
            let r = (scale * radii[i % radii.len()]).min(limit);
            let z: Vec<f64> = (0..n).map(|_| r * next()).collect();
            match i % 4 {
                0 => out.push(z),
                1 => {
                    // Onto a node's plane, then a tiny step off it.
                    let node = &e.nodes[i % e.nodes.len()];
                    let t = dot(&node.normal, &z) - node.offset;
                    let step = 1e-7 * (scale + r) * next();
                    out.push(
                        z.iter()
                            .zip(&node.normal)
                            .map(|(v, g)| v - (t + step) * g)
                            .collect(),
                    );
                }
                _ => {
                    // Onto a facet's plane (beyond it or not), then a tiny step.
                    let j = i % normals.len();
                    let t = dot(&normals[j], &z) - offsets[j];
                    let step = 1e-6 * scale * next();
                    out.push(
                        z.iter()
                            .zip(&normals[j])
                            .map(|(v, a)| v - (t + step) * a)
                            .collect(),
                    );
                }
            }
        }
        out.retain(|z| norm_inf(z) <= limit);
        out
    }

    fn solver(file: &str, scalar: Scalar) -> (SolverData, Explicit) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../polytopes")
            .join(file);
        let text = crate::read(&path).unwrap();
        let poly = crate::validate(&text, &path).unwrap();
        let options = Options::default().method(Method::Explicit).scalar(scalar);
        let data = crate::codegen::method_data(&poly, &options).unwrap();
        let e = crate::codegen::explicit_regions(&poly, &data, &options).unwrap();
        (data.for_tree(&e), e)
    }

    fn all_misses(data: &SolverData, e: &Explicit, z: &[Vec<f64>]) -> Vec<(usize, usize, f64)> {
        z.iter()
            .flat_map(|z| match data.scalar {
                Scalar::F32 => misses::<f32>(e, &data.normals, &data.offsets, z),
                Scalar::F64 => misses::<f64>(e, &data.normals, &data.offsets, z),
            })
            .collect()
    }

    /// Every committed explicit solver's lists hold on the sampled inputs; and the check
    /// catches a list that omits a row computed as violated at one of them.
    #[test]
    fn every_violated_row_is_listed_and_an_omission_is_caught() {
        for (file, scalar) in [
            ("agile_wrist.json", Scalar::F32),
            ("hull28.json", Scalar::F64),
            ("hull28.json", Scalar::F32),
        ] {
            let (data, e) = solver(file, scalar);
            let z = inputs(&e, &data.normals, &data.offsets, data.input_limit);
            let found = all_misses(&data, &e, &z);
            assert!(
                found.is_empty(),
                "{file} {scalar:?}: {:?}",
                &found[..found.len().min(5)]
            );
            // A listed row computed as violated somewhere: drop it from its leaf's list.
            let mut listed = None;
            'search: for z in &z {
                let mut none = e.clone();
                for leaf in &mut none.paths {
                    leaf.checks.clear();
                    leaf.near = 0;
                }
                if let Some(&(l, j, _)) = all_misses(&data, &none, std::slice::from_ref(z)).first()
                {
                    listed = Some((l, j));
                    break 'search;
                }
            }
            let (l, j) = listed.expect("some input violates a row by rounding");
            let mut dropped = e.clone();
            let leaf = &mut dropped.paths[l];
            let at = leaf.checks.iter().position(|&k| k == j).unwrap();
            leaf.checks.remove(at);
            if at < leaf.near {
                leaf.near -= 1;
            }
            let caught = all_misses(&data, &dropped, &z);
            assert!(
                caught.iter().any(|&(cl, cj, _)| (cl, cj) == (l, j)),
                "{file} {scalar:?}: dropping row {j} from leaf {l} goes unnoticed"
            );
            let total: usize = e.paths.iter().map(|l| l.checks.len()).sum();
            eprintln!(
                "{file} {scalar:?}: {} inputs, no row missed; {} leaves, {total} listed rows of {} each",
                z.len(),
                e.paths.len(),
                data.m
            );
        }
    }
}
