//! The `qpgen-workspace` command line: the pinned help text. The commands themselves are
//! tested in `test_inner_approx.rs`.
//!
//! The golden file is overwritten with `QPGEN_BLESS=1` (never when `CI` is set).

use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

fn bless() -> bool {
    std::env::var_os("QPGEN_BLESS").is_some_and(|v| v == "1") && std::env::var_os("CI").is_none()
}

#[test]
fn help_text_is_pinned() {
    let mut text = String::new();
    for args in [
        &["--help"][..],
        &["inner-approx", "--help"],
        &["verify", "--help"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_qpgen-workspace"))
            .args(args)
            .output()
            .expect("run qpgen-workspace");
        assert!(out.status.success(), "{args:?}");
        let _ = writeln!(text, "$ qpgen-workspace {}", args.join(" "));
        text.push_str(&String::from_utf8(out.stdout).unwrap());
        text.push('\n');
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/help.txt");
    let expected = std::fs::read_to_string(&path)
        .unwrap_or_default()
        .replace("\r\n", "\n");
    if expected == text {
        return;
    }
    if bless() {
        std::fs::write(&path, &text).unwrap();
        return;
    }
    let diff: Vec<String> = expected
        .lines()
        .zip(text.lines())
        .enumerate()
        .filter(|(_, (e, a))| e != a)
        .take(5)
        .map(|(i, (e, a))| format!("line {}:\n  - {e}\n  + {a}", i + 1))
        .collect();
    panic!(
        "{} differs ({} vs {} lines):\n{}\nrerun with QPGEN_BLESS=1 to accept",
        path.display(),
        expected.lines().count(),
        text.lines().count(),
        diff.join("\n")
    );
}
