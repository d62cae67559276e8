//! Generates the solvers the property tests run: random bounded polytopes of several families
//! (including degenerate ones) are built in memory from a seed, sent through the real
//! generator (`qpgen::parse_str`, `validate`, `generate`, `render`) and written, together with
//! the original `A`, `b` and weights of each file and a registry of adapter functions, to
//! `$OUT_DIR/solvers.rs`.
//!
//! The seed comes from `QPGEN_TEST_SEED` (decimal or `0x` hex; default [`DEFAULT_SEED`]); the
//! same seed gives the same polytopes. It is written out as `SEED`, which also seeds the
//! tests' proptest runners. The committed example polytopes of `polytopes/` are added as they
//! are, and one fixed regression case (see `ridge_2d`).

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use qpgen::math::rng::SplitMix64;

/// Explicit solvers are generated (and tested) for polytopes with at most this many variables.
const EXPLICIT_MAX_DIM: usize = 3;

/// Seed used when `QPGEN_TEST_SEED` is not set.
const DEFAULT_SEED: u64 = 0x5EED_2024_0001;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

fn add(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + y).collect()
}

fn sub(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

fn scaled(a: &[f64], s: f64) -> Vec<f64> {
    a.iter().map(|x| x * s).collect()
}

fn unit(n: usize, k: usize, sign: f64) -> Vec<f64> {
    let mut v = vec![0.0; n];
    v[k] = sign;
    v
}

/// A unit vector orthogonal to the unit vector `a` (and to `avoid`, if given and possible).
fn orthogonal(rng: &mut SplitMix64, a: &[f64], avoid: Option<&[f64]>) -> Vec<f64> {
    loop {
        let mut v = rng.direction(a.len());
        for w in std::iter::once(a).chain(avoid) {
            let c = dot(&v, w) / dot(w, w);
            v = sub(&v, &scaled(w, c));
        }
        let nv = norm(&v);
        if nv > 1e-3 {
            return scaled(&v, 1.0 / nv);
        }
    }
}

/// One polytope file to generate.
struct Spec {
    family: &'static str,
    notes: String,
    n: usize,
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    /// Construction centre; offered as `interior_point` when `give_interior` is set.
    center: Vec<f64>,
    give_interior: bool,
    weights: Option<Vec<f64>>,
    /// Whether to generate an `f32` solver too (not for rows nearly parallel below 1e-2).
    f32: bool,
}

impl Spec {
    fn new(family: &'static str, notes: String, center: Vec<f64>) -> Self {
        Spec {
            family,
            notes,
            n: center.len(),
            a: Vec::new(),
            b: Vec::new(),
            center,
            give_interior: false,
            weights: None,
            f32: true,
        }
    }

    fn row(&mut self, a: Vec<f64>, b: f64) {
        self.a.push(a);
        self.b.push(b);
    }

    /// Planes tangent to the ellipsoid `c + diag(radii) u`, `|u| = 1`, at random points.
    fn tangent_rows(&mut self, rng: &mut SplitMix64, count: usize, radii: &[f64]) {
        for _ in 0..count {
            let u = rng.direction(self.n);
            let p: Vec<f64> = self
                .center
                .iter()
                .zip(&u)
                .zip(radii)
                .map(|((c, u), r)| c + r * u)
                .collect();
            let normal: Vec<f64> = u.iter().zip(radii).map(|(u, r)| u / r).collect();
            let nn = norm(&normal);
            let normal = scaled(&normal, 1.0 / nn);
            let b = dot(&normal, &p);
            self.row(normal, b);
        }
    }

    /// The box `|x_k - c_k| <= half_k`.
    fn box_rows(&mut self, half: &[f64]) {
        for (k, h) in half.iter().copied().enumerate() {
            let c = self.center[k];
            self.row(unit(self.n, k, 1.0), c + h);
            self.row(unit(self.n, k, -1.0), -(c - h));
        }
    }

    /// Moves the polytope by `shift`.
    fn translate(&mut self, shift: &[f64]) {
        for (a, b) in self.a.iter().zip(&mut self.b) {
            *b += dot(a, shift);
        }
        self.center = add(&self.center, shift);
    }
}

/// Convex polygon through random points on an ellipse, in angular order.
fn hull_2d(rng: &mut SplitMix64, spec: &mut Spec, k: usize, radii: &[f64]) {
    let c = spec.center.clone();
    #[allow(clippy::cast_precision_loss)]
    let points: Vec<Vec<f64>> = (0..k)
        .map(|i| {
            let t = 2.0 * PI * (i as f64 + rng.uniform(0.1, 0.9)) / k as f64;
            vec![c[0] + radii[0] * t.cos(), c[1] + radii[1] * t.sin()]
        })
        .collect();
    for i in 0..k {
        let (p, q) = (&points[i], &points[(i + 1) % k]);
        let normal = vec![q[1] - p[1], p[0] - q[0]];
        let nn = norm(&normal);
        let normal = scaled(&normal, 1.0 / nn);
        let b = dot(&normal, p);
        spec.row(normal, b);
    }
}

fn cross(u: &[f64], v: &[f64]) -> Vec<f64> {
    vec![
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ]
}

/// Facets of the hull of random points on an ellipsoid in 3-D, by brute force over triples.
fn hull_3d(rng: &mut SplitMix64, spec: &mut Spec, k: usize, radii: &[f64]) {
    let c = spec.center.clone();
    let points: Vec<Vec<f64>> = (0..k)
        .map(|_| {
            let u = rng.direction(3);
            (0..3).map(|j| c[j] + radii[j] * u[j]).collect()
        })
        .collect();
    let size = radii.iter().fold(0.0_f64, |m, r| m.max(*r));
    let tol = 1e-9 * size;
    let mut facets: Vec<(Vec<f64>, f64)> = Vec::new();
    for i in 0..k {
        for j in i + 1..k {
            for l in j + 1..k {
                let nrm = cross(&sub(&points[j], &points[i]), &sub(&points[l], &points[i]));
                let nn = norm(&nrm);
                if nn < 1e-9 * size * size {
                    continue;
                }
                let mut normal = scaled(&nrm, 1.0 / nn);
                let mut b = dot(&normal, &points[i]);
                if dot(&normal, &c) > b {
                    normal = scaled(&normal, -1.0);
                    b = -b;
                }
                let supporting = points.iter().all(|p| dot(&normal, p) <= b + tol);
                let known = facets.iter().any(|(f, _)| norm(&sub(f, &normal)) < 1e-9);
                if supporting && !known {
                    facets.push((normal, b));
                }
            }
        }
    }
    for (a, b) in facets {
        spec.row(a, b);
    }
}

/// Hull of points on an ellipsoid: exact facets for n = 2, 3; tangent planes plus a box above.
fn ellipsoid_hull(
    rng: &mut SplitMix64,
    n: usize,
    k: usize,
    center: Vec<f64>,
    radii: &[f64],
) -> Spec {
    let mut spec = Spec::new(
        "ellipsoid-hull",
        format!("hull of {k} random points on an ellipsoid with semi-axes {radii:?}"),
        center,
    );
    match n {
        2 => hull_2d(rng, &mut spec, k, radii),
        3 => hull_3d(rng, &mut spec, k, radii),
        _ => {
            spec.notes = format!(
                "{k} random planes tangent to an ellipsoid with semi-axes {radii:?}, plus a box"
            );
            spec.tangent_rows(rng, k, radii);
            let half: Vec<f64> = radii.iter().map(|r| 1.05 * r).collect();
            spec.box_rows(&half);
        }
    }
    spec
}

/// Random planes tangent to a sphere of radius `r`, plus the box `|x - c| <= 1.3 r`.
fn tangent_sphere(rng: &mut SplitMix64, n: usize, count: usize, r: f64) -> Spec {
    let mut spec = Spec::new(
        "tangent-sphere",
        format!("{count} random planes tangent to a sphere of radius {r:.3}, box-bounded"),
        vec![0.0; n],
    );
    spec.tangent_rows(rng, count, &vec![r; n]);
    spec.box_rows(&vec![1.3 * r; n]);
    spec
}

/// `sum |x_k| <= r`: the cross-polytope, 2^(n-1) facets at every vertex.
fn cross_polytope(n: usize, r: f64) -> Spec {
    let mut spec = Spec::new(
        "degenerate",
        format!(
            "cross-polytope |x|_1 <= {r}: 2^{} facets meet at every vertex",
            n - 1
        ),
        vec![0.0; n],
    );
    for mask in 0..(1usize << n) {
        let a: Vec<f64> = (0..n)
            .map(|k| if mask >> k & 1 == 1 { -1.0 } else { 1.0 })
            .collect();
        spec.row(a, r);
    }
    spec
}

/// Square pyramid over `[-1, 1]^2` with apex `(0, 0, h)`, plus box rows that touch it
/// along the base edges (weakly redundant).
fn square_pyramid(h: f64) -> Spec {
    let mut spec = Spec::new(
        "degenerate",
        format!("square pyramid, apex height {h}: 4 facets at the apex; box rows touching the base edges"),
        vec![0.0, 0.0, 0.25 * h],
    );
    spec.row(vec![0.0, 0.0, -1.0], 0.0);
    for (i, j) in [(0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)] {
        let mut a = vec![0.0, 0.0, 1.0];
        a[i] = j * h;
        spec.row(a, h);
    }
    for k in 0..2 {
        spec.row(unit(3, k, 1.0), 1.0);
        spec.row(unit(3, k, -1.0), 1.0);
    }
    spec
}

/// `dirs.len()` planes through one apex `(0, ..., 0, h)` whose normals lean away from the
/// axis by `slope`, closed by the base `x_n >= 0`.
fn cone(n: usize, dirs: &[Vec<f64>], h: f64, slope: f64) -> Spec {
    let mut apex = vec![0.0; n];
    apex[n - 1] = h;
    let mut center = vec![0.0; n];
    center[n - 1] = 0.2 * h;
    let mut spec = Spec::new(
        "degenerate",
        format!(
            "{} planes through one apex (slope {slope}), closed by a base plane",
            dirs.len()
        ),
        center,
    );
    for d in dirs {
        let mut a: Vec<f64> = d.iter().map(|v| v * slope).collect();
        a.push(1.0);
        let nn = norm(&a);
        let a = scaled(&a, 1.0 / nn);
        let b = dot(&a, &apex);
        spec.row(a, b);
    }
    spec.row(unit(n, n - 1, -1.0), 0.0);
    spec
}

/// Directions in `R^k` that positively span it: `+-e_j`, plus `extra` random ones.
fn spanning_dirs(rng: &mut SplitMix64, k: usize, extra: usize) -> Vec<Vec<f64>> {
    let mut dirs = Vec::new();
    for j in 0..k {
        dirs.push(unit(k, j, 1.0));
        dirs.push(unit(k, j, -1.0));
    }
    for _ in 0..extra {
        dirs.push(rng.direction(k));
    }
    dirs
}

/// The cube `[-1, 1]^n` cut by `sum x <= n - 2`, a plane through the `n` vertices with one
/// coordinate at -1: `n + 1` facets meet at each of them.
fn cube_cut(n: usize) -> Spec {
    let mut spec = Spec::new(
        "degenerate",
        format!(
            "cube [-1,1]^{n} cut by sum x <= {}: {} facets at each of {n} vertices",
            n - 2,
            n + 1
        ),
        vec![-0.1; n],
    );
    spec.box_rows(&vec![1.0; n]);
    #[allow(clippy::cast_precision_loss)]
    spec.row(vec![1.0; n], n as f64 - 2.0);
    spec
}

/// A 2-D polygon with extra lines through one vertex (weakly redundant rows).
fn fan_2d() -> Spec {
    let mut spec = Spec::new(
        "degenerate",
        "triangle with apex (0, 1) and 5 more lines through the apex".into(),
        vec![0.0, 0.2],
    );
    spec.row(vec![0.0, -1.0], 0.5);
    for k in 0..7 {
        // Normal angles from 30 to 150 degrees; the first and last are the two edges.
        let t = PI * (30.0 + 20.0 * f64::from(k)) / 180.0;
        let a = vec![t.cos(), t.sin()];
        let b = a[1];
        spec.row(a, b);
    }
    spec
}

/// Adds an exact duplicate, scaled copies, zero rows and redundant rows to `spec`.
fn add_duplicates(rng: &mut SplitMix64, spec: &mut Spec) {
    let m = spec.a.len();
    let r0 = rng.next_u64() as usize % m;
    spec.row(spec.a[r0].clone(), spec.b[r0]);
    for factor in [1e-6, 1e6, rng.log_uniform(-6.0, 6.0)] {
        let r = rng.next_u64() as usize % m;
        spec.row(scaled(&spec.a[r], factor), spec.b[r] * factor);
    }
    let scale = spec
        .b
        .iter()
        .zip(&spec.a)
        .map(|(b, a)| (b - dot(a, &spec.center)).abs() / norm(a))
        .fold(0.0, f64::max);
    spec.row(vec![0.0; spec.n], 0.0);
    spec.row(vec![0.0; spec.n], 1.0);
    for _ in 0..2 {
        let u = rng.direction(spec.n);
        let b = dot(&u, &spec.center) + 3.0 * scale;
        spec.row(u, b);
    }
    // A copy of a row, loosened a little: redundant by a clear margin.
    let r = rng.next_u64() as usize % m;
    let loose = spec.b[r] + 0.1 * scale * norm(&spec.a[r]);
    spec.row(spec.a[r].clone(), loose);
    spec.notes.push_str("; plus an exact duplicate, copies scaled by 1e-6 and 1e6, two zero rows (b = 0, 1) and 3 redundant rows");
}

/// Adds rows nearly parallel to a row of `spec` through a point `p` of its facet: one
/// rotated by `angle` (and a second one in an orthogonal direction when n >= 3).
fn add_nearly_parallel(rng: &mut SplitMix64, spec: &mut Spec, angle: f64, r: f64) {
    let u = rng.direction(spec.n);
    let p = add(&spec.center, &scaled(&u, r));
    let a = u.clone();
    spec.row(a.clone(), dot(&a, &p));
    let t1 = orthogonal(rng, &a, None);
    let a1 = add(&scaled(&a, angle.cos()), &scaled(&t1, angle.sin()));
    spec.row(a1.clone(), dot(&a1, &p));
    if spec.n >= 3 {
        let t2 = orthogonal(rng, &a, Some(&t1));
        let a2 = add(&scaled(&a, angle.cos()), &scaled(&t2, angle.sin()));
        spec.row(a2.clone(), dot(&a2, &p));
    }
    spec.notes.push_str(&format!(
        "; plus rows at angles {angle:e} through one point of a tangent plane"
    ));
}

/// Adds a slab `|a . (x - c)| <= half` in a random direction.
fn add_slab(rng: &mut SplitMix64, spec: &mut Spec, half: f64) {
    let a = rng.direction(spec.n);
    let ac = dot(&a, &spec.center);
    spec.row(a.clone(), ac + half);
    spec.row(scaled(&a, -1.0), -ac + half);
    spec.notes
        .push_str(&format!("; plus a slab pair of half-width {half:.3}"));
}

/// Multiplies every row (and its `b`) by a random factor in `[1e-6, 1e6]`.
fn scale_rows(rng: &mut SplitMix64, spec: &mut Spec) {
    for (a, b) in spec.a.iter_mut().zip(&mut spec.b) {
        let f = rng.log_uniform(-6.0, 6.0);
        *a = scaled(a, f);
        *b *= f;
    }
    spec.family = "scaled-rows";
    spec.notes
        .push_str("; every row scaled by a random factor in [1e-6, 1e6]");
}

fn weights(rng: &mut SplitMix64, spec: &mut Spec) {
    spec.weights = Some((0..spec.n).map(|_| rng.log_uniform(-1.0, 1.0)).collect());
    spec.family = "weighted";
    spec.notes.push_str("; diagonal weights in [0.1, 10]");
}

/// Every polytope of the test set, in a fixed order.
#[allow(clippy::too_many_lines)]
fn specs(rng: &mut SplitMix64) -> Vec<Spec> {
    // (1) Hulls of points on an ellipsoid.
    let mut out = vec![
        ellipsoid_hull(rng, 2, 9, vec![0.0, 0.0], &[3.0, 1.5]),
        ellipsoid_hull(rng, 3, 14, vec![0.0; 3], &[4.0, 3.0, 2.0]),
        ellipsoid_hull(rng, 3, 9, vec![1.0, -2.0, 0.5], &[1.0, 2.0, 1.5]),
        ellipsoid_hull(rng, 4, 20, vec![0.0; 4], &[5.0, 4.0, 3.0, 2.0]),
        ellipsoid_hull(rng, 6, 30, vec![0.0; 6], &[3.0, 3.0, 2.0, 2.0, 1.0, 1.0]),
    ];
    // (2) Planes tangent to a sphere.
    for (n, count) in [(2, 7), (3, 16), (4, 24), (6, 40)] {
        let r = rng.log_uniform(-0.3, 1.7);
        out.push(tangent_sphere(rng, n, count, r));
    }
    // (3) Degenerate vertices.
    out.push(cross_polytope(3, 2.0));
    out.push(cross_polytope(4, 1.0));
    out.push(cross_polytope(6, 3.0));
    out.push(square_pyramid(2.0));
    let ring: Vec<Vec<f64>> = (0..8)
        .map(|k| {
            let t = 2.0 * PI * f64::from(k) / 8.0;
            vec![t.cos(), t.sin()]
        })
        .collect();
    out.push(cone(3, &ring, 2.0, 1.0));
    let dirs = spanning_dirs(rng, 3, 1);
    out.push(cone(4, &dirs, 3.0, 0.7));
    let dirs = spanning_dirs(rng, 5, 2);
    out.push(cone(6, &dirs, 3.0, 1.5));
    out.push(fan_2d());
    out.push(cube_cut(3));
    out.push(cube_cut(6));
    // (4) Duplicates, zero rows, redundant rows, slabs and nearly parallel rows.
    for (n, count) in [(2, 6), (3, 12), (4, 16), (6, 24)] {
        let mut spec = tangent_sphere(rng, n, count, 2.0);
        spec.family = "duplicates";
        add_duplicates(rng, &mut spec);
        out.push(spec);
    }
    for n in [3, 6] {
        let mut spec = tangent_sphere(rng, n, 4 * n, 5.0);
        spec.family = "slab";
        add_slab(rng, &mut spec, 0.5);
        out.push(spec);
    }
    for (n, angle) in [
        (2, 1e-2),
        (3, 1e-2),
        (3, 1e-4),
        (4, 1e-4),
        (3, 1e-6),
        (6, 1e-6),
    ] {
        let mut spec = tangent_sphere(rng, n, 4 * n, 3.0);
        spec.family = "nearly-parallel";
        add_nearly_parallel(rng, &mut spec, angle, 3.0);
        spec.f32 = angle >= 1e-2;
        out.push(spec);
    }
    // (5) Rows scaled by random factors.
    let mut spec = ellipsoid_hull(rng, 2, 8, vec![0.5, 0.5], &[2.0, 1.0]);
    scale_rows(rng, &mut spec);
    out.push(spec);
    let mut spec = ellipsoid_hull(rng, 3, 12, vec![0.0; 3], &[2.0, 3.0, 4.0]);
    scale_rows(rng, &mut spec);
    out.push(spec);
    let mut spec = tangent_sphere(rng, 4, 16, 1.0);
    scale_rows(rng, &mut spec);
    out.push(spec);
    let mut spec = cone(6, &spanning_dirs(rng, 5, 1), 2.0, 1.0);
    scale_rows(rng, &mut spec);
    out.push(spec);
    // (6) Far from the origin.
    let mut spec = ellipsoid_hull(rng, 3, 16, vec![135.0; 3], &[40.0, 35.0, 30.0]);
    spec.family = "offset";
    out.push(spec);
    let mut spec = tangent_sphere(rng, 6, 30, 30.0);
    spec.translate(&[135.0, 90.0, 135.0, 180.0, 135.0, 45.0]);
    spec.family = "offset";
    out.push(spec);
    for (n, r) in [(2, 5.0), (4, 50.0)] {
        let mut spec = tangent_sphere(rng, n, 6 * n, r);
        spec.translate(&vec![1e4; n]);
        spec.family = "offset";
        out.push(spec);
    }
    let mut spec = cross_polytope(3, 20.0);
    spec.translate(&[1e4, -1e4, 1e4]);
    spec.family = "offset";
    out.push(spec);
    // (7) Weighted projections.
    for (n, count) in [(2, 7), (4, 20)] {
        let mut spec = tangent_sphere(rng, n, count, 2.0);
        weights(rng, &mut spec);
        out.push(spec);
    }
    let mut spec = ellipsoid_hull(rng, 3, 12, vec![0.0; 3], &[3.0, 2.0, 1.0]);
    weights(rng, &mut spec);
    out.push(spec);
    let mut spec = cross_polytope(3, 1.0);
    weights(rng, &mut spec);
    out.push(spec);
    let mut spec = cone(6, &spanning_dirs(rng, 5, 0), 2.0, 1.0);
    weights(rng, &mut spec);
    out.push(spec);
    let mut spec = ellipsoid_hull(rng, 3, 14, vec![135.0; 3], &[40.0, 35.0, 30.0]);
    weights(rng, &mut spec);
    out.push(spec);

    // Half of them give their construction centre as the interior point, when it is
    // safely inside; the others leave the safe point to the Chebyshev centre.
    for (i, spec) in out.iter_mut().enumerate() {
        spec.give_interior = i % 2 == 0 && inside_by_margin(spec);
    }
    out.push(ridge_2d());
    out.push(far_redundant_row());
    out
}

/// Regression: the cube `[-1, 1]^3` plus the row `-x1 - x2 - x3 <= 1e9`, redundant by far.
/// Validation must accept it (and drop the row).
fn far_redundant_row() -> Spec {
    let mut spec = Spec::new(
        "regression",
        "cube [-1, 1]^3 plus the redundant row -x1 - x2 - x3 <= 1e9".into(),
        vec![0.0; 3],
    );
    spec.box_rows(&[1.0; 3]);
    spec.row(vec![-1.0; 3], 1e9);
    spec
}

/// Regression: two rows at an angle of 1e-6 through the vertex `(0, 1)` of a square. Inputs
/// `(0, 1) + R (l1 (0, 1) + l2 (1e-6, 1))`, `l1, l2 > 0`, project onto the vertex.
fn ridge_2d() -> Spec {
    let theta: f64 = 1e-6;
    let mut spec = Spec::new(
        "regression",
        "square [-1, 1]^2 whose top edge y <= 1 meets a second row at an angle of 1e-6 in (0, 1)"
            .into(),
        vec![0.0, 0.0],
    );
    spec.row(vec![0.0, 1.0], 1.0);
    spec.row(vec![theta.sin(), theta.cos()], theta.cos());
    spec.row(vec![1.0, 0.0], 1.0);
    spec.row(vec![-1.0, 0.0], 1.0);
    spec.row(vec![0.0, -1.0], 1.0);
    spec.give_interior = true;
    spec.f32 = false;
    spec
}

/// The committed example polytopes of `polytopes/` (read from disk, as in the repository).
fn examples() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../polytopes");
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|e| e == "json"));
    files.sort();
    files
        .into_iter()
        .map(|p| {
            println!("cargo:rerun-if-changed={}", p.display());
            let text =
                std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (
                format!(
                    "polytopes/{}",
                    p.file_name().unwrap_or_default().to_string_lossy()
                ),
                text,
            )
        })
        .collect()
}

/// Whether the construction centre has slack of at least 1% of the largest slack on each row.
fn inside_by_margin(spec: &Spec) -> bool {
    let slacks: Vec<f64> = spec
        .a
        .iter()
        .zip(&spec.b)
        .filter(|(a, _)| a.iter().any(|v| *v != 0.0))
        .map(|(a, b)| (b - dot(a, &spec.center)) / norm(a))
        .collect();
    let max = slacks.iter().fold(0.0_f64, |m, s| m.max(*s));
    slacks.iter().all(|s| *s > 1e-2 * max)
}

fn seed() -> u64 {
    let Ok(text) = std::env::var("QPGEN_TEST_SEED") else {
        return DEFAULT_SEED;
    };
    let text = text.trim();
    let parsed = match text.strip_prefix("0x").or_else(|| text.strip_prefix("0X")) {
        Some(hex) => u64::from_str_radix(&hex.replace('_', ""), 16),
        None => text.replace('_', "").parse(),
    };
    parsed.unwrap_or_else(|e| panic!("QPGEN_TEST_SEED={text:?} is not a u64: {e}"))
}

/// What the registry records of a polytope file.
struct Described {
    family: String,
    notes: String,
    n: usize,
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    weights: Option<Vec<f64>>,
    interior: Option<Vec<f64>>,
}

impl Described {
    fn new(file: Option<&qpgen::PolytopeFile>, name: &str) -> Self {
        let file = file.cloned().unwrap_or_default();
        let a = file.a.unwrap_or_default();
        let family = match file.name.as_deref() {
            Some(full) if full.starts_with(name) => {
                let rest = full.trim_start_matches(name).trim_start_matches('-');
                rest.rsplit_once("-n").map_or(rest, |(f, _)| f).to_string()
            }
            _ => "example".to_string(),
        };
        Described {
            family,
            notes: file.notes.unwrap_or_default(),
            n: a.first().map_or(0, Vec::len),
            a,
            b: file.b.unwrap_or_default(),
            weights: file.weights,
            interior: file.interior_point,
        }
    }
}

/// A Rust slice literal of `f64`s (`{:?}` prints the shortest representation that round-trips).
fn slice(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("&[{}]", items.join(", "))
}

fn generate(
    poly: &qpgen::Polytope,
    (scalar, method): (qpgen::Scalar, qpgen::Method),
    module: &str,
    source: &str,
    seed: u64,
) -> Result<String, String> {
    let options = qpgen::Options::default()
        .scalar(scalar)
        .method(method)
        .module_name(module);
    let tokens = qpgen::generate(poly, &options).map_err(|e| e.to_string())?;
    let command = format!(
        "tests/build.rs with QPGEN_TEST_SEED={seed:#x} ({} solver {module})",
        scalar.name()
    );
    qpgen::render(
        &tokens,
        &qpgen::Header {
            source,
            command: &command,
            report: &[],
        },
    )
    .map_err(|e| e.to_string())
}

const PREAMBLE: &str = r"// Solvers generated by tests/build.rs; see that file. Not committed.

/// Builds the registry entry of one generated module: adapters taking and returning `f64`
/// slices (the module's own type inside), and its public constants.
macro_rules! qpgen_variant {
    ($m:ident, $method:literal, $active:expr) => {
        ::qpgen_tests::reference::Variant {
            module: stringify!($m),
            project: {
                fn project(y: &[f64]) -> ::qpgen_tests::reference::Outcome {
                    let mut v = [0.0; $m::N_VARS];
                    for (d, s) in v.iter_mut().zip(y) {
                        *d = <$m::Real as ::qpgen_tests::reference::Real>::from_f64(*s);
                    }
                    let s = $m::project(&v);
                    ::qpgen_tests::reference::Outcome {
                        x: s.x.iter().map(|v| ::qpgen_tests::reference::Real::to_f64(*v)).collect(),
                        status: qpgen_status!($m, s.status),
                        iterations: s.iterations,
                        active: ::std::vec::Vec::new(),
                    }
                }
                project
            },
            walk: {
                fn walk(ys: &[::std::vec::Vec<f64>]) -> ::std::vec::Vec<::qpgen_tests::reference::Outcome> {
                    let mut solver = $m::Solver::new();
                    ys.iter()
                        .map(|y| {
                            let mut v = [0.0; $m::N_VARS];
                            for (d, s) in v.iter_mut().zip(y) {
                                *d = <$m::Real as ::qpgen_tests::reference::Real>::from_f64(*s);
                            }
                            let s = solver.project(&v);
                            ::qpgen_tests::reference::Outcome {
                                x: s.x.iter().map(|v| ::qpgen_tests::reference::Real::to_f64(*v)).collect(),
                                status: qpgen_status!($m, s.status),
                                iterations: s.iterations,
                                active: $active(&solver),
                            }
                        })
                        .collect()
                }
                walk
            },
            constants: {
                fn constants() -> ::qpgen_tests::reference::Constants {
                    use ::qpgen_tests::reference::Real as _;
                    ::qpgen_tests::reference::Constants {
                        scalar: <$m::Real as ::qpgen_tests::reference::Real>::NAME,
                        method: $method,
                        a: $m::A.iter().map(|r| r.iter().map(|v| v.to_f64()).collect()).collect(),
                        b: $m::B.iter().map(|v| v.to_f64()).collect(),
                        safe_point: $m::SAFE_POINT.iter().map(|v| v.to_f64()).collect(),
                        feas_tol: $m::FEAS_TOL.to_f64(),
                        accuracy: $m::ACCURACY.map(|v| v.to_f64()),
                        scale: $m::SCALE.to_f64(),
                        input_limit: $m::INPUT_LIMIT.to_f64(),
                        max_iterations: $m::MAX_ITERATIONS,
                    }
                }
                constants
            },
        }
    };
}

macro_rules! qpgen_status {
    ($m:ident, $s:expr) => {
        match $s {
            $m::Status::Inside => ::qpgen_tests::reference::Status::Inside,
            $m::Status::Solved => ::qpgen_tests::reference::Status::Solved,
            $m::Status::MaxIterations => ::qpgen_tests::reference::Status::MaxIterations,
            $m::Status::NumericalError => ::qpgen_tests::reference::Status::NumericalError,
            $m::Status::InvalidInput => ::qpgen_tests::reference::Status::InvalidInput,
            $m::Status::Infeasible => ::qpgen_tests::reference::Status::Infeasible,
        }
    };
}

";

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=QPGEN_TEST_SEED");
    let seed = seed();
    let mut rng = SplitMix64::new(seed);
    let specs = specs(&mut rng);

    let mut modules = String::from(PREAMBLE);
    let mut registry = String::new();
    writeln!(
        registry,
        "/// The seed the polytopes were generated from.\npub const SEED: u64 = {seed};\n"
    )
    .unwrap();
    registry.push_str("/// Every generated polytope, with its solvers.\npub static CASES: &[::qpgen_tests::reference::Case] = &[\n");
    let mut count = 0;
    let mut inputs: Vec<(String, String, String, bool)> = Vec::new();
    for (i, spec) in specs.iter().enumerate() {
        let name = format!("p{i:03}");
        let file = qpgen::PolytopeFile {
            name: Some(format!("{name}-{}-n{}", spec.family, spec.n)),
            notes: Some(spec.notes.clone()),
            a: Some(spec.a.clone()),
            b: Some(spec.b.clone()),
            interior_point: spec.give_interior.then(|| spec.center.clone()),
            weights: spec.weights.clone(),
            ..qpgen::PolytopeFile::default()
        };
        let json = serde_json::to_string(&file).expect("a polytope file serialises");
        inputs.push((
            name.clone(),
            format!("<build.rs>/{name}.json"),
            json,
            spec.f32,
        ));
    }
    for (k, (source, text)) in examples().into_iter().enumerate() {
        inputs.push((format!("e{k:03}"), source, text, true));
    }
    for (index, (name, source, json, want_f32)) in inputs.iter().enumerate() {
        // Interior-point solvers for every other polytope (each family keeps at least one) and
        // every example: they double the compile time of this crate otherwise.
        let want_ipm = index % 2 == 0 || name.starts_with('e');
        let path = PathBuf::from(source);
        let parsed = qpgen::parse_str(json, &path);
        let file = parsed.as_ref().ok();
        let spec = Described::new(file, name);
        let validated = parsed.and_then(|f| qpgen::validate(&f, &path));
        // The explicit method for n <= 3 (its region count grows fast with n), as a case of its
        // own; the interior-point solvers ride along with the active-set case.
        let methods: &[qpgen::Method] = match &validated {
            Ok(poly) if poly.dim <= EXPLICIT_MAX_DIM => {
                &[qpgen::Method::ActiveSet, qpgen::Method::Explicit]
            }
            _ => &[qpgen::Method::ActiveSet],
        };
        for &method in methods {
            use qpgen::Method::{ActiveSet, Explicit, InteriorPoint};
            use qpgen::Scalar::{F32, F64};
            let mut errors = Vec::new();
            let mut removed = 0;
            let mut variants = [None, None, None, None];
            let case = match method {
                Explicit => format!("{name}x"),
                _ => name.clone(),
            };
            let slots: &[(qpgen::Scalar, qpgen::Method)] = match method {
                Explicit => &[(F64, Explicit), (F32, Explicit)],
                _ => &[
                    (F64, ActiveSet),
                    (F32, ActiveSet),
                    (F64, InteriorPoint),
                    (F32, InteriorPoint),
                ],
            };
            match &validated {
                Err(e) => errors.push(format!("{e}")),
                Ok(poly) => {
                    removed = poly.removed.len();
                    for (slot, &(scalar, m)) in slots.iter().enumerate() {
                        // Rows given at each call (arm6_velocity): not the explicit method.
                        let refused = m == Explicit && poly.has_runtime_rows();
                        if (scalar == F32 && !want_f32)
                            || (m == InteriorPoint && !want_ipm)
                            || refused
                        {
                            continue;
                        }
                        let module = match m {
                            InteriorPoint => format!("{name}_ipm_{}", scalar.name()),
                            Explicit => format!("{name}_explicit_{}", scalar.name()),
                            ActiveSet => format!("{name}_{}", scalar.name()),
                        };
                        match generate(poly, (scalar, m), &module, source, seed) {
                            Ok(text) => {
                                modules.push_str(&text);
                                modules.push('\n');
                                variants[slot] = Some((module, m));
                                count += 1;
                            }
                            Err(e) => errors.push(format!("{module}: {e}")),
                        }
                    }
                }
            }
            let variant = |v: &Option<(String, qpgen::Method)>| {
                v.as_ref().map_or_else(
                    || "None".to_string(),
                    |(m, method)| match method {
                        InteriorPoint => format!(
                            "Some(qpgen_variant!({m}, \"interior-point\", |_: &{m}::Solver| ::std::vec::Vec::new()))"
                        ),
                        _ => format!(
                            "Some(qpgen_variant!({m}, {:?}, |s: &{m}::Solver| s.active_set().to_vec()))",
                            method.name()
                        ),
                    },
                )
            };
            let rows: Vec<String> = spec.a.iter().map(|r| slice(r)).collect();
            let json = json.replace('\n', " ");
            writeln!(
                registry,
                "    ::qpgen_tests::reference::Case {{\n        name: {case:?},\n        method: {:?},\n        family: {:?},\n        notes: {:?},\n        n: {},\n        a: &[{}],\n        b: {},\n        weights: {},\n        interior_point: {},\n        removed: {removed},\n        json: {json:?},\n        f64: {},\n        f32: {},\n        ipm_f64: {},\n        ipm_f32: {},\n        errors: &{errors:?},\n    }},",
                method.name(),
                spec.family,
                spec.notes,
                spec.n,
                rows.join(", "),
                slice(&spec.b),
                spec.weights.as_ref().map_or_else(|| "None".into(), |w| format!("Some({})", slice(w))),
                spec.interior.as_ref().map_or_else(|| "None".into(), |p| format!("Some({})", slice(p))),
                variant(&variants[0]),
                variant(&variants[1]),
                variant(&variants[2]),
                variant(&variants[3]),
            )
            .unwrap();
        }
    }
    registry.push_str("];\n");
    writeln!(
        registry,
        "/// Number of generated solver modules.\npub const MODULES: usize = {count};"
    )
    .unwrap();
    modules.push_str(&registry);
    let out =
        PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR")).join("solvers.rs");
    std::fs::write(&out, modules).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
}
