//! Convex inner approximation of a labelled grid's feasible set (the paper's Algorithm 1) and
//! its independent verification. The facet reduction is in [`crate::facet_reduce`].
//!
//! # The algorithm
//!
//! `P` starts as the home point. Each round takes the remaining feasible points nearest to `P`
//! (Euclidean distance; distances within `1e-9` of a step are a tie, and tied points are tried
//! in grid order) and tries them one by one: a point whose hull with `P` meets no forbidden
//! cell is added, one whose hull would meet one is dropped for good. Points inside `P` are
//! absorbed without a test. It ends when no feasible point remains.
//!
//! # How it is fast and exact
//!
//! * Coordinates are taken in half-steps from `lower`, so grid points have even integer
//!   coordinates and cell faces odd ones. The home point is rounded to this half-step lattice
//!   for the construction (for the paper's home `135` on the grid `60 + 2k` it is exact); the
//!   home point as given must end strictly inside. Every predicate is then exact integer
//!   arithmetic in `f64` ([`crate::hull`]).
//! * `P` is an incremental hull ([`Hull`]) that keeps only its extreme points: after each
//!   insertion, horizon vertices that now lie inside a face or an edge are removed, so a flat
//!   face of many grid points stays two triangles. Inserting `v` walks the facets `v` sees from
//!   one it sees (the facet that gave `v` its distance, else found by a scan); a point that sees
//!   none is inside and absorbed.
//! * Only the new part of `co(P, v)` needs testing: the union of the simplices joining `v` to the
//!   facets it sees. Each is tested exactly ([`SimplexSat`]) against the forbidden cells that can
//!   meet it: the grid is the spatial index, and the cells are enumerated column by column
//!   within the simplex's face halfspaces. Cells that blocked recent points are tried first,
//!   and for far points the segments from `v` to the facet corners are sampled first.
//! * Distances only shrink as `P` grows: at the end of a round a point's distance is the
//!   smaller of its old one and its distance to the facets created in the round that are still
//!   on the boundary. Exact distances are kept for the points within a horizon `H` of `P`
//!   (initially two steps); points farther away are "far" and computed (with a doubled `H`) only
//!   when no near point remains. A heap with lazy deletion gives the nearest points.
//!
//! # Cells
//!
//! A forbidden cell is the box of edge `step` centred on a forbidden point, as an open set: `P`
//! may touch it (neighbouring cells share faces, and hull facets through grid points often pass
//! exactly through cell corners). Numerically every test uses the closed cell shrunk by
//! [`CELL_SHRINK`] of the half-step; the construction and [`verify`] use the same definition.

use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};
use std::fmt::{self, Write as _};
use std::ops::ControlFlow;

use crate::box_intersect::{polytope_meets_box, SimplexSat};
use crate::grid::{Coords, Grid, Label, CELL_SHRINK};
use crate::hull::{Hull, MAX_COORD};
use qpgen::math::geometry;

/// A simplex joining a new point to a facet it sees, with that facet's plane `(n, b)`.
type Cap<const N: usize> = (Vec<[f64; N]>, ([f64; N], f64));

/// Distances that differ by at most this (times the smallest step) are a tie.
pub const TIE_REL: f64 = 1e-9;
/// Initial horizon of exact distances, in steps.
pub const HORIZON_STEPS: f64 = 2.0;
/// The home point must have at least this slack (times the polytope's scale) on every facet.
pub const HOME_SLACK_REL: f64 = 1e-9;

/// How many blocking cells are remembered and tried first.
const WITNESSES: usize = 16;

const REMAINING: u8 = 1;
const TAKEN: u8 = 2;
const REMOVED: u8 = 3;

/// Why the construction failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Error {
    /// Only 2 and 3 variables are supported.
    #[error("inner-approx supports grids of 2 or 3 variables; this one has {0}")]
    Dimension(usize),
    /// No feasible point at all.
    #[error("the grid has no feasible point")]
    NoFeasible,
    /// Too many points along an axis for the exact arithmetic.
    #[error("the grid has {points} points along {variable}; at most {limit} are supported")]
    TooLarge {
        /// The variable.
        variable: String,
        /// Its number of points.
        points: usize,
        /// The limit.
        limit: usize,
    },
    /// The polytope never became full-dimensional.
    #[error("the polytope stays flat: the points that could be added from home span only {dim} of {n} dimensions")]
    Flat {
        /// Dimension reached.
        dim: usize,
        /// Number of variables.
        n: usize,
    },
    /// The home point ended on the boundary.
    #[error("the home point {home} is not strictly inside the polytope (slack {slack:e} on a facet); give a home point deeper inside the feasible set")]
    HomeNotInterior {
        /// The home point.
        home: Coords,
        /// Its least slack.
        slack: f64,
    },
    /// A bug: an inconsistent hull update.
    #[error("internal error in inner-approx: {0}")]
    Internal(&'static str),
}

/// Progress of [`inner_approx`], reported to its callback.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    /// Feasible points decided (added, absorbed or dropped).
    pub done: usize,
    /// Feasible points in the grid.
    pub total: usize,
    /// Facets of the current hull (triangles in 3D).
    pub facets: usize,
}

/// Counts of a construction.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    /// Feasible grid points (`|V|`).
    pub feasible: usize,
    /// Forbidden grid points (`|F|`).
    pub forbidden: usize,
    /// Grid points without a label (explicit points and CSV only).
    pub unknown: usize,
    /// Points added while outside the polytope (hull insertions).
    pub added: usize,
    /// Points found inside the polytope (absorbed without a test).
    pub absorbed: usize,
    /// Points dropped because their hull with the polytope meets a forbidden cell.
    pub rejected: usize,
    /// Rounds (sets of equally near points) processed.
    pub rounds: usize,
    /// Simplex-cell intersection tests.
    pub cell_tests: u64,
    /// Times the distance horizon was widened.
    pub rescans: usize,
    /// Final distance horizon.
    pub horizon: f64,
}

/// The result: a polytope in the grid's units.
#[derive(Clone, Debug, PartialEq)]
pub struct InnerApprox {
    /// Number of variables.
    pub dim: usize,
    /// Facets `a . x <= b` with unit `a`, sorted by normal.
    pub rows: Vec<(Vec<f64>, f64)>,
    /// Vertices, sorted.
    pub vertices: Vec<Vec<f64>>,
    /// Volume (area in 2D).
    pub volume: f64,
    /// The home point (strictly interior).
    pub home: Vec<f64>,
    /// The point the construction started from (home on the half-step lattice).
    pub start: Vec<f64>,
    /// Counts.
    pub stats: Stats,
}

/// Runs Algorithm 1 on `grid`. `progress` is called now and then (and once at the end).
///
/// # Errors
/// See [`Error`].
pub fn inner_approx(grid: &Grid, progress: &mut dyn FnMut(Progress)) -> Result<InnerApprox, Error> {
    match grid.dim() {
        2 => Run::<2>::new(grid)?.run(progress),
        3 => Run::<3>::new(grid)?.run(progress),
        n => Err(Error::Dimension(n)),
    }
}

struct Run<'g, const N: usize> {
    grid: &'g Grid,
    dims: [usize; N],
    strides: [usize; N],
    /// Length of one coordinate unit (half a step) per axis.
    h: [f64; N],
    state: Vec<u8>,
    dist: Vec<f64>,
    /// Per cell: the facet that gave the cell its distance (a hint, checked before use).
    near_facet: Vec<u32>,
    heap: BinaryHeap<Reverse<(u64, u32)>>,
    horizon: f64,
    hull: Option<Hull<N>>,
    /// Extreme points of `P` while it is flat (before the hull exists).
    flat: Vec<[f64; N]>,
    start: [f64; N],
    home: Vec<f64>,
    feasible_cells: Vec<u32>,
    lo: [f64; N],
    hi: [f64; N],
    stats: Stats,
    decided: usize,
    buf: Vec<u32>,
    /// Facets created in the current round.
    round_new: Vec<u32>,
    /// Forbidden cells that recently blocked a point, most recent first.
    witness: Vec<u32>,
    /// Per-cell marks of the current distance update (`== epoch`).
    mark: Vec<u32>,
    epoch: u32,
}

impl<'g, const N: usize> Run<'g, N> {
    #[allow(clippy::cast_precision_loss)]
    fn new(grid: &'g Grid) -> Result<Self, Error> {
        let mut dims = [0; N];
        let mut strides = [0; N];
        let mut h = [0.0; N];
        let gs = grid.strides();
        for k in 0..N {
            dims[k] = grid.dims[k];
            strides[k] = gs[k];
            h[k] = 0.5 * grid.step[k];
            // Coordinates 0..=2 (n - 1) must stay below MAX_COORD for exact predicates.
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let limit = (MAX_COORD / 2.0) as usize;
            if dims[k] > limit {
                return Err(Error::TooLarge {
                    variable: grid.variables[k].clone(),
                    points: dims[k],
                    limit,
                });
            }
        }
        let home = grid.home().ok_or(Error::NoFeasible)?;
        let mut start = [0.0; N];
        for k in 0..N {
            start[k] = ((home[k] - grid.lower[k]) / h[k])
                .round()
                .clamp(0.0, 2.0 * (dims[k] - 1) as f64);
        }
        let feasible_cells: Vec<u32> = grid
            .labels
            .iter()
            .enumerate()
            .filter(|(_, &l)| l == Label::Feasible)
            .map(|(i, _)| u32::try_from(i).unwrap_or(u32::MAX))
            .collect();
        if feasible_cells.is_empty() {
            return Err(Error::NoFeasible);
        }
        let mut state = vec![0_u8; grid.len()];
        for &c in &feasible_cells {
            state[c as usize] = REMAINING;
        }
        let counts = Stats {
            feasible: feasible_cells.len(),
            forbidden: grid.count(Label::Forbidden),
            unknown: grid.count(Label::Unknown),
            ..Stats::default()
        };
        let hmax = h.iter().copied().fold(0.0, f64::max);
        Ok(Run {
            grid,
            dims,
            strides,
            h,
            state,
            dist: vec![f64::INFINITY; grid.len()],
            near_facet: vec![u32::MAX; grid.len()],
            heap: BinaryHeap::new(),
            horizon: HORIZON_STEPS * 2.0 * hmax,
            hull: None,
            flat: vec![start],
            start,
            home,
            feasible_cells,
            lo: start,
            hi: start,
            stats: counts,
            decided: 0,
            buf: Vec::new(),
            round_new: Vec::new(),
            witness: Vec::new(),
            mark: vec![0; grid.len()],
            epoch: 1,
        })
    }

    #[allow(clippy::cast_precision_loss)]
    fn cell_u(&self, c: usize) -> [f64; N] {
        let mut u = [0.0; N];
        let mut rest = c;
        for (uk, &s) in u.iter_mut().zip(&self.strides) {
            *uk = 2.0 * (rest / s) as f64;
            rest %= s;
        }
        u
    }

    /// Metric squared distance from `p` to the box `[lo, hi]` (coordinate units).
    fn box_dist2(&self, p: &[f64; N], lo: &[f64; N], hi: &[f64; N]) -> f64 {
        let mut s = 0.0;
        for k in 0..N {
            let d = (lo[k] - p[k]).max(p[k] - hi[k]).max(0.0) * self.h[k];
            s += d * d;
        }
        s
    }

    /// Metric squared distance from `p` to the simplex `verts` (1 to `N` points).
    fn simplex_dist2(&self, p: &[f64; N], verts: &[[f64; N]]) -> f64 {
        let scale = |x: &[f64; N]| {
            let mut out = [0.0; 3];
            for k in 0..N {
                out[k] = x[k] * self.h[k];
            }
            out
        };
        let q = scale(p);
        match verts.len() {
            1 => dist2(&q, &scale(&verts[0])),
            2 => seg_dist2(&q, &scale(&verts[0]), &scale(&verts[1])),
            _ => tri_dist2(&q, &scale(&verts[0]), &scale(&verts[1]), &scale(&verts[2])),
        }
    }

    /// Cells whose centre `c` lies in the coordinate box `[lo, hi]` and satisfies
    /// `n . c <= b` for every `(n, b)` in `cuts`, in a fixed order, until `visit` returns
    /// `false`. Columns run along the axis of the largest `|n_k|` of the first cut. With `verts`
    /// (the points whose hull is looked at, for `N = 3`), each layer of the outer axis only
    /// spans the cells meeting the hull's cross-section in that layer.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_precision_loss
    )]
    fn for_cells(
        &self,
        lo: &[f64; N],
        hi: &[f64; N],
        cuts: &[([f64; N], f64)],
        verts: Option<&[[f64; N]]>,
        mut visit: impl FnMut(u32) -> bool,
    ) {
        let mut a = [0_i64; N];
        let mut b = [0_i64; N];
        for k in 0..N {
            let l = ceil_half(lo[k]).max(0);
            let u = floor_half(hi[k]).min(i64::try_from(self.dims[k]).unwrap_or(i64::MAX) - 1);
            if l > u {
                return;
            }
            a[k] = l;
            b[k] = u;
        }
        let ks = cuts.first().map_or(N - 1, |(n, _)| {
            (0..N)
                .max_by(|&i, &j| n[i].abs().total_cmp(&n[j].abs()))
                .unwrap_or(N - 1)
        });
        let others: Vec<usize> = (0..N).filter(|&k| k != ks).collect();
        let k0 = others[0];
        let k1 = others.get(1).copied();
        let mut idx = a;
        for i0 in a[k0]..=b[k0] {
            idx[k0] = i0;
            // The range of the middle axis within this layer.
            let (mut m_lo, mut m_hi) = k1.map_or((0, 0), |k1| (a[k1], b[k1]));
            if let (Some(k1), Some(vs)) = (k1, verts) {
                let (s_lo, s_hi) = (2.0 * i0 as f64 - 1.0, 2.0 * i0 as f64 + 1.0);
                let (mut c_min, mut c_max) = (f64::INFINITY, f64::NEG_INFINITY);
                for (i, p) in vs.iter().enumerate() {
                    if p[k0] >= s_lo && p[k0] <= s_hi {
                        c_min = c_min.min(p[k1]);
                        c_max = c_max.max(p[k1]);
                    }
                    for q in &vs[i + 1..] {
                        for plane in [s_lo, s_hi] {
                            if (p[k0] - plane) * (q[k0] - plane) < 0.0 {
                                let t = (plane - p[k0]) / (q[k0] - p[k0]);
                                let c = p[k1] + t * (q[k1] - p[k1]);
                                c_min = c_min.min(c);
                                c_max = c_max.max(c);
                            }
                        }
                    }
                }
                if c_min > c_max {
                    continue;
                }
                m_lo = m_lo.max(ceil_half(c_min - 1.0));
                m_hi = m_hi.min(floor_half(c_max + 1.0));
            }
            for i1 in m_lo..=m_hi {
                if let Some(k1) = k1 {
                    idx[k1] = i1;
                }
                // One column along axis ks.
                let (mut il, mut ih) = (a[ks], b[ks]);
                for (n, bound) in cuts {
                    let mut rest = 0.0;
                    for &k in &others {
                        rest += n[k] * 2.0 * idx[k] as f64;
                    }
                    let room = bound - rest;
                    if n[ks] > 0.0 {
                        ih = ih.min(floor_half(room / n[ks]));
                    } else if n[ks] < 0.0 {
                        il = il.max(ceil_half(room / n[ks]));
                    } else if room < 0.0 {
                        il = 1;
                        ih = 0;
                    }
                    if il > ih {
                        break;
                    }
                }
                if il > ih {
                    continue;
                }
                let mut base = 0;
                for &k in &others {
                    base += idx[k] as usize * self.strides[k];
                }
                for i in il..=ih {
                    let c = base + i as usize * self.strides[ks];
                    if !visit(u32::try_from(c).unwrap_or(u32::MAX)) {
                        return;
                    }
                }
            }
        }
    }

    /// A forbidden cell that the hull of `simplex` meets, if any. `plane = (n, b)`: the
    /// simplex lies in `b <= n . u` (it stands on the facet `n . u <= b` of `P`), which narrows
    /// the cells to look at. Recently found cells (witnesses) are tried first.
    fn hits_forbidden(&mut self, simplex: &[[f64; N]], plane: Option<([f64; N], f64)>) -> bool {
        let sat = SimplexSat::new(simplex);
        let half = [1.0 - CELL_SHRINK; N];
        for i in 0..self.witness.len() {
            let c = self.witness[i];
            self.stats.cell_tests += 1;
            if sat.meets(&self.cell_u(c as usize), &half) {
                self.witness[..=i].rotate_right(1);
                return true;
            }
        }
        let (lo, hi) = sat.bounds();
        let mut lo2 = lo;
        let mut hi2 = hi;
        for k in 0..N {
            lo2[k] -= half[k];
            hi2[k] += half[k];
        }
        // A cell can meet the simplex only if it meets every face's halfspace.
        let mut cuts = simplex_cuts(simplex);
        if let Some((n, b)) = plane {
            let r: f64 = n.iter().map(|x| x.abs()).sum();
            let mut neg = n;
            for x in &mut neg {
                *x = -*x;
            }
            cuts.insert(0, (neg, r - b));
        }
        let mut hit = None;
        let mut tests = 0;
        let labels = &self.grid.labels;
        self.for_cells(&lo2, &hi2, &cuts, Some(simplex), |c| {
            if labels[c as usize] != Label::Forbidden {
                return true;
            }
            tests += 1;
            if sat.meets(&self.cell_u(c as usize), &half) {
                hit = Some(c);
                return false;
            }
            true
        });
        self.stats.cell_tests += tests;
        if let Some(c) = hit {
            if self.witness.len() < WITNESSES {
                self.witness.push(c);
            }
            let last = self.witness.len() - 1;
            self.witness[last] = c;
            self.witness.rotate_right(1);
        }
        hit.is_some()
    }

    /// Whether the segment `[p, q]` meets a forbidden cell found by sampling it every half
    /// cell (each candidate is then tested exactly; a miss only means the full test decides).
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_precision_loss
    )]
    #[allow(clippy::many_single_char_names)]
    fn segment_blocked(&mut self, p: &[f64; N], q: &[f64; N]) -> bool {
        let len = (0..N).map(|k| (q[k] - p[k]).abs()).fold(0.0, f64::max);
        let steps = len.ceil().max(1.0) as usize;
        let mut last = u32::MAX;
        let mut sat: Option<SimplexSat<N>> = None;
        let half = [1.0 - CELL_SHRINK; N];
        for s in 1..steps {
            let t = s as f64 / steps as f64;
            let mut flat = 0;
            for k in 0..N {
                let x = p[k] + t * (q[k] - p[k]);
                let i = ((x * 0.5) + 0.5)
                    .floor()
                    .clamp(0.0, (self.dims[k] - 1) as f64) as usize;
                flat += i * self.strides[k];
            }
            let c = u32::try_from(flat).unwrap_or(u32::MAX);
            if c == last || self.grid.labels[flat] != Label::Forbidden {
                last = c;
                continue;
            }
            last = c;
            let sat = sat.get_or_insert_with(|| SimplexSat::new(&[*p, *q]));
            self.stats.cell_tests += 1;
            if sat.meets(&self.cell_u(flat), &half) {
                return true;
            }
        }
        false
    }

    fn push(&mut self, c: u32, d: f64) {
        self.dist[c as usize] = d;
        self.heap.push(Reverse((d.to_bits(), c)));
    }

    fn expand(&mut self, p: &[f64; N]) {
        for (k, &x) in p.iter().enumerate() {
            self.lo[k] = self.lo[k].min(x);
            self.hi[k] = self.hi[k].max(x);
        }
    }

    fn run(mut self, progress: &mut dyn FnMut(Progress)) -> Result<InnerApprox, Error> {
        let total = self.feasible_cells.len();
        // Distances to the home point.
        let h2 = self.horizon * self.horizon;
        for i in 0..total {
            let c = self.feasible_cells[i];
            let d2 = self.simplex_dist2(&self.cell_u(c as usize), &[self.start]);
            if d2 <= h2 {
                self.push(c, d2.sqrt());
            }
        }
        let tie = TIE_REL * 2.0 * self.h.iter().copied().fold(f64::INFINITY, f64::min);
        let mut batch: Vec<u32> = Vec::new();
        let mut last_report = 0;
        loop {
            // The nearest valid entry, then every entry tied with it.
            batch.clear();
            let mut dmin = None;
            while let Some(&Reverse((bits, c))) = self.heap.peek() {
                let valid =
                    self.state[c as usize] == REMAINING && self.dist[c as usize].to_bits() == bits;
                let d = f64::from_bits(bits);
                if valid {
                    match dmin {
                        None => dmin = Some(d),
                        Some(m) if d > m + tie => break,
                        Some(_) => {}
                    }
                    batch.push(c);
                }
                self.heap.pop();
            }
            if batch.is_empty() {
                if self.rescan() {
                    continue;
                }
                break;
            }
            batch.sort_unstable();
            batch.dedup();
            self.stats.rounds += 1;
            for &v in &batch {
                if self.state[v as usize] != REMAINING {
                    continue;
                }
                self.process(v)?;
                if self.decided >= last_report + 2048 {
                    last_report = self.decided;
                    progress(Progress {
                        done: self.decided,
                        total,
                        facets: self.hull.as_ref().map_or(0, Hull::num_facets),
                    });
                }
            }
            self.flush_round();
        }
        progress(Progress {
            done: self.decided,
            total,
            facets: self.hull.as_ref().map_or(0, Hull::num_facets),
        });
        self.stats.horizon = self.horizon;
        self.finish()
    }

    fn take(&mut self, c: u32, added: bool) {
        self.state[c as usize] = TAKEN;
        self.decided += 1;
        if added {
            self.stats.added += 1;
        } else {
            self.stats.absorbed += 1;
        }
    }

    fn process(&mut self, v: u32) -> Result<(), Error> {
        let q = self.cell_u(v as usize);
        if self.hull.is_none() {
            return self.process_flat(v, q);
        }
        let Some(seed) = self.seed(v, &q) else {
            // Inside P: absorbed.
            self.take(v, false);
            return Ok(());
        };
        let hull = self.hull.as_mut().ok_or(Error::Internal("no hull"))?;
        let visible = hull.visible_from(seed, &q);
        let caps: Vec<Cap<N>> = visible
            .iter()
            .map(|&f| {
                let fac = hull.facet(f);
                let mut s = Vec::with_capacity(N + 1);
                s.push(q);
                s.extend(fac.v.iter().map(|&i| hull.points()[i as usize]));
                (s, (fac.normal, fac.offset))
            })
            .collect();
        // Quick check for points farther than a step (large caps): the edges from v to the
        // corners of the facets it sees lie in the new part; a forbidden cell on one of them
        // rejects v at once.
        let far = self.dist[v as usize] > 2.0 * self.h.iter().copied().fold(0.0, f64::max);
        let blocked = far && {
            let mut corners: Vec<[f64; N]> =
                caps.iter().flat_map(|(c, _)| c[1..].to_vec()).collect();
            corners.sort_by(|a, b| lex(a, b));
            corners.dedup();
            corners.iter().any(|a| self.segment_blocked(&q, a))
        };
        for (cap, plane) in &caps {
            if blocked || self.hits_forbidden(cap, Some(*plane)) {
                self.state[v as usize] = REMOVED;
                self.stats.rejected += 1;
                self.decided += 1;
                return Ok(());
            }
        }
        let hull = self.hull.as_mut().ok_or(Error::Internal("no hull"))?;
        let ins = hull
            .insert(q, &visible)
            .ok_or(Error::Internal("degenerate hull update"))?;
        self.take(v, true);
        self.expand(&q);
        // Drop horizon vertices that are no longer extreme (inside a face or an edge).
        let mut fresh = ins.new_facets.clone();
        let hull = self.hull.as_mut().ok_or(Error::Internal("no hull"))?;
        for &w in &ins.horizon {
            let start = fresh
                .iter()
                .copied()
                .find(|&f| hull.facet(f).alive && hull.facet(f).v.contains(&w));
            let Some(start) = start else {
                continue;
            };
            if let Some(simp) = hull.simplify(w, start) {
                fresh.extend_from_slice(&simp.new_facets);
            }
        }
        self.round_new.extend_from_slice(&fresh);
        Ok(())
    }

    /// `P` is flat: `self.flat` are its extreme points.
    fn process_flat(&mut self, v: u32, q: [f64; N]) -> Result<(), Error> {
        for simplex in covering(&self.flat) {
            let mut cap = simplex;
            cap.push(q);
            if self.hits_forbidden(&cap, None) {
                self.state[v as usize] = REMOVED;
                self.stats.rejected += 1;
                self.decided += 1;
                return Ok(());
            }
        }
        self.take(v, true);
        self.expand(&q);
        let mut pts = self.flat.clone();
        pts.push(q);
        let (rank, extreme) = extreme_points(&pts);
        if rank < N {
            self.flat = extreme;
            let faces = covering(&self.flat);
            self.update_distances(&faces, None);
            // Points inside the flat P (distance 0) are absorbed when their turn comes.
            return Ok(());
        }
        // Full-dimensional: build the hull, recompute the distances.
        let hull = build_hull(&pts).ok_or(Error::Internal("initial hull"))?;
        self.flat.clear();
        self.hull = Some(hull);
        let cells = self.feasible_cells.clone();
        let h2 = self.horizon * self.horizon;
        for &c in &cells {
            if self.state[c as usize] != REMAINING {
                continue;
            }
            let p = self.cell_u(c as usize);
            if self.box_dist2(&p, &self.lo, &self.hi) > h2 {
                if self.dist[c as usize].is_finite() {
                    self.dist[c as usize] = f64::INFINITY;
                }
                continue;
            }
            let d = self.hull_dist(c);
            if d <= self.horizon {
                if d.to_bits() != self.dist[c as usize].to_bits() {
                    self.push(c, d);
                }
            } else {
                self.dist[c as usize] = f64::INFINITY;
            }
        }
        Ok(())
    }

    /// A facet that `q` (cell `c`) sees: the cell's hint if it still holds, else by a scan.
    /// `None` when `q` is inside the hull.
    fn seed(&self, c: u32, q: &[f64; N]) -> Option<u32> {
        let hull = self.hull.as_ref()?;
        let hint = self.near_facet[c as usize];
        if hint != u32::MAX && hull.facet(hint).alive && hull.side(hint, q) > 0.0 {
            return Some(hint);
        }
        hull.find_visible(q)
    }

    /// Exact distance from cell `c` to the hull (0 inside).
    fn hull_dist(&mut self, c: u32) -> f64 {
        let p = self.cell_u(c as usize);
        let Some(seed) = self.seed(c, &p) else {
            return 0.0;
        };
        let Some(hull) = self.hull.as_mut() else {
            return f64::INFINITY;
        };
        let visible = hull.visible_from(seed, &p);
        let faces: Vec<Vec<[f64; N]>> = visible
            .iter()
            .map(|&f| {
                hull.facet(f)
                    .v
                    .iter()
                    .map(|&i| hull.points()[i as usize])
                    .collect()
            })
            .collect();
        faces
            .iter()
            .map(|verts| self.simplex_dist2(&p, verts))
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    }

    /// After `P` grew by `faces` (facets created since the distances were last exact and still
    /// on the boundary, or the covering of a flat `P`): lowers the distances of the remaining
    /// points within the horizon of them. A point's distance to the grown `P` is the smaller of
    /// its old distance and its distance to these faces.
    fn update_distances(
        &mut self,
        faces: &[Vec<[f64; N]>],
        planes: Option<&[([f64; N], f64, u32)]>,
    ) {
        let h2 = self.horizon * self.horizon;
        let mut cells = std::mem::take(&mut self.buf);
        let mut changed: Vec<u32> = Vec::new();
        for (j, face) in faces.iter().enumerate() {
            // Within the horizon of the face's plane (metric: the normal scaled by 1 / h).
            let facet_id = planes.and_then(|p| p.get(j)).map_or(u32::MAX, |p| p.2);
            let cuts: Vec<([f64; N], f64)> = planes
                .and_then(|p| p.get(j))
                .map(|&(n, b, _)| {
                    let len: f64 = (0..N)
                        .map(|k| (n[k] / self.h[k]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    let w = self.horizon * len * (1.0 + 1e-12);
                    let mut neg = n;
                    for x in &mut neg {
                        *x = -*x;
                    }
                    vec![(n, b + w), (neg, w - b)]
                })
                .unwrap_or_default();
            let mut a = [f64::INFINITY; N];
            let mut b = [f64::NEG_INFINITY; N];
            for p in face {
                for k in 0..N {
                    a[k] = a[k].min(p[k]);
                    b[k] = b[k].max(p[k]);
                }
            }
            let mut rlo = a;
            let mut rhi = b;
            for k in 0..N {
                rlo[k] -= self.horizon / self.h[k];
                rhi[k] += self.horizon / self.h[k];
            }
            cells.clear();
            self.for_cells(&rlo, &rhi, &cuts, None, |c| {
                cells.push(c);
                true
            });
            for &c in &cells {
                if self.state[c as usize] != REMAINING {
                    continue;
                }
                let cur = self.dist[c as usize];
                let limit2 = if cur.is_finite() { cur * cur } else { h2 };
                let p = self.cell_u(c as usize);
                if self.box_dist2(&p, &a, &b) >= limit2 {
                    continue;
                }
                let d2 = self.simplex_dist2(&p, face);
                if d2 < limit2 || (!cur.is_finite() && d2 <= h2) {
                    let d = d2.sqrt();
                    if d < cur {
                        if self.mark[c as usize] != self.epoch {
                            self.mark[c as usize] = self.epoch;
                            changed.push(c);
                        }
                        self.dist[c as usize] = d;
                        self.near_facet[c as usize] = facet_id;
                    }
                }
            }
        }
        self.epoch = self.epoch.wrapping_add(1);
        for c in changed {
            let d = self.dist[c as usize];
            self.push(c, d);
        }
        self.buf = cells;
    }

    /// End of a round: distances to the facets it created that are still on the boundary.
    fn flush_round(&mut self) {
        let mut ids = std::mem::take(&mut self.round_new);
        ids.sort_unstable();
        ids.dedup();
        let Some(hull) = self.hull.as_ref() else {
            return;
        };
        let alive: Vec<u32> = ids.into_iter().filter(|&f| hull.facet(f).alive).collect();
        let faces: Vec<Vec<[f64; N]>> = alive
            .iter()
            .map(|&f| {
                hull.facet(f)
                    .v
                    .iter()
                    .map(|&i| hull.points()[i as usize])
                    .collect()
            })
            .collect();
        let planes: Vec<([f64; N], f64, u32)> = alive
            .iter()
            .map(|&f| (hull.facet(f).normal, hull.facet(f).offset, f))
            .collect();
        self.update_distances(&faces, Some(&planes));
    }

    /// No near point is left: widens the horizon until some remaining point is within it.
    /// Returns `false` when no point remains.
    fn rescan(&mut self) -> bool {
        loop {
            let cells: Vec<u32> = self
                .feasible_cells
                .iter()
                .copied()
                .filter(|&c| self.state[c as usize] == REMAINING)
                .collect();
            if cells.is_empty() {
                return false;
            }
            self.stats.rescans += 1;
            let lbs: Vec<f64> = cells
                .iter()
                .map(|&c| {
                    self.box_dist2(&self.cell_u(c as usize), &self.lo, &self.hi)
                        .sqrt()
                })
                .collect();
            let min_lb = lbs.iter().copied().fold(f64::INFINITY, f64::min);
            let hmax = self.h.iter().copied().fold(0.0, f64::max);
            self.horizon = (2.0 * self.horizon).max(min_lb + 4.0 * hmax);
            let mut found = false;
            for (&c, &lb) in cells.iter().zip(&lbs) {
                if lb > self.horizon {
                    continue;
                }
                let d = if self.hull.is_some() {
                    self.hull_dist(c)
                } else {
                    let p = self.cell_u(c as usize);
                    covering(&self.flat)
                        .iter()
                        .map(|s| self.simplex_dist2(&p, s))
                        .fold(f64::INFINITY, f64::min)
                        .sqrt()
                };
                if d <= self.horizon {
                    self.push(c, d);
                    found = true;
                }
            }
            if found {
                return true;
            }
        }
    }

    #[allow(clippy::cast_precision_loss)]
    fn finish(self) -> Result<InnerApprox, Error> {
        let grid = self.grid;
        let Some(hull) = &self.hull else {
            let (rank, _) = extreme_points(&self.flat);
            return Err(Error::Flat { dim: rank, n: N });
        };
        // Planes by reduced integer normal: coplanar triangles share one.
        let mut planes: std::collections::BTreeSet<Vec<i64>> = std::collections::BTreeSet::new();
        let mut facet_plane: Vec<(u32, Vec<i64>)> = Vec::new();
        let mut volume_u = 0.0;
        let fact = if N == 2 { 2.0 } else { 6.0 };
        for f in hull.alive_facets() {
            let fac = hull.facet(f);
            let key = reduced(&fac.normal);
            planes.insert(key.clone());
            facet_plane.push((f, key));
            let verts: Vec<[f64; N]> = fac.v.iter().map(|&i| hull.points()[i as usize]).collect();
            volume_u += det_from(&self.start, &verts) / fact;
        }
        let cell_scale: f64 = self.h.iter().product();
        let volume = volume_u * cell_scale;
        // Vertices: points on at least N distinct planes.
        let mut incident: BTreeMap<u32, Vec<&Vec<i64>>> = BTreeMap::new();
        for (f, key) in &facet_plane {
            for &i in &hull.facet(*f).v {
                let e = incident.entry(i).or_default();
                if !e.contains(&key) {
                    e.push(key);
                }
            }
        }
        let to_x = |u: &[f64; N]| -> Vec<f64> {
            (0..N)
                .map(|k| grid.lower[k] + u[k] * self.h[k] + 0.0)
                .collect()
        };
        let mut vertices: Vec<Vec<f64>> = incident
            .iter()
            .filter(|(_, keys)| keys.len() >= N)
            .map(|(&i, _)| to_x(&hull.points()[i as usize]))
            .collect();
        vertices.sort_by(|a, b| lex(a, b));
        // Rows in the grid's units: n . u <= o with u = (x - lower) / h.
        let mut rows: Vec<(Vec<f64>, f64)> = planes
            .iter()
            .map(|key| {
                let a: Vec<f64> = (0..N).map(|k| key[k] as f64 / self.h[k]).collect();
                let len = a.iter().map(|v| v * v).sum::<f64>().sqrt();
                let a: Vec<f64> = a.iter().map(|v| v / len + 0.0).collect();
                let b = vertices
                    .iter()
                    .map(|x| a.iter().zip(x).map(|(p, q)| p * q).sum::<f64>())
                    .fold(f64::NEG_INFINITY, f64::max);
                (a, b + 0.0)
            })
            .collect();
        rows.sort_by(|a, b| lex(&a.0, &b.0).then(a.1.total_cmp(&b.1)));
        let home = self.home.clone();
        check_home(&rows, &home)?;
        let mut stats = self.stats.clone();
        stats.horizon = self.horizon;
        Ok(InnerApprox {
            dim: N,
            rows,
            vertices,
            volume,
            home,
            start: to_x(&self.start),
            stats,
        })
    }
}

/// The face halfspaces `n . x <= b + r` of a full-dimensional simplex (`N + 1` points), with
/// `r = sum |n_k|` added so that a unit box (half-edge 1) centred at `x` meeting the face's
/// halfspace passes; empty for a flat simplex.
fn simplex_cuts<const N: usize>(simplex: &[[f64; N]]) -> Vec<([f64; N], f64)> {
    if simplex.len() != N + 1 {
        return Vec::new();
    }
    let mut cuts = Vec::with_capacity(N + 1);
    for skip in 0..=N {
        let mut face = [[0.0; N]; N];
        let mut j = 0;
        for (i, p) in simplex.iter().enumerate() {
            if i != skip {
                face[j] = *p;
                j += 1;
            }
        }
        let mut n = crate::hull::plane_normal(&face);
        let mut b: f64 = (0..N).map(|k| n[k] * face[0][k]).sum();
        let opposite: f64 = (0..N).map(|k| n[k] * simplex[skip][k]).sum();
        if opposite > b {
            for x in &mut n {
                *x = -*x;
            }
            b = -b;
        } else if opposite < b {
        } else {
            // On the plane (exact for integer coordinates): a flat simplex.
            return Vec::new();
        }
        let r: f64 = n.iter().map(|x| x.abs()).sum();
        cuts.push((n, b + r));
    }
    cuts
}

/// `ceil(x / 2)` for coordinates (saturating), without a libm call.
#[allow(clippy::cast_possible_truncation, clippy::cast_precision_loss)]
fn ceil_half(x: f64) -> i64 {
    let y = (x * 0.5).clamp(-1e15, 1e15);
    let t = y as i64;
    if (t as f64) < y {
        t + 1
    } else {
        t
    }
}

/// `floor(x / 2)` for coordinates (saturating), without a libm call.
#[allow(clippy::cast_possible_truncation, clippy::cast_precision_loss)]
fn floor_half(x: f64) -> i64 {
    let y = (x * 0.5).clamp(-1e15, 1e15);
    let t = y as i64;
    if (t as f64) > y {
        t - 1
    } else {
        t
    }
}

/// The home point must be strictly inside.
fn check_home(rows: &[(Vec<f64>, f64)], home: &[f64]) -> Result<(), Error> {
    let slacks: Vec<f64> = rows
        .iter()
        .map(|(a, b)| b - a.iter().zip(home).map(|(p, q)| p * q).sum::<f64>())
        .collect();
    let scale = 1.0 + slacks.iter().copied().fold(0.0, f64::max);
    let least = slacks.iter().copied().fold(f64::INFINITY, f64::min);
    if least <= HOME_SLACK_REL * scale {
        return Err(Error::HomeNotInterior {
            home: Coords(home.to_vec()),
            slack: least,
        });
    }
    Ok(())
}

/// Integer normal divided by the gcd of its entries.
#[allow(clippy::cast_possible_truncation)]
fn reduced<const N: usize>(normal: &[f64; N]) -> Vec<i64> {
    let ints: Vec<i64> = normal.iter().map(|&v| v.round() as i64).collect();
    let g = ints.iter().fold(0_i64, |g, &v| gcd(g, v.abs()));
    if g <= 1 {
        return ints;
    }
    ints.iter().map(|v| v / g).collect()
}

fn gcd(a: i64, b: i64) -> i64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// `det(v_1 - c, ..., v_N - c)`.
fn det_from<const N: usize>(c: &[f64; N], v: &[[f64; N]]) -> f64 {
    let d: Vec<Vec<f64>> = v
        .iter()
        .map(|p| (0..N).map(|k| p[k] - c[k]).collect())
        .collect();
    match N {
        2 => d[0][0] * d[1][1] - d[0][1] * d[1][0],
        3 => {
            d[0][0] * (d[1][1] * d[2][2] - d[1][2] * d[2][1])
                - d[0][1] * (d[1][0] * d[2][2] - d[1][2] * d[2][0])
                + d[0][2] * (d[1][0] * d[2][1] - d[1][1] * d[2][0])
        }
        _ => 0.0,
    }
}

fn lex(a: &[f64], b: &[f64]) -> std::cmp::Ordering {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.total_cmp(y))
        .find(|o| o.is_ne())
        .unwrap_or(std::cmp::Ordering::Equal)
}

/// Simplices of at most `N` points whose union is the hull of the flat point set `pts` (its
/// extreme points, a polygon in cyclic order when it is 2-dimensional).
fn covering<const N: usize>(pts: &[[f64; N]]) -> Vec<Vec<[f64; N]>> {
    match pts.len() {
        0 => Vec::new(),
        1 | 2 => vec![pts.to_vec()],
        _ => (1..pts.len() - 1)
            .map(|j| vec![pts[0], pts[j], pts[j + 1]])
            .collect(),
    }
}

/// Affine rank of `pts` (exact for integer coordinates) and, when below `N`, its extreme
/// points (for rank 2: the convex polygon in cyclic order); for rank `N`, all points.
fn extreme_points<const N: usize>(pts: &[[f64; N]]) -> (usize, Vec<[f64; N]>) {
    let Some(p0) = pts.first().copied() else {
        return (0, Vec::new());
    };
    let diff = |p: &[f64; N]| -> [f64; N] {
        let mut d = [0.0; N];
        for k in 0..N {
            d[k] = p[k] - p0[k];
        }
        d
    };
    let Some(d1) = pts.iter().map(diff).find(|d| d.iter().any(|&x| x != 0.0)) else {
        return (0, vec![p0]);
    };
    let parallel = |d: &[f64; N]| -> bool {
        (0..N).all(|i| (0..N).all(|j| d1[i] * d[j] - d1[j] * d[i] == 0.0))
    };
    if pts.iter().all(|p| parallel(&diff(p))) {
        let t = |p: &[f64; N]| -> f64 { (0..N).map(|k| diff(p)[k] * d1[k]).sum() };
        let mut a = p0;
        let mut b = p0;
        for p in pts {
            if t(p) < t(&a) {
                a = *p;
            }
            if t(p) > t(&b) {
                b = *p;
            }
        }
        return (1, vec![a, b]);
    }
    if N == 2 {
        return (2, pts.to_vec());
    }
    // N == 3: a plane through p0 spanned by d1 and some d2?
    let cross = |a: &[f64; N], b: &[f64; N]| -> [f64; 3] {
        let (a, b) = (a.as_slice(), b.as_slice());
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let Some(nrm) = pts
        .iter()
        .map(|p| cross(&d1, &diff(p)))
        .find(|c| c.iter().any(|&x| x != 0.0))
    else {
        return (1, vec![p0]);
    };
    let coplanar = pts.iter().all(|p| {
        let d = diff(p);
        (0..3).map(|k| nrm[k] * d.as_slice()[k]).sum::<f64>() == 0.0
    });
    if !coplanar {
        return (3, pts.to_vec());
    }
    // Project by dropping the axis of the largest normal component; monotone chain.
    let drop = (0..3)
        .max_by(|&i, &j| nrm[i].abs().total_cmp(&nrm[j].abs()))
        .unwrap_or(2);
    let (ax, ay) = match drop {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let mut sorted: Vec<[f64; N]> = pts.to_vec();
    sorted.sort_by(|a, b| {
        let (a, b) = (a.as_slice(), b.as_slice());
        a[ax].total_cmp(&b[ax]).then(a[ay].total_cmp(&b[ay]))
    });
    sorted.dedup();
    let turn = |o: &[f64; N], a: &[f64; N], b: &[f64; N]| -> f64 {
        let (o, a, b) = (o.as_slice(), a.as_slice(), b.as_slice());
        (a[ax] - o[ax]) * (b[ay] - o[ay]) - (a[ay] - o[ay]) * (b[ax] - o[ax])
    };
    let mut hull: Vec<[f64; N]> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; N]>> = if pass == 0 {
            Box::new(sorted.iter())
        } else {
            Box::new(sorted.iter().rev())
        };
        for p in iter {
            while hull.len() >= start + 2
                && turn(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(*p);
        }
        hull.pop();
    }
    (2, hull)
}

/// The hull of a full-rank point set: a first simplex, then the rest inserted.
fn build_hull<const N: usize>(pts: &[[f64; N]]) -> Option<Hull<N>> {
    let mut simplex: Vec<[f64; N]> = vec![pts[0]];
    for p in pts {
        let mut trial = simplex.clone();
        trial.push(*p);
        if extreme_points(&trial).0 == trial.len() - 1 {
            simplex = trial;
            if simplex.len() == N + 1 {
                break;
            }
        }
    }
    let mut hull = Hull::from_simplex(&simplex)?;
    for p in pts {
        if let Some(f) = hull.find_visible(p) {
            let vis = hull.visible_from(f, p);
            hull.insert(*p, &vis)?;
        }
    }
    Some(hull)
}

fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]) * (a[k] - b[k])).sum()
}

fn sub3(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot3(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Squared distance from `p` to the segment `[a, b]`.
#[allow(clippy::many_single_char_names)]
fn seg_dist2(p: &[f64; 3], a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let ab = sub3(b, a);
    let ap = sub3(p, a);
    let len2 = dot3(&ab, &ab);
    if len2 == 0.0 {
        return dist2(p, a);
    }
    let t = (dot3(&ap, &ab) / len2).clamp(0.0, 1.0);
    let c = [a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]];
    dist2(p, &c)
}

/// Squared distance from `p` to the triangle `abc` (Ericson's closest-point regions; a
/// degenerate triangle falls back to its edges).
#[allow(clippy::many_single_char_names)]
fn tri_dist2(p: &[f64; 3], a: &[f64; 3], b: &[f64; 3], c: &[f64; 3]) -> f64 {
    let ab = sub3(b, a);
    let ac = sub3(c, a);
    let n = [
        ab[1] * ac[2] - ab[2] * ac[1],
        ab[2] * ac[0] - ab[0] * ac[2],
        ab[0] * ac[1] - ab[1] * ac[0],
    ];
    let n2 = dot3(&n, &n);
    if n2 <= 1e-20 * dot3(&ab, &ab) * dot3(&ac, &ac) {
        return seg_dist2(p, a, b)
            .min(seg_dist2(p, a, c))
            .min(seg_dist2(p, b, c));
    }
    let ap = sub3(p, a);
    let d1 = dot3(&ab, &ap);
    let d2 = dot3(&ac, &ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return dist2(p, a);
    }
    let bp = sub3(p, b);
    let d3 = dot3(&ab, &bp);
    let d4 = dot3(&ac, &bp);
    if d3 >= 0.0 && d4 <= d3 {
        return dist2(p, b);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return seg_dist2(p, a, b);
    }
    let cp = sub3(p, c);
    let d5 = dot3(&ab, &cp);
    let d6 = dot3(&ac, &cp);
    if d6 >= 0.0 && d5 <= d6 {
        return dist2(p, c);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return seg_dist2(p, a, c);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return seg_dist2(p, b, c);
    }
    // Inside the face region: distance to the plane.
    let s = dot3(&n, &ap);
    s * s / n2
}

// ---------------------------------------------------------------------------------------------
// Verification
// ---------------------------------------------------------------------------------------------

/// The outcome of [`verify`].
#[derive(Clone, Debug, PartialEq)]
pub struct Verification {
    /// Forbidden points in the grid.
    pub forbidden: usize,
    /// Forbidden cells tested exactly (those meeting the polytope's bounding box).
    pub tested: usize,
    /// Forbidden grid points whose cell meets the polytope (at most 20 listed).
    pub hits: Vec<Vec<f64>>,
    /// How many forbidden cells meet the polytope.
    pub hit_count: usize,
    /// The polytope lies in the grid box.
    pub inside_box: bool,
    /// The polytope lies in its bounding box `bounds` (expanded by a margin), which the
    /// prefilter uses; `false` would mean the prefilter is unsafe.
    pub bounds_ok: bool,
    /// The least slack `b_i - a_i . home` of the grid's home point (positive: interior).
    pub home_slack: f64,
    /// The least slack required of the home point.
    pub home_slack_min: f64,
}

impl Verification {
    /// Whether every check passed.
    #[must_use]
    pub fn passed(&self) -> bool {
        self.hit_count == 0
            && self.inside_box
            && self.bounds_ok
            && self.home_slack > self.home_slack_min
    }
}

impl fmt::Display for Verification {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "  forbidden cells {} of {} tested exactly (the rest are outside the bounding box), {} met",
            self.tested, self.forbidden, self.hit_count
        )?;
        for p in &self.hits {
            writeln!(f, "    meets the cell of {}", Coords(p.clone()))?;
        }
        writeln!(
            f,
            "  inside the box  {}",
            if self.inside_box { "yes" } else { "NO" }
        )?;
        write!(
            f,
            "  home interior   {} (least slack {:.6})",
            if self.home_slack > self.home_slack_min {
                "yes"
            } else {
                "NO"
            },
            self.home_slack
        )
    }
}

/// Checks, independently of the construction, that `{x : normals[i] . x <= offsets[i]}` (a
/// validated, bounded polytope with interior point `interior` and bounding box `bounds`) meets
/// no forbidden cell of `grid`, lies in the grid box, and has the grid's home point inside.
///
/// Each test is [`polytope_meets_box`] on the inequalities alone; cells are shrunk by
/// [`CELL_SHRINK`] as in the construction. Only cells meeting `bounds` (expanded by `1e-6` of
/// the polytope's size) are tested, after checking that the polytope does lie in that box.
///
/// Returns `None` for a dimension other than 2 or 3 or inconsistent shapes.
#[must_use]
#[allow(clippy::too_many_lines)]
pub fn verify(
    normals: &[Vec<f64>],
    offsets: &[f64],
    interior: &[f64],
    bounds: &[(f64, f64)],
    grid: &Grid,
) -> Option<Verification> {
    let n = grid.dim();
    if !(n == 2 || n == 3) || interior.len() != n || bounds.len() != n {
        return None;
    }
    let upper = grid.upper();
    let size = bounds
        .iter()
        .map(|(lo, hi)| hi - lo)
        .fold(0.0_f64, f64::max)
        .max(grid.step.iter().copied().fold(0.0, f64::max));
    let big = 4.0 * size
        + bounds
            .iter()
            .map(|(lo, hi)| lo.abs().max(hi.abs()))
            .fold(0.0, f64::max);
    // "P has no point beyond `t` along +-e_k": P misses a slab box.
    let beyond = |k: usize, t: f64, up: bool| -> Option<bool> {
        let mut lo = vec![-big; n];
        let mut hi = vec![big; n];
        if up {
            lo[k] = t;
        } else {
            hi[k] = t;
        }
        polytope_meets_box(normals, offsets, interior, &lo, &hi).map(|m| !m)
    };
    let margin = 1e-6 * size;
    let mut bounds_ok = true;
    let mut inside_box = true;
    for k in 0..n {
        let tol = 0.5 * CELL_SHRINK * grid.step[k];
        bounds_ok &= beyond(k, bounds[k].1 + margin, true)?;
        bounds_ok &= beyond(k, bounds[k].0 - margin, false)?;
        inside_box &= beyond(k, upper[k] + tol, true)?;
        inside_box &= beyond(k, grid.lower[k] - tol, false)?;
    }
    let mut tested = 0;
    let mut hits = Vec::new();
    let mut hit_count = 0;
    let half: Vec<f64> = grid
        .step
        .iter()
        .map(|s| 0.5 * s * (1.0 - CELL_SHRINK))
        .collect();
    // Index ranges of the cells meeting the expanded bounds.
    let mut ranges = Vec::with_capacity(n);
    for k in 0..n {
        let lo = ((bounds[k].0 - margin - half[k] - grid.lower[k]) / grid.step[k]).floor();
        let hi = ((bounds[k].1 + margin + half[k] - grid.lower[k]) / grid.step[k]).ceil();
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            clippy::cast_precision_loss
        )]
        let r = (
            lo.max(0.0) as usize,
            (hi.min((grid.dims[k] - 1) as f64)).max(0.0) as usize,
        );
        ranges.push(r);
    }
    // `Break` when the box test cannot decide (a shape it does not handle).
    let undecided = grid.visit_box(&ranges, |flat, _| {
        if grid.labels[flat] == Label::Forbidden {
            tested += 1;
            let c = grid.point(flat);
            let lo: Vec<f64> = c.iter().zip(&half).map(|(c, h)| c - h).collect();
            let hi: Vec<f64> = c.iter().zip(&half).map(|(c, h)| c + h).collect();
            match polytope_meets_box(normals, offsets, interior, &lo, &hi) {
                None => return ControlFlow::Break(()),
                Some(true) => {
                    hit_count += 1;
                    if hits.len() < 20 {
                        hits.push(c);
                    }
                }
                Some(false) => {}
            }
        }
        ControlFlow::Continue(())
    });
    if undecided.is_some() {
        return None;
    }
    let home = grid.home()?;
    let slacks: Vec<f64> = normals
        .iter()
        .zip(offsets)
        .map(|(a, b)| b - a.iter().zip(&home).map(|(p, q)| p * q).sum::<f64>())
        .collect();
    let scale = 1.0 + slacks.iter().copied().fold(0.0, f64::max);
    Some(Verification {
        forbidden: grid.count(Label::Forbidden),
        tested,
        hits,
        hit_count,
        inside_box,
        bounds_ok,
        home_slack: slacks.iter().copied().fold(f64::INFINITY, f64::min),
        home_slack_min: HOME_SLACK_REL * scale,
    })
}

/// Volume of `{x : normals[i] . x <= offsets[i]}` for `n <= 3` from the vertices found by
/// [`geometry::vertices`] (`None` where that gives `None`: unbounded, flat, too large).
#[must_use]
pub fn polytope_volume(normals: &[Vec<f64>], offsets: &[f64], interior: &[f64]) -> Option<f64> {
    let vs = geometry::vertices(normals, offsets, interior)?;
    geometry::volume(normals, offsets, interior, &vs)
}

// ---------------------------------------------------------------------------------------------
// Output
// ---------------------------------------------------------------------------------------------

impl InnerApprox {
    /// Volume of the feasible set as the grid sees it: `|V| prod step`.
    #[must_use]
    #[allow(clippy::cast_precision_loss)]
    pub fn feasible_volume(&self, grid: &Grid) -> f64 {
        self.stats.feasible as f64 * grid.cell_volume()
    }

    /// A summary for provenance: facets, vertices, volume and its ratio to the feasible volume.
    #[must_use]
    pub fn summary_json(&self, grid: &Grid) -> serde_json::Value {
        let fv = self.feasible_volume(grid);
        serde_json::json!({
            "facets": self.rows.len(),
            "vertices": self.vertices.len(),
            "volume": self.volume,
            "feasible_volume": fv,
            "volume_ratio": if fv > 0.0 { self.volume / fv } else { 0.0 },
        })
    }

    /// The polytope file: rows, the home point as `interior_point`, and `provenance`.
    #[must_use]
    pub fn to_file(
        &self,
        grid: &Grid,
        name: &str,
        provenance: serde_json::Value,
    ) -> qpgen::model::PolytopeFile {
        polytope_file(grid, name, &self.rows, &self.home, provenance)
    }

    /// The provenance record of a construction: the tool, the command, the grid, epsilon, the
    /// counts and the result.
    #[must_use]
    pub fn provenance(&self, grid: &Grid, grid_file: &str, command: &str) -> serde_json::Value {
        let s = &self.stats;
        serde_json::json!({
            "tool": format!("qpgen-workspace {} inner-approx", env!("CARGO_PKG_VERSION")),
            "command": command,
            "method": "Algorithm 1 (convex estimate of the feasible workspace): grow the hull of the home point by the nearest feasible grid points, dropping every point whose hull with it meets a forbidden cell (cells are open boxes of edge epsilon)",
            "grid": {
                "file": grid_file,
                "form": grid.form.name(),
                "shape": grid.dims,
                "lower": grid.lower,
                "upper": grid.upper(),
                "home": self.home,
                "start": self.start,
                "provenance": grid.provenance,
            },
            "epsilon": grid.step,
            "counts": {
                "feasible": s.feasible,
                "forbidden": s.forbidden,
                "unknown": s.unknown,
                "added": s.added,
                "absorbed": s.absorbed,
                "used": s.added + s.absorbed,
                "rejected": s.rejected,
                "rounds": s.rounds,
                "cell_tests": s.cell_tests,
            },
            "result": self.summary_json(grid),
        })
    }
}

/// A polytope file for `rows` in the grid's variables, with `home` as `interior_point`.
#[must_use]
pub fn polytope_file(
    grid: &Grid,
    name: &str,
    rows: &[(Vec<f64>, f64)],
    home: &[f64],
    provenance: serde_json::Value,
) -> qpgen::model::PolytopeFile {
    qpgen::model::PolytopeFile {
        version: Some(qpgen::model::FORMAT_VERSION),
        name: Some(name.to_string()),
        notes: Some(format!(
            "convex inner approximation of the feasible points of a labelled grid ({} facets), free of the forbidden cells",
            rows.len()
        )),
        variables: Some(grid.variables.clone()),
        unit: grid.unit.clone(),
        a: Some(rows.iter().map(|r| r.0.clone()).collect()),
        b: Some(rows.iter().map(|r| r.1).collect()),
        interior_point: Some(home.to_vec()),
        provenance: Some(provenance),
        ..qpgen::model::PolytopeFile::default()
    }
}

/// A polytope file as JSON text: one row of `A` per line, the rest as `serde_json` writes it.
/// Deterministic: the same file gives the same bytes.
#[must_use]
pub fn polytope_json(file: &qpgen::model::PolytopeFile) -> String {
    let value = serde_json::to_value(file).unwrap_or(serde_json::Value::Null);
    let serde_json::Value::Object(map) = value else {
        return String::new();
    };
    // The order of the struct (as in the example files), not serde_json's sorted map order.
    let order = [
        "version",
        "name",
        "notes",
        "variables",
        "unit",
        "interior_point",
        "weights",
        "A",
        "b",
        "vertices",
        "provenance",
    ];
    let fields: Vec<(&str, &serde_json::Value)> = order
        .iter()
        .filter_map(|&k| map.get(k).map(|v| (k, v)))
        .collect();
    let mut out = String::from("{\n");
    let count = fields.len();
    for (i, (key, v)) in fields.into_iter().enumerate() {
        let key_text = serde_json::to_string(key).unwrap_or_default();
        let body = match (key, v) {
            ("A" | "vertices", serde_json::Value::Array(rows)) => {
                let lines: Vec<String> =
                    rows.iter().map(|r| format!("    {}", compact(r))).collect();
                format!("[\n{}\n  ]", lines.join(",\n"))
            }
            ("provenance", _) => serde_json::to_string_pretty(v)
                .unwrap_or_default()
                .replace('\n', "\n  "),
            _ => compact(v),
        };
        let _ = write!(out, "  {key_text}: {body}");
        out.push_str(if i + 1 < count { ",\n" } else { "\n" });
    }
    out.push_str("}\n");
    out
}

/// JSON on one line with a space after each comma.
fn compact(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Array(items) => {
            let parts: Vec<String> = items.iter().map(compact).collect();
            format!("[{}]", parts.join(", "))
        }
        other => serde_json::to_string(other).unwrap_or_default(),
    }
}
