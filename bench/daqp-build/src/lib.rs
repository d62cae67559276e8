//! Builds DAQP 0.11, the C reference solver of the benchmarks, for the crate whose build
//! script calls [`configure`]: the host benchmark (`qpgen-bench`, double precision) and the
//! QEMU benchmark (`spm-firmware`'s `bench` example, single precision, for the Cortex-M4F or
//! the host). Written once here so that both fetch, check and compile the same sources.
//!
//! DAQP's C sources come from `QPGEN_DAQP_SRC` (an unpacked source tree: DAQP's repository or
//! its Python source package) or else from DAQP's source package on PyPI, fetched with
//! `pip download` (hash-checked) into `OUT_DIR` and unpacked with `tar`; a later run reuses the
//! unpacked copy. They are compiled at `-O3` with the `cc` crate, together with our interface
//! `shim.c` (next to this file), for the build's target (`arm-none-eabi-gcc` for
//! `thumbv7em-none-eabihf`, with newlib's `libm` and `libc` linked), and `cfg(daqp)` is set.
//! Anything that goes wrong (no pip, no network, no C compiler, a compile error,
//! `QPGEN_SKIP_DAQP` set) gives a `cargo:warning` and a build without DAQP: this never fails
//! a build because of DAQP. The crate's code reads why from the environment variable
//! `QPGEN_DAQP_BUILD` (`env!`).

use std::path::{Path, PathBuf};
use std::process::Command;

/// How to compile DAQP.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Options {
    /// `DAQP_SINGLE_PRECISION`: DAQP's `c_float`, and so the interface's, is `float`.
    pub single_precision: bool,
}

/// Compiles DAQP for the build's target and prints the cargo instructions: `cfg(daqp)` and the
/// link lines when it compiled, a warning otherwise, and `QPGEN_DAQP_BUILD` (where the sources
/// came from and how they were compiled, or why DAQP was skipped) in both cases.
pub fn configure(options: Options) {
    println!("cargo::rerun-if-env-changed=QPGEN_DAQP_SRC");
    println!("cargo::rerun-if-env-changed=QPGEN_SKIP_DAQP");
    println!("cargo::rerun-if-changed={}", shim().display());
    println!("cargo::rustc-check-cfg=cfg(daqp)");
    // The compiler and its flags, which `cc` reads (its own cargo lines are off).
    let target = std::env::var("TARGET").unwrap_or_default();
    for var in ["CC", "CFLAGS"] {
        println!("cargo::rerun-if-env-changed={var}");
        println!("cargo::rerun-if-env-changed=TARGET_{var}");
        println!("cargo::rerun-if-env-changed={var}_{target}");
        println!(
            "cargo::rerun-if-env-changed={var}_{}",
            target.replace('-', "_")
        );
    }
    match build(options) {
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

/// Our C interface to DAQP.
fn shim() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("shim.c")
}

/// Finds or fetches DAQP's C sources and compiles them; returns where they came from and how
/// they were compiled.
fn build(options: Options) -> Result<String, String> {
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
    let how = compile(&csrc, &out, options)?;
    Ok(format!("{origin}, compiled by the build script with {how}"))
}

/// The DAQP release the benchmark measures.
const DAQP_VERSION: &str = "0.11.0";
/// SHA-256 of `daqp-0.11.0.tar.gz` on PyPI; pip refuses a download that does not match.
const DAQP_SDIST_SHA256: &str = "2f27baf18d2acca14186498e651b34e0bed455627e777d3fd8ba655e7e40f920";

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

/// Whether the build is for a bare-metal Arm target (the Cortex-M4F of the QEMU benchmark).
fn bare_metal_arm() -> bool {
    std::env::var("CARGO_CFG_TARGET_ARCH").is_ok_and(|a| a == "arm")
        && std::env::var("CARGO_CFG_TARGET_OS").is_ok_and(|o| o == "none")
}

/// Flags for the Cortex-M4F on top of those `cc` gives for `thumbv7em-none-eabihf` (`-mthumb
/// -march=armv7e-m -mfloat-abi=hard -mfpu=fpv4-sp-d16`), the settings DAQP
/// was first measured with on this core.
const CORTEX_M4F_FLAGS: [&str; 5] = [
    "-mcpu=cortex-m4",
    "-mfpu=fpv4-sp-d16",
    "-mfloat-abi=hard",
    "-ffunction-sections",
    "-fdata-sections",
];

/// A `cc` build at `-O3` for the target, with the options' defines.
fn c_build(include: &Path, options: Options) -> cc::Build {
    let mut build = cc::Build::new();
    build.include(include).opt_level(3).cargo_metadata(false);
    if options.single_precision {
        build.define("DAQP_SINGLE_PRECISION", None);
    }
    if bare_metal_arm() {
        for flag in CORTEX_M4F_FLAGS {
            build.flag(flag);
        }
        // The interface's allocator: DAQP's setup calls malloc and calloc, and there is no heap.
        build.define("QPGEN_DAQP_STATIC_HEAP", None);
    }
    build
}

/// Compiles DAQP's C files and our interface into two static libraries under `out` and
/// prints the link lines (only when both compiled); returns the compiler and its flags.
fn compile(csrc: &Path, out: &Path, options: Options) -> Result<String, String> {
    let src = csrc.join("src");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&src)
        .map_err(|e| format!("cannot read {}: {e}", src.display()))?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "c"))
        .collect();
    files.sort();
    let include = csrc.join("include");
    let daqp = c_build(&include, options);
    let compiler = daqp
        .try_get_compiler()
        .map_err(|e| format!("no C compiler for the target: {e}"))?;
    // DAQP's own code: not ours to lint, so its warnings are off.
    daqp.clone()
        .files(&files)
        .warnings(false)
        .flag_if_supported("-w")
        .try_compile("daqp")
        .map_err(|e| format!("compiling DAQP's C sources failed: {e}"))?;
    c_build(&include, options)
        .file(shim())
        .try_compile("qpgen_daqp_shim")
        .map_err(|e| format!("compiling {} failed: {e}", shim().display()))?;
    let mut libraries = Vec::new();
    if bare_metal_arm() {
        // newlib's libm (sqrt, fabs, fmax in double precision) and libc (memcpy, memset) of
        // the compiler's multilib for these flags.
        for lib in ["libm.a", "libc.a"] {
            let output = compiler
                .to_command()
                .args(CORTEX_M4F_FLAGS)
                .arg(format!("-print-file-name={lib}"))
                .output()
                .map_err(|e| format!("cannot ask the compiler where {lib} is: {e}"))?;
            let path = PathBuf::from(String::from_utf8_lossy(&output.stdout).trim());
            let dir = path
                .parent()
                .filter(|_| path.is_absolute() && path.is_file())
                .ok_or_else(|| {
                    format!("the compiler knows no {lib} (install newlib: libnewlib-arm-none-eabi)")
                })?;
            libraries.push(dir.to_path_buf());
        }
    }
    println!("cargo::rustc-link-search=native={}", out.display());
    // The interface first: it uses DAQP, and a linker may resolve left to right.
    println!("cargo::rustc-link-lib=static=qpgen_daqp_shim");
    println!("cargo::rustc-link-lib=static=daqp");
    if bare_metal_arm() {
        libraries.dedup();
        for dir in libraries {
            println!("cargo::rustc-link-search=native={}", dir.display());
        }
        println!("cargo::rustc-link-lib=m");
        println!("cargo::rustc-link-lib=c");
    } else if std::env::var("CARGO_CFG_TARGET_FAMILY")
        .is_ok_and(|f| f.split(',').any(|f| f == "unix"))
    {
        println!("cargo::rustc-link-lib=m");
    }
    let mut how = vec![compiler.path().display().to_string(), "-O3".to_owned()];
    if bare_metal_arm() {
        how.extend(CORTEX_M4F_FLAGS.iter().map(|f| (*f).to_owned()));
    }
    if options.single_precision {
        how.push("-DDAQP_SINGLE_PRECISION".to_owned());
    }
    Ok(how.join(" "))
}

/// `s` on one line, for `cargo::` instructions.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
