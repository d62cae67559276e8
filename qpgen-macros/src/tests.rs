//! The expansion against the committed files and the build-script API, and the error messages.

use std::path::{Path, PathBuf};

use proc_macro2::{Span, TokenStream};
use quote::{format_ident, quote, ToTokens};
use syn::{LitInt, LitStr};

use qpgen::math::rng::SplitMix64;

use super::expand;

fn manifest_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn root() -> PathBuf {
    manifest_dir().join("..")
}

/// The `include_bytes!` path and the rest of an expansion.
fn split_expansion(tokens: TokenStream) -> (String, TokenStream) {
    let file: syn::File = syn::parse2(tokens).expect("the expansion parses as items");
    let mut items = file.items.into_iter();
    let Some(syn::Item::Const(first)) = items.next() else {
        panic!("the expansion does not start with a const item");
    };
    assert_eq!(first.ident, "_");
    let syn::Expr::Macro(mac) = *first.expr else {
        panic!("the const is not a macro call");
    };
    assert!(mac.mac.path.is_ident("include_bytes"));
    let lit: LitStr = syn::parse2(mac.mac.tokens).expect("include_bytes! of a string literal");
    let rest: TokenStream = items.map(ToTokens::into_token_stream).collect();
    (lit.value(), rest)
}

/// For every committed solver: the `projector!` call with the options of its header expands to
/// tokens that render to the committed file byte for byte, and `qpgen::Builder` with the same
/// options writes that file too. Together with `test_generated_fresh` (the CLI) this makes the
/// three front ends equivalent on every committed polytope.
#[test]
fn expansion_builder_and_committed_file_agree() {
    let mut count = 0;
    for entry in std::fs::read_dir(root().join("generated/src")).unwrap() {
        let file = entry.unwrap().path();
        if file.file_name().unwrap() == "lib.rs" {
            continue;
        }
        let committed = std::fs::read_to_string(&file)
            .unwrap()
            .replace("\r\n", "\n");
        let command = committed
            .lines()
            .nth(1)
            .and_then(|l| l.strip_prefix("// Regenerate with: "))
            .unwrap();
        let words: Vec<&str> = command.split(' ').collect();
        let source = words[1];
        let written = format!("../{source}");
        let path = LitStr::new(&written, Span::call_site());
        let mut input = quote!(path = #path);
        let mut builder = qpgen::Builder::new(root().join(source)).source_name(source);
        for pair in words[2..].chunks(2) {
            match pair {
                ["--scalar", s] => {
                    let ident = format_ident!("{}", s);
                    input.extend(quote!(, scalar = #ident));
                    builder = builder.scalar(qpgen::Scalar::from_name(s).unwrap());
                }
                ["--method", m] => {
                    input.extend(quote!(, method = #m));
                    builder = builder.method(qpgen::Method::from_name(m).unwrap());
                }
                ["--module", m] => {
                    let ident = format_ident!("{}", m);
                    input.extend(quote!(, module = #ident));
                    builder = builder.module_name(*m);
                }
                ["--max-iterations", n] => {
                    let lit = LitInt::new(n, Span::call_site());
                    input.extend(quote!(, max_iterations = #lit));
                    builder = builder.max_iterations(n.parse().unwrap());
                }
                // The search writes only header lines, which an expansion does not have.
                ["--worst-case-points", n] => {
                    builder = builder.worst_case_points(n.parse().unwrap());
                }
                ["-o", o] => builder = builder.out_file(*o),
                other => panic!("{}: unexpected arguments {other:?}", file.display()),
            }
        }
        let expansion = expand(input, Some(&manifest_dir())).unwrap();
        let (included, solver) = split_expansion(expansion);
        assert_eq!(
            Path::new(&included),
            manifest_dir().join(&written),
            "include_bytes! names the polytope file"
        );
        // The worst-case lines of the header come from the generator's search, not from the
        // tokens: take them from the committed file (the builder's output below checks them).
        let report = report_lines(&committed);
        let header = qpgen::Header {
            source,
            command,
            report: &report,
        };
        let rendered = qpgen::render(&solver, &header).unwrap();
        assert!(
            rendered == committed,
            "{}: the expansion differs from the committed file",
            file.display()
        );
        let built = builder.generate().unwrap();
        assert!(
            built == committed,
            "{}: the builder's output differs from the committed file",
            file.display()
        );
        count += 1;
    }
    assert!(count >= 4, "only {count} committed solvers found");
}

/// Defaults are the CLI's defaults: no options but `path` gives `qpgen <file>`'s module.
#[test]
fn defaults_match_the_cli() {
    let expansion = expand(
        quote!(path = "../polytopes/box_cut.json"),
        Some(&manifest_dir()),
    )
    .unwrap();
    let (_, solver) = split_expansion(expansion);
    let cli = qpgen::generate_file(
        &root().join("polytopes/box_cut.json"),
        "polytopes/box_cut.json",
        None,
        &qpgen::Options::default(),
    )
    .unwrap();
    let report = report_lines(&cli);
    let header = qpgen::Header {
        source: "polytopes/box_cut.json",
        command: "qpgen polytopes/box_cut.json --scalar f64",
        report: &report,
    };
    assert_eq!(qpgen::render(&solver, &header).unwrap(), cli);
}

/// The header's comment lines after the first two (the worst-case report), without `// `.
fn report_lines(file: &str) -> Vec<String> {
    file.lines()
        .skip(2)
        .map_while(|l| l.strip_prefix("// "))
        .map(str::to_string)
        .collect()
}

/// The messages of every error, one call each.
fn error(input: TokenStream) -> String {
    expand(input, Some(&manifest_dir()))
        .map(|_| "no error".to_string())
        .unwrap_err()
        .into_iter()
        .map(|e| e.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn argument_errors() {
    let cases: &[(TokenStream, &str)] = &[
        (quote!(), "missing option `path`"),
        (quote!(scalar = f32), "missing option `path`"),
        (
            quote!(path = "p.json", scalr = f32),
            "unknown option `scalr`; the options are `path`, `scalar`, `method`, `module`, `max_iterations`",
        ),
        (
            quote!(path = "p.json", path = "q.json"),
            "duplicate option `path`",
        ),
        (
            quote!(path = concat!("a", ".json")),
            "expected a string literal, e.g. `path = \"polytopes/hull28.json\"`; macros and constants are not expanded here",
        ),
        (quote!(path = PATH), "expected a string literal"),
        (
            quote!(path = "p.json", scalar = f16),
            "unknown scalar type `f16`: expected `f32` or `f64`, e.g. `scalar = f32`",
        ),
        (
            quote!(path = "p.json", scalar = "f32"),
            "unknown scalar type this: expected `f32` or `f64`",
        ),
        (
            quote!(path = "p.json", method = "simplex"),
            "unknown method \"simplex\": expected \"active-set\", \"explicit\" or \"interior-point\"",
        ),
        (
            quote!(path = "p.json", method = active_set),
            "expected a string literal, e.g. `method = \"active-set\"`",
        ),
        (
            quote!(path = "p.json", module = "wrist"),
            "expected the module name as a plain ASCII identifier",
        ),
        (
            quote!(path = "p.json", module = r#type),
            "expected the module name as a plain ASCII identifier",
        ),
        (
            quote!(path = "p.json", max_iterations = -1),
            "expected an integer literal, e.g. `max_iterations = 200`",
        ),
        (
            quote!(path = "p.json", max_iterations = 5000000000),
            "number too large to fit in target type",
        ),
        (quote!(path "p.json"), "expected `=`"),
    ];
    for (input, expected) in cases {
        let message = error(input.clone());
        assert!(
            message.starts_with(expected),
            "{input}: expected {expected:?}, got {message:?}"
        );
    }
    // Several problems in one call are all reported.
    let message = error(quote!(scalr = f32, method = "x", method = "y"));
    let lines: Vec<&str> = message.lines().collect();
    assert_eq!(lines.len(), 4, "{message}");
    assert!(lines[0].starts_with("unknown option `scalr`"));
    assert!(lines[1].starts_with("unknown method \"x\""));
    assert_eq!(lines[2], "duplicate option `method`");
    assert!(lines[3].starts_with("missing option `path`"));
}

#[test]
fn file_errors() {
    let invalid = "../qpgen/tests/fixtures/invalid";
    let cases = [
        (
            "no/such/file.json".to_string(),
            "no/such/file.json: No such file or directory (os error 2) (a relative path starts at the directory of the crate's Cargo.toml)".to_string(),
        ),
        (
            format!("{invalid}/bad_json.json"),
            format!("{invalid}/bad_json.json:2:13: b: expected `,` or `]`"),
        ),
        (
            format!("{invalid}/nan_token.json"),
            format!("{invalid}/nan_token.json:2:11: b[1]: expected value: non-finite number \"NaN\"; JSON has no NaN or Infinity and every number must be finite"),
        ),
        (
            format!("{invalid}/ragged_row.json"),
            format!("{invalid}/ragged_row.json: invalid polytope: A[1]: has 3 entries, expected 2 (the length of A[0])"),
        ),
        (
            format!("{invalid}/unbounded.json"),
            format!("{invalid}/unbounded.json: invalid polytope: the polytope is unbounded: it extends without limit along -x2"),
        ),
    ];
    for (path, expected) in cases {
        let lit = LitStr::new(&path, Span::call_site());
        assert_eq!(error(quote!(path = #lit)), expected);
    }
    // Options that do not fit the polytope: a safe point too close to a facet for f32.
    let dir = std::env::temp_dir().join(format!("qpgen-macros-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let close = dir.join("close.json");
    std::fs::write(
        &close,
        r#"{"A": [[1, 0], [0, 1], [-1, -1]], "b": [1, 1, 0], "interior_point": [0.999999, 0]}"#,
    )
    .unwrap();
    let lit = LitStr::new(close.to_str().unwrap(), Span::call_site());
    assert!(expand(quote!(path = #lit), None).is_ok(), "f64 fits");
    let message = error(quote!(path = #lit, scalar = f32));
    assert!(
        message.starts_with("invalid options: the safe point is only"),
        "{message}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
    // Without CARGO_MANIFEST_DIR a relative path is an error; an absolute one works.
    let message = expand(quote!(path = "../polytopes/box_cut.json"), None)
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("CARGO_MANIFEST_DIR is not set"),
        "{message}"
    );
    let absolute = root().join("polytopes/box_cut.json");
    let lit = LitStr::new(absolute.to_str().unwrap(), Span::call_site());
    assert!(expand(quote!(path = #lit), None).is_ok());
}

/// `safe_point = [..]` replaces the file's point (an error on the argument if it is not
/// inside); a file that names none expands with a deprecated constant whose note is the
/// warning the CLI prints.
#[test]
fn safe_point_argument_and_warning() {
    let messy = "../qpgen/tests/fixtures/valid/messy_square.json";
    let text = expand(quote!(path = #messy), Some(&manifest_dir()))
        .unwrap()
        .to_string();
    assert!(text.contains("deprecated"), "{text}");
    assert!(
        text.contains("the safe point is [0.5, 0.5]: the Chebyshev centre"),
        "{text}"
    );
    let chosen = expand(
        quote!(path = #messy, safe_point = [0.25, 0.75]),
        Some(&manifest_dir()),
    )
    .unwrap()
    .to_string();
    assert!(!chosen.contains("deprecated"));
    assert!(
        chosen.contains("[0.25f64 , 0.75f64]") || chosen.contains("[0.25f64, 0.75f64]"),
        "{chosen}"
    );
    let negative = expand(
        quote!(path = #messy, safe_point = [-0.0, 0.5]),
        Some(&manifest_dir()),
    );
    assert!(
        negative.is_err(),
        "the origin's corner is not strictly inside"
    );
    let message = negative.unwrap_err().to_string();
    assert!(
        message.contains("interior_point: is not strictly inside"),
        "{message}"
    );
    for bad in [
        quote!(safe_point = 1),
        quote!(safe_point = [a, 1]),
        quote!(safe_point = ["1"]),
    ] {
        let message = expand(quote!(path = #messy, #bad), Some(&manifest_dir()))
            .unwrap_err()
            .to_string();
        assert!(
            message.starts_with("expected an array of number literals"),
            "{message}"
        );
    }
}

/// The fuzzing campaign's file (weights `1e-300` to `1e300`) once panicked in
/// `Literal::f64_suffixed`: now a compile error naming the weights, for every option.
#[test]
fn extreme_weights_are_an_error_not_a_panic() {
    for scalar in [quote!(f32), quote!(f64)] {
        for method in ["active-set", "explicit", "interior-point"] {
            let input = quote!(
                path = "../qpgen/tests/fuzz_corpus/pyramid_apex.json",
                scalar = #scalar,
                method = #method
            );
            let result = std::panic::catch_unwind(|| error(input));
            let message = result.unwrap_or_else(|_| panic!("{scalar} {method}: panicked"));
            assert!(
                message.contains("invalid polytope: weights: the dynamic range is too large"),
                "{message}"
            );
        }
    }
}

/// Random argument lists (keys, values of every kind, broken punctuation) parse into options
/// or into errors, and expand into a solver or an error: never a panic.
#[test]
fn fuzzed_arguments_never_panic() {
    // The macro's own keys, then misspelt, raw and reserved ones.
    let keys: Vec<&str> = crate::args::KEYS
        .iter()
        .copied()
        .chain(["r#path", "r#scalar", "Path", "colour", "_", "self"])
        .collect();
    const VALUES: &[&str] = &[
        "\"../qpgen/tests/fixtures/valid/triangle_weighted.json\"",
        "\"../qpgen/tests/fuzz_corpus/pyramid_apex.json\"",
        "\"\"",
        "\"no/such.json\"",
        "r\"raw.json\"",
        "b\"bytes.json\"",
        "'c'",
        "f32",
        "f64",
        "f16",
        "r#f32",
        "\"active-set\"",
        "\"explicit\"",
        "\"interior-point\"",
        "\"simplex\"",
        "wrist",
        "r#type",
        "self",
        "crate",
        "_",
        "Übergröße",
        "0",
        "1",
        "200",
        "200u32",
        "200u8",
        "-1",
        "4294967296",
        "99999999999999999999999999999",
        "1.5",
        "1e400",
        "0x10",
        "concat!(\"a\", \"b\")",
        "[1, 2]",
        "{ }",
        "(f32)",
        "a::b",
        "<T as U>::V",
        "#[doc] x",
        "true",
    ];
    const GLUE: &[&str] = &[",", ",", ",", ", ,", ";", "", "=", "==", "=>"];
    let mut rng = SplitMix64::new(0x6d61_6372_6f73);
    let mut expanded = 0;
    for case in 0..3000 {
        // Half the lists start with a valid `path`, so that many of them expand.
        let mut text = String::new();
        if rng.next_u64() % 2 == 0 {
            text.push_str("path = \"../qpgen/tests/fixtures/valid/triangle_weighted.json\", ");
        }
        for _ in 0..rng.next_u64() % 4 {
            text.push_str(keys[rng.below(keys.len())]);
            text.push(' ');
            if rng.next_u64() % 10 != 0 {
                text.push_str("= ");
            }
            text.push_str(VALUES[rng.below(VALUES.len())]);
            text.push_str(GLUE[rng.below(GLUE.len())]);
            text.push(' ');
        }
        let Ok(input) = text.parse::<TokenStream>() else {
            continue;
        };
        let parsed =
            std::panic::catch_unwind(|| super::args::parse(input.clone()).map(|a| a.options()));
        assert!(
            parsed.is_ok(),
            "case {case}: args::parse panicked on `{text}`"
        );
        // Expanding generates a solver: only for some of the valid argument lists (slow).
        if parsed.is_ok_and(|r| r.is_ok()) && (expanded < 40 || case % 10 == 0) {
            expanded += 1;
            let result = std::panic::catch_unwind(|| expand(input, Some(&manifest_dir())));
            assert!(result.is_ok(), "case {case}: expand panicked on `{text}`");
        }
    }
    assert!(expanded >= 20, "only {expanded} argument lists were valid");
}

/// Each error points at the argument it concerns: the span of the first error covers exactly
/// the text rustc underlines in a real expansion (`proc-macro2`'s `span-locations` gives line
/// and column to tokens parsed from a string; the macro's `to_compile_error` emits each error
/// at its span). Cases: (macro input, start of the message, the underlined text; `None` would
/// be a span without a location, which no error may have).
#[test]
fn errors_point_at_their_argument() {
    let cases: &[(&str, &str, Option<&str>)] = &[
        (
            r#"path = "tests/fixtures/bad_json.json", scalar = f32"#,
            "tests/fixtures/bad_json.json:2:13: b: expected `,` or `]`",
            Some(r#""tests/fixtures/bad_json.json""#),
        ),
        (
            r#"path = "tests/fixtures/nan.json""#,
            "tests/fixtures/nan.json:2:11: b[1]: expected value: non-finite number \"NaN\"; JSON has no NaN or Infinity",
            Some(r#""tests/fixtures/nan.json""#),
        ),
        (
            r#"path = "tests/fixtures/ragged_row.json", module = ragged"#,
            "tests/fixtures/ragged_row.json: invalid polytope: A[1]: has 3 entries, expected 2 (the length of A[0])",
            Some(r#""tests/fixtures/ragged_row.json""#),
        ),
        (
            r#"path = "tests/fixtures/does_not_exist.json""#,
            "tests/fixtures/does_not_exist.json: No such file or directory (os error 2) (a relative path starts at the directory of the crate's Cargo.toml)",
            Some(r#""tests/fixtures/does_not_exist.json""#),
        ),
        (
            r#"path = "polytope.json", method = "simplex""#,
            "unknown method \"simplex\": expected",
            Some(r#""simplex""#),
        ),
        (
            r#"path = "polytope.json", scalar = f16"#,
            "unknown scalar type `f16`",
            Some("f16"),
        ),
        (
            r#"path = "polytope.json", scalar = f32, scalar = f64"#,
            "duplicate option `scalar`",
            Some("scalar"),
        ),
        (
            r#"path = "polytope.json", scalr = f32"#,
            "unknown option `scalr`; the options are `path`, `scalar`, `method`, `module`, `max_iterations`, `safe_point`",
            Some("scalr"),
        ),
        (
            r#"path = concat!("polytopes/", "box_cut.json")"#,
            "expected a string literal, e.g. `path = \"polytopes/hull28.json\"`; macros and constants are not expanded here",
            Some(r#"concat!("polytopes/", "box_cut.json")"#),
        ),
        (
            "scalar = f32, module = wrist",
            "missing option `path`: the polytope file",
            Some("scalar = f32, module = wrist"),
        ),
    ];
    for &(input, message, underlined) in cases {
        let tokens: TokenStream = input.parse().expect("the case is valid tokens");
        let errors = expand(tokens, Some(&manifest_dir()))
            .map(|_| ())
            .expect_err(input);
        let first = errors.into_iter().next().expect("at least one error");
        let text = first.to_string();
        assert!(
            text.starts_with(message),
            "{input}: expected {message:?}, got {text:?}"
        );
        let span = first.span();
        let (start, end) = (span.start(), span.end());
        let got = if start.line == 0 {
            None
        } else {
            assert_eq!((start.line, end.line), (1, 1), "{input}");
            Some(&input[start.column..end.column])
        };
        assert_eq!(got, underlined, "{input}: the error's span");
    }
}
