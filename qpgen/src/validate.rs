//! Validation: the only place where input is rejected. Turns a [`PolytopeFile`] into a
//! [`Polytope`] whose rows are unit-normalised, free of zero, duplicate and redundant rows,
//! and which is known to be non-empty, bounded and full-dimensional.

use std::fmt;
use std::path::Path;

use crate::error::{Error, NumVec, ValidationError};
use crate::math::geometry;
use crate::math::lp::{maximize, LpOutcome};
use crate::model::{PolytopeFile, FORMAT_VERSION};

/// Two unit rows whose entries differ by at most this are the same row.
pub const DUPLICATE_TOL: f64 = 1e-12;
/// A row is redundant when the rest of the polytope keeps `a x <= b + REDUNDANCY_TOL * scale`.
/// Removing such a row can grow the polytope by at most this much, which is below the
/// solvers' feasibility tolerance.
pub const REDUNDANCY_TOL: f64 = 1e-10;
/// A polytope whose largest inscribed ball has radius below this (times its scale) is flat.
pub const FLAT_TOL: f64 = 1e-7;
/// The interior point must have at least this slack (times the scale) on every row.
pub const INTERIOR_TOL: f64 = 1e-9;
/// Without an `interior_point` in the file, the origin becomes the safe point when it is at
/// least this fraction of the Chebyshev radius away from every facet (else the Chebyshev
/// centre does).
pub const ORIGIN_MARGIN: f64 = 0.1;
/// The largest weight may be at most this many times the smallest. The solvers work in
/// coordinates `z = sqrt(W) (x - c)`, whose rows are the file's rows scaled by `1 / sqrt(W)`:
/// beyond a range of `1e12` (`1e6` in `sqrt(W)`) the rows lose more than six of `f64`'s sixteen
/// digits there, and long before `1e308` the scaled weights underflow to zero. Weights that
/// far apart are a unit mistake: rescale the variables instead.
pub const MAX_WEIGHT_RATIO: f64 = 1e12;

/// One inequality `normal . x <= offset` of a validated polytope, with `|normal| = 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Unit normal.
    pub normal: Vec<f64>,
    /// Right-hand side after normalisation.
    pub offset: f64,
    /// Index of the row in the file's `A` (or of the hull facet for a vertex list).
    pub source: usize,
}

/// Why a row of the file is not in the validated polytope.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Removal {
    /// All coefficients are zero and `b >= 0`: every point satisfies it.
    ZeroRow,
    /// After normalisation it equals row `of` (the tighter one of the two is kept).
    Duplicate {
        /// File index of the row that is kept.
        of: usize,
    },
    /// The other rows already imply it.
    Redundant,
}

/// A row removed during validation, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RemovedRow {
    /// File index of the row.
    pub index: usize,
    /// The reason.
    pub reason: Removal,
}

impl std::fmt::Display for RemovedRow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.reason {
            Removal::ZeroRow => write!(
                f,
                "A[{}]: all-zero row (0 <= b holds everywhere)",
                self.index
            ),
            Removal::Duplicate { of } => write!(f, "A[{}]: duplicate of A[{of}]", self.index),
            Removal::Redundant => write!(
                f,
                "A[{}]: redundant (implied by the other rows)",
                self.index
            ),
        }
    }
}

/// Where the solver's safe point comes from. The safe point is the point a generated solver
/// returns for invalid input (NaN or infinite coordinates) and the anchor of every fallback,
/// so it should be a decision: the file's `interior_point` (or [`Options::safe_point`]).
///
/// [`Options::safe_point`]: crate::Options::safe_point
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CenterSource {
    /// The file's `interior_point`.
    InteriorPoint,
    /// The origin: the file names no point, and the origin is inside with a margin of
    /// [`ORIGIN_MARGIN`] times the Chebyshev radius.
    Origin,
    /// The Chebyshev centre (centre of the largest inscribed ball): the file names no point
    /// and the origin is not inside with that margin.
    Chebyshev,
}

impl CenterSource {
    /// Why this point, in words: "the file's `interior_point`", "the origin, ...".
    #[must_use]
    pub fn describe(self) -> &'static str {
        match self {
            CenterSource::InteriorPoint => "the file's `interior_point`",
            CenterSource::Origin => "the origin, chosen because the file names no `interior_point`",
            CenterSource::Chebyshev => {
                "the Chebyshev centre, chosen because the file names no `interior_point` and the origin is not well inside"
            }
        }
    }
}

/// The warning for a safe point the file did not name (see [`Polytope::safe_point_warning`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SafePointWarning {
    /// The chosen point.
    pub point: Vec<f64>,
    /// Why it was chosen.
    pub source: CenterSource,
    /// Unit of the variables, if any.
    pub unit: Option<String>,
}

impl fmt::Display for SafePointWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let unit = self
            .unit
            .as_deref()
            .map(|u| format!(" {u}"))
            .unwrap_or_default();
        write!(
            f,
            "the safe point is {}{unit}: {}. A generated solver returns it for invalid input (NaN or infinite coordinates) and anchors every fallback on it; name it with `interior_point` in the file, `--safe-point`, `Builder::safe_point` or `projector!(safe_point = [..])` to make it a decision",
            NumVec(&self.point),
            self.source.describe()
        )
    }
}

/// A validated polytope `{x : normal_i . x <= offset_i}`: non-empty, bounded, full-dimensional,
/// with no zero, duplicate or redundant rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Polytope {
    /// Name (the file's `name`, else the file stem).
    pub name: String,
    /// Number of variables `n`.
    pub dim: usize,
    /// The kept rows, in file order.
    pub rows: Vec<Row>,
    /// Rows of the file that were removed, in file order.
    pub removed: Vec<RemovedRow>,
    /// Number of rows in the file (or hull facets for a vertex list).
    pub input_rows: usize,
    /// Whether the file gave a vertex list.
    pub from_vertices: bool,
    /// Variable names (`x1`, `x2`, ... when the file has none).
    pub variables: Vec<String>,
    /// Unit of the variables, if given.
    pub unit: Option<String>,
    /// Safe point: strictly interior, used as the solver's fallback and origin.
    pub center: Vec<f64>,
    /// Where `center` comes from.
    pub center_source: CenterSource,
    /// Chebyshev centre.
    pub chebyshev_center: Vec<f64>,
    /// Chebyshev radius (largest inscribed ball).
    pub chebyshev_radius: f64,
    /// Bounding box `[lo, hi]` per variable.
    pub bounds: Vec<(f64, f64)>,
    /// Diagonal weights of a weighted projection, if any.
    pub weights: Option<Vec<f64>>,
    /// Rows whose right-hand side is given at each call, in the order the file lists them;
    /// `offset` is the file's default. `rows` is the fixed polytope `P0` without them.
    pub runtime: Vec<RuntimeRow>,
    /// Default half-widths of the rate box, if the file declares one.
    pub rate_box: Option<Vec<f64>>,
}

/// A row whose right-hand side is given at each call.
#[derive(Clone, Debug, PartialEq)]
pub struct RuntimeRow {
    /// The row normalised (its `offset` from the file's default `b`).
    pub row: Row,
    /// `1 / |A[source]|`: a right-hand side `b` as the file writes the row is `b * inv_norm`
    /// for the normalised row.
    pub inv_norm: f64,
}

impl Polytope {
    /// Whether the file has rows or a box given at each call.
    #[must_use]
    pub fn has_runtime_rows(&self) -> bool {
        !self.runtime.is_empty() || self.rate_box.is_some()
    }
}

impl Polytope {
    /// The warning to print when the file did not name the safe point (`None` when it did).
    #[must_use]
    pub fn safe_point_warning(&self) -> Option<SafePointWarning> {
        (self.center_source != CenterSource::InteriorPoint).then(|| SafePointWarning {
            point: self.center.clone(),
            source: self.center_source,
            unit: self.unit.clone(),
        })
    }

    /// Number of kept rows `m`.
    #[must_use]
    pub fn num_rows(&self) -> usize {
        self.rows.len()
    }

    /// Length scale of the polytope: the largest distance from the safe point to a facet plane.
    #[must_use]
    pub fn scale(&self) -> f64 {
        self.rows
            .iter()
            .map(|r| r.offset - dot(&r.normal, &self.center))
            .fold(0.0, f64::max)
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Validates a parsed polytope file. `path` is used in error messages only.
///
/// # Errors
/// [`Error::Invalid`] listing every problem found.
pub fn validate(file: &PolytopeFile, path: &Path) -> Result<Polytope, Error> {
    validate_inner(file, path).map_err(|errors| Error::Invalid {
        path: path.to_path_buf(),
        errors,
    })
}

fn check_finite(errors: &mut Vec<ValidationError>, field: String, v: f64) {
    if !v.is_finite() {
        errors.push(ValidationError::NonFinite { field, value: v });
    }
}

/// Checks the shape and finiteness of a list of vectors; returns their common length.
fn check_matrix(
    errors: &mut Vec<ValidationError>,
    name: &str,
    rows: &[Vec<f64>],
    why: &'static str,
) -> usize {
    let dim = rows.first().map_or(0, Vec::len);
    if dim == 0 && !rows.is_empty() {
        errors.push(ValidationError::DimMismatch {
            field: format!("{name}[0]"),
            expected: 1,
            found: 0,
            why: "a row needs at least one entry",
        });
    }
    for (i, row) in rows.iter().enumerate() {
        if row.len() != dim {
            errors.push(ValidationError::DimMismatch {
                field: format!("{name}[{i}]"),
                expected: dim,
                found: row.len(),
                why,
            });
        }
        for (k, &v) in row.iter().enumerate() {
            check_finite(errors, format!("{name}[{i}][{k}]"), v);
        }
    }
    dim
}

fn check_vector(
    errors: &mut Vec<ValidationError>,
    name: &str,
    v: &[f64],
    expected: usize,
    why: &'static str,
) {
    if v.len() != expected {
        errors.push(ValidationError::DimMismatch {
            field: name.to_string(),
            expected,
            found: v.len(),
            why,
        });
    }
    for (i, &x) in v.iter().enumerate() {
        check_finite(errors, format!("{name}[{i}]"), x);
    }
}

#[allow(clippy::too_many_lines)]
fn validate_inner(file: &PolytopeFile, path: &Path) -> Result<Polytope, Vec<ValidationError>> {
    let mut errors = Vec::new();
    if let Some(v) = file.version {
        if v == 0 || v > FORMAT_VERSION {
            return Err(vec![ValidationError::UnsupportedVersion {
                found: v,
                supported: FORMAT_VERSION,
            }]);
        }
    }

    // Shape: A and b, or vertices.
    let (raw_rows, from_vertices): (Vec<(Vec<f64>, f64)>, bool) =
        match (&file.a, &file.b, &file.vertices) {
            (Some(_), _, Some(_)) => {
                return Err(vec![ValidationError::Conflict {
                    first: "A",
                    second: "vertices",
                }])
            }
            (None, Some(_), Some(_)) => {
                return Err(vec![ValidationError::Conflict {
                    first: "b",
                    second: "vertices",
                }])
            }
            (None, None, None) => {
                return Err(vec![ValidationError::Missing {
                    field: "A",
                    hint: "give `A` and `b`, or `vertices`",
                }])
            }
            (None, Some(_), None) => {
                return Err(vec![ValidationError::Missing {
                    field: "A",
                    hint: "`b` is given, so `A` is needed too",
                }])
            }
            (Some(_), None, None) => {
                return Err(vec![ValidationError::Missing {
                    field: "b",
                    hint: "`A` is given, so `b` is needed too",
                }])
            }
            (Some(a), Some(b), None) => {
                if a.is_empty() {
                    return Err(vec![ValidationError::NoRows { field: "A" }]);
                }
                check_matrix(&mut errors, "A", a, "the length of A[0]");
                if b.len() != a.len() {
                    errors.push(ValidationError::DimMismatch {
                        field: "b".into(),
                        expected: a.len(),
                        found: b.len(),
                        why: "one entry per row of A",
                    });
                }
                for (i, &v) in b.iter().enumerate() {
                    check_finite(&mut errors, format!("b[{i}]"), v);
                }
                if !errors.is_empty() {
                    return Err(errors);
                }
                (a.iter().cloned().zip(b.iter().copied()).collect(), false)
            }
            (None, None, Some(vs)) => {
                if vs.is_empty() {
                    return Err(vec![ValidationError::NoRows { field: "vertices" }]);
                }
                let dim = check_matrix(&mut errors, "vertices", vs, "the length of vertices[0]");
                if !errors.is_empty() {
                    return Err(errors);
                }
                match geometry::hull_from_vertices(vs) {
                    Ok(rows) => (rows, true),
                    Err(geometry::HullError::Flat) => {
                        return Err(vec![ValidationError::EmptyInterior { radius: 0.0 }])
                    }
                    Err(geometry::HullError::TooLarge(why)) => {
                        return Err(vec![ValidationError::TooManyVertices {
                            count: vs.len(),
                            dim,
                            why,
                        }])
                    }
                }
            }
        };
    let dim = raw_rows[0].0.len();
    let input_rows = raw_rows.len();

    // Metadata that depends on the dimension.
    let variables = match &file.variables {
        Some(names) => {
            if names.len() != dim {
                errors.push(ValidationError::DimMismatch {
                    field: "variables".into(),
                    expected: dim,
                    found: names.len(),
                    why: "one name per column of A",
                });
            }
            for (i, name) in names.iter().enumerate() {
                if name.trim().is_empty() {
                    errors.push(ValidationError::BadVariables(format!(
                        "variables[{i}] is empty"
                    )));
                } else if names[..i].contains(name) {
                    errors.push(ValidationError::BadVariables(format!(
                        "variables[{i}] repeats the name {name:?}"
                    )));
                }
            }
            names.clone()
        }
        None => (1..=dim).map(|i| format!("x{i}")).collect(),
    };
    if let Some(w) = &file.weights {
        check_vector(&mut errors, "weights", w, dim, "one weight per variable");
        for (index, &value) in w.iter().enumerate() {
            if value.is_finite() && value <= 0.0 {
                errors.push(ValidationError::BadWeight { index, value });
            }
        }
        if let Some(range) = weight_range(w) {
            errors.push(range);
        }
    }
    if let Some(p) = &file.interior_point {
        check_vector(
            &mut errors,
            "interior_point",
            p,
            dim,
            "one entry per variable",
        );
    }
    let runtime_rows = runtime_indices(&mut errors, file, from_vertices, raw_rows.len());
    let rate_box = file.rate_box.as_ref().map(|r| {
        check_vector(
            &mut errors,
            "rate_box.delta",
            &r.delta,
            dim,
            "one half-width per variable",
        );
        for (k, d) in r.delta.iter().enumerate() {
            if d.is_finite() && *d <= 0.0 {
                errors.push(ValidationError::RateBox(format!(
                    "delta[{k}] is {d}; the default half-widths must be positive"
                )));
            }
        }
        r.delta.clone()
    });
    if !errors.is_empty() {
        return Err(errors);
    }

    // Zero rows, normalisation, duplicates.
    let mut removed = Vec::new();
    let mut rows: Vec<Row> = Vec::new();
    let mut runtime = Vec::new();
    for (index, (a, b)) in raw_rows.into_iter().enumerate() {
        if runtime_rows.contains(&index) {
            match normalise_row(&a, b) {
                Some((normal, offset, inv_norm)) => runtime.push(RuntimeRow {
                    row: Row {
                        normal,
                        offset,
                        source: index,
                    },
                    inv_norm,
                }),
                None => errors.push(ValidationError::RuntimeRows(format!(
                    "A[{index}] is zero or not finite after normalisation; a runtime row needs a \
                     non-zero normal"
                ))),
            }
            continue;
        }
        if a.iter().all(|&v| v == 0.0) {
            if b < 0.0 {
                errors.push(ValidationError::InfeasibleZeroRow { row: index, b });
            } else {
                removed.push(RemovedRow {
                    index,
                    reason: Removal::ZeroRow,
                });
            }
            continue;
        }
        let Some((normal, offset, _)) = normalise_row(&a, b) else {
            errors.push(ValidationError::NonFinite {
                field: format!("b[{index}] / |A[{index}]|"),
                value: b / a.iter().map(|v| v * v).sum::<f64>().sqrt(),
            });
            continue;
        };
        let dup = rows.iter().position(|r| {
            r.normal
                .iter()
                .zip(&normal)
                .all(|(x, y)| (x - y).abs() <= DUPLICATE_TOL)
        });
        match dup {
            Some(k) => {
                // Keep the tighter of the two.
                if offset < rows[k].offset {
                    removed.push(RemovedRow {
                        index: rows[k].source,
                        reason: Removal::Duplicate { of: index },
                    });
                    rows[k] = Row {
                        normal,
                        offset,
                        source: index,
                    };
                } else {
                    removed.push(RemovedRow {
                        index,
                        reason: Removal::Duplicate { of: rows[k].source },
                    });
                }
            }
            None => rows.push(Row {
                normal,
                offset,
                source: index,
            }),
        }
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    if rows.is_empty() {
        return Err(vec![ValidationError::Unbounded {
            direction: "every direction (no non-zero rows)".into(),
        }]);
    }

    drop_far_rows(&mut rows, &mut removed);

    // Boundedness: min and max of every coordinate.
    let normals: Vec<Vec<f64>> = rows.iter().map(|r| r.normal.clone()).collect();
    let offsets: Vec<f64> = rows.iter().map(|r| r.offset).collect();
    let mut bounds = vec![(0.0, 0.0); dim];
    for k in 0..dim {
        for sign in [1.0, -1.0] {
            let mut c = vec![0.0; dim];
            c[k] = sign;
            match maximize(&c, &normals, &offsets) {
                LpOutcome::Optimal { value, .. } => {
                    if sign > 0.0 {
                        bounds[k].1 = value;
                    } else {
                        bounds[k].0 = -value;
                    }
                }
                LpOutcome::Unbounded => {
                    let s = if sign > 0.0 { '+' } else { '-' };
                    errors.push(ValidationError::Unbounded {
                        direction: format!("{s}{}", variables[k]),
                    });
                }
                LpOutcome::Infeasible => return Err(vec![empty(&rows)]),
                LpOutcome::Failed(s) => unreachable_lp("bounding box", &s)?,
            }
        }
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    // Chebyshev centre: max r s.t. a_j x + r <= b_j, 0 <= r <= cap.
    let cap = bounds.iter().fold(1.0_f64, |m, (lo, hi)| m.max(hi - lo));
    let mut lp_rows: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| {
            let mut v = r.normal.clone();
            v.push(1.0);
            v
        })
        .collect();
    let mut lp_rhs: Vec<f64> = rows.iter().map(|r| r.offset).collect();
    let mut e_r = vec![0.0; dim];
    e_r.push(1.0);
    lp_rows.push(e_r.clone());
    lp_rhs.push(cap);
    let mut neg_r = vec![0.0; dim];
    neg_r.push(-1.0);
    lp_rows.push(neg_r);
    lp_rhs.push(0.0);
    let (chebyshev_center, chebyshev_radius) = match maximize(&e_r, &lp_rows, &lp_rhs) {
        LpOutcome::Optimal { x, value } => (x[..dim].to_vec(), value),
        LpOutcome::Infeasible => return Err(vec![empty(&rows)]),
        LpOutcome::Unbounded => unreachable_lp("Chebyshev centre", "unbounded")?,
        LpOutcome::Failed(s) => unreachable_lp("Chebyshev centre", &s)?,
    };

    // Length scale of the tolerances: the diagonal of the bounding box.
    let scale = bounds
        .iter()
        .map(|(lo, hi)| (hi - lo) * (hi - lo))
        .sum::<f64>()
        .sqrt()
        .max(f64::MIN_POSITIVE);
    // A box that is a point (or nearly) relative to where it sits is flat too: the relative
    // test alone would scale its tolerance down to nothing.
    let magnitude = bounds
        .iter()
        .fold(1.0_f64, |m, (lo, hi)| m.max(lo.abs()).max(hi.abs()));
    if chebyshev_radius <= FLAT_TOL * scale || scale <= FLAT_TOL * 1e-3 * magnitude {
        return Err(vec![ValidationError::EmptyInterior {
            radius: chebyshev_radius,
        }]);
    }

    // Redundancy: row k goes when the other rows still kept imply
    // `a_k x <= b_k + REDUNDANCY_TOL * scale`, tested in file order.
    let keep = redundancy(&rows, &chebyshev_center, scale);
    let mut k = 0;
    rows.retain(|r| {
        k += 1;
        if !keep[k - 1] {
            removed.push(RemovedRow {
                index: r.source,
                reason: Removal::Redundant,
            });
        }
        keep[k - 1]
    });
    removed.sort_by_key(|r| r.index);

    // Safe point.
    let (center, center_source) = if let Some(p) = &file.interior_point {
        let min_slack = INTERIOR_TOL * scale;
        for r in &rows {
            let slack = r.offset - dot(&r.normal, p);
            if slack <= min_slack {
                return Err(vec![ValidationError::NotInterior {
                    row: r.source,
                    slack,
                    min_slack,
                }]);
            }
        }
        (p.clone(), CenterSource::InteriorPoint)
    } else if rows
        .iter()
        .all(|r| r.offset > ORIGIN_MARGIN * chebyshev_radius)
    {
        (vec![0.0; dim], CenterSource::Origin)
    } else {
        (chebyshev_center.clone(), CenterSource::Chebyshev)
    };

    let name = file.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("polytope")
            .to_string()
    });
    Ok(Polytope {
        name,
        dim,
        rows,
        removed,
        input_rows,
        from_vertices,
        variables,
        unit: file.unit.clone(),
        center,
        center_source,
        chebyshev_center,
        chebyshev_radius,
        bounds,
        weights: file.weights.clone(),
        runtime,
        rate_box,
    })
}

/// The row `a x <= b` with a unit normal: `(normal, offset, 1 / |a|)`, `None` when that is not
/// finite (a zero row). Scaled first by the largest entry so that tiny or huge rows do not
/// under- or overflow.
fn normalise_row(a: &[f64], b: f64) -> Option<(Vec<f64>, f64, f64)> {
    let big = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let scaled: Vec<f64> = a.iter().map(|v| v / big).collect();
    let norm2 = scaled.iter().map(|v| v * v).sum::<f64>().sqrt();
    let normal: Vec<f64> = scaled.iter().map(|v| v / norm2).collect();
    // Divided, not multiplied by `inv_norm`: one rounding fewer, which matters for offsets far
    // larger than the polytope (a centre far from the origin).
    let offset = b / big / norm2;
    let inv_norm = 1.0 / big / norm2;
    (offset.is_finite() && inv_norm.is_finite() && normal.iter().all(|v| v.is_finite()))
        .then_some((normal, offset, inv_norm))
}

/// The file's `runtime_rows`, checked: indices into `A`, each once, not for a vertex list.
fn runtime_indices(
    errors: &mut Vec<ValidationError>,
    file: &PolytopeFile,
    from_vertices: bool,
    rows: usize,
) -> Vec<usize> {
    let Some(indices) = &file.runtime_rows else {
        return Vec::new();
    };
    if from_vertices {
        errors.push(ValidationError::RuntimeRows(
            "a vertex list has no rows to give at run time; write the polytope as `A` and `b`"
                .into(),
        ));
        return Vec::new();
    }
    for (k, &i) in indices.iter().enumerate() {
        if i >= rows {
            errors.push(ValidationError::RuntimeRows(format!(
                "runtime_rows[{k}] = {i} is not a row of A (it has {rows} rows)"
            )));
        } else if indices[..k].contains(&i) {
            errors.push(ValidationError::RuntimeRows(format!(
                "runtime_rows[{k}] repeats row {i}"
            )));
        }
    }
    indices.clone()
}

/// Which rows to keep: row `k` is redundant when the rows still kept (the later ones and the
/// earlier ones not removed) without it imply `a_k x <= b_k + REDUNDANCY_TOL * scale`, decided
/// in file order. `center` is strictly inside.
///
/// The decision is that of one LP per row over all the rows still kept (`max a_k x`), but
/// it is reached with far less work, so that thousands of rows take seconds:
/// - a row is kept when a point violating it by more than the tolerance satisfies every other
///   kept row: the point where a ray from `center` leaves the other rows, along `a_k` first;
/// - otherwise the LP runs over a working set of rows known to bound the polytope (Clarkson's
///   method): if the working set already implies the row, so do all rows; if not, the ray from
///   `center` to the LP's maximiser either gives a point as above or first meets a row outside
///   the working set, which joins it, and the LP runs again.
///
/// Only when that stalls (the ray meets no new row) does the LP run over all rows.
fn redundancy(rows: &[Row], center: &[f64], scale: f64) -> Vec<bool> {
    let m = rows.len();
    let tol = REDUNDANCY_TOL * scale;
    let mut keep = vec![true; m];
    let mut working: Vec<usize> = Vec::new();
    // The first row each ray from `center` meets (among kept rows other than `k`), with its
    // step: `center + t d` is on that row.
    let first_hit = |keep: &[bool], k: usize, d: &[f64]| -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        for (j, r) in rows.iter().enumerate() {
            let rate = dot(&r.normal, d);
            if j == k || !keep[j] || rate <= 0.0 {
                continue;
            }
            let t = (r.offset - dot(&r.normal, center)) / rate;
            if best.is_none_or(|(_, s)| t < s) {
                best = Some((j, t));
            }
        }
        best
    };
    // Whether `center + t d`, with `t` clipped to the first other row met, violates row `k` by
    // more than the tolerance (so the row is needed).
    let certified = |keep: &[bool], k: usize, d: &[f64], t_max: f64| {
        let t = first_hit(keep, k, d).map_or(t_max, |(_, t)| t.min(t_max));
        let p: Vec<f64> = center.iter().zip(d).map(|(c, v)| c + t * v).collect();
        t.is_finite() && dot(&rows[k].normal, &p) > rows[k].offset + tol
    };
    let lp = |set: &[usize], k: usize| {
        let mut normals: Vec<Vec<f64>> = set.iter().map(|&j| rows[j].normal.clone()).collect();
        let mut rhs: Vec<f64> = set.iter().map(|&j| rows[j].offset).collect();
        normals.push(rows[k].normal.clone());
        rhs.push(rows[k].offset + scale);
        maximize(&rows[k].normal, &normals, &rhs)
    };
    // Rows met by rays along the axes bound the polytope: the first working set.
    for axis in 0..center.len() {
        for sign in [1.0, -1.0] {
            let mut d = vec![0.0; center.len()];
            d[axis] = sign;
            if let Some((j, _)) = first_hit(&keep, usize::MAX, &d) {
                if !working.contains(&j) {
                    working.push(j);
                }
            }
        }
    }
    // Whether an LP's outcome shows row `k` implied by the rows it ran over.
    let implied = |outcome: &LpOutcome, k: usize| matches!(outcome, LpOutcome::Optimal { value, .. } if *value <= rows[k].offset + tol);
    let needed_by_all = |keep: &[bool], k: usize| {
        let all: Vec<usize> = (0..m).filter(|&j| j != k && keep[j]).collect();
        !implied(&lp(&all, k), k)
    };
    for k in 0..m {
        keep[k] = certified(&keep, k, &rows[k].normal, f64::INFINITY)
            || loop {
                let set: Vec<usize> = working
                    .iter()
                    .copied()
                    .filter(|&j| j != k && keep[j])
                    .collect();
                match lp(&set, k) {
                    outcome if implied(&outcome, k) => break false,
                    LpOutcome::Optimal { x, .. } => {
                        let d: Vec<f64> = x.iter().zip(center).map(|(a, c)| a - c).collect();
                        if certified(&keep, k, &d, 1.0) {
                            break true;
                        }
                        match first_hit(&keep, k, &d) {
                            Some((j, t)) if t < 1.0 && !set.contains(&j) => working.push(j),
                            _ => break needed_by_all(&keep, k),
                        }
                    }
                    _ => break needed_by_all(&keep, k),
                }
            };
        if keep[k] && !working.contains(&k) {
            working.push(k);
        }
    }
    keep
}

/// The error for an empty polytope, naming rows that cannot hold together.
fn empty(rows: &[Row]) -> ValidationError {
    ValidationError::Empty {
        rows: rows.len(),
        conflict: conflicting_rows(rows),
    }
}

/// Most feasibility LPs spent shrinking a conflicting set to an irreducible one.
const CONFLICT_PRUNING_LPS: usize = 200;

/// File indices of rows that no point satisfies together, for an empty polytope. A Farkas
/// certificate `y >= 0, y' A = 0, y' b = -1` (of least `sum y`) gives a conflicting set, its
/// support; dropping each row whose removal leaves the rest still empty (a deletion filter)
/// then leaves an irreducible one, at most `n + 1` rows. Empty if no certificate is found.
fn conflicting_rows(rows: &[Row]) -> Vec<usize> {
    let m = rows.len();
    let Some(dim) = rows.first().map(|r| r.normal.len()) else {
        return Vec::new();
    };
    // max -sum y  s.t.  -y <= 0,  A' y <= 0,  -A' y <= 0,  b' y <= -1.
    let mut lp_rows: Vec<Vec<f64>> = (0..m)
        .map(|i| {
            let mut e = vec![0.0; m];
            e[i] = -1.0;
            e
        })
        .collect();
    for k in 0..dim {
        let column: Vec<f64> = rows.iter().map(|r| r.normal[k]).collect();
        lp_rows.push(column.iter().map(|v| -v).collect());
        lp_rows.push(column);
    }
    lp_rows.push(rows.iter().map(|r| r.offset).collect());
    let mut rhs = vec![0.0; m + 2 * dim];
    rhs.push(-1.0);
    let LpOutcome::Optimal { x: y, .. } = maximize(&vec![-1.0; m], &lp_rows, &rhs) else {
        return Vec::new();
    };
    let largest = y.iter().copied().fold(0.0_f64, f64::max);
    let mut set: Vec<usize> = (0..m).filter(|&i| y[i] > 1e-6 * largest).collect();
    let infeasible = |set: &[usize]| {
        let normals: Vec<Vec<f64>> = set.iter().map(|&i| rows[i].normal.clone()).collect();
        let offsets: Vec<f64> = set.iter().map(|&i| rows[i].offset).collect();
        maximize(&vec![0.0; dim], &normals, &offsets) == LpOutcome::Infeasible
    };
    if set.len() <= CONFLICT_PRUNING_LPS && infeasible(&set) {
        let mut k = 0;
        while k < set.len() {
            let mut rest = set.clone();
            rest.remove(k);
            if infeasible(&rest) {
                set = rest;
            } else {
                k += 1;
            }
        }
    }
    let mut conflict: Vec<usize> = set.iter().map(|&i| rows[i].source).collect();
    conflict.sort_unstable();
    conflict
}

/// The error for weights (all positive and finite, else `None`: those are reported one by one)
/// whose largest is more than [`MAX_WEIGHT_RATIO`] times their smallest.
fn weight_range(w: &[f64]) -> Option<ValidationError> {
    if w.iter().any(|v| !v.is_finite() || *v <= 0.0) {
        return None;
    }
    let (min_index, min) = w
        .iter()
        .copied()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let (max_index, max) = w
        .iter()
        .copied()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    // `max / min >= 1`, and infinite when it overflows: both compare correctly.
    (max / min > MAX_WEIGHT_RATIO).then_some(ValidationError::WeightRange {
        min_index,
        min,
        max_index,
        max,
        limit: MAX_WEIGHT_RATIO,
    })
}

/// Removes rows so far beyond the others that they cannot touch the polytope.
///
/// Right-hand sides that span many orders of magnitude (a row at `1e20` beside rows at `1`)
/// defeat the interior-point LPs. So the offsets above a limit `T` (`1e4` times the median
/// offset magnitude, plus one) are clamped to `T` and the bounding box of the clamped polytope
/// is computed. A clamped row whose plane lies strictly beyond that box is slack on the whole
/// clamped polytope, which is then the polytope of the other rows alone, so the row is
/// redundant. If any clamped row touches the box, nothing is removed here.
fn drop_far_rows(rows: &mut Vec<Row>, removed: &mut Vec<RemovedRow>) {
    let mut magnitudes: Vec<f64> = rows.iter().map(|r| r.offset.abs()).collect();
    magnitudes.sort_by(f64::total_cmp);
    let limit = 1e4 * (1.0 + magnitudes[magnitudes.len() / 2]);
    if rows.iter().all(|r| r.offset <= limit) {
        return;
    }
    let dim = rows[0].normal.len();
    let normals: Vec<Vec<f64>> = rows.iter().map(|r| r.normal.clone()).collect();
    let clamped: Vec<f64> = rows.iter().map(|r| r.offset.min(limit)).collect();
    let mut bounds = vec![(0.0, 0.0); dim];
    for (k, bound) in bounds.iter_mut().enumerate() {
        for sign in [1.0, -1.0] {
            let mut c = vec![0.0; dim];
            c[k] = sign;
            let LpOutcome::Optimal { value, .. } = maximize(&c, &normals, &clamped) else {
                return;
            };
            if sign > 0.0 {
                bound.1 = value;
            } else {
                bound.0 = -value;
            }
        }
    }
    // The largest value of `normal . x` over the box, padded for the LPs' accuracy.
    let over_box = |normal: &[f64]| -> f64 {
        normal
            .iter()
            .zip(&bounds)
            .map(|(a, (lo, hi))| (a * lo).max(a * hi))
            .sum::<f64>()
    };
    let far: Vec<bool> = rows.iter().map(|r| r.offset > limit).collect();
    if rows
        .iter()
        .zip(&far)
        .any(|(r, &f)| f && over_box(&r.normal) >= 0.5 * limit)
    {
        return;
    }
    let mut k = 0;
    rows.retain(|r| {
        let keep = !far[k];
        k += 1;
        if !keep {
            removed.push(RemovedRow {
                index: r.source,
                reason: Removal::Redundant,
            });
        }
        keep
    });
}

fn unreachable_lp<T>(what: &str, status: &str) -> Result<T, Vec<ValidationError>> {
    Err(vec![ValidationError::LpFailed {
        what: what.into(),
        status: status.into(),
    }])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The decision of [`redundancy`] is that of one LP per row over all the rows still kept,
    /// in file order: compared on random polytopes with many redundant and many needed rows.
    #[test]
    fn redundancy_matches_one_lp_per_row() {
        let mut state = 0x1234_5678_u64;
        let mut unit = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            #[allow(clippy::cast_precision_loss)]
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            u
        };
        for (dim, m) in [(2, 60), (3, 120), (5, 80)] {
            let rows: Vec<Row> = (0..m)
                .map(|source| {
                    let v: Vec<f64> = (0..dim).map(|_| unit() - 0.5).collect();
                    let len = dot(&v, &v).sqrt();
                    Row {
                        normal: v.iter().map(|x| x / len).collect(),
                        offset: 1.0 + 2.0 * unit(),
                        source,
                    }
                })
                .collect();
            let center = vec![0.0; dim];
            let scale = 6.0;
            let fast = redundancy(&rows, &center, scale);
            let mut keep = vec![true; m];
            for k in 0..m {
                let others: Vec<usize> = (0..m).filter(|&j| j != k && keep[j]).collect();
                let mut normals: Vec<Vec<f64>> =
                    others.iter().map(|&j| rows[j].normal.clone()).collect();
                let mut rhs: Vec<f64> = others.iter().map(|&j| rows[j].offset).collect();
                normals.push(rows[k].normal.clone());
                rhs.push(rows[k].offset + scale);
                keep[k] = !matches!(maximize(&rows[k].normal, &normals, &rhs),
                    LpOutcome::Optimal { value, .. } if value <= rows[k].offset + REDUNDANCY_TOL * scale);
            }
            assert_eq!(fast, keep, "n = {dim}, m = {m}");
            let kept = keep.iter().filter(|&&k| k).count();
            assert!(kept > dim && kept < m, "n = {dim}: {kept} of {m} kept");
        }
    }
}
