//! Records the compiler version so that the benchmark can print it next to its results, and
//! builds DAQP, the C reference solver of the benchmark, in double precision when its sources
//! can be had (`qpgen-daqp-build`: from `QPGEN_DAQP_SRC` or DAQP's source package on PyPI,
//! hash-checked; `cfg(daqp)` when it compiled). This script never fails because of DAQP: the
//! benchmark prints why it was skipped (`QPGEN_DAQP_BUILD`).
//!
//! It also generates `hull28_rate` and `hull28_rate_ipm`, the solvers of the runtime-rows
//! benchmark (active set and interior point): the committed `polytopes/hull28.json` with a rate
//! box `|x - center| <= delta` added (`OUT_DIR/hull28_rate.rs`, `OUT_DIR/hull28_rate_ipm.rs`).

use std::process::Command;

fn main() {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".to_owned());
    let version = Command::new(rustc)
        .arg("-V")
        .output()
        .ok()
        .and_then(|out| String::from_utf8(out.stdout).ok())
        .unwrap_or_default();
    println!("cargo::rustc-env=BENCH_RUSTC_VERSION={}", version.trim());
    println!("cargo::rerun-if-changed=build.rs");
    qpgen_daqp_build::configure(qpgen_daqp_build::Options::default());
    generate_rate_solver("hull28_rate", qpgen::Method::ActiveSet);
    generate_rate_solver("hull28_rate_ipm", qpgen::Method::InteriorPoint);
}

/// Half-width of the benchmark's rate box, degrees per call on every joint.
const RATE_DELTA: f64 = 3.0;

/// Writes `OUT_DIR/<module>.rs`: hull28 with a rate box of half-width [`RATE_DELTA`], solved by
/// `method`.
fn generate_rate_solver(module: &str, method: qpgen::Method) {
    let source = "../polytopes/hull28.json";
    println!("cargo::rerun-if-changed={source}");
    let path = std::path::Path::new(source);
    let text = std::fs::read_to_string(path).expect("polytopes/hull28.json is readable");
    let mut file = qpgen::parse_str(&text, path).expect("hull28.json parses");
    let n = file.a.as_ref().map_or(0, |a| a.first().map_or(0, Vec::len));
    file.rate_box = Some(qpgen::model::RateBox {
        delta: vec![RATE_DELTA; n],
    });
    let poly = qpgen::validate(&file, path).expect("hull28.json is valid");
    let options = qpgen::Options::default().module_name(module).method(method);
    let tokens = qpgen::generate(&poly, &options).expect("hull28 with a rate box generates");
    let command =
        format!("bench/build.rs (hull28.json with a rate box of half-width {RATE_DELTA})");
    let text = qpgen::render(
        &tokens,
        &qpgen::Header {
            source,
            command: &command,
            report: &[],
        },
    )
    .expect("the generated module renders");
    let out = std::path::PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    std::fs::write(out.join(format!("{module}.rs")), text).expect("OUT_DIR is writable");
}
