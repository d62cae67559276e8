//! Fewer facets and more volume: a local search over polytopes `{x : a_k . x <= b_k}` with at
//! most `N` facets that meet no forbidden cell of a grid, lie in its box and keep the home point
//! inside (`qpgen-workspace inner-approx --max-facets N`).
//!
//! The hull from Algorithm 1 has its facets through grid points, and its growth stops where a
//! whole face is blocked. This search starts from it and repeats three moves, each keeping the
//! polytope free of forbidden cells exactly:
//!
//! * **push**: raise one offset `b_k` as far as it goes. For each forbidden cell `C` that the
//!   polytope without facet `k` meets, the facet may rise until `min {a_k . x : x in C, the other
//!   inequalities}` (attained at a vertex of the intersection:
//!   [`min_over_box_and_polytope`]); the least of these over the cells near the facet, and over
//!   the outside of the grid box, is the new offset. Cells touch, never overlap.
//! * **merge** (while there are more than `N` facets): replace two neighbouring facets by one
//!   with their area-weighted normal, pushed as far as it goes; the merge losing least volume is
//!   taken.
//! * **turn**: tilt one normal by an angle (halved when no tilt helps), push it, then push every
//!   facet; kept when the volume grows.
//!
//! The result is checked again by [`crate::inner_approx::verify`] before it is written.

use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use crate::box_intersect::min_over_box_and_polytope;
use crate::grid::{Grid, Label, CELL_SHRINK};
use qpgen::math::geometry;

/// One inequality `a . x <= b`.
type Row = (Vec<f64>, f64);

/// The offsets are set this much (times the box size) below the exact touching value.
const MARGIN_REL: f64 = 1e-9;
/// A move is kept when it grows the volume by more than this (relative).
const GAIN_REL: f64 = 1e-7;
/// Largest tilt tried, in degrees.
const MAX_TURN_DEG: f64 = 8.0;
/// Smallest tilt tried, in degrees.
const MIN_TURN_DEG: f64 = 0.25;

/// What [`reduce`] produced.
#[derive(Clone, Debug, PartialEq)]
pub struct Reduced {
    /// Facets `a . x <= b` with unit `a`, sorted by normal.
    pub rows: Vec<Row>,
    /// Vertices, sorted.
    pub vertices: Vec<Vec<f64>>,
    /// Volume (area in 2D).
    pub volume: f64,
    /// Merges done.
    pub merges: usize,
    /// Tilts kept.
    pub turns: usize,
    /// Push sweeps done.
    pub sweeps: usize,
    /// Tilts tried.
    pub trials: usize,
    /// Whether the search stopped at the time limit (then the result depends on the speed of
    /// the machine; otherwise it is deterministic).
    pub timed_out: bool,
}

/// Options of [`reduce`].
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// At most this many facets.
    pub max_facets: usize,
    /// At most this many tilts are tried (deterministic budget).
    pub max_trials: usize,
    /// A safety stop: the tilt search also ends after this long (the result is valid whenever
    /// it stops, but no longer reproducible).
    pub time_limit: Duration,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            max_facets: 28,
            max_trials: 20_000,
            time_limit: Duration::from_secs(300),
        }
    }
}

/// Why [`reduce`] could not run.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// Fewer facets than a bounded polytope needs.
    #[error("--max-facets must be at least {min} for {n} variables")]
    TooFewFacets {
        /// The least number.
        min: usize,
        /// Variables.
        n: usize,
    },
    /// The search needs 2 or 3 variables and vertex enumeration.
    #[error("facet reduction supports 2 or 3 variables and at most 300 facets")]
    Unsupported,
    /// The start polytope is not usable.
    #[error("facet reduction could not start: {0}")]
    Start(&'static str),
}

/// Searches for a polytope with at most `options.max_facets` facets, free of the forbidden
/// cells of `grid`, inside its box, with `home` strictly inside, starting from `rows` (such a
/// polytope, e.g. from Algorithm 1). Deterministic: the moves are tried in a fixed order.
///
/// # Errors
/// See [`Error`].
#[allow(clippy::too_many_lines)]
pub fn reduce(
    grid: &Grid,
    rows: &[Row],
    home: &[f64],
    options: &Options,
) -> Result<Reduced, Error> {
    let n = grid.dim();
    if !(n == 2 || n == 3) || rows.len() > 300 {
        return Err(Error::Unsupported);
    }
    if options.max_facets < n + 1 {
        return Err(Error::TooFewFacets { min: n + 1, n });
    }
    let fit = Fitter::new(grid, home);
    let mut q: Vec<Row> = rows.to_vec();
    let mut vol = fit.volume(&q).ok_or(Error::Start("no volume"))?;
    let mut out = Reduced {
        rows: Vec::new(),
        vertices: Vec::new(),
        volume: 0.0,
        merges: 0,
        turns: 0,
        sweeps: 0,
        trials: 0,
        timed_out: false,
    };
    let started = Instant::now();
    fit.sweep(&mut q, &mut out.sweeps);
    vol = fit.volume(&q).unwrap_or(vol);
    // Merges.
    while q.len() > options.max_facets {
        let Some((next, v)) = fit.best_merge(&q) else {
            return Err(Error::Start("no valid merge"));
        };
        q = next;
        vol = v;
        out.merges += 1;
        fit.sweep(&mut q, &mut out.sweeps);
        vol = fit.volume(&q).unwrap_or(vol);
    }
    // Tilts.
    let mut angle = MAX_TURN_DEG;
    'search: while angle >= MIN_TURN_DEG {
        let mut improved = false;
        for k in 0..q.len() {
            for dir in 0..2 * (n - 1) {
                if out.trials >= options.max_trials {
                    break 'search;
                }
                if started.elapsed() >= options.time_limit {
                    out.timed_out = true;
                    break 'search;
                }
                out.trials += 1;
                let Some(a) = tilt(&q[k].0, dir, angle.to_radians()) else {
                    continue;
                };
                let mut trial = q.clone();
                let others: Vec<Row> = without(&trial, k);
                let Some(b) = fit.max_offset(&others, &a) else {
                    continue;
                };
                trial[k] = (a, b);
                if !fit.home_inside(&trial) {
                    continue;
                }
                if let Some(v) = fit.volume(&trial) {
                    if v > vol * (1.0 + GAIN_REL) {
                        q = trial;
                        vol = v;
                        out.turns += 1;
                        improved = true;
                        break;
                    }
                }
            }
        }
        if improved {
            fit.sweep(&mut q, &mut out.sweeps);
            vol = fit.volume(&q).unwrap_or(vol);
        } else {
            angle *= 0.5;
        }
    }
    let q = fit.drop_redundant(&q);
    let mut rows: Vec<Row> = q
        .into_iter()
        .map(|(a, b)| (a.iter().map(|v| v + 0.0).collect(), b + 0.0))
        .collect();
    rows.sort_by(|x, y| {
        x.0.iter()
            .zip(&y.0)
            .map(|(p, q)| p.total_cmp(q))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let (normals, offsets): (Vec<Vec<f64>>, Vec<f64>) = rows.iter().cloned().unzip();
    let mut vertices = geometry::vertices(&normals, &offsets, home).unwrap_or_default();
    vertices.sort_by(|x, y| {
        x.iter()
            .zip(y)
            .map(|(p, q)| p.total_cmp(q))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    out.volume = geometry::volume(&normals, &offsets, home, &vertices).unwrap_or(vol);
    out.vertices = vertices;
    out.rows = rows;
    Ok(out)
}

/// `a` tilted by `angle` towards the `dir`-th of `+-t1, +-t2` (a tangent basis), normalised.
#[allow(clippy::many_single_char_names)]
fn tilt(a: &[f64], dir: usize, angle: f64) -> Option<Vec<f64>> {
    let n = a.len();
    let basis = tangent_basis(a);
    let t = basis.get(dir / 2)?;
    let s = if dir % 2 == 0 { 1.0 } else { -1.0 };
    let (c, sn) = (angle.cos(), angle.sin());
    let v: Vec<f64> = (0..n).map(|k| c * a[k] + s * sn * t[k]).collect();
    let len = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    Some(v.iter().map(|x| x / len).collect())
}

/// An orthonormal basis of the plane orthogonal to the unit vector `a` (2 or 3 dimensions).
#[allow(clippy::many_single_char_names)]
fn tangent_basis(a: &[f64]) -> Vec<Vec<f64>> {
    if a.len() == 2 {
        return vec![vec![-a[1], a[0]]];
    }
    // The coordinate axis least aligned with a.
    let k = (0..3)
        .min_by(|&i, &j| a[i].abs().total_cmp(&a[j].abs()))
        .unwrap_or(0);
    let mut e = [0.0; 3];
    e[k] = 1.0;
    let d: f64 = (0..3).map(|i| e[i] * a[i]).sum();
    let mut t1: Vec<f64> = (0..3).map(|i| e[i] - d * a[i]).collect();
    let l = t1.iter().map(|x| x * x).sum::<f64>().sqrt();
    for x in &mut t1 {
        *x /= l;
    }
    let t2 = vec![
        a[1] * t1[2] - a[2] * t1[1],
        a[2] * t1[0] - a[0] * t1[2],
        a[0] * t1[1] - a[1] * t1[0],
    ];
    vec![t1, t2]
}

fn without(q: &[Row], k: usize) -> Vec<Row> {
    q.iter()
        .enumerate()
        .filter(|(i, _)| *i != k)
        .map(|(_, r)| r.clone())
        .collect()
}

struct Fitter<'g> {
    grid: &'g Grid,
    n: usize,
    home: Vec<f64>,
    half: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    size: f64,
}

impl<'g> Fitter<'g> {
    fn new(grid: &'g Grid, home: &[f64]) -> Self {
        let upper = grid.upper();
        let size = grid
            .lower
            .iter()
            .zip(&upper)
            .map(|(l, u)| u - l)
            .fold(0.0, f64::max)
            .max(1.0);
        Fitter {
            grid,
            n: grid.dim(),
            home: home.to_vec(),
            // Cells as in the construction and the verification: shrunk by CELL_SHRINK, so
            // that cells the polytope only touches do not stop a facet.
            half: grid
                .step
                .iter()
                .map(|s| 0.5 * s * (1.0 - CELL_SHRINK))
                .collect(),
            lower: grid.lower.clone(),
            upper,
            size,
        }
    }

    fn volume(&self, q: &[Row]) -> Option<f64> {
        let (a, b): (Vec<Vec<f64>>, Vec<f64>) = q.iter().cloned().unzip();
        let vs = geometry::vertices(&a, &b, &self.home)?;
        geometry::volume(&a, &b, &self.home, &vs)
    }

    fn home_inside(&self, q: &[Row]) -> bool {
        q.iter().all(|(a, b)| {
            b - a.iter().zip(&self.home).map(|(x, y)| x * y).sum::<f64>() > 1e-6 * self.size
        })
    }

    /// Raises every offset as far as it goes, in order, until nothing moves.
    fn sweep(&self, q: &mut [Row], sweeps: &mut usize) {
        for _ in 0..50 {
            *sweeps += 1;
            let mut moved = false;
            for k in 0..q.len() {
                let others = without(q, k);
                if let Some(b) = self.max_offset(&others, &q[k].0) {
                    if b > q[k].1 + 1e-7 * self.size {
                        q[k].1 = b;
                        moved = true;
                    }
                }
            }
            if !moved {
                break;
            }
        }
    }

    /// The largest offset `b` (less a margin) such that `others` with `a . x <= b` meets no
    /// forbidden cell and stays in the grid box; `None` when that leaves the home point outside
    /// or cannot be computed. Exact whatever the current offset: every cell that meets `others`
    /// beyond the home point (along `a`) gives the value of `a . x` at which the polytope would
    /// start to enter it.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_precision_loss
    )]
    fn max_offset(&self, others: &[Row], a: &[f64]) -> Option<f64> {
        let n = self.n;
        let floor: f64 = a.iter().zip(&self.home).map(|(x, y)| x * y).sum();
        // The region beyond the home point, within the others and a cell around the box.
        let mut rows: Vec<Row> = others.to_vec();
        rows.push((a.iter().map(|x| -x).collect(), -floor));
        for k in 0..n {
            let mut e = vec![0.0; n];
            e[k] = 1.0;
            rows.push((e.clone(), self.upper[k] + self.grid.step[k]));
            e[k] = -1.0;
            rows.push((e, -(self.lower[k] - self.grid.step[k])));
        }
        let (rn, rb): (Vec<Vec<f64>>, Vec<f64>) = rows.into_iter().unzip();
        let verts = geometry::vertices(&rn, &rb, &self.home)?;
        if verts.is_empty() {
            return None;
        }
        let (on, ob): (Vec<Vec<f64>>, Vec<f64>) = others.iter().cloned().unzip();
        let mut best = f64::INFINITY;
        // Outside the grid box: one slab per side.
        let big = 4.0 * self.size;
        for k in 0..n {
            for up in [true, false] {
                let mut lo: Vec<f64> = self.lower.iter().map(|l| l - big).collect();
                let mut hi: Vec<f64> = self.upper.iter().map(|u| u + big).collect();
                let tol = 0.5 * CELL_SHRINK * self.grid.step[k];
                if up {
                    lo[k] = self.upper[k] + tol;
                } else {
                    hi[k] = self.lower[k] - tol;
                }
                if let Some(t) = min_over_box_and_polytope(&on, &ob, &verts, &lo, &hi, a) {
                    best = best.min(t);
                }
            }
        }
        // Forbidden cells in the bounding box of the region.
        let mut ranges = Vec::with_capacity(n);
        for k in 0..n {
            let lo = verts.iter().map(|v| v[k]).fold(f64::INFINITY, f64::min);
            let hi = verts.iter().map(|v| v[k]).fold(f64::NEG_INFINITY, f64::max);
            let il = ((lo - self.half[k] - self.lower[k]) / self.grid.step[k])
                .floor()
                .max(0.0);
            let ih = ((hi + self.half[k] - self.lower[k]) / self.grid.step[k])
                .ceil()
                .min((self.grid.dims[k] - 1) as f64);
            if il > ih {
                ranges.clear();
                break;
            }
            ranges.push((il as usize, ih as usize));
        }
        if ranges.len() == n {
            let mut lo = vec![0.0; n];
            let mut hi = vec![0.0; n];
            self.grid.visit_box(&ranges, |flat, idx| {
                if self.grid.labels[flat] == Label::Forbidden {
                    for k in 0..n {
                        let c = self.lower[k] + idx[k] as f64 * self.grid.step[k];
                        lo[k] = c - self.half[k];
                        hi[k] = c + self.half[k];
                    }
                    // Only cells the facet could reach before `best` and the others do not
                    // exclude on their own.
                    let min_a: f64 = (0..n).map(|k| (a[k] * lo[k]).min(a[k] * hi[k])).sum();
                    let excluded = || {
                        on.iter().zip(&ob).any(|(r, b)| {
                            (0..n)
                                .map(|k| (r[k] * lo[k]).min(r[k] * hi[k]))
                                .sum::<f64>()
                                > *b
                        })
                    };
                    if min_a < best && !excluded() {
                        if let Some(t) = min_over_box_and_polytope(&on, &ob, &verts, &lo, &hi, a) {
                            best = best.min(t);
                        }
                    }
                }
                ControlFlow::<()>::Continue(())
            });
        }
        // Below the shrunk cell's value by the shrink along a: the true cell is not entered
        // where the contact is a proper one.
        let shrink: f64 = (0..n)
            .map(|k| a[k].abs() * 0.5 * CELL_SHRINK * self.grid.step[k])
            .sum();
        let b = best - shrink - MARGIN_REL * self.size;
        (best.is_finite() && b > floor + 1e-6 * self.size).then_some(b)
    }

    /// The rows without those that touch the polytope in fewer than `n` vertices (redundant).
    fn drop_redundant(&self, q: &[Row]) -> Vec<Row> {
        let (a, b): (Vec<Vec<f64>>, Vec<f64>) = q.iter().cloned().unzip();
        let Some(vs) = geometry::vertices(&a, &b, &self.home) else {
            return q.to_vec();
        };
        let tol = 1e-7 * self.size;
        q.iter()
            .filter(|(r, o)| {
                vs.iter()
                    .filter(|v| {
                        (o - r.iter().zip(v.iter()).map(|(x, y)| x * y).sum::<f64>()).abs() <= tol
                    })
                    .count()
                    >= self.n
            })
            .cloned()
            .collect()
    }

    /// The merge of two neighbouring facets that keeps the most volume.
    #[allow(clippy::many_single_char_names)]
    fn best_merge(&self, q: &[Row]) -> Option<(Vec<Row>, f64)> {
        let (a, b): (Vec<Vec<f64>>, Vec<f64>) = q.iter().cloned().unzip();
        let vs = geometry::vertices(&a, &b, &self.home)?;
        let tol = 1e-7 * self.size;
        let active: Vec<Vec<usize>> = vs
            .iter()
            .map(|v| {
                (0..q.len())
                    .filter(|&i| {
                        (b[i] - a[i].iter().zip(v).map(|(x, y)| x * y).sum::<f64>()).abs() <= tol
                    })
                    .collect()
            })
            .collect();
        let areas: Vec<f64> = (0..q.len())
            .map(|i| facet_area(&a[i], &vs, &active, i))
            .collect();
        // Neighbours: facets sharing n - 1 vertices.
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for i in 0..q.len() {
            for j in i + 1..q.len() {
                let shared = active
                    .iter()
                    .filter(|act| act.contains(&i) && act.contains(&j))
                    .count();
                if shared + 1 >= self.n {
                    let cos: f64 = a[i].iter().zip(&a[j]).map(|(x, y)| x * y).sum();
                    pairs.push((-cos, i, j));
                }
            }
        }
        pairs.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
        let mut best: Option<(Vec<Row>, f64)> = None;
        for &(_, i, j) in pairs.iter().take(24) {
            let w = (areas[i], areas[j]);
            let mut m: Vec<f64> = (0..self.n).map(|k| w.0 * a[i][k] + w.1 * a[j][k]).collect();
            let len = m.iter().map(|x| x * x).sum::<f64>().sqrt();
            if len <= 0.0 {
                continue;
            }
            for x in &mut m {
                *x /= len;
            }
            let others: Vec<Row> = q
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != i && *k != j)
                .map(|(_, r)| r.clone())
                .collect();
            let Some(bm) = self.max_offset(&others, &m) else {
                continue;
            };
            let mut trial = others;
            trial.push((m, bm));
            if !self.home_inside(&trial) {
                continue;
            }
            let Some(v) = self.volume(&trial) else {
                continue;
            };
            if best.as_ref().is_none_or(|(_, bv)| v > *bv) {
                best = Some((trial, v));
            }
        }
        best
    }
}

/// Area of facet `i` (length in 2D) from the vertices active on it.
#[allow(clippy::many_single_char_names, clippy::cast_precision_loss)]
fn facet_area(a: &[f64], vs: &[Vec<f64>], active: &[Vec<usize>], i: usize) -> f64 {
    let pts: Vec<&Vec<f64>> = vs
        .iter()
        .zip(active)
        .filter(|(_, act)| act.contains(&i))
        .map(|(v, _)| v)
        .collect();
    if pts.len() < 2 {
        return 0.0;
    }
    if a.len() == 2 {
        let mut best = 0.0_f64;
        for p in &pts {
            for q in &pts {
                best = best.max(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt());
            }
        }
        return best;
    }
    let c: Vec<f64> = (0..3)
        .map(|k| pts.iter().map(|p| p[k]).sum::<f64>() / pts.len() as f64)
        .collect();
    let basis = tangent_basis(a);
    let mut ang: Vec<(f64, f64, f64)> = pts
        .iter()
        .map(|p| {
            let d: Vec<f64> = (0..3).map(|k| p[k] - c[k]).collect();
            let x: f64 = d.iter().zip(&basis[0]).map(|(u, v)| u * v).sum();
            let y: f64 = d.iter().zip(&basis[1]).map(|(u, v)| u * v).sum();
            (y.atan2(x), x, y)
        })
        .collect();
    ang.sort_by(|p, q| p.0.total_cmp(&q.0));
    let m = ang.len();
    (0..m)
        .map(|t| {
            let (p, q) = (ang[t], ang[(t + 1) % m]);
            p.1 * q.2 - p.2 * q.1
        })
        .sum::<f64>()
        .abs()
        * 0.5
}
