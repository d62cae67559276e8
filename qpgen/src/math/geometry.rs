//! Vertex enumeration, volume and convex hulls of small polytopes.
//!
//! Plain `f64` arithmetic with explicit, scale-relative tolerances. Every function returns its
//! results in a deterministic order and none of them panics on inputs of inconsistent shape
//! (they return `None`, an error or an empty result instead).

use std::cmp::Ordering;
use std::collections::{HashMap, HashSet};

use super::dense;

/// Why a convex hull could not be computed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum HullError {
    /// The points do not span the space (the hull has an empty interior).
    Flat,
    /// Too many points (or facets) for the hull's work limit; the message says which limit.
    TooLarge(String),
}

/// Most point-plane tests [`hull_from_vertices`] performs before it gives up with
/// [`HullError::TooLarge`].
pub const HULL_WORK_LIMIT: u64 = 200_000_000;

/// Points closer than this (times the bounding-box diameter) are one point in the hull.
const DEDUPE_REL: f64 = 1e-12;
/// Rank and point-on-plane tolerance of the hull, times the bounding-box diameter.
const HULL_TOL_REL: f64 = 1e-10;
/// Two hull facets are the same when normals and offsets agree to this (offsets relative to
/// the bounding-box diameter).
const SAME_FACET_REL: f64 = 1e-9;
/// Feasibility and activity tolerance of [`vertices`], times `1 + max slack at the interior`.
const VERTEX_TOL_REL: f64 = 1e-9;
/// A pivot at most this times the largest entry makes an `n x n` system singular
/// ([`dense::Lu::new`]).
const PIVOT_REL: f64 = 1e-10;

// ---------------------------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------------------------

/// Facets `(a, b)` with `a . x <= b` of the convex hull of `points` (all vectors of one length
/// `n >= 1`, finite; the caller has checked this).
///
/// Every facet of the hull is present exactly once, with a unit normal `a` and the offset
/// `b = max_j a . points[j]`, so no row cuts the hull. Rows are sorted lexicographically by
/// normal, then offset. For `n = 1` the rows are `[-1] . x <= -min` and `[1] . x <= max`.
///
/// Points closer than `1e-12` times the bounding-box diameter are merged; points within
/// `1e-10` times the diameter of a facet's plane lie on that facet.
///
/// The hull is computed by gift wrapping rather than by trying all `n`-subsets of points: one
/// facet is found by rotating a supporting plane, then the plane of each facet is rotated about
/// each of its ridges to reach the neighbouring facet. A simplex facet's ridges are its
/// `(n-1)`-subsets; other facets' ridges are the facets of their own point sets, found
/// recursively one dimension lower (each face's hull once, memoised). The work is
/// output-sensitive, about `3 * #points` point-plane tests (`O(n)` each) per (facet, ridge)
/// pair plus the recursive hulls, and non-simplicial facets (a cube's squares) come out whole.
/// For example the 64 vertices of a 6-cube take about 5e5 tests, not `C(64, 6) * 64 = 4.8e9`.
///
/// # Errors
/// [`HullError::Flat`] when there are fewer than `n + 1` distinct points or they are affinely
/// dependent (rank tolerance `1e-10` of the bounding-box diameter); also, defensively, for an
/// empty list, `n = 0`, rows of different lengths or non-finite entries.
/// [`HullError::TooLarge`] after more than [`HULL_WORK_LIMIT`] point-plane tests (evaluations
/// of `a . p` against a candidate plane, counted over all recursion levels); the message reads
/// "more than 2e8 point-plane tests; reduce the vertex list or give A and b".
pub fn hull_from_vertices(points: &[Vec<f64>]) -> Result<Vec<(Vec<f64>, f64)>, HullError> {
    hull_with_limit(points, HULL_WORK_LIMIT)
}

/// Vertices of `{x : normals[i] . x <= offsets[i]}`.
///
/// The rows are expected unit-normalised and the polytope bounded and full-dimensional, with
/// `interior` a strictly interior point. Points are feasible within `tol = 1e-9 * scale` (with
/// `scale = 1 + max_i |offsets[i] - normals[i] . interior|`); the result has no two points
/// closer than `tol` and is sorted lexicographically.
///
/// The enumeration is output-sensitive, by polar duality: with the slacks
/// `o_i = offsets[i] - normals[i] . c > 0` at an interior point `c`, the vertices of the
/// polytope are in one-to-one correspondence with the facets of the hull of the dual points
/// `normals[i] / o_i` (a facet `u . d <= h` is the vertex `c + u / h`; the rows on it are the
/// rows tight there). That hull is computed by the gift wrapping of [`hull_from_vertices`],
/// whose cost grows with the number of facets found, not with `C(m, n)`; duplicate and
/// redundant rows are dual points on or inside the hull and cost nothing, and a degenerate
/// vertex (more than `n` tight rows) is one non-simplicial dual facet. Each vertex is then
/// computed from its tight rows: the first `n` of them (in row order) that form a regular
/// system (LU with partial pivoting; pivot tolerance `1e-10` times the largest entry) and
/// give a feasible point. When `interior` is not strictly interior, the Chebyshev centre (an
/// LP) is used as `c` instead.
///
/// Returns `None` when the shapes are inconsistent (`interior` empty,
/// `offsets.len() != normals.len()`, or a row whose length is not `interior.len()`), when the
/// polytope is unbounded, empty or flat, or when the dual hull exceeds [`HULL_WORK_LIMIT`].
#[must_use]
pub fn vertices(normals: &[Vec<f64>], offsets: &[f64], interior: &[f64]) -> Option<Vec<Vec<f64>>> {
    Some(
        vertices_with_rows(normals, offsets, interior)?
            .into_iter()
            .map(|(x, _)| x)
            .collect(),
    )
}

/// [`vertices`] together with the rows tight at each vertex (slack at most the tolerance of
/// [`vertices`], increasing row indices); sorted lexicographically by vertex.
#[must_use]
pub fn vertices_with_rows(
    normals: &[Vec<f64>],
    offsets: &[f64],
    interior: &[f64],
) -> Option<Vec<(Vec<f64>, Vec<usize>)>> {
    if !shapes_ok(normals, offsets, interior) {
        return None;
    }
    let n = interior.len();
    let m = normals.len();
    if m <= n
        || normals
            .iter()
            .flatten()
            .chain(offsets)
            .any(|v| !v.is_finite())
    {
        // Fewer than n + 1 rows bound nothing; non-finite data has no vertices we can trust.
        return None;
    }
    let tol = vertex_tol(normals, offsets, interior);
    let slack = |c: &[f64]| -> Vec<f64> {
        normals
            .iter()
            .zip(offsets)
            .map(|(a, &b)| b - dot(a, c))
            .collect()
    };
    let mut centre = interior.to_vec();
    let mut slacks = slack(&centre);
    if slacks.iter().any(|&o| !above(o, tol)) {
        centre = chebyshev_centre(normals, offsets)?;
        slacks = slack(&centre);
        if slacks.iter().any(|&o| !above(o, 0.0)) {
            return None;
        }
    }
    let dual: Vec<Vec<f64>> = normals
        .iter()
        .zip(&slacks)
        .map(|(a, &o)| a.iter().map(|v| v / o).collect())
        .collect();
    let facets = hull_with_limit(&dual, HULL_WORK_LIMIT).ok()?;
    // The origin is strictly inside the dual hull exactly when the polytope is bounded.
    let diam = dual.iter().map(|d| norm(d)).fold(0.0_f64, f64::max);
    let on_facet = HULL_TOL_REL * 2.0 * diam;
    if facets.iter().any(|(_, h)| !above(*h, on_facet)) {
        return None;
    }
    let mut found: Vec<(Vec<f64>, Vec<usize>)> = Vec::with_capacity(facets.len());
    for (u, h) in &facets {
        // The rows on this dual facet are the rows tight at the vertex (an indexed loop: this
        // runs over every row for every vertex).
        let mut rows: Vec<usize> = Vec::new();
        let mut i = 0;
        while i < m {
            if h - dot(u, &dual[i]) <= on_facet {
                rows.push(i);
            }
            i += 1;
        }
        let guess: Vec<f64> = centre.iter().zip(u).map(|(c, v)| c + v / h).collect();
        let x = vertex_from_rows(normals, offsets, &rows, tol).unwrap_or(guess);
        if !x.iter().all(|v| v.is_finite()) {
            return None;
        }
        let mut tight: Vec<usize> = Vec::new();
        let mut i = 0;
        while i < m {
            if offsets[i] - dot(&normals[i], &x) <= tol {
                tight.push(i);
            }
            i += 1;
        }
        found.push((x, tight));
    }
    found.sort_by(|a, b| lex_cmp(&a.0, &b.0));
    // Facets found twice at the tolerance's edge would give the same vertex twice.
    let mut kept: Vec<(Vec<f64>, Vec<usize>)> = Vec::with_capacity(found.len());
    for v in found {
        let duplicate = kept
            .iter()
            .rev()
            .take_while(|k| v.0[0] - k.0[0] <= tol)
            .any(|k| dist(&k.0, &v.0) < tol);
        if !duplicate {
            kept.push(v);
        }
    }
    Some(kept)
}

/// Most `n`-subsets of a degenerate vertex's tight rows tried before falling back to the
/// vertex read off the dual facet.
const VERTEX_SUBSET_TRIES: usize = 64;

/// The vertex where the rows `rows` (sorted) are tight: the solution of the first `n`-subset of
/// them (in lexicographic order) that is regular and feasible within `tol`.
fn vertex_from_rows(
    normals: &[Vec<f64>],
    offsets: &[f64],
    rows: &[usize],
    tol: f64,
) -> Option<Vec<f64>> {
    let n = normals.first().map_or(0, Vec::len);
    if rows.len() < n || n == 0 {
        return None;
    }
    let mut idx: Vec<usize> = (0..n).collect();
    for _ in 0..VERTEX_SUBSET_TRIES {
        let chosen: Vec<usize> = idx.iter().map(|&k| rows[k]).collect();
        if let Some(x) = solve_rows(normals, offsets, &chosen) {
            let feasible = x.iter().all(|v| v.is_finite())
                && normals
                    .iter()
                    .zip(offsets)
                    .all(|(a, &b)| dot(a, &x) - b <= tol);
            if feasible {
                return Some(x);
            }
        }
        if !next_combination(&mut idx, rows.len()) {
            break;
        }
    }
    None
}

/// Solves `normals[i] . x = offsets[i]` for the `n` rows `chosen`; `None` when a pivot is at
/// most [`PIVOT_REL`] times the largest entry ([`dense::solve`]).
fn solve_rows(normals: &[Vec<f64>], offsets: &[f64], chosen: &[usize]) -> Option<Vec<f64>> {
    let rows = chosen
        .iter()
        .map(|&i| Some((normals.get(i)?.as_slice(), *offsets.get(i)?)))
        .collect::<Option<Vec<_>>>()?;
    dense::solve(rows, PIVOT_REL)
}

/// The centre of the largest ball in `{x : normals[i] . x <= offsets[i]}` (radius at most 1 to
/// keep the LP bounded), if the ball has a positive radius.
fn chebyshev_centre(normals: &[Vec<f64>], offsets: &[f64]) -> Option<Vec<f64>> {
    let n = normals.first()?.len();
    let mut rows: Vec<Vec<f64>> = normals
        .iter()
        .map(|a| {
            let mut r = a.clone();
            r.push(norm(a));
            r
        })
        .collect();
    let mut rhs = offsets.to_vec();
    let mut cap = vec![0.0; n + 1];
    cap[n] = 1.0;
    rows.push(cap);
    rhs.push(1.0);
    let mut c = vec![0.0; n + 1];
    c[n] = 1.0;
    match super::lp::maximize(&c, &rows, &rhs) {
        super::lp::LpOutcome::Optimal { mut x, value } if value > 0.0 => {
            x.truncate(n);
            Some(x)
        }
        _ => None,
    }
}

/// Volume (length for `n = 1`, area for `n = 2`) of `{x : normals[i] . x <= offsets[i]}` for
/// `n <= 3`, from its `vertices` (as returned by [`vertices`]).
///
/// * `n = 1`: `max - min` of the vertices.
/// * `n = 2`: the shoelace formula on the vertices sorted by angle around their centroid.
/// * `n = 3`: the sum over rows of `area(facet) * height / 3`, where `height` is the distance
///   of `interior` from the row's plane and the facet's vertices are those with slack at most
///   `tol` (the tolerance of [`vertices`]), ordered by angle around their centroid in the
///   facet plane. Rows touching fewer than 3 vertices contribute 0; a row repeating an earlier
///   one (same direction and offset) is counted once.
///
/// Returns `None` for `n > 3`, `n = 0`, or inconsistent shapes (see [`vertices`], and every
/// vertex must have length `n`). Fewer vertices than a polytope of that dimension needs give 0.
#[must_use]
pub fn volume(
    normals: &[Vec<f64>],
    offsets: &[f64],
    interior: &[f64],
    vertices: &[Vec<f64>],
) -> Option<f64> {
    let n = interior.len();
    if !shapes_ok(normals, offsets, interior) || vertices.iter().any(|v| v.len() != n) {
        return None;
    }
    match n {
        1 => {
            let lo = vertices.iter().map(|v| v[0]).fold(f64::INFINITY, f64::min);
            let hi = vertices
                .iter()
                .map(|v| v[0])
                .fold(f64::NEG_INFINITY, f64::max);
            Some(if hi > lo { hi - lo } else { 0.0 })
        }
        2 => {
            let coords: Vec<(f64, f64)> = vertices.iter().map(|v| (v[0], v[1])).collect();
            Some(polygon_area(&coords))
        }
        3 => {
            let tol = vertex_tol(normals, offsets, interior);
            let mut total = 0.0;
            for (i, (a, &b)) in normals.iter().zip(offsets).enumerate() {
                let len = norm(a);
                if len <= 0.0 || !len.is_finite() {
                    continue;
                }
                let repeated = normals[..i]
                    .iter()
                    .zip(offsets)
                    .any(|(a2, &b2)| same_row(a, b, a2, b2, tol));
                if repeated {
                    continue;
                }
                let face: Vec<&Vec<f64>> =
                    vertices.iter().filter(|v| b - dot(a, v) <= tol).collect();
                if face.len() < 3 {
                    continue;
                }
                let unit: Vec<f64> = a.iter().map(|v| v / len).collect();
                let height = (b - dot(a, interior)) / len;
                total += planar_area(&face, &unit) * height / 3.0;
            }
            Some(total)
        }
        _ => None,
    }
}

/// For each vertex, how many rows are active there (slack `offsets[i] - normals[i] . v` at
/// most `tol`, the same tolerance as [`vertices`]).
///
/// Used to report degenerate vertices (more than `n` active rows). Rows or vertices of the
/// wrong length are compared over their common prefix; the result always has one entry per
/// vertex.
#[must_use]
pub fn active_counts(
    normals: &[Vec<f64>],
    offsets: &[f64],
    interior: &[f64],
    vertices: &[Vec<f64>],
) -> Vec<usize> {
    let tol = vertex_tol(normals, offsets, interior);
    vertices
        .iter()
        .map(|v| {
            normals
                .iter()
                .zip(offsets)
                .filter(|(a, &b)| b - dot(a, v) <= tol)
                .count()
        })
        .collect()
}

/// Most `n`-subsets of one vertex's tight rows that [`conditioning`] examines; a vertex with
/// more (a highly degenerate one) makes it give up.
const CONDITIONING_SUBSETS: usize = 4096;

/// How much a perturbation of the right-hand sides can move the projection onto
/// `{x : normals[i] . x <= offsets[i]}` (unit rows, `interior` strictly inside): the largest
/// Frobenius norm of `N_T^-1` over the vertices and the regular `n`-subsets `T` of the rows
/// tight at each (the pivot tolerance of [`vertices`]).
///
/// The projection of a fixed point is a continuous, piecewise-affine function of the offsets
/// whose pieces are `b_W -> (proj. onto the span's complement) + N_W^+ b_W` for sets `W` of
/// linearly independent rows tight at a face. Every face contains a vertex, `W` extends to a
/// regular subset `T` of that vertex's tight rows, and `|N_W^+|_2 <= |N_T^-1|_2 <=
/// |N_T^-1|_F` (removing rows cannot shrink the smallest singular value). So offsets moved by
/// at most `v` each move the projection by at most `sqrt(n) v` times the result, as long as
/// they do not change which faces the polytope has.
///
/// `None` when the vertices cannot be enumerated (see [`vertices`]) or a vertex has more than
/// `CONDITIONING_SUBSETS` subsets of tight rows.
#[must_use]
pub fn conditioning(normals: &[Vec<f64>], offsets: &[f64], interior: &[f64]) -> Option<f64> {
    let n = interior.len();
    let found = vertices_with_rows(normals, offsets, interior)?;
    let mut worst = 0.0_f64;
    for (_, tight) in &found {
        if tight.len() < n {
            return None;
        }
        let mut idx: Vec<usize> = (0..n).collect();
        let mut tried = 0;
        loop {
            tried += 1;
            if tried > CONDITIONING_SUBSETS {
                return None;
            }
            let chosen: Vec<usize> = idx.iter().map(|&k| tight[k]).collect();
            if let Some(norm) = inverse_frobenius(normals, &chosen) {
                worst = worst.max(norm);
            }
            if !next_combination(&mut idx, tight.len()) {
                break;
            }
        }
    }
    (worst > 0.0 && worst.is_finite()).then_some(worst)
}

/// The Frobenius norm of the inverse of the `n x n` matrix of rows `chosen`; `None` when it is
/// singular to the pivot tolerance of [`solve_rows`].
fn inverse_frobenius(normals: &[Vec<f64>], chosen: &[usize]) -> Option<f64> {
    let rows = chosen
        .iter()
        .map(|&i| normals.get(i).map(Vec::as_slice))
        .collect::<Option<Vec<_>>>()?;
    dense::Lu::new(rows, PIVOT_REL)?.inverse_frobenius()
}

// ---------------------------------------------------------------------------------------------
// Hull (gift wrapping)
// ---------------------------------------------------------------------------------------------

/// A facet found while wrapping: unit normal and the indices of the points on it.
#[derive(Clone, Debug)]
struct Facet {
    normal: Vec<f64>,
    contact: Vec<usize>,
}

/// Tolerances and the remaining work budget of one hull computation.
struct Ctx {
    /// Point-on-plane and rank tolerance (absolute).
    tol: f64,
    /// Point-plane tests still allowed.
    left: u64,
    /// The budget's initial value, for the error message.
    limit: u64,
    /// Ridges of the faces already wrapped: the ids (indices into the deduplicated input) of a
    /// face's points, sorted, to the ids of each of its ridges' points. A lower-dimensional face
    /// is reached through many chains of facets; this computes its hull once.
    ridges: HashMap<Vec<usize>, Vec<Vec<usize>>>,
}

impl Ctx {
    /// Spends `k` point-plane tests of the budget.
    fn spend(&mut self, k: usize) -> Result<(), HullError> {
        let k = u64::try_from(k).unwrap_or(u64::MAX);
        if k > self.left {
            return Err(HullError::TooLarge(limit_message(self.limit)));
        }
        self.left -= k;
        Ok(())
    }
}

/// The [`HullError::TooLarge`] message for a work limit.
fn limit_message(limit: u64) -> String {
    format!("more than {limit:e} point-plane tests; reduce the vertex list or give A and b")
}

/// [`hull_from_vertices`] with an explicit work limit.
fn hull_with_limit(points: &[Vec<f64>], limit: u64) -> Result<Vec<(Vec<f64>, f64)>, HullError> {
    let Some(first) = points.first() else {
        return Err(HullError::Flat);
    };
    let n = first.len();
    if n == 0
        || points
            .iter()
            .any(|p| p.len() != n || p.iter().any(|v| !v.is_finite()))
    {
        return Err(HullError::Flat);
    }
    let mut lo = first.clone();
    let mut hi = first.clone();
    for p in points {
        for (k, &v) in p.iter().enumerate() {
            lo[k] = lo[k].min(v);
            hi[k] = hi[k].max(v);
        }
    }
    if n == 1 {
        return if hi[0] > lo[0] {
            Ok(vec![(vec![-1.0], -lo[0]), (vec![1.0], hi[0])])
        } else {
            Err(HullError::Flat)
        };
    }
    let diam = lo
        .iter()
        .zip(&hi)
        .fold(0.0_f64, |acc, (l, h)| acc.hypot(h - l));
    if !(diam > 0.0 && diam.is_finite()) {
        return Err(HullError::Flat);
    }
    let pts = dedupe(points, DEDUPE_REL * diam);
    if pts.len() < n + 1 {
        return Err(HullError::Flat);
    }
    // Work relative to the centroid: it is interior, and offsets stay of the order of `diam`.
    let centre = centroid(pts.iter().map(Vec::as_slice), n);
    let centred: Vec<Vec<f64>> = pts.iter().map(|p| sub(p, &centre)).collect();
    let tol = HULL_TOL_REL * diam;
    if span_basis(&centred, tol, n).len() < n {
        return Err(HullError::Flat);
    }
    let mut ctx = Ctx {
        tol,
        left: limit,
        limit,
        ridges: HashMap::new(),
    };
    let ids: Vec<usize> = (0..centred.len()).collect();
    let facets = wrap(&centred, &ids, &mut ctx)?;
    let mut rows: Vec<(Vec<f64>, f64)> = facets
        .into_iter()
        .map(|f| {
            // Over all input points, merged duplicates included: no row cuts any of them.
            let b = points
                .iter()
                .map(|p| dot(&f.normal, p))
                .fold(f64::NEG_INFINITY, f64::max);
            (f.normal, b)
        })
        .collect();
    rows.sort_by(|a, b| lex_cmp(&a.0, &b.0).then(a.1.total_cmp(&b.1)));
    // Safety net against a facet found twice with point sets that differ at the tolerance's
    // edge. Rows are sorted by first normal entry, so only a short tail can match.
    let same_offset = SAME_FACET_REL * diam;
    let mut kept: Vec<(Vec<f64>, f64)> = Vec::with_capacity(rows.len());
    for row in rows {
        let duplicate = kept
            .iter()
            .rev()
            .take_while(|k| row.0[0] - k.0[0] <= SAME_FACET_REL)
            .any(|k| {
                max_diff(&k.0, &row.0) <= SAME_FACET_REL && (k.1 - row.1).abs() <= same_offset
            });
        if !duplicate {
            kept.push(row);
        }
    }
    Ok(kept)
}

/// All facets of the hull of `points` (full-dimensional, length `n >= 1`), by gift wrapping.
/// `ids` (increasing, one per point) names the points across recursion levels.
fn wrap(points: &[Vec<f64>], ids: &[usize], ctx: &mut Ctx) -> Result<Vec<Facet>, HullError> {
    let n = points.first().map_or(0, Vec::len);
    if n == 0 {
        return Err(HullError::Flat);
    }
    if n == 1 {
        return interval_facets(points, ctx);
    }
    let first = initial_facet(points, ctx)?;
    let mut seen: HashSet<Vec<usize>> = HashSet::new();
    seen.insert(first.contact.clone());
    let mut facets = vec![first];
    // Every ridge lies in exactly two facets: crossing it from the second one finds the
    // first again, so a ridge (named by the ids of its points) is crossed once.
    let mut crossed: HashSet<Vec<usize>> = HashSet::new();
    let mut next = 0;
    while let Some(facet) = facets.get(next) {
        let normal = facet.normal.clone();
        let contact = facet.contact.clone();
        next += 1;
        for (v, base, ridge) in facet_ridges(points, ids, &normal, &contact, ctx)? {
            if !crossed.insert(ridge) {
                continue;
            }
            let candidate = rotate(points, &normal, &v, &points[base], ctx)?;
            let facet = support(points, candidate, ctx)?;
            // A facet is determined by the points on it (they span its plane).
            if seen.insert(facet.contact.clone()) {
                facets.push(facet);
            }
        }
    }
    Ok(facets)
}

/// The two facets of a set of numbers (points of length 1).
fn interval_facets(points: &[Vec<f64>], ctx: &mut Ctx) -> Result<Vec<Facet>, HullError> {
    ctx.spend(points.len())?;
    let lo = points.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let hi = points
        .iter()
        .map(|p| p[0])
        .fold(f64::NEG_INFINITY, f64::max);
    if !above(hi - lo, ctx.tol) {
        return Err(HullError::Flat);
    }
    let near = |target: f64| -> Vec<usize> {
        (0..points.len())
            .filter(|&j| (points[j][0] - target).abs() <= ctx.tol)
            .collect()
    };
    Ok(vec![
        Facet {
            normal: vec![-1.0],
            contact: near(lo),
        },
        Facet {
            normal: vec![1.0],
            contact: near(hi),
        },
    ])
}

/// The supporting plane with outward unit normal `normal`, and the points on it.
fn support(points: &[Vec<f64>], normal: Vec<f64>, ctx: &mut Ctx) -> Result<Facet, HullError> {
    ctx.spend(2 * points.len())?;
    let offset = max_dot(points, &normal);
    let mut contact: Vec<usize> = Vec::new();
    let mut j = 0;
    while j < points.len() {
        if offset - dot(&normal, &points[j]) <= ctx.tol {
            contact.push(j);
        }
        j += 1;
    }
    if contact.is_empty() {
        return Err(HullError::Flat);
    }
    Ok(Facet { normal, contact })
}

/// One facet: start from the supporting plane with normal `-e_1` and rotate it until the points
/// on it span a hyperplane; every rotation adds at least one affinely independent point.
fn initial_facet(points: &[Vec<f64>], ctx: &mut Ctx) -> Result<Facet, HullError> {
    let n = points.first().map_or(0, Vec::len);
    let mut normal = vec![0.0; n];
    normal[0] = -1.0;
    for _ in 0..=n {
        let facet = support(points, normal, ctx)?;
        let base = &points[facet.contact[0]];
        let dirs: Vec<Vec<f64>> = facet
            .contact
            .iter()
            .map(|&j| sub(&points[j], base))
            .collect();
        let span = span_basis(&dirs, ctx.tol, n);
        if span.len() + 1 >= n {
            return Ok(facet);
        }
        let mut known = vec![facet.normal.clone()];
        known.extend(span);
        let Some(v) = orthogonal_unit(&orthonormalize(&known), n) else {
            return Err(HullError::Flat);
        };
        normal = rotate(points, &facet.normal, &v, base, ctx)?;
    }
    Err(HullError::Flat)
}

/// A ridge of a facet: its outward unit normal inside the facet's plane, the index of one of
/// its points and the ids of its points.
type Ridge = (Vec<f64>, usize, Vec<usize>);

/// The ridges of the facet with unit normal `normal` whose points are `contact`: for each, the
/// outward unit normal of the ridge inside the facet's plane (orthogonal to `normal`), the
/// index of one point of the ridge and the ids of its points.
///
/// The ridges' point sets are the facets of the facet's points in coordinates of its plane,
/// one dimension lower (memoised in `ctx` by point ids; for a simplex, its subsets of `n - 1`
/// points); each ridge's normal is then the part of `ridge point - facet centroid` orthogonal
/// to `normal` and to the ridge's own directions.
fn facet_ridges(
    points: &[Vec<f64>],
    ids: &[usize],
    normal: &[f64],
    contact: &[usize],
    ctx: &mut Ctx,
) -> Result<Vec<Ridge>, HullError> {
    let n = normal.len();
    let centre = centroid(contact.iter().map(|&j| points[j].as_slice()), n);
    let key: Vec<usize> = contact.iter().map(|&j| ids[j]).collect();
    let ridge_sets = if key.len() == n {
        // A simplex (n affinely independent points in an (n-1)-flat): each ridge drops one.
        (0..n)
            .map(|k| [&key[..k], &key[k + 1..]].concat())
            .collect()
    } else if let Some(known) = ctx.ridges.get(&key) {
        known.clone()
    } else {
        let basis = complement(&[normal.to_vec()], n);
        if basis.len() + 1 != n {
            return Err(HullError::Flat);
        }
        ctx.spend(contact.len() * basis.len())?;
        let local: Vec<Vec<f64>> = contact
            .iter()
            .map(|&j| {
                let d = sub(&points[j], &centre);
                basis.iter().map(|b| dot(b, &d)).collect()
            })
            .collect();
        let sets: Vec<Vec<usize>> = wrap(&local, &key, ctx)?
            .into_iter()
            .map(|f| f.contact.iter().map(|&k| key[k]).collect())
            .collect();
        ctx.ridges.insert(key, sets.clone());
        sets
    };
    let mut ridges = Vec::with_capacity(ridge_sets.len());
    for set in ridge_sets {
        ctx.spend(set.len() * n)?;
        let local: Vec<usize> = set
            .iter()
            .map(|id| ids.binary_search(id))
            .collect::<Result<_, _>>()
            .map_err(|_| HullError::Flat)?;
        let Some(&first) = local.first() else {
            return Err(HullError::Flat);
        };
        let base = &points[first];
        let dirs: Vec<Vec<f64>> = local.iter().map(|&j| sub(&points[j], base)).collect();
        let mut known = vec![normal.to_vec()];
        known.extend(span_basis(&dirs, ctx.tol, n.saturating_sub(2)));
        let known = orthonormalize(&known);
        let mut v = sub(base, &centre);
        for _ in 0..2 {
            for q in &known {
                let c = dot(&v, q);
                axpy(&mut v, -c, q);
            }
        }
        let len = norm(&v);
        if !above(len, 0.0) {
            return Err(HullError::Flat);
        }
        for x in &mut v {
            *x /= len;
        }
        ridges.push((v, first, set));
    }
    Ok(ridges)
}

/// Rotates the supporting plane with unit normal `u` through `base` about the flat
/// `base + span(u, v)^perp` (with `v` a unit vector orthogonal to `u`), towards `+v`, until it
/// touches another point; returns the new unit normal. All points must satisfy
/// `u . (p - base) <= tol`.
fn rotate(
    points: &[Vec<f64>],
    u: &[f64],
    v: &[f64],
    base: &[f64],
    ctx: &mut Ctx,
) -> Result<Vec<f64>, HullError> {
    ctx.spend(points.len())?;
    let ub = dot(u, base);
    let vb = dot(v, base);
    // In the (u, v) plane the points strictly below the current plane (along_u < 0) lie at
    // angles atan2(along_v, -along_u) in (-pi/2, pi/2); the largest angle is the first point
    // the rotating plane meets. The angle grows with along_v / -along_u, compared here by
    // cross-multiplying (both denominators are positive).
    let mut best: Option<(f64, f64)> = None;
    for p in points {
        let along_u = dot(u, p) - ub;
        if along_u < -ctx.tol {
            let along_v = dot(v, p) - vb;
            let better = best.is_none_or(|(bu, bv)| along_v * -bu > bv * -along_u);
            if better {
                best = Some((along_u, along_v));
            }
        }
    }
    let Some((along_u, along_v)) = best else {
        return Err(HullError::Flat);
    };
    // The normal orthogonal to the winner's (along_u, along_v) that keeps the others below.
    let mut normal: Vec<f64> = u
        .iter()
        .zip(v)
        .map(|(x, y)| along_v * x - along_u * y)
        .collect();
    let len = norm(&normal);
    if !above(len, 0.0) {
        return Err(HullError::Flat);
    }
    for x in &mut normal {
        *x /= len;
    }
    Ok(normal)
}

/// The points without near-duplicates (closer than `tol`), sorted lexicographically.
fn dedupe(points: &[Vec<f64>], tol: f64) -> Vec<Vec<f64>> {
    let mut sorted: Vec<&Vec<f64>> = points.iter().collect();
    sorted.sort_by(|a, b| lex_cmp(a, b));
    let mut kept: Vec<Vec<f64>> = Vec::with_capacity(sorted.len());
    for p in sorted {
        // `kept` is sorted by first coordinate, so only its tail can be within `tol` of `p`.
        let duplicate = kept
            .iter()
            .rev()
            .take_while(|q| p[0] - q[0] <= tol)
            .any(|q| dist(p, q) <= tol);
        if !duplicate {
            kept.push(p.clone());
        }
    }
    kept
}

// ---------------------------------------------------------------------------------------------
// Small linear algebra
// ---------------------------------------------------------------------------------------------

// The innermost loops are plain indexed loops: iterator chains are several times slower in
// unoptimised (debug and test) builds, where the hull of a 6-cube should still be quick.

/// `a . b` over the common length.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = if a.len() < b.len() { a.len() } else { b.len() };
    let (a, b) = (&a[..len], &b[..len]);
    let mut sum = 0.0;
    let mut i = 0;
    while i < len {
        sum += a[i] * b[i];
        i += 1;
    }
    sum
}

/// Euclidean norm.
fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// `a - b` over the common length.
fn sub(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = a[..a.len().min(b.len())].to_vec();
    axpy(&mut out, -1.0, b);
    out
}

/// Euclidean distance over the common length.
fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// `y += c * x` over the common length.
fn axpy(y: &mut [f64], c: f64, x: &[f64]) {
    let len = y.len().min(x.len());
    let (y, x) = (&mut y[..len], &x[..len]);
    let mut i = 0;
    while i < len {
        y[i] += c * x[i];
        i += 1;
    }
}

/// `x > bound`, and `false` when `x` is NaN: `!above(x, t)` reads "not safely above `t`".
fn above(x: f64, bound: f64) -> bool {
    x > bound
}

/// Largest absolute entry of `a - b`.
fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0_f64, |acc, (x, y)| acc.max((x - y).abs()))
}

/// `max_j a . points[j]` (`-inf` for no points).
fn max_dot(points: &[Vec<f64>], a: &[f64]) -> f64 {
    let mut best = f64::NEG_INFINITY;
    for p in points {
        let d = dot(a, p);
        if d > best {
            best = d;
        }
    }
    best
}

/// Lexicographic order with `f64::total_cmp`, then by length.
fn lex_cmp(a: &[f64], b: &[f64]) -> Ordering {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.total_cmp(y))
        .find(|o| o.is_ne())
        .unwrap_or_else(|| a.len().cmp(&b.len()))
}

/// Mean of the given points of length `n` (zero for none).
#[allow(clippy::cast_precision_loss)]
fn centroid<'a>(points: impl Iterator<Item = &'a [f64]>, n: usize) -> Vec<f64> {
    let mut sum = vec![0.0; n];
    let mut count = 0_usize;
    for p in points {
        axpy(&mut sum, 1.0, p);
        count += 1;
    }
    if count > 0 {
        let c = count as f64;
        for x in &mut sum {
            *x /= c;
        }
    }
    sum
}

/// Orthonormal basis of the span of `vectors`: repeatedly takes the vector with the largest
/// component orthogonal to the basis so far, until that component is at most `tol` or the
/// basis has `max_rank` vectors.
///
/// Hand-written rather than through [`dense`]: the greedy order is the contract when `max_rank`
/// caps the basis ([`facet_ridges`] takes a ridge's `n - 2` longest directions from its points,
/// which on lattice grids need not be collinear to the tolerance). An SVD gives the principal
/// subspace instead (it changed the hulls of the inner approximation's tests), and nalgebra's
/// column-pivoted QR pivots on the largest entry, not on the longest remaining column.
fn span_basis(vectors: &[Vec<f64>], tol: f64, max_rank: usize) -> Vec<Vec<f64>> {
    let dim = vectors.first().map_or(0, Vec::len).min(max_rank);
    let mut resid: Vec<Vec<f64>> = vectors.to_vec();
    let mut basis: Vec<Vec<f64>> = Vec::new();
    while basis.len() < dim {
        let best = resid
            .iter()
            .enumerate()
            .map(|(i, r)| (i, norm(r)))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        let Some((i, len)) = best else { break };
        if !above(len, tol) {
            break;
        }
        let mut q = resid[i].clone();
        // Re-orthogonalise against the basis for accuracy.
        for b in &basis {
            let c = dot(&q, b);
            axpy(&mut q, -c, b);
        }
        let len = norm(&q);
        if !above(len, tol) {
            break;
        }
        for x in &mut q {
            *x /= len;
        }
        for r in &mut resid {
            let c = dot(r, &q);
            axpy(r, -c, &q);
        }
        basis.push(q);
    }
    basis
}

/// Orthonormalises `vectors` in order (modified Gram-Schmidt, twice), dropping vectors that
/// are numerically dependent on the earlier ones.
fn orthonormalize(vectors: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = Vec::new();
    for v in vectors {
        let scale = norm(v);
        let mut q = v.clone();
        for _ in 0..2 {
            for b in &out {
                let c = dot(&q, b);
                axpy(&mut q, -c, b);
            }
        }
        let len = norm(&q);
        if len > 1e-12 * scale && len > 0.0 {
            for x in &mut q {
                *x /= len;
            }
            out.push(q);
        }
    }
    out
}

/// A unit vector of length `n` orthogonal to the orthonormal `basis`: the standard basis vector
/// with the largest component outside the span, projected and normalised. `None` when the
/// basis already spans the space.
fn orthogonal_unit(basis: &[Vec<f64>], n: usize) -> Option<Vec<f64>> {
    if basis.len() >= n {
        return None;
    }
    let mut best: Option<(f64, Vec<f64>)> = None;
    for k in 0..n {
        let mut r = vec![0.0; n];
        r[k] = 1.0;
        for _ in 0..2 {
            for b in basis {
                let c = dot(&r, b);
                axpy(&mut r, -c, b);
            }
        }
        let len = norm(&r);
        if best.as_ref().is_none_or(|(l, _)| len > *l) {
            best = Some((len, r));
        }
    }
    let (len, mut r) = best?;
    if !above(len, 1e-6) {
        return None;
    }
    for x in &mut r {
        *x /= len;
    }
    Some(r)
}

/// Unit vectors that extend the orthonormal `basis` to an orthonormal basis of `R^n`.
fn complement(basis: &[Vec<f64>], n: usize) -> Vec<Vec<f64>> {
    let mut all = basis.to_vec();
    let mut out = Vec::new();
    while let Some(v) = orthogonal_unit(&all, n) {
        all.push(v.clone());
        out.push(v);
    }
    out
}

/// Advances `idx` (strictly increasing indices below `m`) to the next combination in
/// lexicographic order; `false` after the last one.
fn next_combination(idx: &mut [usize], m: usize) -> bool {
    let k = idx.len();
    for i in (0..k).rev() {
        if idx[i] + (k - i) < m {
            idx[i] += 1;
            for j in i + 1..k {
                idx[j] = idx[j - 1] + 1;
            }
            return true;
        }
    }
    false
}

// ---------------------------------------------------------------------------------------------
// Helpers of `vertices`, `volume`, `active_counts`
// ---------------------------------------------------------------------------------------------

/// Whether the H-representation has consistent shapes and `n >= 1`.
fn shapes_ok(normals: &[Vec<f64>], offsets: &[f64], interior: &[f64]) -> bool {
    !interior.is_empty()
        && normals.len() == offsets.len()
        && normals.iter().all(|r| r.len() == interior.len())
}

/// `1e-9 * (1 + max_i |offsets[i] - normals[i] . interior|)`.
fn vertex_tol(normals: &[Vec<f64>], offsets: &[f64], interior: &[f64]) -> f64 {
    let worst = normals
        .iter()
        .zip(offsets)
        .map(|(a, &b)| (b - dot(a, interior)).abs())
        .fold(0.0_f64, f64::max);
    VERTEX_TOL_REL * (1.0 + worst)
}

/// Whether two rows describe the same half-space (same direction and offset after
/// normalisation, within `tol` on the offset).
fn same_row(a: &[f64], b: f64, a2: &[f64], b2: f64, tol: f64) -> bool {
    let (l, l2) = (norm(a), norm(a2));
    if !(l > 0.0 && l2 > 0.0) {
        return false;
    }
    let normal_gap = a
        .iter()
        .zip(a2)
        .fold(0.0_f64, |acc, (x, y)| acc.max((x / l - y / l2).abs()));
    normal_gap <= SAME_FACET_REL && (b / l - b2 / l2).abs() <= tol
}

/// Area of the convex polygon with the given vertices (any order): shoelace formula on the
/// vertices sorted by angle around their centroid. Zero for fewer than three.
#[allow(clippy::cast_precision_loss)]
fn polygon_area(coords: &[(f64, f64)]) -> f64 {
    if coords.len() < 3 {
        return 0.0;
    }
    let count = coords.len() as f64;
    let cx = coords.iter().map(|c| c.0).sum::<f64>() / count;
    let cy = coords.iter().map(|c| c.1).sum::<f64>() / count;
    let mut around: Vec<(f64, f64, f64)> = coords
        .iter()
        .map(|&(x, y)| {
            let (dx, dy) = (x - cx, y - cy);
            (dy.atan2(dx), dx, dy)
        })
        .collect();
    around.sort_by(|a, b| a.0.total_cmp(&b.0));
    let twice: f64 = (0..around.len())
        .map(|i| {
            let (_, x0, y0) = around[i];
            let (_, x1, y1) = around[(i + 1) % around.len()];
            x0 * y1 - x1 * y0
        })
        .sum();
    twice.abs() / 2.0
}

/// Area of a convex polygon in 3-space lying in a plane with unit normal `unit`.
fn planar_area(face: &[&Vec<f64>], unit: &[f64]) -> f64 {
    let Some(u) = orthogonal_unit(&[unit.to_vec()], 3) else {
        return 0.0;
    };
    let w = [
        unit[1] * u[2] - unit[2] * u[1],
        unit[2] * u[0] - unit[0] * u[2],
        unit[0] * u[1] - unit[1] * u[0],
    ];
    let coords: Vec<(f64, f64)> = face.iter().map(|p| (dot(&u, p), dot(&w, p))).collect();
    polygon_area(&coords)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random numbers in [-1, 1).
    struct Lcg(u64);

    impl Lcg {
        #[allow(clippy::cast_precision_loss)]
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((self.0 >> 11) as f64 / (1_u64 << 53) as f64) * 2.0 - 1.0
        }
    }

    fn cube_points(n: usize, lo: f64, hi: f64) -> Vec<Vec<f64>> {
        (0..1_usize << n)
            .map(|mask| {
                (0..n)
                    .map(|k| if mask >> k & 1 == 1 { hi } else { lo })
                    .collect()
            })
            .collect()
    }

    fn split(rows: &[(Vec<f64>, f64)]) -> (Vec<Vec<f64>>, Vec<f64>) {
        (
            rows.iter().map(|r| r.0.clone()).collect(),
            rows.iter().map(|r| r.1).collect(),
        )
    }

    fn mean(points: &[Vec<f64>]) -> Vec<f64> {
        let n = points[0].len();
        centroid(points.iter().map(Vec::as_slice), n)
    }

    /// Unit-normalised, sorted copy of the rows.
    fn normalised(rows: &[(Vec<f64>, f64)]) -> Vec<(Vec<f64>, f64)> {
        let mut out: Vec<(Vec<f64>, f64)> = rows
            .iter()
            .map(|(a, b)| {
                let l = norm(a);
                (a.iter().map(|v| v / l).collect(), b / l)
            })
            .collect();
        out.sort_by(|a, b| lex_cmp(&a.0, &b.0).then(a.1.total_cmp(&b.1)));
        out
    }

    fn assert_rows_eq(got: &[(Vec<f64>, f64)], want: &[(Vec<f64>, f64)]) {
        // Same set of rows up to rounding (sorted order can differ in the last bit).
        let (got, want) = (normalised(got), normalised(want));
        assert_eq!(got.len(), want.len(), "got {got:?}\nwant {want:?}");
        for w in &want {
            let matches = got
                .iter()
                .filter(|g| {
                    max_diff(&g.0, &w.0) < 1e-9 && (g.1 - w.1).abs() < 1e-9 * (1.0 + w.1.abs())
                })
                .count();
            assert_eq!(matches, 1, "row {w:?} in {got:?}");
        }
    }

    /// Every point satisfies every row, and every row touches n affinely independent points.
    fn assert_valid_hull(points: &[Vec<f64>], rows: &[(Vec<f64>, f64)]) {
        let n = points[0].len();
        for (a, b) in rows {
            let mut on = Vec::new();
            for p in points {
                let slack = b - dot(a, p);
                assert!(slack >= -1e-9, "row {a:?} <= {b} cuts {p:?}");
                if slack <= 1e-9 {
                    on.push(p.clone());
                }
            }
            let dirs: Vec<Vec<f64>> = on.iter().map(|p| sub(p, &on[0])).collect();
            assert_eq!(
                span_basis(&dirs, 1e-9, n).len() + 1,
                n,
                "row {a:?} is not a facet"
            );
        }
    }

    /// Brute-force facets for cross-checking: all n-subsets, one-sided planes.
    fn brute_hull(points: &[Vec<f64>]) -> Vec<(Vec<f64>, f64)> {
        let n = points[0].len();
        let mut idx: Vec<usize> = (0..n).collect();
        let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
        loop {
            let dirs: Vec<Vec<f64>> = idx[1..]
                .iter()
                .map(|&j| sub(&points[j], &points[idx[0]]))
                .collect();
            let span = if n == 1 {
                Vec::new()
            } else {
                span_basis(&dirs, 1e-9, n)
            };
            if span.len() + 1 == n {
                if let Some(mut a) = orthogonal_unit(&span, n) {
                    let b = dot(&a, &points[idx[0]]);
                    let above = points.iter().any(|p| dot(&a, p) > b + 1e-9);
                    let below = points.iter().any(|p| dot(&a, p) < b - 1e-9);
                    if above != below {
                        if above {
                            for x in &mut a {
                                *x = -*x;
                            }
                        }
                        let b = max_dot(points, &a);
                        if !rows.iter().any(|r| max_diff(&r.0, &a) < 1e-9) {
                            rows.push((a, b));
                        }
                    }
                }
            }
            if !next_combination(&mut idx, points.len()) {
                break;
            }
        }
        rows
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * (1.0 + b.abs())
    }

    #[test]
    fn unit_cube_from_vertices() {
        let pts = cube_points(3, 0.0, 1.0);
        let rows = hull_from_vertices(&pts).unwrap();
        let want: Vec<(Vec<f64>, f64)> = (0..3)
            .flat_map(|k| {
                let mut e = vec![0.0; 3];
                e[k] = 1.0;
                let neg: Vec<f64> = e.iter().map(|v| -v).collect();
                [(e, 1.0), (neg, 0.0)]
            })
            .collect();
        assert_rows_eq(&rows, &want);
        let (a, b) = split(&rows);
        let x0 = [0.5, 0.5, 0.5];
        let vs = vertices(&a, &b, &x0).unwrap();
        assert_eq!(vs.len(), 8);
        for (v, p) in vs.iter().zip({
            let mut sorted = pts.clone();
            sorted.sort_by(|x, y| lex_cmp(x, y));
            sorted
        }) {
            assert!(dist(v, &p) < 1e-12);
        }
        assert_eq!(active_counts(&a, &b, &x0, &vs), vec![3; 8]);
        assert!(close(volume(&a, &b, &x0, &vs).unwrap(), 1.0));
    }

    #[test]
    fn round_trip_cube() {
        // The box [-1, 2] x [-1, 3] x [-1, 4].
        let mut a = Vec::new();
        let mut b = Vec::new();
        for (k, hi) in [(0, 2.0), (1, 3.0), (2, 4.0)] {
            let mut e = vec![0.0; 3];
            e[k] = 1.0;
            a.push(e.clone());
            b.push(hi);
            e[k] = -1.0;
            a.push(e);
            b.push(1.0);
        }
        let x0 = [0.0, 0.0, 0.0];
        let vs = vertices(&a, &b, &x0).unwrap();
        assert_eq!(vs.len(), 8);
        let rows = hull_from_vertices(&vs).unwrap();
        let want: Vec<(Vec<f64>, f64)> = a.into_iter().zip(b.iter().copied()).collect();
        assert_rows_eq(&rows, &want);
        let (a, b) = split(&rows);
        assert!(close(volume(&a, &b, &x0, &vs).unwrap(), 3.0 * 4.0 * 5.0));
    }

    #[test]
    fn octahedron() {
        let s = 1.0 / 3.0_f64.sqrt();
        let mut a = Vec::new();
        for mask in 0..8 {
            a.push(
                (0..3)
                    .map(|k| if mask >> k & 1 == 1 { -s } else { s })
                    .collect::<Vec<f64>>(),
            );
        }
        let b = vec![s; 8];
        let x0 = [0.1, -0.05, 0.2];
        let vs = vertices(&a, &b, &x0).unwrap();
        assert_eq!(vs.len(), 6);
        for v in &vs {
            assert!(close(v.iter().map(|x| x.abs()).sum(), 1.0));
        }
        assert_eq!(active_counts(&a, &b, &x0, &vs), vec![4; 6]);
        assert!(close(volume(&a, &b, &x0, &vs).unwrap(), 4.0 / 3.0));
        let rows = hull_from_vertices(&vs).unwrap();
        assert_eq!(rows.len(), 8);
        let want: Vec<(Vec<f64>, f64)> = a.into_iter().zip(b).collect();
        assert_rows_eq(&rows, &want);
    }

    #[test]
    fn simplex_volume_is_det_over_six() {
        let pts = vec![
            vec![0.3, -1.2, 0.5],
            vec![2.1, 0.4, -0.7],
            vec![-0.8, 1.9, 0.6],
            vec![0.2, 0.3, 2.4],
        ];
        let d: Vec<Vec<f64>> = pts[1..].iter().map(|p| sub(p, &pts[0])).collect();
        let det = d[0][0] * (d[1][1] * d[2][2] - d[1][2] * d[2][1])
            - d[0][1] * (d[1][0] * d[2][2] - d[1][2] * d[2][0])
            + d[0][2] * (d[1][0] * d[2][1] - d[1][1] * d[2][0]);
        let rows = hull_from_vertices(&pts).unwrap();
        assert_eq!(rows.len(), 4);
        assert_valid_hull(&pts, &rows);
        let (a, b) = split(&rows);
        let x0 = mean(&pts);
        let vs = vertices(&a, &b, &x0).unwrap();
        assert_eq!(vs.len(), 4);
        let mut sorted = pts.clone();
        sorted.sort_by(|x, y| lex_cmp(x, y));
        for (v, p) in vs.iter().zip(&sorted) {
            assert!(dist(v, p) < 1e-9);
        }
        assert_eq!(active_counts(&a, &b, &x0, &vs), vec![3; 4]);
        assert!(close(volume(&a, &b, &x0, &vs).unwrap(), det.abs() / 6.0));
    }

    #[test]
    fn square_in_2d() {
        let mut pts = vec![
            vec![2.0, 1.0],
            vec![0.0, -1.0],
            vec![0.0, 1.0],
            vec![2.0, -1.0],
            vec![1.0, 0.0],
            vec![1.0, 1.0],  // on an edge
            vec![2.0, -1.0], // duplicate
        ];
        pts.push(vec![0.5, 0.25]);
        let rows = hull_from_vertices(&pts).unwrap();
        let want = vec![
            (vec![1.0, 0.0], 2.0),
            (vec![-1.0, 0.0], 0.0),
            (vec![0.0, 1.0], 1.0),
            (vec![0.0, -1.0], 1.0),
        ];
        assert_rows_eq(&rows, &want);
        let (a, b) = split(&rows);
        let x0 = [1.0, 0.0];
        let vs = vertices(&a, &b, &x0).unwrap();
        assert_eq!(vs.len(), 4);
        assert_eq!(active_counts(&a, &b, &x0, &vs), vec![2; 4]);
        assert!(close(volume(&a, &b, &x0, &vs).unwrap(), 4.0));
    }

    #[test]
    fn interval_in_1d() {
        let pts = vec![vec![3.0], vec![-1.0], vec![0.5], vec![3.0]];
        let rows = hull_from_vertices(&pts).unwrap();
        assert_eq!(rows, vec![(vec![-1.0], 1.0), (vec![1.0], 3.0)]);
        let (a, b) = split(&rows);
        let vs = vertices(&a, &b, &[0.0]).unwrap();
        assert_eq!(vs, vec![vec![-1.0], vec![3.0]]);
        assert_eq!(active_counts(&a, &b, &[0.0], &vs), vec![1, 1]);
        assert!(close(volume(&a, &b, &[0.0], &vs).unwrap(), 4.0));
        assert_eq!(
            hull_from_vertices(&[vec![2.0], vec![2.0]]),
            Err(HullError::Flat)
        );
    }

    #[test]
    fn icosahedron() {
        let phi = 0.5 + 0.5 * 5.0_f64.sqrt();
        let mut pts = Vec::new();
        for s1 in [-1.0, 1.0] {
            for s2 in [-1.0, 1.0] {
                let (a, b) = (s1, s2 * phi);
                pts.push(vec![0.0, a, b]);
                pts.push(vec![a, b, 0.0]);
                pts.push(vec![b, 0.0, a]);
            }
        }
        let edge = 2.0;
        let rows = hull_from_vertices(&pts).unwrap();
        assert_eq!(rows.len(), 20);
        assert_valid_hull(&pts, &rows);
        let (a, b) = split(&rows);
        let x0 = [0.0, 0.0, 0.0];
        let vs = vertices(&a, &b, &x0).unwrap();
        assert_eq!(vs.len(), 12);
        assert_eq!(active_counts(&a, &b, &x0, &vs), vec![5; 12]);
        let want = 5.0 * (3.0 + 5.0_f64.sqrt()) / 12.0 * edge * edge * edge;
        assert!(close(volume(&a, &b, &x0, &vs).unwrap(), want));
    }

    #[test]
    fn interior_and_boundary_points_make_no_facets() {
        let mut pts = cube_points(3, -1.0, 1.0);
        let mut rng = Lcg(7);
        for _ in 0..40 {
            pts.push((0..3).map(|_| 0.99 * rng.next()).collect());
        }
        // Face centres, edge midpoints, the centre.
        pts.push(vec![0.0, 0.0, 1.0]);
        pts.push(vec![-1.0, 0.0, 0.0]);
        pts.push(vec![1.0, 1.0, 0.3]);
        pts.push(vec![0.0, -1.0, -1.0]);
        pts.push(vec![0.0, 0.0, 0.0]);
        let rows = hull_from_vertices(&pts).unwrap();
        assert_eq!(rows.len(), 6);
        assert_rows_eq(
            &rows,
            &hull_from_vertices(&cube_points(3, -1.0, 1.0)).unwrap(),
        );
    }

    #[test]
    fn flat_inputs() {
        let plane: Vec<Vec<f64>> = [[0.0, 0.0], [1.0, 0.0], [0.0, 2.0], [3.0, 1.0], [0.5, 0.5]]
            .iter()
            .map(|&[x, y]| vec![x, y, 2.0 * x - y + 1.0])
            .collect();
        assert_eq!(hull_from_vertices(&plane), Err(HullError::Flat));
        let line: Vec<Vec<f64>> = (0..5).map(|i| vec![f64::from(i), 1.0]).collect();
        assert_eq!(hull_from_vertices(&line), Err(HullError::Flat));
        assert_eq!(
            hull_from_vertices(&vec![vec![1.0, 2.0, 3.0]; 5]),
            Err(HullError::Flat)
        );
        // Three points in 3D, even if distinct.
        let three = vec![
            vec![0.0, 0.0, 0.0],
            vec![1.0, 0.0, 0.0],
            vec![0.0, 1.0, 0.0],
        ];
        assert_eq!(hull_from_vertices(&three), Err(HullError::Flat));
        assert_eq!(hull_from_vertices(&[]), Err(HullError::Flat));
        assert_eq!(hull_from_vertices(&[vec![]]), Err(HullError::Flat));
        let ragged = vec![vec![0.0, 0.0], vec![1.0], vec![0.0, 1.0]];
        assert_eq!(hull_from_vertices(&ragged), Err(HullError::Flat));
    }

    #[test]
    fn duplicates_and_near_duplicates() {
        let cube = cube_points(3, 0.0, 1.0);
        let mut pts = cube.clone();
        pts.extend(cube.iter().cloned());
        pts.extend(
            cube.iter()
                .map(|p| p.iter().map(|v| v + 1e-14).collect::<Vec<f64>>()),
        );
        let rows = hull_from_vertices(&pts).unwrap();
        assert_rows_eq(&rows, &hull_from_vertices(&cube).unwrap());
        // Four copies of a tetrahedron's corners.
        let tet = [
            vec![0.0, 0.0, 0.0],
            vec![1.0, 0.0, 0.0],
            vec![0.0, 1.0, 0.0],
            vec![0.0, 0.0, 1.0],
        ];
        let many: Vec<Vec<f64>> = tet.iter().cycle().take(16).cloned().collect();
        assert_eq!(hull_from_vertices(&many).unwrap().len(), 4);
    }

    #[test]
    fn hypercube_6d() {
        let pts = cube_points(6, -1.0, 1.0);
        let rows = hull_from_vertices(&pts).unwrap();
        assert_eq!(rows.len(), 12);
        for (a, b) in &rows {
            assert!(close(*b, 1.0));
            assert_eq!(a.iter().filter(|v| v.abs() > 1e-12).count(), 1);
            assert!(a.iter().any(|v| close(v.abs(), 1.0)));
        }
        let (a, b) = split(&rows);
        let x0 = [0.0; 6];
        let vs = vertices(&a, &b, &x0).unwrap();
        assert_eq!(vs.len(), 64);
        assert_eq!(active_counts(&a, &b, &x0, &vs), vec![6; 64]);
        assert_eq!(volume(&a, &b, &x0, &vs), None);
    }

    #[test]
    fn square_pyramid_and_far_from_origin() {
        let shift = [1e6, -3e5, 2e4];
        let pts: Vec<Vec<f64>> = [
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [2.0, 2.0, 0.0],
            [1.0, 1.0, 3.0],
        ]
        .iter()
        .map(|p| p.iter().zip(&shift).map(|(x, s)| x + s).collect())
        .collect();
        let rows = hull_from_vertices(&pts).unwrap();
        assert_eq!(rows.len(), 5);
        assert_valid_hull(&pts, &rows);
        let (a, b) = split(&rows);
        let x0 = mean(&pts);
        let vs = vertices(&a, &b, &x0).unwrap();
        assert_eq!(vs.len(), 5);
        let mut counts = active_counts(&a, &b, &x0, &vs);
        counts.sort_unstable();
        assert_eq!(counts, vec![3, 3, 3, 3, 4]);
        let vol = volume(&a, &b, &x0, &vs).unwrap();
        assert!((vol - 4.0).abs() < 1e-6, "{vol}");
    }

    #[test]
    fn random_point_sets_match_brute_force() {
        let mut rng = Lcg(12_345);
        for n in 2..=4 {
            for trial in 0..20 {
                let count = n + 2 + trial % 9;
                let pts: Vec<Vec<f64>> = (0..count)
                    .map(|_| (0..n).map(|_| rng.next()).collect())
                    .collect();
                let rows = hull_from_vertices(&pts).unwrap();
                assert_valid_hull(&pts, &rows);
                assert_rows_eq(&rows, &brute_hull(&pts));
            }
        }
        // Points on a sphere: all of them are vertices.
        let pts: Vec<Vec<f64>> = (0..30)
            .map(|_| {
                let p: Vec<f64> = (0..3).map(|_| rng.next()).collect();
                let l = norm(&p);
                p.iter().map(|v| v / l).collect()
            })
            .collect();
        let rows = hull_from_vertices(&pts).unwrap();
        assert_rows_eq(&rows, &brute_hull(&pts));
        assert_eq!(rows.len(), 2 * 30 - 4);
    }

    #[test]
    fn degenerate_grid_points_match_brute_force() {
        // Points on a coarse grid: many coplanar and collinear subsets, non-simplicial facets.
        let mut rng = Lcg(99);
        for (n, count, half) in [(2, 25, 3.0), (3, 30, 2.0), (3, 40, 1.0), (4, 20, 1.0)] {
            for _ in 0..5 {
                let pts: Vec<Vec<f64>> = (0..count)
                    .map(|_| {
                        (0..n)
                            .map(|_| (rng.next() * (half + 0.5)).round())
                            .collect()
                    })
                    .collect();
                let Ok(rows) = hull_from_vertices(&pts) else {
                    continue;
                };
                assert_valid_hull(&pts, &rows);
                assert_rows_eq(&rows, &brute_hull(&pts));
            }
        }
        // The 4-dimensional cross-polytope and the 24-cell.
        let mut cross = Vec::new();
        for k in 0..4 {
            for s in [-1.0, 1.0] {
                let mut p = vec![0.0; 4];
                p[k] = s;
                cross.push(p);
            }
        }
        let rows = hull_from_vertices(&cross).unwrap();
        assert_eq!(rows.len(), 16);
        assert_rows_eq(&rows, &brute_hull(&cross));
        let mut cell24 = Vec::new();
        for i in 0..4 {
            for j in i + 1..4 {
                for (si, sj) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                    let mut p = vec![0.0; 4];
                    p[i] = si;
                    p[j] = sj;
                    cell24.push(p);
                }
            }
        }
        let rows = hull_from_vertices(&cell24).unwrap();
        assert_eq!(rows.len(), 24);
        assert_valid_hull(&cell24, &rows);
        let (a, b) = split(&rows);
        let vs = vertices(&a, &b, &[0.0; 4]).unwrap();
        assert_eq!(vs.len(), 24);
        assert_eq!(active_counts(&a, &b, &[0.0; 4], &vs), vec![6; 24]);
    }

    #[test]
    fn regular_polygon_with_points_on_edges() {
        let k = 7;
        let mut pts: Vec<Vec<f64>> = (0..k)
            .map(|i| {
                let t = std::f64::consts::TAU * f64::from(i) / f64::from(k);
                vec![t.cos(), t.sin()]
            })
            .collect();
        let corners = pts.len();
        for i in 0..corners {
            let (p, q) = (&pts[i], &pts[(i + 1) % corners]);
            let mid: Vec<f64> = p.iter().zip(q).map(|(x, y)| 0.3 * x + 0.7 * y).collect();
            pts.push(mid);
        }
        let rows = hull_from_vertices(&pts).unwrap();
        assert_eq!(rows.len(), 7);
        let (a, b) = split(&rows);
        let vs = vertices(&a, &b, &[0.0, 0.0]).unwrap();
        assert_eq!(vs.len(), 7);
        let t = std::f64::consts::TAU / 7.0;
        assert!(close(
            volume(&a, &b, &[0.0, 0.0], &vs).unwrap(),
            3.5 * t.sin()
        ));
    }

    #[test]
    fn limits() {
        let pts = cube_points(3, 0.0, 1.0);
        match hull_with_limit(&pts, 10) {
            Err(HullError::TooLarge(why)) => assert!(why.contains("1e1"), "{why}"),
            other => panic!("expected TooLarge, got {other:?}"),
        }
        assert!(limit_message(HULL_WORK_LIMIT).starts_with("more than 2e8 point-plane tests"));
        // Sixty copies of one row: unbounded.
        let a = vec![vec![1.0; 6]; 60];
        let b = vec![1.0; 60];
        assert_eq!(vertices(&a, &b, &[0.0; 6]), None);
        // Inconsistent shapes.
        assert_eq!(vertices(&a, &b[1..], &[0.0; 6]), None);
        assert_eq!(vertices(&a, &b, &[0.0; 5]), None);
        assert_eq!(volume(&a, &b, &[0.0; 5], &[]), None);
    }

    #[test]
    fn volume_dimension_limits_and_repeated_rows() {
        let a = vec![vec![1.0, 0.0, 0.0, 0.0]];
        assert_eq!(volume(&a, &[1.0], &[0.0; 4], &[]), None);
        // The unit cube with one facet listed twice still has volume 1.
        let pts = cube_points(3, 0.0, 1.0);
        let mut rows = hull_from_vertices(&pts).unwrap();
        rows.push(rows[0].clone());
        let (a, b) = split(&rows);
        let x0 = [0.5; 3];
        let vs = vertices(&a, &b, &x0).unwrap();
        assert_eq!(vs.len(), 8);
        assert!(close(volume(&a, &b, &x0, &vs).unwrap(), 1.0));
    }

    // -----------------------------------------------------------------------------------------
    // Vertex enumeration against the brute force it replaced
    // -----------------------------------------------------------------------------------------

    /// `C(m, k)`, or `None` on overflow of `u128`.
    fn binomial(m: usize, k: usize) -> Option<u128> {
        if k > m {
            return Some(0);
        }
        let k = k.min(m - k);
        let mut acc: u128 = 1;
        for i in 0..k {
            // acc * (m - i) is divisible by i + 1: it is (i + 1) * C(m, i + 1).
            acc = acc.checked_mul((m - i) as u128)? / (i as u128 + 1);
        }
        Some(acc)
    }

    /// The former enumeration: every `n`-subset of rows, solved and kept when feasible.
    fn brute_vertices(normals: &[Vec<f64>], offsets: &[f64], interior: &[f64]) -> Vec<Vec<f64>> {
        let n = interior.len();
        let m = normals.len();
        assert!(binomial(m, n).unwrap() <= 20_000_000);
        let tol = vertex_tol(normals, offsets, interior);
        let mut idx: Vec<usize> = (0..n).collect();
        let mut found: Vec<Vec<f64>> = Vec::new();
        loop {
            if let Some(x) = solve_rows(normals, offsets, &idx) {
                let feasible = x.iter().all(|v| v.is_finite())
                    && normals
                        .iter()
                        .zip(offsets)
                        .all(|(a, &b)| dot(a, &x) - b <= tol);
                if feasible && !found.iter().any(|y| dist(y, &x) < tol) {
                    found.push(x);
                }
            }
            if !next_combination(&mut idx, m) {
                break;
            }
        }
        found.sort_by(|a, b| lex_cmp(a, b));
        found
    }

    fn unit_rows(rows: Vec<(Vec<f64>, f64)>) -> (Vec<Vec<f64>>, Vec<f64>) {
        rows.into_iter()
            .map(|(a, b)| {
                let l = norm(&a);
                (a.iter().map(|v| v / l).collect(), b / l)
            })
            .unzip()
    }

    /// Random tangent planes to the unit sphere (plus the box `[-2, 2]^n` to keep it bounded),
    /// each shifted outwards by a random amount, some repeated, in random order.
    fn random_polytope(rng: &mut Lcg, n: usize, m: usize) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
        for k in 0..n {
            for s in [-1.0, 1.0] {
                let mut a = vec![0.0; n];
                a[k] = s;
                rows.push((a, 2.0));
            }
        }
        for _ in 0..m {
            let a: Vec<f64> = (0..n).map(|_| rng.next()).collect();
            let shift = if rng.next() < -0.6 {
                0.0
            } else {
                0.25 * (rng.next() + 1.0)
            };
            rows.push((a.clone(), norm(&a) * (1.0 + shift)));
            if rng.next() < -0.8 {
                rows.push((
                    a.iter().map(|v| 3.0 * v).collect(),
                    3.0 * norm(&a) * (1.0 + shift),
                ));
            }
        }
        unit_rows(rows)
    }

    #[test]
    fn vertices_match_the_brute_force_on_random_polytopes() {
        let mut rng = Lcg(12345);
        for case in 0..60 {
            let n = 2 + case % 4;
            let m = 3 + case % 9;
            let (a, b) = random_polytope(&mut rng, n, m);
            let x0 = vec![0.0; n];
            let got = vertices(&a, &b, &x0).unwrap();
            let want = brute_vertices(&a, &b, &x0);
            assert_eq!(got.len(), want.len(), "case {case}: n {n}, m {}", a.len());
            for (g, w) in got.iter().zip(&want) {
                // Same subset of rows, same factorisation: the same bits.
                assert_eq!(g, w, "case {case}");
            }
            // The rows with each vertex are exactly those tight there.
            let tol = vertex_tol(&a, &b, &x0);
            for (v, rows) in vertices_with_rows(&a, &b, &x0).unwrap() {
                let tight: Vec<usize> = (0..a.len())
                    .filter(|&i| b[i] - dot(&a[i], &v) <= tol)
                    .collect();
                assert_eq!(rows, tight);
            }
        }
    }

    #[test]
    fn degenerate_and_boundary_interior_points() {
        // The cube (three facets at each vertex, as in 3-D), the octahedron's four-row apexes,
        // and an interior point on the boundary: the brute force's answer.
        let (a, b) = split(&hull_from_vertices(&cube_points(3, 0.0, 1.0)).unwrap());
        assert_eq!(
            vertices(&a, &b, &[0.0, 0.5, 0.5]),
            Some(brute_vertices(&a, &b, &[0.5; 3]))
        );
        let mut oct = Vec::new();
        for k in 0..3 {
            for s in [-1.0, 1.0] {
                let mut p = vec![0.0; 3];
                p[k] = s;
                oct.push(p);
            }
        }
        let (a, b) = split(&hull_from_vertices(&oct).unwrap());
        assert_eq!(
            vertices(&a, &b, &[0.0; 3]),
            Some(brute_vertices(&a, &b, &[0.0; 3]))
        );
        // An unbounded set (a cone) and an empty one.
        let cone = vec![vec![-1.0, 0.0], vec![0.0, -1.0], vec![-0.6, -0.8]];
        assert_eq!(vertices(&cone, &[0.0, 0.0, 1.0], &[1.0, 1.0]), None);
        let empty = vec![
            vec![1.0, 0.0],
            vec![-1.0, 0.0],
            vec![0.0, 1.0],
            vec![0.0, -1.0],
        ];
        assert_eq!(vertices(&empty, &[-1.0, -1.0, 1.0, 1.0], &[0.0, 0.0]), None);
    }

    #[test]
    fn twelve_dimensions_and_118_rows_are_quick() {
        // The cube [-1, 1]^12 with 94 of its corners cut off: 4096 - 94 + 94 * 12 vertices,
        // C(118, 12) = 1.1e16 subsets for the brute force.
        let n = 12;
        let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
        for k in 0..n {
            for s in [-1.0, 1.0] {
                let mut a = vec![0.0; n];
                a[k] = s;
                rows.push((a, 1.0));
            }
        }
        for corner in 0..94_u32 {
            let mask = corner.wrapping_mul(2_654_435_761) >> 20;
            let a: Vec<f64> = (0..n)
                .map(|k| if mask >> k & 1 == 1 { 1.0 } else { -1.0 })
                .collect();
            rows.push((a, 11.5));
        }
        let corners: HashSet<Vec<u64>> = rows[24..]
            .iter()
            .map(|(a, _)| a.iter().map(|v| v.to_bits()).collect())
            .collect();
        let (a, b) = unit_rows(rows);
        let start = std::time::Instant::now();
        let vs = vertices(&a, &b, &[0.0; 12]).unwrap();
        let took = start.elapsed();
        assert_eq!(vs.len(), 4096 - corners.len() + corners.len() * 12);
        assert!(took.as_secs_f64() < 20.0, "{took:?}");
    }

    #[test]
    fn six_dimensions_and_40_rows_agree_with_the_brute_force() {
        // Like the fuzz's n = 6 hulls: random tangent planes to a sphere and a box. With 28
        // planes (1035 vertices, 43 rows) this took 0.23 s against 35 s for the brute force's
        // C(43, 6) = 6.1e6 systems; 16 planes keep the brute force's share of the test short.
        let mut rng = Lcg(99);
        let (a, b) = random_polytope(&mut rng, 6, 16);
        let x0 = [0.0; 6];
        let start = std::time::Instant::now();
        let got = vertices(&a, &b, &x0).unwrap();
        let fast = start.elapsed();
        let start = std::time::Instant::now();
        let want = brute_vertices(&a, &b, &x0);
        let slow = start.elapsed();
        eprintln!(
            "{} vertices: dual hull {fast:?}, all 6-subsets {slow:?}",
            got.len()
        );
        assert_eq!(got, want);
        assert!(fast < slow, "{fast:?} vs {slow:?}");
    }

    #[test]
    fn small_helpers() {
        assert_eq!(binomial(5, 2), Some(10));
        assert_eq!(binomial(64, 6), Some(74_974_368));
        assert_eq!(binomial(3, 5), Some(0));
        let mut idx = vec![0, 1];
        let mut seen = vec![idx.clone()];
        while next_combination(&mut idx, 4) {
            seen.push(idx.clone());
        }
        assert_eq!(
            seen,
            vec![
                vec![0, 1],
                vec![0, 2],
                vec![0, 3],
                vec![1, 2],
                vec![1, 3],
                vec![2, 3]
            ]
        );
    }
}

#[cfg(test)]
mod conditioning_tests {
    use super::conditioning;

    #[test]
    fn a_box_is_as_well_conditioned_as_a_basis() {
        // Each vertex of a square is tight on two orthogonal unit rows: |I^-1|_F = sqrt(2).
        let normals = vec![
            vec![1.0, 0.0],
            vec![-1.0, 0.0],
            vec![0.0, 1.0],
            vec![0.0, -1.0],
        ];
        let k = conditioning(&normals, &[1.0, 1.0, 2.0, 2.0], &[0.0, 0.0]).unwrap();
        assert!((k - 2_f64.sqrt()).abs() < 1e-12, "{k}");
    }

    #[test]
    fn a_sharp_vertex_is_ill_conditioned() {
        // A triangle whose apex lies between rows at an angle of 2 t: moving one of them by v
        // moves the apex by about v / sin(2 t).
        let t: f64 = 1e-3;
        let normals = vec![
            vec![t.sin(), t.cos()],
            vec![t.sin(), -t.cos()],
            vec![-1.0, 0.0],
        ];
        let k = conditioning(&normals, &[1.0, 1.0, 1.0], &[0.0, 0.0]).unwrap();
        let expected = 1.0 / (2.0 * t).sin();
        assert!(k >= expected && k <= 2.0 * expected, "{k} vs {expected}");
    }

    #[test]
    fn an_unbounded_set_has_none() {
        let normals = vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![-1.0, -1.0]];
        assert!(conditioning(&normals, &[1.0, 1.0, 1.0], &[0.0, 0.0]).is_some());
        let open = vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![-1.0, 0.0]];
        assert!(conditioning(&open, &[1.0, 1.0, 1.0], &[0.0, 0.0]).is_none());
    }
}
