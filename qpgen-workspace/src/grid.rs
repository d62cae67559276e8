//! Labelled grids: a box of configurations sampled on a regular grid, each point labelled
//! feasible or forbidden (the input of `qpgen-workspace inner-approx`, the paper's `V` and `F`).
//!
//! Three ways to write one, all read by [`read`] / [`parse_str`]:
//!
//! * the grid file (JSON, `version` 1), what the SPM classifier writes with [`GridFileOut`]:
//!
//!   ```json
//!   {"version": 1, "variables": ["theta1", "theta2"], "unit": "deg",
//!    "lower": [60, 60], "upper": [64, 62], "step": [2, 2], "home": [62, 61],
//!    "labels": "011111101", "provenance": {"tool": "..."}}
//!   ```
//!
//!   `labels` has one character per grid point, `1` feasible and `0` forbidden, in row-major
//!   order with the last variable fastest: point `(i1, ..., in)` (with
//!   `theta_k = lower_k + i_k step_k`) is character `((i1 n2 + i2) n3 + i3) ...`, where
//!   `n_k = (upper_k - lower_k) / step_k + 1` (an integer within `1e-6`);
//! * explicit points (JSON): `{"points": [[60, 60], ...], "feasible": [true, ...],
//!   "step": [2, 2]}`, optionally with `lower`, `upper` (default: the points' bounding box),
//!   `variables`, `unit`, `home`, `provenance`. The points must lie on the grid
//!   `lower + k step` (within `1e-6` of a step); grid points that are not listed are
//!   unknown: neither feasible nor forbidden;
//! * CSV, as an experiment log gives it: rows `theta1,...,thetan,label` with the label `1`,
//!   `0`, `feasible`, `forbidden`, `V` or `F` (any case); an optional header line names the
//!   variables; empty lines and lines starting with `#` are skipped. The step is the smallest
//!   gap between distinct values of each variable unless given ([`ReadOptions::step`]).
//!
//! `home` is optional; without it [`Grid::home`] is the feasible grid point nearest to the
//! centre of the box (ties: the first in grid order). It must lie in the box and outside every
//! forbidden cell.
//!
//! The forbidden set is the union of the cells (boxes of edge `step`, centred on the grid
//! points) of the forbidden points. Cells of neighbouring points share faces, so a set may
//! touch a forbidden cell but not enter it: see [`CELL_SHRINK`].

use std::fmt;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize, Serializer};

/// The newest grid file format version this crate reads.
pub const GRID_FORMAT_VERSION: u32 = 1;

/// Most grid points (the product of the points per axis) a grid may have.
pub const MAX_GRID_POINTS: u64 = 50_000_000;

/// A forbidden cell, for every intersection test, is the closed box centred on its point with
/// half-edges `(1 - CELL_SHRINK) step_k / 2`: a set may touch the cell's boundary (the shared
/// face of a feasible and a forbidden cell, or a corner that a facet through grid points passes
/// exactly) and may enter the cell by at most `CELL_SHRINK step_k / 2` (rounding). On a grid
/// this decides every case as the open cell would: an exact touch is allowed, any real overlap
/// is not.
pub const CELL_SHRINK: f64 = 1e-6;

/// Coordinates within this many steps of a grid line are on it.
const ON_GRID_TOL: f64 = 1e-6;

/// The label of one grid point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Label {
    /// Not in the file (explicit points and CSV only): neither feasible nor forbidden.
    Unknown = 0,
    /// Feasible: the paper's `V`.
    Feasible = 1,
    /// Forbidden: the paper's `F`; its cell is excluded.
    Forbidden = 2,
}

/// Which of the three input forms a grid came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridForm {
    /// The JSON grid file with `lower`, `upper`, `step`, `labels`.
    Labels,
    /// JSON with explicit `points` and `feasible`.
    Points,
    /// CSV rows `theta1,...,thetan,label`.
    Csv,
}

impl GridForm {
    /// A short name for messages and provenance.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            GridForm::Labels => "grid",
            GridForm::Points => "points",
            GridForm::Csv => "csv",
        }
    }
}

/// A validated labelled grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// One name per variable.
    pub variables: Vec<String>,
    /// Unit of every variable, if given.
    pub unit: Option<String>,
    /// Coordinates of grid point `(0, ..., 0)`.
    pub lower: Vec<f64>,
    /// Grid spacing per variable (positive); also the edge of the cells.
    pub step: Vec<f64>,
    /// Number of grid points per variable.
    pub dims: Vec<usize>,
    /// One label per grid point, row-major with the last variable fastest.
    pub labels: Vec<Label>,
    /// The home point as given (see [`Grid::home`] for the default).
    pub home_given: Option<Vec<f64>>,
    /// The file's free-form provenance, if any.
    pub provenance: Option<serde_json::Value>,
    /// The input form.
    pub form: GridForm,
}

impl Grid {
    /// Number of variables `n`.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dims.len()
    }

    /// Number of grid points (all labels, unknown included).
    #[must_use]
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    /// Whether the grid has no points (never true for a validated grid).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// Coordinates of the last grid point.
    #[must_use]
    #[allow(clippy::cast_precision_loss)]
    pub fn upper(&self) -> Vec<f64> {
        (0..self.dim())
            .map(|k| self.lower[k] + (self.dims[k] - 1) as f64 * self.step[k])
            .collect()
    }

    /// Strides of the row-major index (last variable fastest).
    #[must_use]
    pub fn strides(&self) -> Vec<usize> {
        let n = self.dim();
        let mut s = vec![1; n];
        for k in (0..n.saturating_sub(1)).rev() {
            s[k] = s[k + 1] * self.dims[k + 1];
        }
        s
    }

    /// The multi-index `(i1, ..., in)` of a grid point.
    #[must_use]
    pub fn multi_index(&self, mut index: usize) -> Vec<usize> {
        let mut out = vec![0; self.dim()];
        for k in (0..self.dim()).rev() {
            out[k] = index % self.dims[k];
            index /= self.dims[k];
        }
        out
    }

    /// Coordinates of a grid point.
    #[must_use]
    #[allow(clippy::cast_precision_loss)]
    pub fn point(&self, index: usize) -> Vec<f64> {
        self.multi_index(index)
            .iter()
            .enumerate()
            .map(|(k, &i)| self.lower[k] + i as f64 * self.step[k])
            .collect()
    }

    /// How many points carry `label`.
    #[must_use]
    pub fn count(&self, label: Label) -> usize {
        self.labels.iter().filter(|&&l| l == label).count()
    }

    /// Volume of one cell, `prod step_k`.
    #[must_use]
    pub fn cell_volume(&self) -> f64 {
        self.step.iter().product()
    }

    /// The home point: the given one, else the feasible grid point nearest to the box centre
    /// (ties: the first in grid order); `None` when there is no feasible point.
    #[must_use]
    pub fn home(&self) -> Option<Vec<f64>> {
        if let Some(h) = &self.home_given {
            return Some(h.clone());
        }
        let upper = self.upper();
        let centre: Vec<f64> = self
            .lower
            .iter()
            .zip(&upper)
            .map(|(l, u)| 0.5 * (l + u))
            .collect();
        let mut best: Option<(f64, usize)> = None;
        for (i, &l) in self.labels.iter().enumerate() {
            if l != Label::Feasible {
                continue;
            }
            let p = self.point(i);
            let d: f64 = p.iter().zip(&centre).map(|(a, b)| (a - b) * (a - b)).sum();
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, i));
            }
        }
        best.map(|(_, i)| self.point(i))
    }

    /// Replaces the home point (checked as the file's `home` is).
    ///
    /// # Errors
    /// The problem with the point: wrong length, non-finite, outside the box, or inside a
    /// forbidden cell.
    pub fn set_home(&mut self, home: Vec<f64>) -> Result<(), Problem> {
        check_home(self, &home)?;
        self.home_given = Some(home);
        Ok(())
    }

    /// The forbidden grid point whose cell (shrunk by [`CELL_SHRINK`]) contains `x`, if any.
    #[must_use]
    #[allow(clippy::cast_precision_loss)]
    pub fn forbidden_cell_containing(&self, x: &[f64]) -> Option<usize> {
        let n = self.dim();
        if x.len() != n {
            return None;
        }
        // Along each axis at most two cells (an exact face) can be candidates.
        let mut ranges = Vec::with_capacity(n);
        for (k, &xk) in x.iter().enumerate() {
            let t = (xk - self.lower[k]) / self.step[k];
            let half = 0.5 * (1.0 - CELL_SHRINK);
            let lo = (t - half).ceil();
            let hi = (t + half).floor();
            if hi < 0.0 || lo > (self.dims[k] - 1) as f64 || lo > hi {
                return None;
            }
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            ranges.push((lo.max(0.0) as usize, (hi as usize).min(self.dims[k] - 1)));
        }
        self.visit_box(&ranges, |flat, _| {
            if self.labels[flat] == Label::Forbidden {
                ControlFlow::Break(flat)
            } else {
                ControlFlow::Continue(())
            }
        })
    }

    /// Calls `visit` with the flat index and the axis indices of every grid point whose axis
    /// indices lie in `ranges` (inclusive, one range per axis, within the grid), in the labels'
    /// order (the last index fastest), until it breaks, and returns the value it broke with.
    /// Nothing is visited when `ranges` does not have one range per axis or one is empty.
    pub fn visit_box<B>(
        &self,
        ranges: &[(usize, usize)],
        mut visit: impl FnMut(usize, &[usize]) -> ControlFlow<B>,
    ) -> Option<B> {
        let n = self.dim();
        if ranges.len() != n || ranges.iter().any(|r| r.0 > r.1) {
            return None;
        }
        let strides = self.strides();
        let mut idx: Vec<usize> = ranges.iter().map(|r| r.0).collect();
        loop {
            let flat: usize = idx.iter().zip(&strides).map(|(i, s)| i * s).sum();
            if let ControlFlow::Break(value) = visit(flat, &idx) {
                return Some(value);
            }
            let mut k = n;
            loop {
                if k == 0 {
                    return None;
                }
                k -= 1;
                if idx[k] < ranges[k].1 {
                    idx[k] += 1;
                    break;
                }
                idx[k] = ranges[k].0;
            }
        }
    }
}

/// Options of [`read_with`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReadOptions {
    /// The grid step of a CSV file (one per variable); inferred from the data when `None`.
    pub step: Option<Vec<f64>>,
}

/// Everything that can go wrong reading a grid.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be read.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said (not an error `source`, so that a chain of causes
        /// does not print it twice).
        error: std::io::Error,
    },
    /// The file is not valid JSON, or its JSON does not fit the grid schema.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong there.
        message: String,
    },
    /// A line of a CSV file is wrong.
    #[error("{}:{line}: {problem}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong on it.
        problem: Problem,
    },
    /// The file is well-formed but does not describe a usable grid.
    #[error("{}: invalid grid: {problem}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: Problem,
    },
}

/// One problem with a grid. `field` strings use JSON paths with 0-based indices.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Problem {
    /// `version` is newer than this qpgen-workspace understands.
    #[error("version: grid format version {found} is not supported (this qpgen-workspace reads version {supported})")]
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
        /// What to write.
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
    /// A vector has the wrong length.
    #[error("{field}: has {found} entries, expected {expected} ({why})")]
    DimMismatch {
        /// The field.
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
        /// The value.
        value: f64,
    },
    /// A step is zero or negative.
    #[error("{field}: is {value}, a grid step must be positive")]
    NonPositiveStep {
        /// The field, e.g. `step[1]`.
        field: String,
        /// The value.
        value: f64,
    },
    /// `upper` is below `lower`.
    #[error("upper[{axis}]: is {upper}, below lower[{axis}] = {lower}")]
    UpperBelowLower {
        /// The axis.
        axis: usize,
        /// The lower bound.
        lower: f64,
        /// The upper bound.
        upper: f64,
    },
    /// A coordinate is not on the grid `origin + k step`.
    #[error("{field}: {value} is not on the grid {origin} + k * {step} (off by {off:.3} steps)")]
    NotOnGrid {
        /// The field.
        field: String,
        /// The value.
        value: f64,
        /// The grid origin on that axis.
        origin: f64,
        /// The step on that axis.
        step: f64,
        /// Distance to the nearest grid line, in steps.
        off: f64,
    },
    /// A coordinate lies outside `[lower, upper]`.
    #[error("{field}: {value} is outside the box [{lower}, {upper}]")]
    OutsideBox {
        /// The field.
        field: String,
        /// The value.
        value: f64,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// `labels` has the wrong length.
    #[error("labels: has {found} characters, expected {expected} (one per grid point: {shape})")]
    LabelsLength {
        /// The number of grid points.
        expected: usize,
        /// The number of characters.
        found: usize,
        /// The grid shape, e.g. `56 x 56 x 56`.
        shape: String,
    },
    /// A character of `labels` is neither `0` nor `1`.
    #[error("labels[{index}]: {found:?} is not a label (use '1' for feasible, '0' for forbidden)")]
    BadLabel {
        /// Character index.
        index: usize,
        /// The character.
        found: char,
    },
    /// A CSV label is not one of the accepted words.
    #[error("label {text:?} is not one of 1, 0, feasible, forbidden, V, F")]
    BadCsvLabel {
        /// The text.
        text: String,
    },
    /// A CSV line has the wrong number of fields.
    #[error("has {found} fields, expected {expected} ({why})")]
    FieldCount {
        /// Expected count.
        expected: usize,
        /// Found count.
        found: usize,
        /// Where the expected count comes from.
        why: &'static str,
    },
    /// A CSV field is not a number.
    #[error("field {column} ({name}): {text:?} is not a number")]
    NotANumber {
        /// 1-based column.
        column: usize,
        /// Column name.
        name: String,
        /// The text.
        text: String,
    },
    /// The grid has too many points.
    #[error("the grid has {points} points ({shape}), more than the limit {limit}")]
    TooLarge {
        /// Number of points.
        points: u128,
        /// The shape.
        shape: String,
        /// The limit.
        limit: u64,
    },
    /// The same grid point is listed twice.
    #[error("{what} {point} is listed twice (first at {first})")]
    Duplicate {
        /// `point` or `line`.
        what: &'static str,
        /// The point's coordinates.
        point: Coords,
        /// Where it was first listed (`points[3]` or `line 5`).
        first: String,
    },
    /// The CSV step of a variable cannot be inferred.
    #[error("{name}: cannot infer the grid step, all points have the same value (give the step)")]
    CannotInferStep {
        /// The variable.
        name: String,
    },
    /// There are no points at all.
    #[error("no grid points")]
    NoPoints,
    /// The variable names are not usable.
    #[error("variables: {0}")]
    BadVariables(String),
    /// The home point lies in a forbidden cell.
    #[error("home: {home} lies in the cell of the forbidden grid point {point}")]
    HomeForbidden {
        /// The home point.
        home: Coords,
        /// The forbidden grid point.
        point: Coords,
    },
}

/// Coordinates, formatted `[a, b, c]` in messages.
#[derive(Clone, Debug, PartialEq)]
pub struct Coords(pub Vec<f64>);

impl fmt::Display for Coords {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[")?;
        for (i, v) in self.0.iter().enumerate() {
            if i > 0 {
                write!(f, ", ")?;
            }
            write!(f, "{}", v + 0.0)?;
        }
        write!(f, "]")
    }
}

/// Reads and validates a grid file (JSON or CSV, told apart by the first character: `{`
/// starts JSON).
///
/// # Errors
/// [`Error::Io`], [`Error::Json`], [`Error::Csv`] or [`Error::Invalid`].
pub fn read(path: &Path) -> Result<Grid, Error> {
    read_with(path, &ReadOptions::default())
}

/// [`read`] with options.
///
/// # Errors
/// As [`read`].
pub fn read_with(path: &Path, options: &ReadOptions) -> Result<Grid, Error> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        error: source,
    })?;
    parse_str_with(&text, path, options)
}

/// Parses and validates the text of a grid file. `path` is used in error messages only.
///
/// # Errors
/// [`Error::Json`], [`Error::Csv`] or [`Error::Invalid`].
pub fn parse_str(text: &str, path: &Path) -> Result<Grid, Error> {
    parse_str_with(text, path, &ReadOptions::default())
}

/// [`parse_str`] with options.
///
/// # Errors
/// As [`parse_str`].
pub fn parse_str_with(text: &str, path: &Path, options: &ReadOptions) -> Result<Grid, Error> {
    let text = text.trim_start_matches('\u{feff}');
    if text.trim_start().starts_with('{') {
        if options.step.is_some() {
            return Err(Error::Invalid {
                path: path.to_path_buf(),
                problem: Problem::Conflict {
                    first: "step (option)",
                    second: "the JSON file",
                },
            });
        }
        parse_json(text, path)
    } else {
        parse_csv(text, path, options.step.as_deref())
    }
}

// ---------------------------------------------------------------------------------------------
// JSON
// ---------------------------------------------------------------------------------------------

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GridFile {
    #[serde(default)]
    version: Option<u32>,
    #[serde(default)]
    variables: Option<Vec<String>>,
    #[serde(default)]
    unit: Option<String>,
    #[serde(default)]
    lower: Option<Vec<f64>>,
    #[serde(default)]
    upper: Option<Vec<f64>>,
    #[serde(default)]
    step: Option<Vec<f64>>,
    #[serde(default)]
    home: Option<Vec<f64>>,
    #[serde(default)]
    labels: Option<String>,
    #[serde(default)]
    points: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    feasible: Option<Vec<bool>>,
    #[serde(default)]
    provenance: Option<serde_json::Value>,
}

/// A number written as a JSON integer when it is one (`60`, not `60.0`), as grid files are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Number(pub f64);

impl Number {
    /// `x` rounded to `1e-9` (removes rounding noise such as `135.00000000000003`).
    #[must_use]
    pub fn tidy(x: f64) -> Self {
        Self((x * 1e9).round() / 1e9)
    }
}

impl Serialize for Number {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let x = self.0;
        if x.is_finite() && x.fract() == 0.0 && x.abs() < 1e15 {
            // |x| < 1e15 and integral: exact as i64.
            #[allow(clippy::cast_possible_truncation)]
            s.serialize_i64(x as i64)
        } else {
            s.serialize_f64(x)
        }
    }
}

/// A grid file (JSON, version [`GRID_FORMAT_VERSION`]) to be written: the form [`read`] reads
/// with `labels`, and what a classifier of configurations writes. `P` is the writer's own
/// provenance record.
#[derive(Clone, Debug)]
pub struct GridFileOut<'a, P> {
    /// Names of the variables.
    pub variables: &'a [&'a str],
    /// Unit of the variables (written when not empty).
    pub unit: &'a str,
    /// First grid value of each variable.
    pub lower: &'a [Number],
    /// Last grid value of each variable.
    pub upper: &'a [Number],
    /// Grid step of each variable.
    pub step: &'a [Number],
    /// The home point, if the writer knows one.
    pub home: Option<&'a [Number]>,
    /// One character per grid point, `1` feasible and `0` forbidden, the last variable fastest.
    pub labels: &'a str,
    /// How the grid was made.
    pub provenance: P,
}

impl<P: Serialize> GridFileOut<'_, P> {
    /// The file's text: pretty-printed JSON with a final newline.
    ///
    /// # Errors
    /// Any error of serialising `provenance`.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        #[derive(Serialize)]
        struct Out<'b, P> {
            version: u32,
            variables: &'b [&'b str],
            #[serde(skip_serializing_if = "str::is_empty")]
            unit: &'b str,
            lower: &'b [Number],
            upper: &'b [Number],
            step: &'b [Number],
            #[serde(skip_serializing_if = "Option::is_none")]
            home: Option<&'b [Number]>,
            labels: &'b str,
            provenance: &'b P,
        }
        let mut text = serde_json::to_string_pretty(&Out {
            version: GRID_FORMAT_VERSION,
            variables: self.variables,
            unit: self.unit,
            lower: self.lower,
            upper: self.upper,
            step: self.step,
            home: self.home,
            labels: self.labels,
            provenance: &self.provenance,
        })?;
        text.push('\n');
        Ok(text)
    }
}

fn parse_json(text: &str, path: &Path) -> Result<Grid, Error> {
    let file: GridFile = serde_json::from_str(text).map_err(|e| json_error(text, path, &e))?;
    let invalid = |problem| Error::Invalid {
        path: path.to_path_buf(),
        problem,
    };
    if let Some(v) = file.version {
        if v == 0 || v > GRID_FORMAT_VERSION {
            return Err(invalid(Problem::UnsupportedVersion {
                found: v,
                supported: GRID_FORMAT_VERSION,
            }));
        }
    }
    let grid = match (&file.labels, &file.points) {
        (Some(_), Some(_)) => Err(Problem::Conflict {
            first: "labels",
            second: "points",
        }),
        (None, None) => Err(Problem::Missing {
            field: "labels",
            hint: "give `labels` with `lower`, `upper` and `step`, or `points` with `feasible` and `step`",
        }),
        (Some(labels), None) => from_labels(&file, labels),
        (None, Some(points)) => from_points_json(&file, points),
    }
    .map_err(invalid)?;
    Ok(grid)
}

fn from_labels(file: &GridFile, labels: &str) -> Result<Grid, Problem> {
    if file.feasible.is_some() {
        return Err(Problem::Conflict {
            first: "labels",
            second: "feasible",
        });
    }
    let lower = file.lower.as_ref().ok_or(Problem::Missing {
        field: "lower",
        hint: "the coordinates of the first grid point",
    })?;
    let upper = file.upper.as_ref().ok_or(Problem::Missing {
        field: "upper",
        hint: "the coordinates of the last grid point",
    })?;
    let step = file.step.as_ref().ok_or(Problem::Missing {
        field: "step",
        hint: "the grid spacing, one per variable",
    })?;
    let n = lower.len();
    if n == 0 {
        return Err(Problem::DimMismatch {
            field: "lower".into(),
            expected: 1,
            found: 0,
            why: "at least one variable",
        });
    }
    check_len("upper", upper.len(), n, "the length of lower")?;
    check_len("step", step.len(), n, "the length of lower")?;
    check_steps(step)?;
    let dims = dims_of(lower, upper, step)?;
    let total = total_points(&dims)?;
    let count = labels.chars().count();
    if count != total {
        return Err(Problem::LabelsLength {
            expected: total,
            found: count,
            shape: shape(&dims),
        });
    }
    let mut out = Vec::with_capacity(total);
    for (index, c) in labels.chars().enumerate() {
        out.push(match c {
            '1' => Label::Feasible,
            '0' => Label::Forbidden,
            found => return Err(Problem::BadLabel { index, found }),
        });
    }
    finish(
        file.variables.clone(),
        file.unit.clone(),
        lower.clone(),
        step.clone(),
        dims,
        out,
        file.home.clone(),
        file.provenance.clone(),
        GridForm::Labels,
    )
}

fn from_points_json(file: &GridFile, points: &[Vec<f64>]) -> Result<Grid, Problem> {
    let feasible = file.feasible.as_ref().ok_or(Problem::Missing {
        field: "feasible",
        hint: "one true/false per point",
    })?;
    let step = file.step.as_ref().ok_or(Problem::Missing {
        field: "step",
        hint: "the grid spacing (the cell edge), one per variable",
    })?;
    let Some(first) = points.first() else {
        return Err(Problem::NoPoints);
    };
    let n = first.len();
    if n == 0 {
        return Err(Problem::DimMismatch {
            field: "points[0]".into(),
            expected: 1,
            found: 0,
            why: "at least one variable",
        });
    }
    for (i, p) in points.iter().enumerate() {
        check_len(
            &format!("points[{i}]"),
            p.len(),
            n,
            "the length of points[0]",
        )?;
    }
    check_len("feasible", feasible.len(), points.len(), "one per point")?;
    check_len("step", step.len(), n, "the length of points[0]")?;
    check_steps(step)?;
    let built = from_point_list(
        points,
        feasible,
        step,
        file.lower.as_deref(),
        file.upper.as_deref(),
        |i| format!("points[{i}]"),
    )
    .map_err(|(_, p)| p)?;
    finish(
        file.variables.clone(),
        file.unit.clone(),
        built.lower,
        step.clone(),
        built.dims,
        built.labels,
        file.home.clone(),
        file.provenance.clone(),
        GridForm::Points,
    )
}

struct Built {
    lower: Vec<f64>,
    dims: Vec<usize>,
    labels: Vec<Label>,
}

/// Puts listed points on their grid. Errors carry the index of the point they concern.
fn from_point_list(
    points: &[Vec<f64>],
    feasible: &[bool],
    step: &[f64],
    lower: Option<&[f64]>,
    upper: Option<&[f64]>,
    name: impl Fn(usize) -> String,
) -> Result<Built, (Option<usize>, Problem)> {
    let n = step.len();
    let lower: Vec<f64> = match lower {
        Some(l) => {
            check_len("lower", l.len(), n, "one per variable").map_err(|p| (None, p))?;
            l.to_vec()
        }
        None => (0..n)
            .map(|k| points.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min))
            .collect(),
    };
    // Grid indices first (so that an off-grid point is named), then the shape.
    let mut indices: Vec<Vec<i64>> = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        let mut idx = Vec::with_capacity(n);
        for k in 0..n {
            let field = format!("{}[{k}]", name(i));
            if !p[k].is_finite() {
                return Err((Some(i), Problem::NonFinite { field, value: p[k] }));
            }
            let t = grid_index(p[k], lower[k], step[k], &field).map_err(|e| (Some(i), e))?;
            idx.push(t);
        }
        indices.push(idx);
    }
    let upper: Vec<f64> = match upper {
        Some(u) => {
            check_len("upper", u.len(), n, "one per variable").map_err(|p| (None, p))?;
            u.to_vec()
        }
        #[allow(clippy::cast_precision_loss)]
        None => (0..n)
            .map(|k| {
                let last = indices.iter().map(|ix| ix[k]).max().unwrap_or(0);
                lower[k] + last as f64 * step[k]
            })
            .collect(),
    };
    let dims = dims_of(&lower, &upper, step).map_err(|p| (None, p))?;
    let total = total_points(&dims).map_err(|p| (None, p))?;
    let strides = {
        let mut s = vec![1; n];
        for k in (0..n.saturating_sub(1)).rev() {
            s[k] = s[k + 1] * dims[k + 1];
        }
        s
    };
    let mut labels = vec![Label::Unknown; total];
    let mut first_at = vec![u32::MAX; total];
    for (i, (p, idx)) in points.iter().zip(&indices).enumerate() {
        let mut flat = 0;
        for k in 0..n {
            let t = idx[k];
            if t < 0 || t >= i64::try_from(dims[k]).unwrap_or(i64::MAX) {
                return Err((
                    Some(i),
                    Problem::OutsideBox {
                        field: format!("{}[{k}]", name(i)),
                        value: p[k],
                        lower: lower[k],
                        upper: upper[k],
                    },
                ));
            }
            flat += usize::try_from(t).unwrap_or(0) * strides[k];
        }
        if first_at[flat] != u32::MAX {
            return Err((
                Some(i),
                Problem::Duplicate {
                    what: "point",
                    point: Coords(p.clone()),
                    first: name(first_at[flat] as usize),
                },
            ));
        }
        first_at[flat] = u32::try_from(i).unwrap_or(u32::MAX - 1);
        labels[flat] = if feasible[i] {
            Label::Feasible
        } else {
            Label::Forbidden
        };
    }
    Ok(Built {
        lower,
        dims,
        labels,
    })
}

// ---------------------------------------------------------------------------------------------
// CSV
// ---------------------------------------------------------------------------------------------

#[allow(clippy::too_many_lines)]
fn parse_csv(text: &str, path: &Path, step: Option<&[f64]>) -> Result<Grid, Error> {
    let csv_err = |line: usize, problem| Error::Csv {
        path: path.to_path_buf(),
        line,
        problem,
    };
    let invalid = |problem| Error::Invalid {
        path: path.to_path_buf(),
        problem,
    };
    let mut names: Option<Vec<String>> = None;
    let mut width: Option<usize> = None;
    let mut points: Vec<Vec<f64>> = Vec::new();
    let mut feasible: Vec<bool> = Vec::new();
    let mut lines: Vec<usize> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let first_data_line = width.is_none();
        if let Some(w) = width {
            if fields.len() != w {
                return Err(csv_err(
                    line_no,
                    Problem::FieldCount {
                        expected: w,
                        found: fields.len(),
                        why: "as the first line: the variables, then the label",
                    },
                ));
            }
        } else {
            if fields.len() < 2 {
                return Err(csv_err(
                    line_no,
                    Problem::FieldCount {
                        expected: 2,
                        found: fields.len(),
                        why: "at least one variable and the label",
                    },
                ));
            }
            width = Some(fields.len());
        }
        let n = fields.len() - 1;
        let numeric = fields[..n].iter().all(|f| f.parse::<f64>().is_ok());
        if first_data_line && !numeric {
            names = Some(fields[..n].iter().map(|s| (*s).to_string()).collect());
            continue;
        }
        let col_name = |k: usize| {
            names
                .as_ref()
                .map_or_else(|| format!("x{}", k + 1), |v| v[k].clone())
        };
        let mut p = Vec::with_capacity(n);
        for (k, f) in fields[..n].iter().enumerate() {
            match f.parse::<f64>() {
                Ok(v) if v.is_finite() => p.push(v),
                Ok(v) => {
                    return Err(csv_err(
                        line_no,
                        Problem::NonFinite {
                            field: col_name(k),
                            value: v,
                        },
                    ))
                }
                Err(_) => {
                    return Err(csv_err(
                        line_no,
                        Problem::NotANumber {
                            column: k + 1,
                            name: col_name(k),
                            text: (*f).to_string(),
                        },
                    ))
                }
            }
        }
        let label = fields[n];
        let is_feasible = match label.to_ascii_lowercase().as_str() {
            "1" | "feasible" | "v" => true,
            "0" | "forbidden" | "f" => false,
            _ => {
                return Err(csv_err(
                    line_no,
                    Problem::BadCsvLabel {
                        text: label.to_string(),
                    },
                ))
            }
        };
        points.push(p);
        feasible.push(is_feasible);
        lines.push(line_no);
    }
    if points.is_empty() {
        return Err(invalid(Problem::NoPoints));
    }
    let n = points[0].len();
    let names_or_default = names
        .clone()
        .unwrap_or_else(|| (1..=n).map(|k| format!("x{k}")).collect());
    let step: Vec<f64> = if let Some(s) = step {
        check_len("step", s.len(), n, "one per variable").map_err(invalid)?;
        s.to_vec()
    } else {
        let mut out = Vec::with_capacity(n);
        for (k, name) in names_or_default.iter().enumerate() {
            let mut vals: Vec<f64> = points.iter().map(|p| p[k]).collect();
            vals.sort_by(f64::total_cmp);
            let range = vals[vals.len() - 1] - vals[0];
            let gap = vals
                .windows(2)
                .map(|w| w[1] - w[0])
                .filter(|&d| d > 1e-9 * range)
                .fold(f64::INFINITY, f64::min);
            if !gap.is_finite() {
                return Err(invalid(Problem::CannotInferStep { name: name.clone() }));
            }
            out.push(gap);
        }
        out
    };
    check_steps(&step).map_err(invalid)?;
    let built = from_point_list(&points, &feasible, &step, None, None, |i| {
        format!("line {}", lines[i])
    })
    .map_err(|(at, problem)| match at {
        Some(i) => csv_err(lines[i], strip_line_field(problem, &names_or_default)),
        None => invalid(problem),
    })?;
    finish(
        names,
        None,
        built.lower,
        step,
        built.dims,
        built.labels,
        None,
        None,
        GridForm::Csv,
    )
    .map_err(invalid)
}

/// In CSV messages a coordinate is named by its column, not by `line 5[1]`.
fn strip_line_field(problem: Problem, names: &[String]) -> Problem {
    let rename = |field: String| -> String {
        field
            .rsplit_once('[')
            .and_then(|(_, k)| k.trim_end_matches(']').parse::<usize>().ok())
            .and_then(|k| names.get(k).cloned())
            .unwrap_or(field)
    };
    match problem {
        Problem::NotOnGrid {
            field,
            value,
            origin,
            step,
            off,
        } => Problem::NotOnGrid {
            field: rename(field),
            value,
            origin,
            step,
            off,
        },
        Problem::OutsideBox {
            field,
            value,
            lower,
            upper,
        } => Problem::OutsideBox {
            field: rename(field),
            value,
            lower,
            upper,
        },
        Problem::NonFinite { field, value } => Problem::NonFinite {
            field: rename(field),
            value,
        },
        Problem::Duplicate { point, first, .. } => Problem::Duplicate {
            what: "point",
            point,
            first,
        },
        other => other,
    }
}

// ---------------------------------------------------------------------------------------------
// Shared checks
// ---------------------------------------------------------------------------------------------

#[allow(clippy::too_many_arguments)]
fn finish(
    variables: Option<Vec<String>>,
    unit: Option<String>,
    lower: Vec<f64>,
    step: Vec<f64>,
    dims: Vec<usize>,
    labels: Vec<Label>,
    home: Option<Vec<f64>>,
    provenance: Option<serde_json::Value>,
    form: GridForm,
) -> Result<Grid, Problem> {
    let n = dims.len();
    let variables = match variables {
        Some(names) => {
            check_len("variables", names.len(), n, "one name per variable")?;
            for (i, name) in names.iter().enumerate() {
                if name.trim().is_empty() {
                    return Err(Problem::BadVariables(format!("variables[{i}] is empty")));
                }
                if names[..i].contains(name) {
                    return Err(Problem::BadVariables(format!(
                        "variables[{i}] repeats the name {name:?}"
                    )));
                }
            }
            names
        }
        None => (1..=n).map(|k| format!("x{k}")).collect(),
    };
    let mut grid = Grid {
        variables,
        unit,
        lower,
        step,
        dims,
        labels,
        home_given: None,
        provenance,
        form,
    };
    if let Some(h) = home {
        grid.set_home(h)?;
    }
    Ok(grid)
}

fn check_home(grid: &Grid, home: &[f64]) -> Result<(), Problem> {
    let n = grid.dim();
    check_len("home", home.len(), n, "one entry per variable")?;
    let upper = grid.upper();
    for k in 0..n {
        let field = format!("home[{k}]");
        if !home[k].is_finite() {
            return Err(Problem::NonFinite {
                field,
                value: home[k],
            });
        }
        let tol = ON_GRID_TOL * grid.step[k];
        if home[k] < grid.lower[k] - tol || home[k] > upper[k] + tol {
            return Err(Problem::OutsideBox {
                field,
                value: home[k],
                lower: grid.lower[k],
                upper: upper[k],
            });
        }
    }
    if let Some(cell) = grid.forbidden_cell_containing(home) {
        return Err(Problem::HomeForbidden {
            home: Coords(home.to_vec()),
            point: Coords(grid.point(cell)),
        });
    }
    Ok(())
}

fn check_len(field: &str, found: usize, expected: usize, why: &'static str) -> Result<(), Problem> {
    if found == expected {
        Ok(())
    } else {
        Err(Problem::DimMismatch {
            field: field.to_string(),
            expected,
            found,
            why,
        })
    }
}

fn check_steps(step: &[f64]) -> Result<(), Problem> {
    for (k, &s) in step.iter().enumerate() {
        let field = format!("step[{k}]");
        if !s.is_finite() {
            return Err(Problem::NonFinite { field, value: s });
        }
        if s <= 0.0 {
            return Err(Problem::NonPositiveStep { field, value: s });
        }
    }
    Ok(())
}

/// `round((x - origin) / step)`, or an error when `x` is off the grid.
fn grid_index(x: f64, origin: f64, step: f64, field: &str) -> Result<i64, Problem> {
    let t = (x - origin) / step;
    let r = t.round();
    if (t - r).abs() > ON_GRID_TOL || r.abs() > 1e15 {
        return Err(Problem::NotOnGrid {
            field: field.to_string(),
            value: x,
            origin,
            step,
            off: (t - r).abs(),
        });
    }
    #[allow(clippy::cast_possible_truncation)]
    Ok(r as i64)
}

fn dims_of(lower: &[f64], upper: &[f64], step: &[f64]) -> Result<Vec<usize>, Problem> {
    let mut dims = Vec::with_capacity(lower.len());
    for k in 0..lower.len() {
        for (name, v) in [("lower", lower[k]), ("upper", upper[k])] {
            if !v.is_finite() {
                return Err(Problem::NonFinite {
                    field: format!("{name}[{k}]"),
                    value: v,
                });
            }
        }
        if upper[k] < lower[k] {
            return Err(Problem::UpperBelowLower {
                axis: k,
                lower: lower[k],
                upper: upper[k],
            });
        }
        let last = grid_index(upper[k], lower[k], step[k], &format!("upper[{k}]"))?;
        if last >= i64::try_from(MAX_GRID_POINTS).unwrap_or(i64::MAX) {
            return Err(Problem::TooLarge {
                points: u128::try_from(last).unwrap_or(0) + 1,
                shape: format!("{} points along variable {}", last + 1, k + 1),
                limit: MAX_GRID_POINTS,
            });
        }
        dims.push(usize::try_from(last).unwrap_or(0) + 1);
    }
    Ok(dims)
}

fn total_points(dims: &[usize]) -> Result<usize, Problem> {
    let total: u128 = dims.iter().map(|&d| d as u128).product();
    if total > u128::from(MAX_GRID_POINTS) {
        return Err(Problem::TooLarge {
            points: total,
            shape: shape(dims),
            limit: MAX_GRID_POINTS,
        });
    }
    Ok(usize::try_from(total).unwrap_or(usize::MAX))
}

fn shape(dims: &[usize]) -> String {
    dims.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(" x ")
}

fn json_error(text: &str, path: &Path, e: &serde_json::Error) -> Error {
    let (line, column, message) = qpgen::json_diagnostic(text, e);
    Error::Json {
        path: path.to_path_buf(),
        line,
        column,
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Grid, Error> {
        parse_str(text, Path::new("g.json"))
    }

    #[test]
    fn a_written_grid_file_reads_back() {
        let n = |v: &[f64]| v.iter().copied().map(Number::tidy).collect::<Vec<_>>();
        let (lower, upper, step, home) = (
            n(&[0.0, 10.0]),
            n(&[2.0, 13.000_000_000_000_002]),
            n(&[1.0, 1.5]),
            n(&[1.0, 11.5]),
        );
        let out = GridFileOut {
            variables: &["a", "b"],
            unit: "deg",
            lower: &lower,
            upper: &upper,
            step: &step,
            home: Some(&home),
            labels: "011111110",
            provenance: serde_json::json!({"tool": "test"}),
        };
        let text = out.to_json().unwrap();
        assert!(text.starts_with("{\n  \"version\": 1,\n"), "{text}");
        assert!(text.contains("\"upper\": [\n    2,\n    13\n  ]"), "{text}");
        assert!(text.ends_with("}\n"));
        let g = parse(&text).unwrap();
        assert_eq!(
            (g.dims.clone(), g.step.clone()),
            (vec![3, 3], vec![1.0, 1.5])
        );
        assert_eq!(g.variables, ["a", "b"]);
        assert_eq!(g.unit.as_deref(), Some("deg"));
        assert_eq!(g.home(), Some(vec![1.0, 11.5]));
        assert_eq!(
            (g.count(Label::Feasible), g.count(Label::Forbidden)),
            (7, 2)
        );
        assert_eq!(g.provenance, Some(serde_json::json!({"tool": "test"})));
    }

    #[test]
    fn labels_order_is_row_major_last_fastest() {
        let g = parse(
            r#"{"version": 1, "lower": [0, 10], "upper": [2, 13], "step": [1, 1.5],
                "labels": "100000000000", "home": [1, 11.5]}"#,
        )
        .unwrap_err();
        // 3 x 3 points, so 12 characters is wrong.
        assert!(g.to_string().contains("expected 9"), "{g}");
        let g = parse(
            r#"{"lower": [0, 10], "upper": [2, 13], "step": [1, 1.5], "labels": "011111110"}"#,
        )
        .unwrap();
        assert_eq!(g.dims, vec![3, 3]);
        assert_eq!(g.point(1), vec![0.0, 11.5]);
        assert_eq!(g.point(3), vec![1.0, 10.0]);
        assert_eq!(g.multi_index(5), vec![1, 2]);
        assert_eq!(g.labels[0], Label::Forbidden);
        assert_eq!(g.count(Label::Feasible), 7);
        // Default home: the feasible point nearest to the centre [1, 11.5].
        assert_eq!(g.home(), Some(vec![1.0, 11.5]));
        assert_eq!(g.forbidden_cell_containing(&[0.2, 10.1]), Some(0));
        assert_eq!(g.forbidden_cell_containing(&[0.5, 10.0]), None);
    }

    #[test]
    fn home_in_forbidden_cell() {
        let e = parse(r#"{"lower": [0, 0], "upper": [1, 1], "step": [1, 1], "labels": "0111", "home": [0.2, 0]}"#)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "g.json: invalid grid: home: [0.2, 0] lies in the cell of the forbidden grid point [0, 0]"
        );
    }
}
