//! Exact tests of whether a convex polytope meets an axis-aligned box, in 2 and 3 dimensions.
//!
//! Two independent methods, one for each side of `qpgen-workspace inner-approx`:
//!
//! * [`SimplexSat`]: the convex hull of a few points (a simplex of the construction) against
//!   boxes, by the separating axis theorem. Two convex polytopes are disjoint exactly when
//!   their projections onto one of finitely many axes are: the box's face normals, the
//!   polytope's facet normals and, in 3D, the cross products of a box edge direction with a
//!   polytope edge direction. Taking every difference of two points as an edge direction (and
//!   every cross product of two of them as a facet normal) gives a superset of those axes, so
//!   the test needs no face structure. For integer coordinates every projection is an exact
//!   integer.
//! * [`polytope_meets_box`]: a polytope `{x : a_i . x <= b_i}` against a box, from the
//!   inequalities only (the verification). If they meet, either the polytope meets the box's
//!   boundary, so some face of the box clipped by every inequality is non-empty
//!   (Sutherland-Hodgman in 3D, interval clipping of the edges in 2D), or the polytope lies
//!   inside the box, so its interior point does.

/// A point set prepared for separating-axis tests against boxes.
#[derive(Clone, Debug)]
pub struct SimplexSat<const N: usize> {
    /// Axes with the interval `[lo, hi]` of the points' projections.
    axes: Vec<([f64; N], f64, f64)>,
    /// Bounding box of the points.
    lo: [f64; N],
    hi: [f64; N],
}

impl<const N: usize> SimplexSat<N> {
    /// Prepares the hull of `pts` (any number of points; `N` must be 2 or 3, otherwise only
    /// the bounding box is tested and the answer may be a false "meets").
    #[must_use]
    pub fn new(pts: &[[f64; N]]) -> Self {
        let mut lo = [f64::INFINITY; N];
        let mut hi = [f64::NEG_INFINITY; N];
        for p in pts {
            for k in 0..N {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let mut dirs: Vec<[f64; N]> = Vec::new();
        for i in 0..pts.len() {
            for j in i + 1..pts.len() {
                let mut d = [0.0; N];
                for k in 0..N {
                    d[k] = pts[j][k] - pts[i][k];
                }
                if d.iter().any(|&c| c != 0.0) {
                    dirs.push(d);
                }
            }
        }
        let mut axes: Vec<[f64; N]> = Vec::new();
        match N {
            2 => {
                for d in &dirs {
                    let mut a = [0.0; N];
                    a[0] = -d[1];
                    a[1] = d[0];
                    axes.push(a);
                }
            }
            3 => {
                // Facet normals first (they separate most often), then box edge x edge.
                for i in 0..dirs.len() {
                    for j in i + 1..dirs.len() {
                        if let Some(a) = cross_checked(&dirs[i], &dirs[j]) {
                            axes.push(a);
                        }
                    }
                }
                for d in &dirs {
                    for k in 0..3 {
                        let mut e = [0.0; N];
                        e[k] = 1.0;
                        if let Some(a) = cross_checked(&e, d) {
                            axes.push(a);
                        }
                    }
                }
            }
            _ => {}
        }
        let axes = axes
            .into_iter()
            .map(|a| {
                let (mut smin, mut smax) = (f64::INFINITY, f64::NEG_INFINITY);
                for p in pts {
                    let s = dot(&a, p);
                    smin = smin.min(s);
                    smax = smax.max(s);
                }
                (a, smin, smax)
            })
            .collect();
        SimplexSat { axes, lo, hi }
    }

    /// Bounding box of the points.
    #[must_use]
    pub fn bounds(&self) -> ([f64; N], [f64; N]) {
        (self.lo, self.hi)
    }

    /// Whether the hull of the points meets the closed box `centre +- half`.
    #[must_use]
    pub fn meets(&self, centre: &[f64; N], half: &[f64; N]) -> bool {
        for k in 0..N {
            if self.hi[k] < centre[k] - half[k] || self.lo[k] > centre[k] + half[k] {
                return false;
            }
        }
        for (a, smin, smax) in &self.axes {
            let c = dot(a, centre);
            let mut r = 0.0;
            for k in 0..N {
                r += a[k].abs() * half[k];
            }
            if *smax < c - r || *smin > c + r {
                return false;
            }
        }
        true
    }
}

/// `a x b`, or `None` when it is (numerically) zero: an axis that is not trusted is left
/// out, which can only turn a "disjoint" into a "meets".
fn cross_checked<const N: usize>(a: &[f64; N], b: &[f64; N]) -> Option<[f64; N]> {
    let (a, b) = (a.as_slice(), b.as_slice());
    let c = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    let len2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    let scale =
        (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) * (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    if len2 == 0.0 || len2 <= 1e-24 * scale {
        return None;
    }
    let mut out = [0.0; N];
    out.copy_from_slice(&c[..N]);
    Some(out)
}

/// Whether `{x : normals[i] . x <= offsets[i]}` (with `interior` a point of it) meets the closed
/// box `[lo, hi]`, for `n = 2` or `n = 3`. Returns `None` for other dimensions or inconsistent
/// shapes.
///
/// Rows the box satisfies entirely are skipped, a row the box violates entirely answers "no"
/// at once; then the faces of the box (edges in 2D) are clipped by the remaining rows.
#[must_use]
pub fn polytope_meets_box(
    normals: &[Vec<f64>],
    offsets: &[f64],
    interior: &[f64],
    lo: &[f64],
    hi: &[f64],
) -> Option<bool> {
    let n = lo.len();
    if !(n == 2 || n == 3)
        || hi.len() != n
        || interior.len() != n
        || offsets.len() != normals.len()
        || normals.iter().any(|a| a.len() != n)
    {
        return None;
    }
    let Some(cutting) = cutting_rows(normals, offsets, lo, hi) else {
        return Some(false);
    };
    if cutting.is_empty() || (0..n).all(|k| lo[k] <= interior[k] && interior[k] <= hi[k]) {
        return Some(true);
    }
    let meets = clipped_faces(normals, offsets, &cutting, lo, hi)
        .next()
        .is_some();
    Some(meets)
}

/// The least value of `c . x` over the points of the closed box `[lo, hi]` that satisfy every
/// `normals[i] . x <= offsets[i]`, for `n = 2` or `n = 3`; `None` when there are none (or for
/// other dimensions). `inner` are points of the polytope (e.g. its vertices) that the minimum
/// may be attained at when they lie inside the box: pass every vertex of the polytope near the
/// box.
///
/// The minimum is attained at a vertex of the intersection; each is a vertex of the polytope
/// inside the box or a vertex of a box face (edge in 2D) clipped by the inequalities.
#[must_use]
#[allow(clippy::many_single_char_names)]
pub fn min_over_box_and_polytope(
    normals: &[Vec<f64>],
    offsets: &[f64],
    inner: &[Vec<f64>],
    lo: &[f64],
    hi: &[f64],
    c: &[f64],
) -> Option<f64> {
    let n = lo.len();
    if !(n == 2 || n == 3) || hi.len() != n || c.len() != n {
        return None;
    }
    let cutting = cutting_rows(normals, offsets, lo, hi)?;
    let value = |x: &[f64]| -> f64 { (0..n).map(|k| c[k] * x[k]).sum() };
    let inside = inner
        .iter()
        .filter(|p| p.len() == n && (0..n).all(|k| lo[k] <= p[k] && p[k] <= hi[k]))
        .map(|p| value(p));
    let on_faces = clipped_faces(normals, offsets, &cutting, lo, hi)
        .flatten()
        .map(|p| value(&p[..n]));
    inside.chain(on_faces).reduce(f64::min)
}

/// The rows that cut the box `[lo, hi]`: those that neither hold on all of it nor fail on all
/// of it. `None` when a row fails on the whole box, so the box misses the polytope.
fn cutting_rows(
    normals: &[Vec<f64>],
    offsets: &[f64],
    lo: &[f64],
    hi: &[f64],
) -> Option<Vec<usize>> {
    let mut cutting = Vec::new();
    for (i, a) in normals.iter().enumerate() {
        let (mut min, mut max) = (0.0, 0.0);
        for k in 0..lo.len() {
            let (p, q) = (a[k] * lo[k], a[k] * hi[k]);
            min += p.min(q);
            max += p.max(q);
        }
        if min > offsets[i] {
            return None;
        }
        if max > offsets[i] {
            cutting.push(i);
        }
    }
    Some(cutting)
}

/// The faces of the box `[lo, hi]` (its four edges for `n = 2`, as parameter intervals) clipped
/// by the rows `cutting`, one at a time: each non-empty piece as its vertices (for `n = 2` the
/// two ends of the clipped edge, third coordinate 0).
fn clipped_faces<'a>(
    normals: &'a [Vec<f64>],
    offsets: &'a [f64],
    cutting: &'a [usize],
    lo: &'a [f64],
    hi: &'a [f64],
) -> Box<dyn Iterator<Item = Vec<[f64; 3]>> + 'a> {
    if lo.len() == 2 {
        let corners = [
            [lo[0], lo[1]],
            [hi[0], lo[1]],
            [hi[0], hi[1]],
            [lo[0], hi[1]],
        ];
        return Box::new((0..4).filter_map(move |e| {
            let (p, q) = (corners[e], corners[(e + 1) % 4]);
            let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
            for &i in cutting {
                let a = &normals[i];
                let sp = a[0] * p[0] + a[1] * p[1] - offsets[i];
                let sq = a[0] * q[0] + a[1] * q[1] - offsets[i];
                if sp > 0.0 && sq > 0.0 {
                    return None;
                }
                if sp > 0.0 {
                    t0 = t0.max(sp / (sp - sq));
                } else if sq > 0.0 {
                    t1 = t1.min(sp / (sp - sq));
                }
                if t0 > t1 {
                    return None;
                }
            }
            let at = |t: f64| [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), 0.0];
            Some(vec![at(t0), at(t1)])
        }));
    }
    // The six faces as quadrilaterals, by axis and side.
    Box::new((0..6).filter_map(move |face| {
        let axis = face / 2;
        let side = if face % 2 == 0 { lo[axis] } else { hi[axis] };
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let mut poly: Vec<[f64; 3]> = [
            (lo[u], lo[v]),
            (hi[u], lo[v]),
            (hi[u], hi[v]),
            (lo[u], hi[v]),
        ]
        .iter()
        .map(|&(a, b)| {
            let mut p = [0.0; 3];
            p[axis] = side;
            p[u] = a;
            p[v] = b;
            p
        })
        .collect();
        for &i in cutting {
            poly = clip(&poly, &normals[i], offsets[i]);
            if poly.is_empty() {
                return None;
            }
        }
        Some(poly)
    }))
}

/// Sutherland-Hodgman: the part of the convex polygon `poly` with `a . x <= b`.
#[allow(clippy::many_single_char_names)]
fn clip(poly: &[[f64; 3]], a: &[f64], b: f64) -> Vec<[f64; 3]> {
    let s: Vec<f64> = poly
        .iter()
        .map(|p| a[0] * p[0] + a[1] * p[1] + a[2] * p[2] - b)
        .collect();
    if s.iter().all(|&v| v <= 0.0) {
        return poly.to_vec();
    }
    let mut out = Vec::with_capacity(poly.len() + 1);
    for i in 0..poly.len() {
        let j = (i + 1) % poly.len();
        let (p, q) = (poly[i], poly[j]);
        if s[i] <= 0.0 {
            out.push(p);
        }
        if (s[i] <= 0.0) != (s[j] <= 0.0) {
            let t = s[i] / (s[i] - s[j]);
            out.push([
                p[0] + t * (q[0] - p[0]),
                p[1] + t * (q[1] - p[1]),
                p[2] + t * (q[2] - p[2]),
            ]);
        }
    }
    out
}

fn dot<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    let mut s = 0.0;
    for k in 0..N {
        s += a[k] * b[k];
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows of the hull of `pts` (3D), `None` when it is flat.
    fn rows(pts: &[[f64; 3]]) -> Option<(Vec<Vec<f64>>, Vec<f64>)> {
        let v: Vec<Vec<f64>> = pts.iter().map(|p| p.to_vec()).collect();
        qpgen::math::geometry::hull_from_vertices(&v)
            .ok()
            .map(|r| r.into_iter().unzip())
    }

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            #[allow(clippy::cast_precision_loss)]
            let r = (self.0 >> 11) as f64 / (1_u64 << 53) as f64;
            r
        }
    }

    #[test]
    fn both_methods_agree_on_random_tetrahedra_and_boxes() {
        let mut rng = Lcg(3);
        let mut meets = 0;
        for _ in 0..3000 {
            // Small integer coordinates: many touching and degenerate cases.
            let pts: Vec<[f64; 3]> = (0..4)
                .map(|_| [0, 1, 2].map(|_| (rng.next() * 6.0).floor()))
                .collect();
            let c = [0, 1, 2].map(|_| 1.0 + 2.0 * (rng.next() * 3.0).floor());
            let half = [1.0 - 1e-6; 3];
            let sat = SimplexSat::new(&pts).meets(&c, &half);
            let Some((a, b)) = rows(&pts) else {
                continue;
            };
            let centroid: Vec<f64> = (0..3)
                .map(|k| pts.iter().map(|p| p[k]).sum::<f64>() / 4.0)
                .collect();
            let lo: Vec<f64> = (0..3).map(|k| c[k] - half[k]).collect();
            let hi: Vec<f64> = (0..3).map(|k| c[k] + half[k]).collect();
            let clip = polytope_meets_box(&a, &b, &centroid, &lo, &hi).unwrap();
            assert_eq!(sat, clip, "{pts:?} box {c:?}");
            meets += usize::from(sat);
        }
        assert!(meets > 100, "{meets}");
    }

    #[test]
    fn touching_is_not_meeting() {
        // A triangle through the corner (1, 1) of the square [1, 3]^2 (2D).
        let tri = [[0.0, 2.0], [2.0, 0.0], [0.0, 0.0]];
        let half = [1.0 - 1e-6; 2];
        assert!(!SimplexSat::new(&tri).meets(&[2.0, 2.0], &half));
        assert!(SimplexSat::new(&tri).meets(&[2.0, 2.0], &[1.0; 2]));
        let a = vec![vec![1.0, 1.0], vec![-1.0, 0.0], vec![0.0, -1.0]];
        let b = vec![2.0, 0.0, 0.0];
        let lo = [1.0 + 1e-6; 2];
        let hi = [3.0 - 1e-6; 2];
        assert_eq!(
            polytope_meets_box(&a, &b, &[0.5, 0.5], &lo, &hi),
            Some(false)
        );
        assert_eq!(
            polytope_meets_box(&a, &b, &[0.5, 0.5], &[1.0, 0.5], &[3.0, 3.0]),
            Some(true)
        );
        // A polytope inside the box.
        assert_eq!(
            polytope_meets_box(&a, &b, &[0.5, 0.5], &[-5.0, -5.0], &[5.0, 5.0]),
            Some(true)
        );
    }

    #[test]
    fn random_triangles_2d_agree() {
        let mut rng = Lcg(8);
        for _ in 0..3000 {
            let pts: Vec<[f64; 2]> = (0..3)
                .map(|_| [0, 1].map(|_| (rng.next() * 6.0).floor()))
                .collect();
            let area = (pts[1][0] - pts[0][0]) * (pts[2][1] - pts[0][1])
                - (pts[1][1] - pts[0][1]) * (pts[2][0] - pts[0][0]);
            if area == 0.0 {
                continue;
            }
            let c = [0, 1].map(|_| 1.0 + 2.0 * (rng.next() * 3.0).floor());
            let half = [1.0 - 1e-6; 2];
            let sat = SimplexSat::new(&pts).meets(&c, &half);
            let v: Vec<Vec<f64>> = pts.iter().map(|p| p.to_vec()).collect();
            let (a, b): (Vec<Vec<f64>>, Vec<f64>) = qpgen::math::geometry::hull_from_vertices(&v)
                .unwrap()
                .into_iter()
                .unzip();
            let centroid: Vec<f64> = (0..2)
                .map(|k| pts.iter().map(|p| p[k]).sum::<f64>() / 3.0)
                .collect();
            let lo: Vec<f64> = (0..2).map(|k| c[k] - half[k]).collect();
            let hi: Vec<f64> = (0..2).map(|k| c[k] + half[k]).collect();
            assert_eq!(
                sat,
                polytope_meets_box(&a, &b, &centroid, &lo, &hi).unwrap(),
                "{pts:?} {c:?}"
            );
        }
    }
}
