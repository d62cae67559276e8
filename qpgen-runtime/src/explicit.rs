// The explicit method: the projection is piecewise affine, one affine map per face of the
// polytope. A point-location tree finds the leaf of the input by hyperplane tests, the leaf's
// region's map gives the projection, and the feasibility guarantee of `common.rs` absorbs the
// rounding of the map where the accuracy bound does not already (`Tree::unchecked_norm`),
// scanning only the rows the leaf's answers can violate (`Leaf::checks`).
//
// Part of the algorithm source that qpgen embeds in generated modules; it uses `common.rs` and
// the `Solver` of `active_rows.rs`.
// The generator builds the regions, the tree and the check lists
// (`qpgen::codegen::explicit_regions`) and passes them as data in a `Tree`.

/// A node of the point-location tree: a complete binary subtree of `C - 1` hyperplane tests
/// `normal . z <= offset` (`C` a power of two), made at once, and its `C` children.
///
/// The tests are in heap order: test 0 first, then after test `j` the test `2 j + 1` when
/// `normal . z <= offset` and `2 j + 2` otherwise; the outcome after the last level picks the
/// child (the `<=` sides first). `C = 2` is the plain binary tree, one test per node; wider
/// nodes make the walk's chain of dependent steps shorter, their tests being independent of
/// each other. A test below a leaf of the binary tree is padding (normal and offset zero: always
/// `<=`, both its children that leaf), and so are the lanes from `C - 1` on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Node<const T: usize, const C: usize> {
    /// The tests' unit normals (solver coordinates), by coordinate: `normals[k][j]` is entry
    /// `k` of test `j`'s normal.
    pub normals: [[Real; T]; N_VARS],
    /// The tests' offsets.
    pub offsets: [Real; T],
    /// The children, by outcome: the node `child` when it is below the number of nodes, else
    /// the leaf `child - ` that number.
    pub child: [u32; C],
}

/// A leaf of the point-location tree: a region, and the rows that the answers of inputs
/// walking to it can violate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Leaf {
    /// Its region.
    pub region: u32,
    /// Its check list `Tree::checks[start..end]`, `[start, near, end]`: up to `near` for
    /// inputs with `|z0|_inf <= Tree::near_norm`, up to `end` beyond. Every other row is
    /// computed as satisfied (violation at most 0) at the point returned for any input that
    /// walks to this leaf (the generator's argument: `qpgen::math::explicit::check_lists`).
    pub checks: [u32; 3],
}

/// The affine solution on one region: `z* = map z + offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Region {
    /// `I - U U'`, `U` an orthonormal basis of the face's normal space.
    pub map: [[Real; N_VARS]; N_VARS],
    /// The offset.
    pub offset: [Real; N_VARS],
    /// Independent rows tight on the face (the first `rank` entries).
    pub rows: [usize; N_VARS],
    /// How many entries of `rows` are used.
    pub rank: usize,
}

/// The piecewise-affine solution: the point-location tree over the regions, `C - 1` tests
/// per node (see [`Node`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tree<'a, const T: usize, const C: usize> {
    /// The nodes; node 0 is the root.
    pub nodes: &'a [Node<T, C>],
    /// The leaves.
    pub leaves: &'a [Leaf],
    /// The hyperplane tests on the path to each leaf, where a walk counts them otherwise
    /// (padding tests on its path: wider nodes); empty when every walk makes `C - 1` tests per
    /// node, the binary tree.
    pub tests: &'a [u8],
    /// The regions, region 0 the interior.
    pub regions: &'a [Region],
    /// The leaves' check lists, one after the other: row indices.
    pub checks: &'a [u16],
    /// Inputs with `|z0|_inf` at most this use their leaf's near check list.
    pub near_norm: Real,
    /// The most nodes on the path to a leaf (for the binary tree its depth, the most
    /// hyperplane tests of one call).
    pub depth: u32,
    /// Inputs with `|z0|_inf` at most this (solver coordinates) skip every row scan: the
    /// interior region's answer is the input (`Inside`), another region's is its map
    /// (`Solved`), both feasible without a check. Negative: every call checks.
    ///
    /// Why no check is needed (the generator computes the bound, `qpgen::codegen::explicit`):
    /// the point `z` returned for an input `z0` located in region `R` is the map of `R` at
    /// `z0` (the identity for the interior), and the contract's accuracy bound puts it within
    /// `ACCURACY (SCALE + |z0|_inf)` (2-norm) of the exact projection `z*`, which satisfies
    /// every row. Rows have unit normals, so row `i` has `normal_i . z - offset_i <=
    /// |z - z*|_2`; its violation as the solver computes it (`Problem::violations`) adds at
    /// most `(n + 1) eps (|z|_2 + offset_i)` of rounding, with `|z|_2` at most the largest
    /// distance from the safe point to a vertex plus that distance to `z*`. The generator
    /// takes the largest `|z0|_inf` for which the sum is at most `FEAS_TOL`: below it the scan
    /// of `make_feasible` could not fail, for a map or for the interior (an input located in
    /// the interior is within the accuracy bound of `P`; it is returned bit for bit). Beyond
    /// it the interior's input goes through `make_feasible` too, and is returned as `Inside`
    /// when that leaves it unchanged (every row within `FEAS_TOL`).
    pub unchecked_norm: Real,
}

impl<const T: usize, const C: usize> Tree<'_, T, C> {
    /// The levels of the binary tree that one node tests.
    const LEVELS: u32 = {
        assert!(C.is_power_of_two() && C >= 2 && C - 1 <= T && T <= 32);
        C.trailing_zeros()
    };

    /// The leaf of `z` (solver coordinates) and the number of hyperplane tests on its path;
    /// `None` when the walk does not end in a leaf within `depth` nodes (not for a tree the
    /// generator built), with the tests made.
    fn locate(&self, z: &[Real; N_VARS]) -> (Option<&Leaf>, u32) {
        let mut next: usize = 0;
        let mut nodes: u32 = 0;
        while nodes < self.depth {
            let Some(node) = self.nodes.get(next) else {
                break;
            };
            nodes += 1;
            // The node's tests, independent of each other: each is `dot(normal, z)`, the same
            // operations in the same order, bit for bit.
            let mut sums: [Real; T] = [-0.0; T];
            for (column, zk) in node.normals.iter().zip(z) {
                for (sum, a) in sums.iter_mut().zip(column) {
                    *sum += a * zk;
                }
            }
            // Down the node's levels: `path` the outcomes above (1 for `>`) picks the level's
            // test among its `width` (heap positions from `width - 1`).
            let mut path: u32 = 0;
            let mut below = true;
            for level in 0..Self::LEVELS {
                if level > 0 {
                    path = 2 * path + u32::from(!below);
                }
                let width: u32 = 1 << level;
                let mut above: u32 = 0;
                for j in 0..width {
                    let i = (width - 1 + j) as usize;
                    if let (Some(sum), Some(offset)) = (sums.get(i), node.offsets.get(i)) {
                        above |= (u32::from(*sum <= *offset) ^ 1) << j;
                    }
                }
                below = above.wrapping_shr(path) & 1 == 0;
            }
            // The last outcome picks one of the pair of children below `path`.
            let pair = (2 * path) as usize;
            let (Some(&left), Some(&right)) = (node.child.get(pair), node.child.get(pair + 1))
            else {
                break;
            };
            next = if below { left } else { right } as usize;
        }
        let index = next.wrapping_sub(self.nodes.len());
        let leaf = self.leaves.get(index);
        let tests = match (leaf, self.tests.get(index)) {
            (Some(_), Some(&tests)) => u32::from(tests),
            _ => nodes * Self::LEVELS,
        };
        (leaf, tests)
    }

    /// The check list of `leaf` for an input of max norm `norm`; `None` (check every row)
    /// when out of range, never for a tree the generator built.
    fn checks(&self, leaf: &Leaf, norm: Real) -> Option<&[u16]> {
        let [start, near, end] = leaf.checks;
        let end = if norm <= self.near_norm { near } else { end };
        self.checks.get(start as usize..end as usize)
    }
}

impl Region {
    /// The region's affine map at `z`.
    fn apply(&self, z: &[Real; N_VARS]) -> [Real; N_VARS] {
        let mut out = self.offset;
        for (o, row) in out.iter_mut().zip(&self.map) {
            *o += dot(row, z);
        }
        out
    }
}

impl Solver {
    /// Projects `y` onto `problem`, whose piecewise-affine solution is `tree`.
    fn solve<const T: usize, const C: usize>(
        &mut self,
        problem: &Problem<'_>,
        tree: &Tree<'_, T, C>,
        y: &[Real; N_VARS],
    ) -> Solution {
        self.reset();
        let Some((z0, norm)) = problem.solver_coordinates(y) else {
            return problem.invalid_input();
        };
        // A module that checks every input (`unchecked_norm` negative: the `f64` solvers, whose
        // `FEAS_TOL` is below the point location's accuracy) answers an input inside `P` with
        // one branch-free scan (on a superscalar host about as fast as the walk and the
        // interior leaf's short list for one repeated input, faster over distinct inputs:
        // measured both ways); elsewhere the tree decides whether the input is inside
        // (region 0) and no scan comes first.
        if tree.unchecked_norm < 0.0 && problem.within(&z0, 0.0) {
            return Solution::inside(y);
        }
        let (leaf, iterations) = tree.locate(&z0);
        let Some((leaf, region)) =
            leaf.and_then(|leaf| Some((leaf, tree.regions.get(leaf.region as usize)?)))
        else {
            return Solution {
                x: problem.safe_point,
                status: Status::NumericalError,
                iterations,
            };
        };
        let unchecked = norm <= tree.unchecked_norm;
        let interior = region.rank == 0;
        if interior && unchecked {
            // The interior: the input itself, bit for bit (with the tests made, as for every
            // located input).
            return Solution {
                iterations,
                ..Solution::inside(y)
            };
        }
        let mut z = if interior { z0 } else { region.apply(&z0) };
        let status = if unchecked {
            Status::Solved
        } else {
            // Rounding can leave the mapped point just outside: the same pull-back towards
            // the safe point as the iterative methods, on the rows of the leaf's check list
            // (every other row holds at `z`).
            match tree.checks(leaf, norm) {
                Some(checks) => {
                    let rows = checks.iter().filter_map(|&i| {
                        let i = usize::from(i);
                        Some((problem.normals.get(i)?, problem.offsets.get(i)?))
                    });
                    // On a superscalar core (wide nodes, `C > 2`: the host layout) the list is
                    // first checked without a branch per row: the rows tight at the answer have
                    // violations of either sign (rounding), which a predictor cannot guess
                    // (hull28's sweep 67 -> 60 ns). An in-order core (the binary tree) gains
                    // nothing and scans twice when a row fails (the Cortex-M4F's hard inputs:
                    // 617 -> 841 instructions at most), so it makes the one scan of
                    // `make_feasible_on`. When every listed row holds within `FEAS_TOL` at a
                    // finite point, `make_feasible_on` would return `z` unchanged with its
                    // status.
                    let mut holds = C > 2 && z.iter().all(|v| v.is_finite());
                    if holds {
                        for (normal, offset) in rows.clone() {
                            holds &= row_violation(normal, *offset, &z) <= problem.feas_tol;
                        }
                    }
                    if holds {
                        Status::Solved
                    } else {
                        problem.make_feasible_on(&mut z, Status::Solved, None, rows)
                    }
                }
                None => problem.make_feasible(&mut z, Status::Solved, None),
            }
        };
        // The interior's input, checked and not pulled back (a pull-back scales every entry
        // by less than 1, so a nonzero point changes): the input itself.
        if interior
            && status == Status::Solved
            && z.iter().zip(&z0).all(|(a, b)| a.to_bits() == b.to_bits())
        {
            return Solution {
                iterations,
                ..Solution::inside(y)
            };
        }
        if status == Status::Solved {
            self.active = region.rows;
            self.n_active = region.rank;
        }
        Solution {
            x: problem.original_coordinates(&z),
            status,
            iterations,
        }
    }
}
