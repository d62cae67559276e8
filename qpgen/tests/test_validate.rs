//! Validation: what is kept, what is removed and why, and that no input makes it panic.

use std::path::Path;

use proptest::prelude::*;
use qpgen::validate::Removal;

fn validate(text: &str) -> Result<qpgen::Polytope, qpgen::Error> {
    let path = Path::new("test.json");
    qpgen::validate(&qpgen::parse_str(text, path)?, path)
}

#[test]
fn rows_are_normalised_and_the_tighter_duplicate_is_kept() {
    let p = validate(
        r#"{"A": [[2, 0], [0, 1e-6], [-1e6, 0], [0, -1], [4, 0]], "b": [4, 1e-6, 0, 0, 6]}"#,
    )
    .unwrap();
    assert_eq!(p.num_rows(), 4);
    // 2 x1 <= 4 is x1 <= 2 and 4 x1 <= 6 is x1 <= 1.5: the tighter row 4 is kept.
    let kept: Vec<usize> = p.rows.iter().map(|r| r.source).collect();
    assert_eq!(kept, vec![4, 1, 2, 3]);
    assert_eq!(p.removed.len(), 1);
    assert_eq!(p.removed[0].index, 0);
    assert_eq!(p.removed[0].reason, Removal::Duplicate { of: 4 });
    for r in &p.rows {
        let norm: f64 = r.normal.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-15);
    }
    assert!((p.rows[0].offset - 1.5).abs() < 1e-15);
    assert!((p.bounds[0].1 - 1.5).abs() < 1e-8);
}

#[test]
fn vertex_form_equals_inequality_form() {
    let from_v = validate(r#"{"vertices": [[0, 0], [1, 0], [0, 1], [1, 1], [0.5, 0.5]]}"#).unwrap();
    let from_h =
        validate(r#"{"A": [[1, 0], [-1, 0], [0, 1], [0, -1]], "b": [1, 0, 1, 0]}"#).unwrap();
    assert!(from_v.from_vertices);
    assert_eq!(from_v.num_rows(), 4);
    assert!((from_v.chebyshev_radius - 0.5).abs() < 1e-8);
    for r in &from_v.rows {
        let same = from_h.rows.iter().any(|h| {
            h.normal
                .iter()
                .zip(&r.normal)
                .all(|(a, b)| (a - b).abs() < 1e-12)
                && (h.offset - r.offset).abs() < 1e-12
        });
        assert!(same, "{r:?}");
    }
}

#[test]
fn weakly_redundant_rows_are_removed() {
    // x1 + x2 <= 2 touches the unit square only at its corner (1, 1).
    let p = validate(r#"{"A": [[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1]], "b": [1, 0, 1, 0, 2]}"#)
        .unwrap();
    assert_eq!(p.num_rows(), 4);
    assert_eq!(p.removed[0].index, 4);
    assert_eq!(p.removed[0].reason, Removal::Redundant);
}

#[test]
fn every_error_is_collected_with_its_field() {
    let err = validate(r#"{"A": [[1, 0], [0, 1, 3], [1, 2]], "b": [1, 2]}"#)
        .unwrap_err()
        .to_string();
    assert!(err.contains("A[1]: has 3 entries, expected 2"), "{err}");
    assert!(err.contains("b: has 2 entries, expected 3"), "{err}");
}

/// A JSON number, including values the solver math must survive.
fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        -10.0..10.0_f64,
        Just(0.0),
        Just(1e-300),
        Just(-1e300),
        Just(1e300),
        prop::num::f64::NORMAL,
    ]
}

fn json_number(v: f64) -> String {
    format!("{v:e}")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Arbitrary text: Ok or Err, never a panic.
    #[test]
    fn any_text_parses_or_fails_cleanly(text in "\\PC{0,80}") {
        let _ = validate(&text);
    }

    /// Arbitrary shapes and numbers: Ok or Err, never a panic; Ok means a usable polytope.
    #[test]
    fn any_matrix_validates_or_fails_cleanly(
        n in 1usize..4,
        rows in prop::collection::vec(prop::collection::vec(number(), 1..5), 0..9),
        b in prop::collection::vec(number(), 0..9),
    ) {
        let a: Vec<String> = rows.iter().map(|r| {
            let r: Vec<String> = r.iter().take(n).map(|v| json_number(*v)).collect();
            format!("[{}]", r.join(","))
        }).collect();
        let b: Vec<String> = b.iter().map(|v| json_number(*v)).collect();
        let text = format!(r#"{{"A": [{}], "b": [{}]}}"#, a.join(","), b.join(","));
        if let Ok(p) = validate(&text) {
            prop_assert!(p.num_rows() > p.dim);
            prop_assert!(p.chebyshev_radius > 0.0);
            let generated = qpgen::generate(&p, &qpgen::Options::default());
            if let Ok(tokens) = generated {
                let header = qpgen::Header { source: "test.json", command: "qpgen test.json", report: &[] };
                prop_assert!(qpgen::render(&tokens, &header).is_ok());
            }
        }
    }
}

/// The issue's case: a joint-velocity set without `interior_point`. The origin (zero velocity)
/// is well inside, so it becomes the safe point, with a warning that names it; NaN or infinite
/// input returns it, for every method and scalar.
#[test]
fn velocity_set_without_a_safe_point_stops_at_zero_velocity() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../polytopes/arm6_velocity.json"
    ))
    .unwrap();
    let mut file = qpgen::parse_str(&text, Path::new("arm6.json")).unwrap();
    file.interior_point = None;
    // The interior-point method takes no rows given at each call: here they are fixed rows
    // at their defaults (and redundant).
    file.runtime_rows = None;
    let poly = qpgen::validate(&file, Path::new("arm6.json")).unwrap();
    assert_eq!(poly.center, vec![0.0; 6]);
    assert_eq!(poly.center_source, qpgen::validate::CenterSource::Origin);
    let warning = poly.safe_point_warning().expect("a warning").to_string();
    assert!(
        warning.starts_with("the safe point is [0, 0, 0, 0, 0, 0] deg/s: the origin"),
        "{warning}"
    );
    assert!(warning.contains("invalid input"), "{warning}");
    for scalar in [qpgen::Scalar::F64, qpgen::Scalar::F32] {
        for method in [qpgen::Method::ActiveSet, qpgen::Method::InteriorPoint] {
            let options = qpgen::Options::default().scalar(scalar).method(method);
            let data = qpgen::codegen::method_data(&poly, &options).unwrap();
            let runner = qpgen::math::run::Runner::new(&data).unwrap();
            for y in [
                [f64::INFINITY, 0.0, 0.0, 0.0, 0.0, 0.0],
                [0.0, f64::NAN, 10.0, 0.0, 0.0, 0.0],
            ] {
                let run = runner.run(method, &y).unwrap();
                assert_eq!(run.status, qpgen::math::run::Status::InvalidInput);
                assert_eq!(run.x, vec![0.0; 6], "{scalar:?} {method:?}");
            }
        }
    }
    // The file's own point is a decision: no warning.
    let named = validate(&text).unwrap();
    assert!(named.safe_point_warning().is_none());
}

/// A symmetric set has many largest inscribed balls; the origin is the natural choice. A set
/// whose origin is on (or near) the boundary falls back to the Chebyshev centre, still with a
/// warning.
#[test]
fn the_default_safe_point_is_the_origin_when_well_inside() {
    let symmetric =
        validate(r#"{"A": [[1, 0], [-1, 0], [0, 1], [0, -1]], "b": [2, 2, 1, 1]}"#).unwrap();
    assert_eq!(symmetric.center, vec![0.0, 0.0]);
    let corner =
        validate(r#"{"A": [[1, 0], [-1, 0], [0, 1], [0, -1]], "b": [1, 0, 1, 0]}"#).unwrap();
    assert_eq!(
        corner.center_source,
        qpgen::validate::CenterSource::Chebyshev
    );
    assert!((corner.center[0] - 0.5).abs() < 1e-8 && (corner.center[1] - 0.5).abs() < 1e-8);
    assert!(corner.safe_point_warning().is_some());
    // Barely inside: 1% of the inscribed radius from a facet is not a margin.
    let near =
        validate(r#"{"A": [[1, 0], [-1, 0], [0, 1], [0, -1]], "b": [1, 0.01, 1, 1]}"#).unwrap();
    assert_eq!(near.center_source, qpgen::validate::CenterSource::Chebyshev);
}

/// `Options::safe_point` replaces the file's point and is validated like it.
#[test]
fn an_option_safe_point_replaces_the_files() {
    let dir = std::env::temp_dir().join(format!("qpgen-safe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("square.json");
    std::fs::write(
        &path,
        r#"{"A": [[1, 0], [-1, 0], [0, 1], [0, -1]], "b": [1, 1, 1, 1], "interior_point": [0.5, 0]}"#,
    )
    .unwrap();
    let options = qpgen::Options::default().safe_point([-0.25, 0.5]);
    let poly = qpgen::read_and_validate(&path, &options).unwrap();
    assert_eq!(poly.center, vec![-0.25, 0.5]);
    let outside = qpgen::Options::default().safe_point([2.0, 0.0]);
    let err = qpgen::read_and_validate(&path, &outside)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("interior_point: is not strictly inside"),
        "{err}"
    );
    let source = qpgen::generate_file(&path, "square.json", None, &options).unwrap();
    assert!(
        source
            .contains("// Regenerate with: qpgen square.json --scalar f64 --safe-point -0.25,0.5"),
        "{}",
        &source[..300]
    );
    assert!(source.contains("SAFE_POINT: [Real; N_VARS] = [-0.25f64, 0.5f64]"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An empty polytope names rows that cannot hold together: an irreducible set, found among
/// many rows that are each satisfiable.
#[test]
fn an_empty_polytope_names_its_conflicting_rows() {
    // 40 rows of a disc of radius 1 around (0, 0), then x1 >= 3 (row 40) and x2 <= -5 (41).
    let mut a = Vec::new();
    let mut b = Vec::new();
    for k in 0..40 {
        let t = f64::from(k) * std::f64::consts::TAU / 40.0;
        a.push(format!("[{}, {}]", t.cos(), t.sin()));
        b.push("1".to_string());
    }
    a.push("[-1, 0]".into());
    b.push("-3".into());
    a.push("[0, 1]".into());
    b.push("-5".into());
    let text = format!(r#"{{"A": [{}], "b": [{}]}}"#, a.join(", "), b.join(", "));
    let Err(qpgen::Error::Invalid { errors, .. }) = validate(&text) else {
        panic!("not rejected")
    };
    let [qpgen::ValidationError::Empty { rows, conflict }] = &errors[..] else {
        panic!("{errors:?}")
    };
    // Rows 20 and 10 of the disc are duplicates of rows 40 and 41 (which are tighter).
    assert_eq!(*rows, 40);
    // Each of rows 40 and 41 conflicts with the disc alone, through rows facing it: the
    // set is small (at most n + 1 = 3 rows) and every row of it is needed.
    assert!(conflict.len() <= 3 && conflict.len() >= 2, "{conflict:?}");
    assert!(
        conflict.contains(&40) || conflict.contains(&41),
        "{conflict:?}"
    );
    let message = errors[0].to_string();
    assert!(message.contains("cannot hold together"), "{message}");
}

/// A JSON type error names the field it is in.
#[test]
fn type_errors_name_their_field() {
    let path = Path::new("t.json");
    for (text, start) in [
        (
            r#"{"A": [1, 0, 0, 1], "b": [1, 1]}"#,
            "A[0]: invalid type: integer `1`, expected a sequence",
        ),
        (
            r#"{"A": [[1, 0], [0, 1], [-1, -1]], "b": [1, "x", 0]}"#,
            "b[1]: invalid type: string \"x\"",
        ),
        (
            r#"{"A": [[1, 0]], "b": [1], "weights": 2}"#,
            "weights: invalid type: integer `2`",
        ),
    ] {
        let Err(qpgen::Error::Json { message, .. }) = qpgen::parse_str(text, path) else {
            panic!("{text} parsed")
        };
        assert!(message.starts_with(start), "{message}");
    }
}
