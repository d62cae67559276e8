//! The `spm-grid` binary on small grids: file schema, label order, CSV, atomic output, errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn spm_grid(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_spm-grid"))
        .args(args)
        .output()
        .expect("run spm-grid")
}

/// A fresh scratch directory under the target directory.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn writes_the_labelled_grid_and_the_csv() {
    let dir = scratch("spm_grid_small");
    let json_path = dir.join("sub/grid.json");
    let csv_path = dir.join("grid.csv");
    let out = spm_grid(&[
        "--lower",
        "100",
        "--upper",
        "170",
        "--step",
        "10",
        "-o",
        json_path.to_str().unwrap(),
        "--csv",
        csv_path.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("feasible") && stdout.contains("zeta_F < 0.3"),
        "{stdout}"
    );

    let text = std::fs::read_to_string(&json_path).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let keys: Vec<&str> = json
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    let mut expected = [
        "version",
        "variables",
        "unit",
        "lower",
        "upper",
        "step",
        "home",
        "labels",
        "provenance",
    ];
    expected.sort_unstable();
    assert_eq!(keys, expected); // serde_json's map is sorted
    assert_eq!(json["version"], 1);
    assert_eq!(
        json["variables"],
        serde_json::json!(["theta1", "theta2", "theta3"])
    );
    assert_eq!(json["unit"], "deg");
    assert_eq!(json["lower"], serde_json::json!([100, 100, 100]));
    assert_eq!(json["upper"], serde_json::json!([170, 170, 170]));
    assert_eq!(json["step"], serde_json::json!([10, 10, 10]));
    assert_eq!(json["home"], serde_json::json!([135, 135, 135]));
    // Field order in the file follows the schema.
    let order: Vec<usize> = [
        "\"version\"",
        "\"variables\"",
        "\"unit\"",
        "\"lower\"",
        "\"upper\"",
        "\"step\"",
        "\"home\"",
        "\"labels\"",
        "\"provenance\"",
    ]
    .iter()
    .map(|k| text.find(k).unwrap())
    .collect();
    assert!(order.windows(2).all(|w| w[0] < w[1]), "{order:?}");
    let provenance = &json["provenance"];
    assert_eq!(provenance["tool"], "spm-sim spm-grid");
    let command = provenance["command"].as_str().unwrap();
    assert!(
        command.starts_with("spm-grid --lower 100 --upper 170 --step 10 -o "),
        "{command}"
    );
    assert_eq!(provenance["params"]["norm"], "frobenius");
    assert_eq!(provenance["params"]["zeta_min"], 0.3);
    assert_eq!(provenance["params"]["collision"]["phi_max"], 140);

    let labels = json["labels"].as_str().unwrap();
    assert_eq!(labels.len(), 8 * 8 * 8);
    assert!(labels.bytes().all(|b| b == b'0' || b == b'1'));
    let counts = &provenance["counts"];
    assert_eq!(counts["points"], 512);
    assert_eq!(counts["feasible"], labels.matches('1').count());

    // The CSV lists the same points in the same order (last variable fastest).
    let csv = std::fs::read_to_string(&csv_path).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("theta1,theta2,theta3,label"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 512);
    assert_eq!(
        rows[0].split(',').take(3).collect::<Vec<_>>(),
        ["100", "100", "100"]
    );
    assert_eq!(
        rows[1].split(',').take(3).collect::<Vec<_>>(),
        ["100", "100", "110"]
    );
    assert_eq!(
        rows[8].split(',').take(3).collect::<Vec<_>>(),
        ["100", "110", "100"]
    );
    for (row, label) in rows.iter().zip(labels.chars()) {
        let want = if label == '1' {
            "feasible"
        } else {
            "forbidden"
        };
        assert!(row.ends_with(want), "{row} vs {label}");
    }
    // [130, 130, 130] is feasible, [170, 170, 170] is not (hinge stop).
    let at = |a: usize, b: usize, c: usize| labels.as_bytes()[(a * 8 + b) * 8 + c];
    assert_eq!(at(3, 3, 3), b'1');
    assert_eq!(at(7, 7, 7), b'0');

    // Nothing but the outputs is left behind.
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .chain(std::fs::read_dir(dir.join("sub")).unwrap())
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["grid.csv", "grid.json", "sub"]);
}

#[test]
fn symmetry_does_not_change_the_labels() {
    let dir = scratch("spm_grid_symmetry");
    let run = |name: &str, extra: &[&str]| {
        let path = dir.join(name);
        let mut args = vec!["--lower", "60", "--upper", "170", "--step", "22", "-o"];
        args.push(path.to_str().unwrap());
        args.extend_from_slice(extra);
        let out = spm_grid(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        json["labels"].as_str().unwrap().to_owned()
    };
    assert_eq!(
        run("sym.json", &[]),
        run("all.json", &["--no-symmetry", "--threads", "1"])
    );
}

#[test]
fn rejects_bad_arguments_and_writes_nothing() {
    let dir = scratch("spm_grid_errors");
    let path = dir.join("grid.json");
    let p = path.to_str().unwrap();
    for args in [
        vec!["--step", "0", "-o", p],
        vec!["--lower", "170", "--upper", "60", "-o", p],
        vec!["--zeta-min", "2", "-o", p],
        vec!["--norm", "max", "-o", p],
        vec!["--step", "10", "--check-spec", "-o", p],
    ] {
        let out = spm_grid(&args);
        assert_eq!(
            out.status.code(),
            Some(if args[0] == "--norm" { 2 } else { 1 }),
            "{args:?}"
        );
        assert!(!path.exists(), "{args:?}");
    }
    let out = spm_grid(&["--step", "0"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("spm-grid: error: invalid grid: grid step must be positive"),
        "{stderr}"
    );
}

/// The committed labelled grid of the Agile Wrist is what the command in its provenance
/// writes, byte for byte (run from a scratch directory with the same relative path).
#[test]
fn committed_grid_is_what_its_command_writes() {
    let dir = scratch("spm_grid_committed");
    let file = "grids/agile_wrist_grid.json";
    let out = Command::new(env!("CARGO_BIN_EXE_spm-grid"))
        .args(["-o", file])
        .current_dir(&dir)
        .output()
        .expect("run spm-grid");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let fresh = std::fs::read(dir.join(file)).unwrap();
    let committed = std::fs::read(root.join(file)).unwrap();
    assert!(
        fresh == committed,
        "{file} is stale: regenerate it with the command in its provenance (from the \
         repository's root)"
    );
}
