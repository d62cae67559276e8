//! Compile-fail tests: every error of `projector!` is a compile error on its argument.
//! Bless the `.stderr` files with `TRYBUILD=overwrite cargo test -p qpgen-macros --test test_ui`.

use std::path::Path;

#[test]
fn compile_errors() {
    // trybuild compiles the cases as part of a crate it generates in
    // `<target>/tests/trybuild/qpgen-macros`, which is the CARGO_MANIFEST_DIR the macro sees:
    // the JSON fixtures are copied there under the same relative paths as in this crate.
    let target = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("CARGO_TARGET_TMPDIR is inside the target directory");
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ui/fixtures");
    let dest = target.join("tests/trybuild/qpgen-macros/tests/ui/fixtures");
    std::fs::create_dir_all(&dest).unwrap();
    for entry in std::fs::read_dir(&source).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, dest.join(path.file_name().unwrap())).unwrap();
    }
    trybuild::TestCases::new().compile_fail("tests/ui/*.rs");
}
