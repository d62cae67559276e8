// The explicit method: the projection is piecewise affine, one affine map per face of the
// polytope. A point-location tree finds the region of the input by hyperplane tests, the
// region's map gives the projection, and the feasibility guarantee of `common.rs` absorbs the
// rounding of the map.
//
// Part of the algorithm source that qpgen embeds in generated modules; it uses `common.rs`.
// The generator builds the regions and the tree (`qpgen::codegen::explicit_regions`) and
// passes them as data in a `Tree`.

/// A node of the point-location tree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Node {
    /// Unit normal of the hyperplane (solver coordinates).
    pub normal: [Real; N_VARS],
    /// Its offset.
    pub offset: Real,
    /// Where to go when `normal . z <= offset` and otherwise: the node `child` when it is
    /// below the number of nodes, else the region `child - ` that number.
    pub child: [u32; 2],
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

/// The piecewise-affine solution: the point-location tree over the regions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tree<'a> {
    /// The nodes; node 0 is the root.
    pub nodes: &'a [Node],
    /// The regions, region 0 the interior.
    pub regions: &'a [Region],
    /// The depth of the tree: the most hyperplane tests of one call.
    pub depth: u32,
}

impl Tree<'_> {
    /// The region of `z` (solver coordinates) and the number of hyperplane tests made; `None`
    /// when the walk does not end in a region within `depth` tests (not for a tree the
    /// generator built).
    fn locate(&self, z: &[Real; N_VARS]) -> (Option<&Region>, u32) {
        let mut next: usize = 0;
        let mut tests: u32 = 0;
        while tests < self.depth {
            let Some(node) = self.nodes.get(next) else {
                break;
            };
            tests += 1;
            let [below, above] = node.child;
            let child = if dot(&node.normal, z) <= node.offset {
                below
            } else {
                above
            };
            next = child as usize;
        }
        (self.regions.get(next.wrapping_sub(self.nodes.len())), tests)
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

/// Explicit projection solver. It keeps no warm-start state (the worst case does not depend
/// on history), only the active rows of its last call for [`Solver::active_set`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Solver {
    /// Independent rows active at the last `Solved` result (the first `n_active` entries).
    active: [usize; N_VARS],
    /// How many entries of `active` are in use.
    n_active: usize,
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
        Solver {
            active: [0; N_VARS],
            n_active: 0,
        }
    }

    /// Forgets the last active rows.
    pub fn reset(&mut self) {
        self.n_active = 0;
    }

    /// Independent rows active at the last `Solved` result (empty otherwise).
    #[must_use]
    pub fn active_set(&self) -> &[usize] {
        self.active.get(..self.n_active).unwrap_or(&[])
    }

    /// Projects `y` onto `problem`, whose piecewise-affine solution is `tree`.
    fn solve(&mut self, problem: &Problem<'_>, tree: &Tree<'_>, y: &[Real; N_VARS]) -> Solution {
        self.reset();
        let Some((z0, _)) = problem.solver_coordinates(y) else {
            return Solution {
                x: problem.safe_point,
                status: Status::InvalidInput,
                iterations: 0,
            };
        };
        if problem.within(&z0, 0.0) {
            return Solution {
                x: *y,
                status: Status::Inside,
                iterations: 0,
            };
        }
        let (region, iterations) = tree.locate(&z0);
        let Some(region) = region else {
            return Solution {
                x: problem.safe_point,
                status: Status::NumericalError,
                iterations,
            };
        };
        let mut z = region.apply(&z0);
        // Rounding can leave the mapped point just outside: the same pull-back towards the
        // safe point as the iterative methods.
        let status = problem.make_feasible(&mut z, Status::Solved, None);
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
