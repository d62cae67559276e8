//! Shared helpers for the integration tests: the list of committed solvers and paths.

pub use qpgen_reference as reference;

use std::path::{Path, PathBuf};

use qpgen::{Method, Options, Scalar};

/// One committed solver in `generated/src/`.
#[derive(Clone, Copy, Debug)]
pub struct Committed {
    /// Polytope file, relative to the workspace root.
    pub polytope: &'static str,
    /// Module name.
    pub module: &'static str,
    /// Scalar type.
    pub scalar: Scalar,
    /// Solution method.
    pub method: Method,
    /// Output file, relative to the workspace root.
    pub output: &'static str,
}

impl Committed {
    /// The generator options of this solver.
    #[must_use]
    pub fn options(&self) -> Options {
        Options::default()
            .worst_case_points(qpgen::RECOMMENDED_WORST_CASE_POINTS)
            .method(self.method)
            .scalar(self.scalar)
            .module_name(self.module)
    }

    /// The command-line arguments that regenerate it (after `qpgen`).
    #[must_use]
    pub fn args(&self) -> Vec<String> {
        qpgen::regenerate_command(self.polytope, Some(self.output), &self.options())
            .split(' ')
            .skip(1)
            .map(String::from)
            .collect()
    }
}

/// Builds [`committed`] from the list of `generated::for_each_solver`.
macro_rules! committed_list {
    ($($module:ident: $polytope:literal, $scalar:literal, $method:literal;)*) => {
        /// Every solver committed in `generated/src/`, with the options it was generated with,
        /// from the one list of them (`generated::for_each_solver`).
        ///
        /// # Panics
        /// If the list names a scalar or a method the generator does not know.
        #[must_use]
        pub fn committed() -> Vec<Committed> {
            vec![$(Committed {
                polytope: $polytope,
                module: stringify!($module),
                scalar: Scalar::from_name($scalar).expect("a scalar of the generator"),
                method: Method::from_name($method).expect("a method of the generator"),
                output: concat!("generated/src/", stringify!($module), ".rs"),
            }),*]
        }
    };
}

generated::for_each_solver!(committed_list);

/// The workspace root.
#[must_use]
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// Whether golden files may be overwritten: `QPGEN_BLESS=1` and not under CI.
#[must_use]
pub fn bless() -> bool {
    std::env::var_os("QPGEN_BLESS").is_some_and(|v| v == "1") && std::env::var_os("CI").is_none()
}

/// A readable line diff of two texts (first differences only).
#[must_use]
pub fn diff(expected: &str, actual: &str) -> String {
    let mut out = String::new();
    let mut shown = 0;
    let (e, a): (Vec<&str>, Vec<&str>) = (expected.lines().collect(), actual.lines().collect());
    for i in 0..e.len().max(a.len()) {
        let (x, y) = (e.get(i).copied(), a.get(i).copied());
        if x != y {
            out.push_str(&format!(
                "line {}:\n  - {}\n  + {}\n",
                i + 1,
                x.unwrap_or("<none>"),
                y.unwrap_or("<none>")
            ));
            shown += 1;
            if shown == 10 {
                out.push_str("  ...\n");
                break;
            }
        }
    }
    out
}

/// The README's Rust examples, compiled and run as doc tests.
#[doc = include_str!("../../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;

/// The Rust examples of firmware-sim's README (the controller), compiled and run as doc tests.
#[doc = include_str!("../../firmware-sim/README.md")]
#[cfg(doctest)]
pub struct FirmwareSimReadmeDoctests;
