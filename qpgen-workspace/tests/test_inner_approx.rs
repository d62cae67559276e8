//! `qpgen-workspace inner-approx` (the paper's Algorithm 1), the labelled-grid formats, the
//! verification (`qpgen-workspace verify`) and `--max-facets`, on small synthetic grids and a coarse grid
//! of the Agile Wrist from `spm-grid`, in `tests/fixtures/grids/`.
// Test code: grid coordinates are named as in the paper (x, y, z, i, j, k), counts become
// volumes, and a grid's own coordinates are compared exactly.
#![allow(
    clippy::many_single_char_names,
    clippy::cast_precision_loss,
    clippy::float_cmp
)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use qpgen::math::geometry;
use qpgen_workspace::box_intersect::polytope_meets_box;
use qpgen_workspace::facet_reduce;
use qpgen_workspace::grid::{self, Grid, Label, CELL_SHRINK};
use qpgen_workspace::inner_approx::{self, InnerApprox};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/grids")
        .join(name)
}

fn read(name: &str) -> Grid {
    grid::read(&fixture(name)).unwrap_or_else(|e| panic!("{e}"))
}

fn run(g: &Grid) -> InnerApprox {
    inner_approx::inner_approx(g, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"))
}

fn qpgen_workspace(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qpgen-workspace"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run qpgen-workspace")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("qpgen-ia-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn split(rows: &[(Vec<f64>, f64)]) -> (Vec<Vec<f64>>, Vec<f64>) {
    rows.iter().cloned().unzip()
}

fn bounds(vertices: &[Vec<f64>]) -> Vec<(f64, f64)> {
    let n = vertices[0].len();
    (0..n)
        .map(|k| {
            let lo = vertices.iter().map(|v| v[k]).fold(f64::INFINITY, f64::min);
            let hi = vertices
                .iter()
                .map(|v| v[k])
                .fold(f64::NEG_INFINITY, f64::max);
            (lo, hi)
        })
        .collect()
}

/// The verification of a result, which must pass.
fn assert_verified(g: &Grid, rows: &[(Vec<f64>, f64)], home: &[f64]) -> inner_approx::Verification {
    let (a, b) = split(rows);
    let vs = geometry::vertices(&a, &b, home).expect("vertices");
    let v = inner_approx::verify(&a, &b, home, &bounds(&vs), g).expect("verify");
    assert!(v.passed(), "verification failed:\n{v}");
    v
}

// ---------------------------------------------------------------------------------------------
// A brute-force reference of Algorithm 1, independent of the library's construction: it
// recomputes the hull (gift wrapping) of every candidate, tests it against every forbidden cell
// with the inequality-based clipping test, and recomputes every distance each round.
// ---------------------------------------------------------------------------------------------

fn seg_dist2(p: &[f64], a: &[f64], b: &[f64]) -> f64 {
    let n = p.len();
    let ab: Vec<f64> = (0..n).map(|k| b[k] - a[k]).collect();
    let ap: Vec<f64> = (0..n).map(|k| p[k] - a[k]).collect();
    let l2: f64 = ab.iter().map(|x| x * x).sum();
    let t = if l2 == 0.0 {
        0.0
    } else {
        (ap.iter().zip(&ab).map(|(x, y)| x * y).sum::<f64>() / l2).clamp(0.0, 1.0)
    };
    (0..n).map(|k| (ap[k] - t * ab[k]).powi(2)).sum()
}

fn tri_dist(p: &[f64], a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    let mut best = seg_dist2(p, a, b)
        .min(seg_dist2(p, b, c))
        .min(seg_dist2(p, a, c))
        .sqrt();
    let ab: Vec<f64> = (0..3).map(|k| b[k] - a[k]).collect();
    let ac: Vec<f64> = (0..3).map(|k| c[k] - a[k]).collect();
    let n = [
        ab[1] * ac[2] - ab[2] * ac[1],
        ab[2] * ac[0] - ab[0] * ac[2],
        ab[0] * ac[1] - ab[1] * ac[0],
    ];
    let nn: f64 = n.iter().map(|x| x * x).sum();
    if nn > 1e-12 {
        let s = (0..3).map(|k| (p[k] - a[k]) * n[k]).sum::<f64>() / nn;
        let q: Vec<f64> = (0..3).map(|k| p[k] - s * n[k]).collect();
        let side = |x: &[f64], y: &[f64], z: &[f64]| -> f64 {
            let u: Vec<f64> = (0..3).map(|k| y[k] - x[k]).collect();
            let v: Vec<f64> = (0..3).map(|k| z[k] - x[k]).collect();
            (u[1] * v[2] - u[2] * v[1]) * n[0]
                + (u[2] * v[0] - u[0] * v[2]) * n[1]
                + (u[0] * v[1] - u[1] * v[0]) * n[2]
        };
        if side(&q, b, c) >= 0.0 && side(a, &q, c) >= 0.0 && side(a, b, &q) >= 0.0 {
            best = best.min((s * s * nn).sqrt());
        }
    }
    best
}

/// Distance from `p` to the hull of `verts` (3D), the hull given by `rows` when full-dimensional.
fn ref_dist(p: &[f64], rows: &[(Vec<f64>, f64)], verts: &[Vec<f64>]) -> f64 {
    if rows.is_empty() {
        let mut best = f64::INFINITY;
        for i in 0..verts.len() {
            best = best.min(seg_dist2(p, &verts[i], &verts[i]).sqrt());
            for j in i + 1..verts.len() {
                best = best.min(seg_dist2(p, &verts[i], &verts[j]).sqrt());
                for k in j + 1..verts.len() {
                    best = best.min(tri_dist(p, &verts[i], &verts[j], &verts[k]));
                }
            }
        }
        return best;
    }
    if rows
        .iter()
        .all(|(a, b)| a.iter().zip(p).map(|(x, y)| x * y).sum::<f64>() <= b + 1e-9)
    {
        return 0.0;
    }
    // Every triangle of vertices on a common facet.
    let mut best = f64::INFINITY;
    for (a, b) in rows {
        let on: Vec<&Vec<f64>> = verts
            .iter()
            .filter(|v| (a.iter().zip(v.iter()).map(|(x, y)| x * y).sum::<f64>() - b).abs() < 1e-7)
            .collect();
        for i in 0..on.len() {
            for j in i + 1..on.len() {
                for k in j + 1..on.len() {
                    best = best.min(tri_dist(p, on[i], on[j], on[k]));
                }
            }
        }
    }
    best
}

/// Returns the volume and the sorted vertices of the reference result (3D).
fn reference_3d(g: &Grid) -> (f64, Vec<Vec<f64>>) {
    let home = g.home().unwrap();
    let forbidden: Vec<Vec<f64>> = (0..g.len())
        .filter(|&i| g.labels[i] == Label::Forbidden)
        .map(|i| g.point(i))
        .collect();
    let half: Vec<f64> = g
        .step
        .iter()
        .map(|s| 0.5 * s * (1.0 - CELL_SHRINK))
        .collect();
    let mut remaining: Vec<usize> = (0..g.len())
        .filter(|&i| g.labels[i] == Label::Feasible)
        .collect();
    let mut verts = vec![home.clone()];
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    while !remaining.is_empty() {
        let d: Vec<f64> = remaining
            .iter()
            .map(|&c| ref_dist(&g.point(c), &rows, &verts))
            .collect();
        let m = d.iter().copied().fold(f64::INFINITY, f64::min);
        let batch: Vec<usize> = remaining
            .iter()
            .zip(&d)
            .filter(|(_, &x)| x <= m + 1e-9 * g.step[0])
            .map(|(&c, _)| c)
            .collect();
        remaining.retain(|c| !batch.contains(c));
        for c in batch {
            let mut pts = verts.clone();
            pts.push(g.point(c));
            let Ok(hull) = geometry::hull_from_vertices(&pts) else {
                // Flat: a thin slab around the flat hull stands for it (only the first steps).
                verts = pts;
                continue;
            };
            let (a, b) = split(&hull);
            let centre: Vec<f64> = (0..3)
                .map(|k| pts.iter().map(|v| v[k]).sum::<f64>() / pts.len() as f64)
                .collect();
            let hit = forbidden.iter().any(|f| {
                let lo: Vec<f64> = (0..3).map(|k| f[k] - half[k]).collect();
                let hi: Vec<f64> = (0..3).map(|k| f[k] + half[k]).collect();
                polytope_meets_box(&a, &b, &centre, &lo, &hi).unwrap()
            });
            if !hit {
                verts = geometry::vertices(&a, &b, &centre).unwrap();
                rows = hull;
            }
        }
    }
    let (a, b) = split(&rows);
    let vol = geometry::volume(&a, &b, &home, &verts).unwrap();
    let mut verts: Vec<Vec<f64>> = verts
        .iter()
        .map(|v| v.iter().map(|x| (x * 1e9).round() / 1e9 + 0.0).collect())
        .collect();
    verts.sort_by(|x, y| x.partial_cmp(y).unwrap());
    (vol, verts)
}

fn same_points(a: &[Vec<f64>], b: &[Vec<f64>]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(p, q)| p.iter().zip(q).all(|(x, y)| (x - y).abs() < 1e-6))
}

fn write_grid(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A 3D lattice grid as JSON text from a label function.
fn grid_text(
    lower: [f64; 3],
    n: usize,
    step: f64,
    home: [f64; 3],
    feasible: impl Fn([f64; 3]) -> bool,
) -> String {
    let mut labels = String::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let p = [i, j, k].map(|t| t as f64 * step);
                let p = [lower[0] + p[0], lower[1] + p[1], lower[2] + p[2]];
                labels.push(if feasible(p) { '1' } else { '0' });
            }
        }
    }
    let upper = lower.map(|l| l + (n - 1) as f64 * step);
    format!(
        r#"{{"version": 1, "lower": {lower:?}, "upper": {upper:?}, "step": [{step}, {step}, {step}], "home": {home:?}, "labels": "{labels}"}}"#
    )
}

// ---------------------------------------------------------------------------------------------
// Algorithm 1
// ---------------------------------------------------------------------------------------------

#[test]
fn disc_2d_matches_the_exact_reference() {
    let g = read("disc.json");
    let r = run(&g);
    // From an exact rational implementation of Algorithm 1 (open cells, exact ties).
    assert_eq!(r.vertices.len(), 16);
    assert!((r.volume - 654.0).abs() < 1e-9, "{}", r.volume);
    assert_verified(&g, &r.rows, &r.home);
    // pi 15^2 = 706.9: the boundary loses about a cell layer.
    assert!(r.volume > 0.9 * std::f64::consts::PI * 225.0);
    assert_eq!(r.stats.feasible, 709);
    assert_eq!(r.stats.added + r.stats.absorbed + r.stats.rejected, 709);
}

#[test]
fn notch_2d_matches_the_exact_reference() {
    let g = read("notch.json");
    let r = run(&g);
    let want: Vec<Vec<f64>> = [
        [-17.0, -2.0],
        [-17.0, 3.0],
        [-16.0, 4.0],
        [-14.0, -11.0],
        [-11.0, -14.0],
        [-2.0, -17.0],
        [-2.0, 6.0],
        [2.0, 6.0],
        [3.0, -17.0],
        [3.0, -11.0],
    ]
    .iter()
    .map(|p| p.to_vec())
    .collect();
    assert!(same_points(&r.vertices, &want), "{:?}", r.vertices);
    assert!((r.volume - 376.5).abs() < 1e-9);
    assert_verified(&g, &r.rows, &r.home);
}

#[test]
fn small_3d_grid_matches_the_brute_force_reference() {
    // A ball of radius 3.5 minus a blob, 9^3 points.
    let text = grid_text([-4.0; 3], 9, 1.0, [0.0; 3], |[x, y, z]| {
        x * x + y * y + z * z <= 12.25 && (x - 2.0).powi(2) + y * y + (z - 1.0).powi(2) > 1.5
    });
    let g = grid::parse_str(&text, Path::new("small.json")).unwrap();
    let r = run(&g);
    let (vol, verts) = reference_3d(&g);
    assert!((r.volume - vol).abs() < 1e-6 * vol, "{} vs {vol}", r.volume);
    assert!(
        same_points(&r.vertices, &verts),
        "{:?}\n{verts:?}",
        r.vertices
    );
    assert_verified(&g, &r.rows, &r.home);
}

#[test]
fn blobs_3d_and_the_agile_wrist_grid() {
    // spm_step10: pinned from the brute-force reference above (run once in release; blobs3d is
    // too large for it in a test, so only bounds are checked there).
    for (name, volume) in [
        ("blobs3d.json", None),
        ("spm_step10.json", Some((377_166.666_666_666_6, 28))),
    ] {
        let g = read(name);
        let r = run(&g);
        if let Some((vol, vertices)) = volume {
            assert!((r.volume - vol).abs() < 1e-6 * vol, "{name}: {}", r.volume);
            assert_eq!(r.vertices.len(), vertices, "{name}");
        }
        let v = assert_verified(&g, &r.rows, &r.home);
        assert!(v.tested > 0);
        // P lies in the grid box, contains home and most of the feasible cells near it.
        let upper = g.upper();
        for p in &r.vertices {
            for k in 0..3 {
                assert!(p[k] >= g.lower[k] && p[k] <= upper[k]);
            }
        }
        assert!(v.home_slack > 0.0);
        assert!(
            r.volume > 0.2 * r.feasible_volume(&g),
            "{name}: {}",
            r.volume
        );
    }
}

#[test]
fn the_three_forms_give_the_same_polytope() {
    let a = run(&read("notch.json"));
    let b = run(&read("notch_points.json"));
    // CSV has no home: give the same one.
    let mut csv = read("notch.csv");
    csv.set_home(vec![-3.0, 0.0]).unwrap();
    let c = run(&csv);
    assert_eq!(a.rows, b.rows);
    assert_eq!(a.rows, c.rows);
    assert_eq!(a.vertices, c.vertices);
    assert_eq!(read("notch.csv").variables, vec!["x", "y"]);
    assert_eq!(read("notch.csv").form, grid::GridForm::Csv);
}

#[test]
fn unsupported_and_degenerate_grids() {
    let one_d = r#"{"lower": [0], "upper": [3], "step": [1], "labels": "1111"}"#;
    let g = grid::parse_str(one_d, Path::new("a.json")).unwrap();
    assert_eq!(
        inner_approx::inner_approx(&g, &mut |_| {})
            .unwrap_err()
            .to_string(),
        "inner-approx supports grids of 2 or 3 variables; this one has 1"
    );
    // Only a plane of feasible points: the polytope stays flat.
    let flat = grid_text([0.0; 3], 4, 1.0, [1.0, 1.0, 1.0], |[_, _, z]| z == 1.0);
    let g = grid::parse_str(&flat, Path::new("flat.json")).unwrap();
    let e = inner_approx::inner_approx(&g, &mut |_| {}).unwrap_err();
    assert!(e.to_string().starts_with("the polytope stays flat"), "{e}");
    let none = r#"{"lower": [0, 0], "upper": [1, 1], "step": [1, 1], "labels": "0000"}"#;
    let g = grid::parse_str(none, Path::new("n.json")).unwrap();
    assert_eq!(
        inner_approx::inner_approx(&g, &mut |_| {}).unwrap_err(),
        inner_approx::Error::NoFeasible
    );
}

#[test]
fn progress_is_reported() {
    let g = read("blobs3d.json");
    let mut last = None;
    let r = inner_approx::inner_approx(&g, &mut |p| last = Some(p)).unwrap();
    let p = last.unwrap();
    assert_eq!(p.done, p.total);
    assert_eq!(p.total, r.stats.feasible);
}

// ---------------------------------------------------------------------------------------------
// Verification
// ---------------------------------------------------------------------------------------------

#[test]
fn verification_detects_every_kind_of_violation() {
    let g = read("blobs3d.json");
    let r = run(&g);
    let (a, b) = split(&r.rows);
    let vs = geometry::vertices(&a, &b, &r.home).unwrap();
    let ok = inner_approx::verify(&a, &b, &r.home, &bounds(&vs), &g).unwrap();
    assert!(ok.passed());
    // Grown by half a cell: it enters forbidden cells.
    let grown: Vec<f64> = b.iter().map(|x| x + 0.5).collect();
    let vs2 = geometry::vertices(&a, &grown, &r.home).unwrap();
    let v = inner_approx::verify(&a, &grown, &r.home, &bounds(&vs2), &g).unwrap();
    assert!(!v.passed() && v.hit_count > 0 && !v.hits.is_empty(), "{v}");
    // A bounding box that is too small makes the prefilter unsafe: reported.
    let mut small = bounds(&vs);
    small[0].1 -= 1.0;
    let v = inner_approx::verify(&a, &b, &r.home, &small, &g).unwrap();
    assert!(!v.bounds_ok && !v.passed());
    // Outside the grid box.
    let box_rows = vec![
        (vec![1.0, 0.0, 0.0], 9.0),
        (vec![-1.0, 0.0, 0.0], 0.5),
        (vec![0.0, 1.0, 0.0], 0.5),
        (vec![0.0, -1.0, 0.0], 0.5),
        (vec![0.0, 0.0, 1.0], 0.5),
        (vec![0.0, 0.0, -1.0], 0.5),
    ];
    let (ba, bb) = split(&box_rows);
    let bv = geometry::vertices(&ba, &bb, &[0.0; 3]).unwrap();
    let v = inner_approx::verify(&ba, &bb, &[0.0; 3], &bounds(&bv), &g).unwrap();
    assert!(!v.inside_box, "{v}");
    // A small box next to home (0, 0, 0), which is outside it.
    let near: Vec<(Vec<f64>, f64)> = box_rows
        .iter()
        .map(|(n, _)| {
            (
                n.clone(),
                if n.iter().sum::<f64>() > 0.0 {
                    1.2
                } else {
                    -0.8
                },
            )
        })
        .collect();
    let (na, nb) = split(&near);
    let nv = geometry::vertices(&na, &nb, &[1.0; 3]).unwrap();
    let v = inner_approx::verify(&na, &nb, &[1.0; 3], &bounds(&nv), &g).unwrap();
    assert!(v.home_slack <= v.home_slack_min && !v.passed(), "{v}");
}

// ---------------------------------------------------------------------------------------------
// Facet reduction
// ---------------------------------------------------------------------------------------------

#[test]
fn reduction_keeps_the_polytope_free_and_grows_it() {
    let g = read("spm_step10.json");
    let r = run(&g);
    for (max, trials) in [(28, 0), (16, 8)] {
        let opts = facet_reduce::Options {
            max_facets: max,
            max_trials: trials,
            ..facet_reduce::Options::default()
        };
        let red = facet_reduce::reduce(&g, &r.rows, &r.home, &opts).unwrap();
        assert!(red.rows.len() <= max, "{max}: {}", red.rows.len());
        assert_verified(&g, &red.rows, &r.home);
        if max == 28 {
            // Pushing every facet until it touches a forbidden cell only grows it.
            assert!(red.volume > r.volume, "{} vs {}", red.volume, r.volume);
        }
        if max == 16 {
            // Deterministic.
            let again = facet_reduce::reduce(&g, &r.rows, &r.home, &opts).unwrap();
            assert_eq!(red, again);
        }
    }
    // 2D: the disc's 16-gon down to 8 edges.
    let disc = read("disc.json");
    let r2 = run(&disc);
    let opts = facet_reduce::Options {
        max_facets: 8,
        max_trials: 40,
        ..facet_reduce::Options::default()
    };
    let red = facet_reduce::reduce(&disc, &r2.rows, &r2.home, &opts).unwrap();
    assert!(red.rows.len() <= 8 && red.merges >= 8);
    assert_verified(&disc, &red.rows, &r2.home);
    assert!(red.volume > 0.8 * r2.volume, "{}", red.volume);
    let opts = facet_reduce::Options {
        max_facets: 3,
        ..facet_reduce::Options::default()
    };
    assert_eq!(
        facet_reduce::reduce(&g, &r.rows, &r.home, &opts)
            .unwrap_err()
            .to_string(),
        "--max-facets must be at least 4 for 3 variables"
    );
}

// ---------------------------------------------------------------------------------------------
// The command line
// ---------------------------------------------------------------------------------------------

#[test]
fn cli_writes_a_verified_polytope_that_qpgen_accepts() {
    let dir = temp_dir("cli");
    let out = dir.join("spm.json");
    let out_s = out.to_str().unwrap();
    let grid_s = "tests/fixtures/grids/spm_step10.json";
    let o = qpgen_workspace(&["inner-approx", grid_s, "-o", out_s, "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = String::from_utf8(o.stdout).unwrap();
    assert!(summary.contains("verification    passed"), "{summary}");
    // Same bytes again.
    let first = std::fs::read(&out).unwrap();
    let o = qpgen_workspace(&["inner-approx", grid_s, "-o", out_s, "-q"]);
    assert!(o.status.success());
    assert_eq!(first, std::fs::read(&out).unwrap());
    // The file is a polytope file: check, verification, generation.
    let text = String::from_utf8(first).unwrap();
    assert!(
        text.contains("\"interior_point\": [135.0, 135.0, 135.0]"),
        "{text}"
    );
    assert!(text.contains(
        "\"command\": \"qpgen-workspace inner-approx tests/fixtures/grids/spm_step10.json"
    ));
    let o = qpgen_workspace(&["verify", out_s, "--forbidden", grid_s]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = String::from_utf8(o.stdout).unwrap();
    let parsed: serde_json::Value = serde_json::from_str(&text).unwrap();
    let rows = parsed["A"].as_array().unwrap().len();
    assert!(
        s.contains(&format!("n = 3, m = {rows}\n")) && s.contains("  passed"),
        "{rows} rows: {s}"
    );
    // No row was removed by validation, and qpgen generates a solver from it.
    let poly = qpgen::validate(&qpgen::parse_str(&text, &out).unwrap(), &out).unwrap();
    assert_eq!(poly.num_rows(), poly.input_rows);
    let tokens = qpgen::generate(&poly, &qpgen::Options::default()).unwrap();
    assert!(tokens.to_string().contains("pub fn project"));
    // A grown copy fails the verification with status 1.
    let mut file: serde_json::Value = serde_json::from_str(&text).unwrap();
    for b in file["b"].as_array_mut().unwrap() {
        *b = serde_json::json!(b.as_f64().unwrap() + 3.0);
    }
    let grown = dir.join("grown.json");
    std::fs::write(&grown, file.to_string()).unwrap();
    let o = qpgen_workspace(&["verify", grown.to_str().unwrap(), "--forbidden", grid_s]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8(o.stdout).unwrap().contains("FAILED"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_max_facets_and_full_output() {
    let dir = temp_dir("max");
    let out = dir.join("p.json");
    let full = dir.join("full.json");
    let o = qpgen_workspace(&[
        "inner-approx",
        "tests/fixtures/grids/blobs3d.json",
        "--max-facets",
        "10",
        "--reduce-trials",
        "40",
        "-o",
        out.to_str().unwrap(),
        "--full-output",
        full.to_str().unwrap(),
        "--name",
        "blobs",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let f: serde_json::Value = serde_json::from_slice(&std::fs::read(&full).unwrap()).unwrap();
    assert!(p["A"].as_array().unwrap().len() <= 10);
    assert!(f["A"].as_array().unwrap().len() > 10);
    assert_eq!(p["name"], "blobs");
    assert_eq!(p["provenance"]["reduction"]["max_facets"], 10);
    assert!(p["provenance"]["full"]["facets"].as_u64().unwrap() > 10);
    let o = qpgen_workspace(&[
        "verify",
        out.to_str().unwrap(),
        "--forbidden",
        "tests/fixtures/grids/blobs3d.json",
    ]);
    assert!(o.status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_errors_name_the_file_and_write_nothing() {
    let dir = temp_dir("err");
    let out = dir.join("never.json");
    let bad = write_grid(
        &dir,
        "bad.json",
        r#"{"lower": [0, 0], "upper": [1, 1], "step": [1, 1], "labels": "011"}"#,
    );
    let o = qpgen_workspace(&[
        "inner-approx",
        bad.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(
        err.contains("bad.json: invalid grid: labels: has 3 characters, expected 4"),
        "{err}"
    );
    assert!(!out.exists());
    let o = qpgen_workspace(&[
        "inner-approx",
        "tests/fixtures/grids/notch.json",
        "--home",
        "10,0",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(
        err.contains("--home: home: [10, 0] lies in the cell of the forbidden grid point [10, 0]"),
        "{err}"
    );
    assert!(!out.exists());
    let o = qpgen_workspace(&[
        "inner-approx",
        "tests/fixtures/grids/notch.json",
        "--step",
        "1,1",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let square = dir.join("square.json");
    std::fs::write(
        &square,
        r#"{"A": [[1, 0], [-1, 0], [0, 1], [0, -1]], "b": [1, 1, 1, 1]}"#,
    )
    .unwrap();
    let o = qpgen_workspace(&[
        "verify",
        square.to_str().unwrap(),
        "--forbidden",
        "tests/fixtures/grids/blobs3d.json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8(o.stderr)
        .unwrap()
        .contains("the grid has 3 variables, the polytope 2"));
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------
// Grid files: every malformed input gives a clear error, never a panic
// ---------------------------------------------------------------------------------------------

fn err(text: &str) -> String {
    match grid::parse_str(text, Path::new("g.json")) {
        Ok(_) => panic!("accepted: {text}"),
        Err(e) => e.to_string(),
    }
}

fn csv_err(text: &str) -> String {
    match grid::parse_str(text, Path::new("g.csv")) {
        Ok(_) => panic!("accepted: {text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn grid_json_errors() {
    let cases = [
        (
            r#"{"lower": [0, 0], "upper": [2, 1], "step": [1, 1], "labels": "01"}"#,
            "g.json: invalid grid: labels: has 2 characters, expected 6 (one per grid point: 3 x 2)",
        ),
        (
            r#"{"lower": [0, 0], "upper": [1, 1], "step": [1, 1], "labels": "01x1"}"#,
            "g.json: invalid grid: labels[2]: 'x' is not a label (use '1' for feasible, '0' for forbidden)",
        ),
        (
            r#"{"lower": [0, 0], "upper": [1, 1], "step": [1, 0], "labels": "0111"}"#,
            "g.json: invalid grid: step[1]: is 0, a grid step must be positive",
        ),
        (
            r#"{"lower": [0, 0], "upper": [1, 1], "step": [-1, 1], "labels": "0111"}"#,
            "g.json: invalid grid: step[0]: is -1, a grid step must be positive",
        ),
        (
            r#"{"lower": [0, 0], "upper": [1, 1, 1], "step": [1, 1], "labels": "0111"}"#,
            "g.json: invalid grid: upper: has 3 entries, expected 2 (the length of lower)",
        ),
        (
            r#"{"lower": [0, 0], "upper": [1.5, 1], "step": [1, 1], "labels": "0111"}"#,
            "g.json: invalid grid: upper[0]: 1.5 is not on the grid 0 + k * 1 (off by 0.500 steps)",
        ),
        (
            r#"{"lower": [0, 0], "upper": [-1, 1], "step": [1, 1], "labels": "0111"}"#,
            "g.json: invalid grid: upper[0]: is -1, below lower[0] = 0",
        ),
        (
            r#"{"lower": [0, 0], "upper": [1, 1], "step": [1, 1], "labels": "0111", "home": [0, 0]}"#,
            "g.json: invalid grid: home: [0, 0] lies in the cell of the forbidden grid point [0, 0]",
        ),
        (
            r#"{"lower": [0, 0], "upper": [1, 1], "step": [1, 1], "labels": "0111", "home": [3, 0]}"#,
            "g.json: invalid grid: home[0]: 3 is outside the box [0, 1]",
        ),
        (
            r#"{"lower": [0, 0], "upper": [1, 1], "step": [1, 1], "labels": "0111", "variables": ["a", "a"]}"#,
            "g.json: invalid grid: variables: variables[1] repeats the name \"a\"",
        ),
        (
            r#"{"version": 2, "lower": [0], "upper": [1], "step": [1], "labels": "01"}"#,
            "g.json: invalid grid: version: grid format version 2 is not supported (this qpgen-workspace reads version 1)",
        ),
        (
            r#"{"lower": [0], "upper": [1], "labels": "01"}"#,
            "g.json: invalid grid: step: missing (the grid spacing, one per variable)",
        ),
        (
            r#"{"lower": [0], "upper": [1], "step": [1]}"#,
            "g.json: invalid grid: labels: missing (give `labels` with `lower`, `upper` and `step`, or `points` with `feasible` and `step`)",
        ),
        (
            r#"{"lower": [0], "upper": [1], "step": [1], "labels": "01", "points": [[0]]}"#,
            "g.json: invalid grid: `labels` and `points` are both given; give one of them",
        ),
        (
            r#"{"lower": [0], "upper": [100000000], "step": [1], "labels": "01"}"#,
            "g.json: invalid grid: the grid has 100000001 points (100000001 points along variable 1), more than the limit 50000000",
        ),
        (
            r#"{"points": [[0, 0], [1, 0], [0, 1], [0, 0]], "feasible": [true, false, true, true], "step": [1, 1]}"#,
            "g.json: invalid grid: point [0, 0] is listed twice (first at points[0])",
        ),
        (
            r#"{"points": [[0, 0], [1, 0.5]], "feasible": [true, false], "step": [1, 1]}"#,
            "g.json: invalid grid: points[1][1]: 0.5 is not on the grid 0 + k * 1 (off by 0.500 steps)",
        ),
        (
            r#"{"points": [[0, 0], [1]], "feasible": [true, false], "step": [1, 1]}"#,
            "g.json: invalid grid: points[1]: has 1 entries, expected 2 (the length of points[0])",
        ),
        (
            r#"{"points": [[0, 0], [1, 1]], "feasible": [true], "step": [1, 1]}"#,
            "g.json: invalid grid: feasible: has 1 entries, expected 2 (one per point)",
        ),
    ];
    for (text, want) in cases {
        assert_eq!(err(text), want, "{text}");
    }
    // JSON syntax, NaN, unknown fields: line and column.
    assert_eq!(
        err("{\"lower\": [0],\n \"upper\": [NaN]}"),
        "g.json:2:12: expected value: non-finite number \"NaN\"; JSON has no NaN or Infinity and every number must be finite"
    );
    let e = err(r#"{"lower": [0], "labelz": "01"}"#);
    assert!(
        e.starts_with("g.json:1:23: unknown field `labelz`, expected one of `version`"),
        "{e}"
    );
    assert!(
        err(r#"{"lower": [0], "step": ["a"]}"#).starts_with("g.json:1:27: invalid type: string")
    );
}

#[test]
fn grid_csv_errors_carry_the_line() {
    let cases = [
        (
            "x,y,label\n0,0,1\n1,0\n",
            "g.csv:3: has 2 fields, expected 3 (as the first line: the variables, then the label)",
        ),
        (
            "x,y,label\n0,0,1\n1,abc,0\n",
            "g.csv:3: field 2 (y): \"abc\" is not a number",
        ),
        (
            "# log\nx,y,label\n0,0,1\n1,0,maybe\n",
            "g.csv:4: label \"maybe\" is not one of 1, 0, feasible, forbidden, V, F",
        ),
        ("0,0,1\n1,0,0\n0,1,1\n1,1,1\n0,0,0\n", "g.csv:5: point [0, 0] is listed twice (first at line 1)"),
        (
            "0,0,1\n2,0,0\n3.5,1,1\n0,1,1\n",
            "g.csv:2: x1: 2 is not on the grid 0 + k * 1.5 (off by 0.333 steps)",
        ),
        ("0,0,1\n0,1,1\n", "g.csv: invalid grid: x1: cannot infer the grid step, all points have the same value (give the step)"),
        ("x,y,label\n", "g.csv: invalid grid: no grid points"),
        ("0,nan,1\n", "g.csv:1: x2: is NaN, numbers must be finite"),
    ];
    for (text, want) in cases {
        assert_eq!(csv_err(text), want, "{text}");
    }
    // An explicit step.
    let g = grid::parse_str_with(
        "0,0,1\n0,1,1\n",
        Path::new("g.csv"),
        &grid::ReadOptions {
            step: Some(vec![2.0, 1.0]),
        },
    )
    .unwrap();
    assert_eq!(g.dims, vec![1, 2]);
    // Unknown cells of the explicit-point forms are neither feasible nor forbidden.
    let g = grid::parse_str("0,0,V\n2,2,F\n", Path::new("g.csv")).unwrap();
    assert_eq!(g.count(Label::Unknown), 2);
}

#[test]
fn grid_parsing_never_panics_on_garbage() {
    let base = std::fs::read_to_string(fixture("notch.json")).unwrap();
    let csv = std::fs::read_to_string(fixture("notch.csv")).unwrap();
    // Truncations and byte flips of valid files.
    for text in [&base, &csv] {
        let bytes = text.as_bytes();
        for cut in (0..bytes.len()).step_by(97) {
            let s = String::from_utf8_lossy(&bytes[..cut]);
            let _ = grid::parse_str(&s, Path::new("t"));
            let mut flipped = bytes.to_vec();
            flipped[cut] = b"0x,]{\"9-"[cut % 8];
            let _ = grid::parse_str(&String::from_utf8_lossy(&flipped), Path::new("t"));
        }
    }
}

/// The committed workspace polytope of the Agile Wrist passes the independent verification
/// against the committed grid (and the picture of both is drawn). That both are what their
/// commands produce is checked by `scripts/test-all.sh` (release builds, about a minute).
#[test]
fn committed_agile_wrist_polytope_is_verified() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = temp_dir("committed_agile_wrist");
    let svg = dir.join("agile_wrist.svg");
    let out = qpgen_workspace(&[
        "verify",
        root.join("polytopes/agile_wrist.json").to_str().unwrap(),
        "--forbidden",
        root.join("grids/agile_wrist_grid.json").to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains(", 0 met") && stdout.contains("  passed"),
        "{stdout}"
    );
    // At most 28 facets and at least 80% of the feasible volume (107,855 points x 8 deg^3).
    let file: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("polytopes/agile_wrist.json")).unwrap(),
    )
    .unwrap();
    let rows = file["A"].as_array().unwrap().len();
    assert!(rows <= 28, "{rows} facets");
    let volume: f64 = stdout
        .lines()
        .find_map(|l| l.trim().strip_prefix("volume"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no volume in {stdout}"));
    assert!(volume >= 0.8 * 107_855.0 * 8.0, "volume {volume}");
    let picture = std::fs::read_to_string(&svg).unwrap();
    assert!(picture.starts_with("<svg") && picture.contains(&format!("P ({rows} facets)")));
}

/// The committed workspace polytopes are what the command in their provenance writes from the
/// committed grid (whose own freshness `spm-sim`'s `test_spm_grid` checks): run from a scratch
/// directory with the same relative paths, byte for byte.
#[test]
fn committed_polytopes_are_what_their_command_writes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = temp_dir("committed_polytopes");
    std::fs::create_dir_all(dir.join("grids")).unwrap();
    std::fs::create_dir_all(dir.join("polytopes")).unwrap();
    let grid = "grids/agile_wrist_grid.json";
    std::fs::copy(root.join(grid), dir.join(grid)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_qpgen-workspace"))
        .args([
            "inner-approx",
            grid,
            "--max-facets",
            "28",
            "--full-output",
            "polytopes/agile_wrist_full.json",
            "-o",
            "polytopes/agile_wrist.json",
            "-q",
        ])
        .current_dir(&dir)
        .output()
        .expect("run qpgen-workspace");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for file in [
        "polytopes/agile_wrist.json",
        "polytopes/agile_wrist_full.json",
    ] {
        let fresh = std::fs::read(dir.join(file)).unwrap();
        let committed = std::fs::read(root.join(file)).unwrap();
        assert!(
            fresh == committed,
            "{file} is stale: regenerate it with the command in its provenance (from the \
             repository's root)"
        );
    }
}
