//! The `qpgen` command line: help text, generation, `check`, and the error for every kind of
//! bad input (clear message, exit status 1, nothing written).
//!
//! Golden files are overwritten with `QPGEN_BLESS=1` (never when `CI` is set).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn qpgen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qpgen"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run qpgen")
}

fn manifest_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bless() -> bool {
    std::env::var_os("QPGEN_BLESS").is_some_and(|v| v == "1") && std::env::var_os("CI").is_none()
}

/// Compares `actual` with the golden file, printing the first differing lines.
fn golden(path: &Path, actual: &str) {
    let expected = std::fs::read_to_string(path)
        .unwrap_or_default()
        .replace("\r\n", "\n");
    if expected == actual {
        return;
    }
    if bless() {
        std::fs::write(path, actual).unwrap();
        return;
    }
    let diff: Vec<String> = expected
        .lines()
        .zip(actual.lines())
        .enumerate()
        .filter(|(_, (e, a))| e != a)
        .take(5)
        .map(|(i, (e, a))| format!("line {}:\n  - {e}\n  + {a}", i + 1))
        .collect();
    panic!(
        "{} differs ({} vs {} lines):\n{}\nrerun with QPGEN_BLESS=1 to accept",
        path.display(),
        expected.lines().count(),
        actual.lines().count(),
        diff.join("\n")
    );
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("qpgen-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn help_text_is_pinned() {
    let mut text = String::new();
    for args in [
        &["--help"][..],
        &["generate", "--help"],
        &["check", "--help"],
    ] {
        let out = qpgen(args);
        assert!(out.status.success(), "{args:?}");
        let _ = writeln!(text, "$ qpgen {}", args.join(" "));
        text.push_str(&String::from_utf8(out.stdout).unwrap());
        text.push('\n');
    }
    golden(&manifest_dir().join("tests/fixtures/help.txt"), &text);
}

#[test]
fn every_invalid_file_gives_a_clear_error_and_writes_nothing() {
    let dir = manifest_dir().join("tests/fixtures/invalid");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    assert!(files.len() >= 15, "fixtures missing");
    let out_dir = temp_dir("invalid");
    let mut report = String::new();
    for file in &files {
        let rel = format!(
            "tests/fixtures/invalid/{}",
            file.file_name().unwrap().to_string_lossy()
        );
        // `check`: exit 1 and one error line naming the file.
        let out = qpgen(&["check", &rel]);
        assert_eq!(out.status.code(), Some(1), "{rel}: check should fail");
        let stderr = String::from_utf8(out.stderr).unwrap();
        assert!(
            stderr.starts_with(&format!("error: {rel}")),
            "{rel}: {stderr}"
        );
        assert!(out.stdout.is_empty(), "{rel}: nothing on stdout");
        // Generation: same error, and the output file is not created.
        let target = out_dir.join("solver.rs");
        let target_str = target.to_string_lossy().to_string();
        let gen = qpgen(&[&rel, "-o", &target_str]);
        assert_eq!(gen.status.code(), Some(1), "{rel}: generate should fail");
        assert_eq!(String::from_utf8(gen.stderr).unwrap(), stderr, "{rel}");
        assert!(!target.exists(), "{rel}: no output file on error");
        report.push_str(&stderr);
    }
    assert_eq!(
        std::fs::read_dir(&out_dir).unwrap().count(),
        0,
        "no temporary files left"
    );
    golden(&dir.join("expected_errors.txt"), &report);
}

#[test]
fn an_existing_output_file_survives_an_error() {
    let dir = temp_dir("survive");
    let target = dir.join("solver.rs");
    std::fs::write(&target, "// previous solver\n").unwrap();
    let out = qpgen(&[
        "tests/fixtures/invalid/empty.json",
        "-o",
        &target.to_string_lossy(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        std::fs::read_to_string(&target).unwrap(),
        "// previous solver\n"
    );
}

#[test]
fn stdout_and_file_output_match_the_library() {
    let src = "tests/fixtures/valid/triangle_weighted.json";
    let out = qpgen(&[src, "--scalar", "f32", "--module", "tri"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let options = qpgen::Options::default()
        .scalar(qpgen::Scalar::F32)
        .module_name("tri");
    let lib = qpgen::generate_file(&manifest_dir().join(src), src, None, &options).unwrap();
    assert_eq!(String::from_utf8(out.stdout).unwrap(), lib);
    assert!(lib.contains("pub type Real = f32;"));

    let dir = temp_dir("file");
    let target = dir.join("tri.rs");
    let t = target.to_string_lossy().to_string();
    assert!(
        qpgen(&[src, "--scalar", "f32", "--module", "tri", "-o", &t])
            .status
            .success()
    );
    let written = std::fs::read_to_string(&target).unwrap();
    assert_eq!(
        written.lines().skip(2).collect::<Vec<_>>(),
        lib.lines().skip(2).collect::<Vec<_>>()
    );
    // --check: fresh passes, stale fails with the regenerate command.
    assert!(
        qpgen(&[src, "--scalar", "f32", "--module", "tri", "-o", &t, "--check"])
            .status
            .success()
    );
    let stale = qpgen(&[
        src, "--scalar", "f64", "--module", "tri", "-o", &t, "--check",
    ]);
    assert_eq!(stale.status.code(), Some(1));
    assert!(String::from_utf8(stale.stderr)
        .unwrap()
        .contains("is out of date; regenerate it with: qpgen"));
    assert_eq!(
        std::fs::read_to_string(&target).unwrap(),
        written,
        "--check never writes"
    );
}

#[test]
fn golden_generated_solver() {
    let src = "tests/fixtures/valid/triangle_weighted.json";
    let out = qpgen(&[src, "--module", "triangle"]);
    assert!(out.status.success());
    golden(
        &manifest_dir().join("tests/fixtures/valid/triangle_weighted.expected.rs"),
        &String::from_utf8(out.stdout).unwrap(),
    );
}

#[test]
fn bad_options_are_rejected() {
    let out = qpgen(&[
        "tests/fixtures/valid/messy_square.json",
        "--module",
        "not an ident",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8(out.stderr)
        .unwrap()
        .contains("is not a Rust identifier"));
    let out = qpgen(&["tests/fixtures/valid/messy_square.json", "--scalar", "f16"]);
    assert_eq!(out.status.code(), Some(2), "clap usage error");
    let out = qpgen(&["tests/fixtures/does_not_exist.json"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8(out.stderr)
        .unwrap()
        .starts_with("error: tests/fixtures/does_not_exist.json: "));
}

#[test]
fn check_reports_removed_rows_and_geometry() {
    let out = qpgen(&["check", "tests/fixtures/valid/messy_square.json"]);
    assert!(out.status.success());
    golden(
        &manifest_dir().join("tests/fixtures/valid/messy_square.check.txt"),
        &String::from_utf8(out.stdout).unwrap(),
    );
    let out = qpgen(&["check", "../polytopes/hull28.json"]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("n = 3"), "{text}");
    assert!(text.contains("m = 28 kept of 28 rows"), "{text}");
    assert!(text.contains("vertices        16 "), "{text}");
}

#[test]
fn explicit_region_limit_is_a_clear_error_and_writes_nothing() {
    let dir = temp_dir("regions");
    let out_file = dir.join("solver.rs");
    let out = qpgen(&[
        "../polytopes/hull28.json",
        "--method",
        "explicit",
        "--max-regions",
        "50",
        "-o",
        out_file.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(!out_file.exists(), "nothing may be written");
    golden(
        &manifest_dir().join("tests/fixtures/explicit/too_many_regions.stderr.txt"),
        &String::from_utf8(out.stderr).unwrap(),
    );
    // Under the limit (hull28 has 87 regions) the same command succeeds.
    let out = qpgen(&[
        "../polytopes/hull28.json",
        "--method",
        "explicit",
        "--max-regions",
        "87",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("Worst case (exact, computed at generation): 87 regions"),
        "{}",
        &text[..2000]
    );
    assert!(text.contains("--method explicit --scalar f64 --max-regions 87"));
}

/// Rows given at each call: the explicit method refuses the file with a clear message and
/// writes nothing; the active-set and interior-point methods generate it, and `check` reports
/// the worst case of both.
#[test]
fn explicit_refuses_rows_given_at_each_call() {
    let dir = temp_dir("runtime_rows");
    let out_file = dir.join("solver.rs");
    let source = "../polytopes/arm6_velocity.json";
    let out = qpgen(&[
        source,
        "--method",
        "explicit",
        "-o",
        out_file.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(!out_file.exists(), "nothing may be written");
    golden(
        &manifest_dir().join("tests/fixtures/explicit/runtime_rows.stderr.txt"),
        &String::from_utf8(out.stderr).unwrap(),
    );
    for method in ["active-set", "interior-point"] {
        let out = qpgen(&[source, "--method", method, "--worst-case-points", "0"]);
        assert!(out.status.success(), "{method}");
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(text.contains("pub fn project_with("), "{method}");
    }
    let out = qpgen(&["check", source, "--worst-case-points", "2000"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for line in [
        "worst case      active-set f64: Worst case: at most 328 iterations (2 MAX_ITERATIONS",
        "worst case      interior-point f64: Worst case: at most 330 iterations (2 (MAX_ITERATIONS",
        "active-set and interior-point methods",
    ] {
        assert!(text.contains(line), "{line}\n{text}");
    }
}

/// The fuzzing campaign's file (weights from `1e-300` to `1e300`) once made `qpgen FILE -o OUT`
/// panic in `Literal::f64_suffixed`: now `check` and generation both fail with the reason, and
/// no output file is written.
#[test]
fn extreme_weights_are_a_clear_error_and_write_nothing() {
    let src = "tests/fuzz_corpus/pyramid_apex.json";
    let check = qpgen(&["check", src]);
    assert_eq!(check.status.code(), Some(1));
    let stderr = String::from_utf8(check.stderr).unwrap();
    assert!(
        stderr.starts_with(&format!(
            "error: {src}: invalid polytope: weights: the dynamic range is too large"
        )),
        "{stderr}"
    );
    let dir = temp_dir("weights");
    let target = dir.join("out.rs");
    for method in ["active-set", "explicit", "interior-point"] {
        for scalar in ["f32", "f64"] {
            let out = qpgen(&[
                src,
                "-o",
                target.to_str().unwrap(),
                "--worst-case-points",
                "0",
                "--method",
                method,
                "--scalar",
                scalar,
            ]);
            let err = String::from_utf8(out.stderr).unwrap();
            assert_eq!(out.status.code(), Some(1), "{method} {scalar}: {err}");
            assert_eq!(err, stderr, "{method} {scalar}");
            assert!(
                !target.exists(),
                "{method} {scalar}: no output file on error"
            );
        }
    }
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "no temporary files left"
    );
}

/// The regenerate command in a committed solver's header, run from the workspace root with
/// `--check`, reproduces it. (Every committed file's bytes and header are checked in-process by
/// the freshness test of `qpgen-tests`; this ties the header's command line to the CLI.)
#[test]
fn committed_header_command_reproduces_the_file() {
    let root = manifest_dir().parent().unwrap().to_path_buf();
    let file = "generated/src/box_cut.rs";
    let text = std::fs::read_to_string(root.join(file)).unwrap();
    let command = text
        .lines()
        .nth(1)
        .and_then(|l| l.strip_prefix("// Regenerate with: qpgen "))
        .unwrap_or_else(|| panic!("{file}: no regenerate command on line 2"));
    let out = Command::new(env!("CARGO_BIN_EXE_qpgen"))
        .args(command.split_whitespace())
        .arg("--check")
        .current_dir(&root)
        .output()
        .expect("run qpgen");
    assert!(
        out.status.success(),
        "`qpgen {command} --check` failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A file without `interior_point` generates, with one warning on stderr that names the chosen
/// safe point; the header states it. A file that names it gets no warning.
#[test]
fn an_unnamed_safe_point_is_a_warning() {
    let out = qpgen(&["tests/fixtures/valid/messy_square.json"]);
    assert!(out.status.success());
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("warning: tests/fixtures/valid/messy_square.json: the safe point is [0.5, 0.5]: the Chebyshev centre"),
        "{stderr}"
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(stdout.contains("/// Safe point [`SAFE_POINT`](messy_square::SAFE_POINT) = [0.5, 0.5]: the Chebyshev centre"));
    let named = qpgen(&["../polytopes/box_cut.json"]);
    assert!(named.status.success());
    assert!(
        named.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&named.stderr)
    );
    // --safe-point makes it a decision.
    let chosen = qpgen(&[
        "tests/fixtures/valid/messy_square.json",
        "--safe-point",
        "0.25,0.75",
    ]);
    assert!(chosen.status.success());
    assert!(chosen.stderr.is_empty());
    assert!(String::from_utf8(chosen.stdout)
        .unwrap()
        .contains("= [0.25, 0.75]: the file's `interior_point`"));
}

/// `qpgen check FILE | head -1`: a reader that stops reading ends qpgen quietly with status 0.
#[test]
fn a_closed_stdout_ends_quietly() {
    for args in [
        &["check", "../polytopes/hull28.json"][..],
        &["../polytopes/hull28.json"][..],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_qpgen"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Close the read end before qpgen writes anything.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            out.stderr.is_empty(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// A missing file is one line that says so once.
#[test]
fn a_missing_file_is_one_clear_line() {
    let out = qpgen(&["check", "no/such/file.json"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.starts_with("error: no/such/file.json: "), "{stderr}");
    assert_eq!(stderr.matches("os error").count(), 1, "{stderr}");
}

/// Many removed rows are summarised as index ranges; `--verbose` lists each.
#[test]
fn many_removed_rows_are_summarised() {
    let dir = temp_dir("removed");
    // The unit square, then 30 rows x1 + 0.001 (k + 1) x2 <= 2 + k (redundant) and 5 zero rows.
    let mut a = ["[1, 0]", "[-1, 0]", "[0, 1]", "[0, -1]"].join(", ");
    let mut b = "1, 0, 1, 0".to_string();
    for k in 0..30 {
        let _ = write!(a, ", [1, {}]", 0.001 * f64::from(k + 1));
        let _ = write!(b, ", {}", 2 + k);
    }
    for _ in 0..5 {
        a.push_str(", [0, 0]");
        b.push_str(", 1");
    }
    let path = dir.join("many.json");
    std::fs::write(
        &path,
        format!(r#"{{"A": [{a}], "b": [{b}], "interior_point": [0.5, 0.5]}}"#),
    )
    .unwrap();
    let path = path.to_str().unwrap();
    let out = String::from_utf8(qpgen(&["check", path]).stdout).unwrap();
    assert!(out.contains("  rows removed    35\n    5 all-zero: A[34..=38]\n    30 redundant: A[4..=33]\n    (--verbose lists every row and why)\n"), "{out}");
    let verbose = String::from_utf8(qpgen(&["check", "--verbose", path]).stdout).unwrap();
    assert!(
        verbose.contains("    A[33]: redundant (implied by the other rows)\n"),
        "{verbose}"
    );
    assert_eq!(verbose.matches(": redundant").count(), 30);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn check_exports_the_hard_set() {
    let dir = temp_dir("export-hard");
    let file = dir.join("hard.json");
    let path = file.to_str().unwrap();
    let args = [
        "check",
        "tests/fixtures/valid/messy_square.json",
        "--worst-case-points",
        "3000",
        "--export-hard",
        path,
    ];
    let out = qpgen(&args);
    assert!(out.status.success(), "{out:?}");
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        stdout.contains("hard set        200 + 200 + 200 points"),
        "{stdout}"
    );
    let text = std::fs::read_to_string(&file).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(json["points_searched"], 3000);
    for part in ["most_iterations", "far", "near_degenerate"] {
        let points = json[part].as_array().unwrap();
        assert_eq!(points.len(), 200, "{part}");
        assert!(points.iter().all(|p| {
            let p = p.as_array().unwrap();
            p.len() == 2 && p.iter().all(|v| v.as_f64().is_some_and(f64::is_finite))
        }));
    }
    // Deterministic: a second run writes the same bytes.
    assert!(qpgen(&args).status.success());
    assert_eq!(std::fs::read_to_string(&file).unwrap(), text);
    let _ = std::fs::remove_dir_all(&dir);
}
