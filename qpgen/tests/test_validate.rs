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
