//! Records the compiler version so that the benchmark can print it next to its results, and
//! builds DAQP, the C reference solver of the benchmark, when its sources can be had.
//!
//! DAQP's C sources come from `QPGEN_DAQP_SRC` (an unpacked source tree: DAQP's repository or
//! its Python source package) or else from DAQP's source package on PyPI, fetched with
//! `pip download` (hash-checked) into `OUT_DIR` and unpacked with `tar`; a later run of this
//! script reuses the unpacked copy. They are compiled at `-O3` with the `cc` crate, together
//! with our interface `daqp/shim.c`, and `cfg(daqp)` is set. Anything that goes wrong (no pip,
//! no network, no C compiler, a compile error, `QPGEN_SKIP_DAQP` set) gives a
//! `cargo:warning` and a build without DAQP: this script never fails because of DAQP. The
//! benchmark prints why (`QPGEN_DAQP_BUILD`).

use std::path::{Path, PathBuf};
use std::process::Command;

/// The DAQP release the benchmark measures.
const DAQP_VERSION: &str = "0.11.0";
/// SHA-256 of `daqp-0.11.0.tar.gz` on PyPI; pip refuses a download that does not match.
const DAQP_SDIST_SHA256: &str = "2f27baf18d2acca14186498e651b34e0bed455627e777d3fd8ba655e7e40f920";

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
    println!("cargo::rerun-if-changed=daqp/shim.c");
    println!("cargo::rerun-if-env-changed=QPGEN_DAQP_SRC");
    println!("cargo::rerun-if-env-changed=QPGEN_SKIP_DAQP");
    println!("cargo::rustc-check-cfg=cfg(daqp)");

    match build_daqp() {
        Ok(note) => {
            println!("cargo::rustc-cfg=daqp");
            println!("cargo::rustc-env=QPGEN_DAQP_BUILD={}", one_line(&note));
        }
        Err(why) => {
            let why = one_line(&why);
            println!("cargo::warning=DAQP skipped: {why}");
            println!("cargo::rustc-env=QPGEN_DAQP_BUILD={why}");
        }
    }
}

/// Finds or fetches DAQP's C sources and compiles them; returns where they came from.
fn build_daqp() -> Result<String, String> {
    if std::env::var_os("QPGEN_SKIP_DAQP").is_some() {
        return Err("QPGEN_SKIP_DAQP is set".into());
    }
    let out = PathBuf::from(std::env::var_os("OUT_DIR").ok_or("OUT_DIR is not set")?);
    let (csrc, origin) = match std::env::var_os("QPGEN_DAQP_SRC") {
        Some(dir) => {
            let dir = PathBuf::from(dir);
            let csrc = c_sources_in(&dir).ok_or_else(|| {
                format!(
                    "QPGEN_DAQP_SRC={} holds neither csrc/src/daqp.c nor src/daqp.c",
                    dir.display()
                )
            })?;
            // A local tree may be edited: rebuild when it is.
            println!("cargo::rerun-if-changed={}", csrc.display());
            (
                csrc,
                format!("local sources from QPGEN_DAQP_SRC={}", dir.display()),
            )
        }
        None => fetch_sdist(&out)?,
    };
    compile(&csrc, &out)?;
    Ok(format!("{origin}, compiled by build.rs at -O3"))
}

/// The directory with DAQP's `src/` and `include/` in an unpacked source tree: `csrc/` of the
/// Python source package, or the root of DAQP's repository.
fn c_sources_in(dir: &Path) -> Option<PathBuf> {
    [dir.join("csrc"), dir.to_path_buf()]
        .into_iter()
        .find(|d| d.join("src/daqp.c").is_file() && d.join("include/api.h").is_file())
}

/// DAQP's source package from PyPI, unpacked under `OUT_DIR` (reused when it is already
/// there); returns its `csrc/` directory and a note on where it came from.
fn fetch_sdist(out: &Path) -> Result<(PathBuf, String), String> {
    let root = out.join("daqp-sdist");
    let unpacked = root.join(format!("daqp-{DAQP_VERSION}"));
    if let Some(csrc) = c_sources_in(&unpacked) {
        return Ok((
            csrc,
            format!("daqp {DAQP_VERSION} source package (cached in OUT_DIR)"),
        ));
    }
    std::fs::create_dir_all(&root).map_err(|e| format!("cannot create {}: {e}", root.display()))?;
    let archive = root.join(format!("daqp-{DAQP_VERSION}.tar.gz"));
    if !archive.is_file() {
        pip_download(&root)?;
    }
    // Unpack next to the final place, then rename, so that an interrupted run leaves no
    // half-unpacked tree that the next run would take for the cache.
    let scratch = root.join("unpacking");
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch)
        .map_err(|e| format!("cannot create {}: {e}", scratch.display()))?;
    let status = Command::new("tar")
        .arg("-xzf")
        .arg(&archive)
        .arg("-C")
        .arg(&scratch)
        .status()
        .map_err(|e| format!("cannot run tar to unpack {}: {e}", archive.display()))?;
    if !status.success() {
        return Err(format!(
            "tar could not unpack {} ({status})",
            archive.display()
        ));
    }
    std::fs::rename(scratch.join(format!("daqp-{DAQP_VERSION}")), &unpacked)
        .map_err(|e| format!("the package has no daqp-{DAQP_VERSION}/ directory: {e}"))?;
    let csrc = c_sources_in(&unpacked)
        .ok_or_else(|| format!("no csrc/src/daqp.c in {}", unpacked.display()))?;
    Ok((
        csrc,
        format!("daqp {DAQP_VERSION} source package from PyPI (pip download)"),
    ))
}

/// `pip download` of the source package into `dir`, checked against [`DAQP_SDIST_SHA256`].
/// Only DAQP is taken as source (`--no-binary daqp`): pip prepares the package's metadata
/// with its build requirements as wheels, which takes seconds, where building them from
/// source (`--no-binary :all:`) takes minutes.
fn pip_download(dir: &Path) -> Result<(), String> {
    let requirements = dir.join("requirements.txt");
    std::fs::write(
        &requirements,
        format!("daqp=={DAQP_VERSION} --hash=sha256:{DAQP_SDIST_SHA256}\n"),
    )
    .map_err(|e| format!("cannot write {}: {e}", requirements.display()))?;
    let candidates: [(&str, &[&str]); 3] =
        [("pip3", &[]), ("pip", &[]), ("python3", &["-m", "pip"])];
    for (program, prefix) in candidates {
        let output = Command::new(program)
            .args(prefix)
            .args([
                "download",
                "--no-deps",
                "--no-binary",
                "daqp",
                "--require-hashes",
            ])
            .args(["--no-input", "--disable-pip-version-check"])
            // Without a network, give up within a minute instead of pip's default retries.
            .args(["--timeout", "15", "--retries", "1"])
            .arg("-r")
            .arg(&requirements)
            .arg("-d")
            .arg(dir)
            .output();
        let output = match output {
            Ok(o) => o,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(format!("cannot run {program}: {e}")),
        };
        if output.status.success() {
            return Ok(());
        }
        let stderr = String::from_utf8_lossy(&output.stderr);
        let reason = stderr
            .lines()
            .find(|l| l.starts_with("ERROR"))
            .or_else(|| stderr.lines().rev().find(|l| !l.trim().is_empty()))
            .unwrap_or("no message");
        let reason: String = reason.chars().take(200).collect();
        return Err(format!(
            "`{program} download daqp=={DAQP_VERSION}` failed ({}): {reason}",
            output.status
        ));
    }
    Err("no pip to fetch DAQP's sources (tried pip3, pip, python3 -m pip); set QPGEN_DAQP_SRC to an unpacked source tree".into())
}

/// Compiles DAQP's C files and our interface into two static libraries under `out` and
/// links them. The link lines are printed only when both compiled.
fn compile(csrc: &Path, out: &Path) -> Result<(), String> {
    let src = csrc.join("src");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&src)
        .map_err(|e| format!("cannot read {}: {e}", src.display()))?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "c"))
        .collect();
    files.sort();
    let include = csrc.join("include");
    // DAQP's own code: not ours to lint, so its warnings are off.
    cc::Build::new()
        .files(&files)
        .include(&include)
        .opt_level(3)
        .warnings(false)
        .flag_if_supported("-w")
        .cargo_metadata(false)
        .try_compile("daqp")
        .map_err(|e| format!("compiling DAQP's C sources failed: {e}"))?;
    let manifest =
        PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").ok_or("no CARGO_MANIFEST_DIR")?);
    cc::Build::new()
        .file(manifest.join("daqp/shim.c"))
        .include(&include)
        .opt_level(3)
        .cargo_metadata(false)
        .try_compile("qpgen_daqp_shim")
        .map_err(|e| format!("compiling bench/daqp/shim.c failed: {e}"))?;
    println!("cargo::rustc-link-search=native={}", out.display());
    // The interface first: it uses DAQP, and the linker resolves left to right.
    println!("cargo::rustc-link-lib=static=qpgen_daqp_shim");
    println!("cargo::rustc-link-lib=static=daqp");
    if std::env::var("CARGO_CFG_TARGET_FAMILY").is_ok_and(|f| f.split(',').any(|f| f == "unix")) {
        println!("cargo::rustc-link-lib=m");
    }
    Ok(())
}

/// `s` on one line, for `cargo::` instructions.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
