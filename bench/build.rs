//! Records the compiler version so that the benchmark can print it next to its results, and
//! builds DAQP, the C reference solver of the benchmark, in double precision when its sources
//! can be had (`qpgen-daqp-build`: from `QPGEN_DAQP_SRC` or DAQP's source package on PyPI,
//! hash-checked; `cfg(daqp)` when it compiled). This script never fails because of DAQP: the
//! benchmark prints why it was skipped (`QPGEN_DAQP_BUILD`).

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
}
