//! Errors: one [`Error`] for the library, with the file path in every variant, and
//! [`ValidationError`] for each way a polytope file can be wrong.

use std::fmt;
use std::path::PathBuf;

/// Everything that can go wrong between reading a polytope file and rendering its solver.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be read or written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said (not an error `source`, so that a chain of causes
        /// does not print it twice).
        error: std::io::Error,
    },
    /// The file is not valid JSON, or its JSON does not fit the polytope schema.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line of the problem.
        line: usize,
        /// 1-based column of the problem.
        column: usize,
        /// What is wrong there.
        message: String,
    },
    /// The file is well-formed but does not describe a usable polytope.
    #[error("{}: invalid polytope:{}", path.display(), ErrorList(errors))]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Every problem found, in file order.
        errors: Vec<ValidationError>,
    },
    /// The generator options cannot be used with this polytope.
    #[error("invalid options: {0}")]
    Options(String),
    /// The generator produced tokens that do not parse as a Rust file (a bug in qpgen).
    #[error("internal error: generated code does not parse: {0}")]
    Render(String),
}

/// Formats a number for a message with up to six significant digits: plain for ordinary
/// magnitudes (`0.25`, `135`), scientific otherwise (`1e-7`, `2.5e12`). One format for every
/// number qpgen prints to a person (errors, warnings, `qpgen check`).
#[derive(Clone, Copy, Debug)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // `+ 0.0` turns -0 into 0.
        let v = self.0 + 0.0;
        let a = v.abs();
        if v == 0.0 || !v.is_finite() {
            write!(f, "{v}")
        } else if (1e-3..1e6).contains(&a) {
            // Digits after the point that give six significant ones; `a < 1e6` keeps it >= 0.
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
            let text = format!("{v:.decimals$}");
            let text = if text.contains('.') {
                text.trim_end_matches('0').trim_end_matches('.')
            } else {
                &text
            };
            f.write_str(text)
        } else {
            let text = format!("{v:.5e}");
            let (mantissa, exponent) = text.split_once('e').unwrap_or((&text, "0"));
            let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
            write!(f, "{mantissa}e{exponent}")
        }
    }
}

/// A vector of [`Num`]s, `[1, 0.5, -2e-9]`.
#[derive(Clone, Copy, Debug)]
pub struct NumVec<'a>(pub &'a [f64]);

impl fmt::Display for NumVec<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("[")?;
        for (k, &v) in self.0.iter().enumerate() {
            if k > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{}", Num(v))?;
        }
        f.write_str("]")
    }
}

/// `rows A[0], A[3] and A[5]`, or `the rows` when the list is empty.
struct RowList<'a>(&'a [usize]);

impl fmt::Display for RowList<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            [] => f.write_str("the rows"),
            [only] => write!(f, "row A[{only}] alone"),
            [init @ .., last] => {
                f.write_str("rows ")?;
                for (k, i) in init.iter().enumerate() {
                    write!(f, "{}A[{i}]", if k > 0 { ", " } else { "" })?;
                }
                write!(f, " and A[{last}]")
            }
        }
    }
}

struct ErrorList<'a>(&'a [ValidationError]);

impl fmt::Display for ErrorList<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let [only] = self.0 {
            return write!(f, " {only}");
        }
        for e in self.0 {
            write!(f, "\n  - {e}")?;
        }
        Ok(())
    }
}

/// One problem with a polytope. `field` strings use JSON paths with 0-based indices, e.g. `A[3][1]`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ValidationError {
    /// `version` is newer than this qpgen understands.
    #[error(
        "version: format version {found} is not supported (this qpgen reads version {supported})"
    )]
    UnsupportedVersion {
        /// The version in the file.
        found: u32,
        /// The newest version supported.
        supported: u32,
    },
    /// A required field is absent.
    #[error("{field}: missing ({hint})")]
    Missing {
        /// The field.
        field: &'static str,
        /// What to write instead.
        hint: &'static str,
    },
    /// Two fields that exclude each other are both present.
    #[error("`{first}` and `{second}` are both given; give one of them")]
    Conflict {
        /// One field.
        first: &'static str,
        /// The other.
        second: &'static str,
    },
    /// The polytope has no inequalities (or no vertices) at all.
    #[error("{field}: has no rows; a polytope needs at least n + 1 inequalities")]
    NoRows {
        /// `A` or `vertices`.
        field: &'static str,
    },
    /// A row or vector has the wrong length.
    #[error("{field}: has {found} entries, expected {expected} ({why})")]
    DimMismatch {
        /// The field, e.g. `A[3]` or `b`.
        field: String,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        found: usize,
        /// Where the expected length comes from.
        why: &'static str,
    },
    /// A number is NaN or infinite.
    #[error("{field}: is {value}, numbers must be finite")]
    NonFinite {
        /// The field.
        field: String,
        /// The offending value.
        value: f64,
    },
    /// A row `0 x <= b` with `b < 0`: no point satisfies it.
    #[error("A[{row}]: all coefficients are zero and b[{row}] = {b} < 0, so no point satisfies it (the polytope is empty)")]
    InfeasibleZeroRow {
        /// The row.
        row: usize,
        /// Its right-hand side.
        b: f64,
    },
    /// No point satisfies all the inequalities.
    #[error("the polytope is empty: {} cannot hold together (no point satisfies all {rows} inequalities)", RowList(conflict))]
    Empty {
        /// How many rows were checked.
        rows: usize,
        /// File indices of a small set of rows that no point satisfies together (an
        /// irreducible infeasible subset when it could be computed, else the support of the
        /// LP's infeasibility certificate), in file order.
        conflict: Vec<usize>,
    },
    /// The polytope is flat: it contains no ball of positive radius.
    #[error("the polytope has an empty interior (largest inscribed ball radius {}); it must be full-dimensional", Num(*radius))]
    EmptyInterior {
        /// Chebyshev radius found.
        radius: f64,
    },
    /// The polytope is unbounded in a direction.
    #[error("the polytope is unbounded: it extends without limit along {direction}")]
    Unbounded {
        /// Human-readable direction, e.g. `+x2`.
        direction: String,
    },
    /// The given interior point is not strictly inside.
    #[error("interior_point: is not strictly inside the polytope: row A[{row}] has slack b - a x = {} (must be > {})", Num(*slack), Num(*min_slack))]
    NotInterior {
        /// The row that excludes it (file index).
        row: usize,
        /// `b - a x` at the point.
        slack: f64,
        /// The least slack accepted.
        min_slack: f64,
    },
    /// A weight is zero, negative or non-finite.
    #[error("weights[{index}]: is {value}, weights must be positive and finite")]
    BadWeight {
        /// The index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The weights span too many orders of magnitude for the solver's coordinates.
    #[error("weights: the dynamic range is too large: weights[{max_index}] = {} is more than {} times weights[{min_index}] = {} (the largest weight may be at most {} times the smallest; rescale the variables instead)", Num(*max), Num(*limit), Num(*min), Num(*limit))]
    WeightRange {
        /// Index of the smallest weight.
        min_index: usize,
        /// The smallest weight.
        min: f64,
        /// Index of the largest weight.
        max_index: usize,
        /// The largest weight.
        max: f64,
        /// The largest ratio accepted.
        limit: f64,
    },
    /// The vertex list is too large for the built-in hull computation.
    #[error(
        "vertices: {count} vertices in {dim} dimensions is too many for the built-in hull ({why})"
    )]
    TooManyVertices {
        /// Number of vertices.
        count: usize,
        /// Dimension.
        dim: usize,
        /// The limit that was hit.
        why: String,
    },
    /// The runtime rows are not usable (an index out of range or repeated, a zero row, a
    /// vertex list).
    #[error("runtime_rows: {0}")]
    RuntimeRows(String),
    /// The rate box is not usable.
    #[error("rate_box: {0}")]
    RateBox(String),
    /// The variable names are not usable.
    #[error("variables: {0}")]
    BadVariables(String),
    /// An LP needed for validation did not solve.
    #[error("internal LP ({what}) failed: {status}")]
    LpFailed {
        /// Which LP.
        what: String,
        /// Solver status.
        status: String,
    },
}

#[cfg(test)]
mod tests {
    use super::{Num, NumVec};

    #[test]
    fn numbers_print_with_six_significant_digits() {
        let cases = [
            (0.0, "0"),
            (-0.0, "0"),
            (135.0, "135"),
            (0.5, "0.5"),
            (-2.0 / 3.0, "-0.666667"),
            (84.692_358_1, "84.6924"),
            (123_456.7, "123457"),
            (1e-7, "1e-7"),
            (2.828_427_1e-9, "2.82843e-9"),
            (2.5e12, "2.5e12"),
            (0.001, "0.001"),
            (f64::INFINITY, "inf"),
        ];
        for (v, text) in cases {
            assert_eq!(Num(v).to_string(), text, "{v:e}");
        }
        assert_eq!(NumVec(&[1.0, -0.25, 1e-9]).to_string(), "[1, -0.25, 1e-9]");
        assert_eq!(NumVec(&[]).to_string(), "[]");
    }
}
