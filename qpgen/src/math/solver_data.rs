//! The numbers a generated solver is built from: rows in the solver's coordinates, the safe
//! point, tolerances and limits, all rounded to the target scalar type (held as `f64`).

use super::geometry;
use crate::options::{Method, Scalar};
use crate::validate::Polytope;

/// Constants of one generated solver. Every `f64` here is exactly representable in `scalar`.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverData {
    /// Target scalar type.
    pub scalar: Scalar,
    /// Number of variables.
    pub n: usize,
    /// Number of rows.
    pub m: usize,
    /// Public rows `A` (unit normals, original coordinates).
    pub a: Vec<Vec<f64>>,
    /// Public right-hand side `b`.
    pub b: Vec<f64>,
    /// File index of each row.
    pub source_rows: Vec<usize>,
    /// Safe point `c`, the origin of the solver's coordinates.
    pub center: Vec<f64>,
    /// Rows in solver coordinates `z = sqrt(W) (x - c)`, unit-normalised; equal to `a` when
    /// the projection is not weighted.
    pub normals: Vec<Vec<f64>>,
    /// Right-hand sides in solver coordinates; all strictly positive.
    pub offsets: Vec<f64>,
    /// `sqrt(W)` (weights scaled so that the largest is 1), if weighted.
    pub sqrt_w: Option<Vec<f64>>,
    /// `1 / sqrt(W)`, if weighted.
    pub inv_sqrt_w: Option<Vec<f64>>,
    /// Largest offset: the length scale of the polytope in solver coordinates.
    pub scale: f64,
    /// Relative tolerance: stop when no row is violated by more than `tol_rel (scale + |z0|)`.
    pub tol_rel: f64,
    /// Rounding level of a row violation, relative to `scale + |z0|`: a row that depends on the
    /// working rows and is violated by less than this is taken as satisfied.
    pub noise_rel: f64,
    /// A row whose part orthogonal to the working rows is shorter than this is dependent on them.
    pub tol_dep: f64,
    /// `tol_dep` squared (the test the solver makes, without square roots).
    pub tol_dep_sq: f64,
    /// Every returned point satisfies `normals x <= offsets + feas_tol` in solver coordinates.
    pub feas_tol: f64,
    /// Inputs farther than this from `c` (max norm, solver coordinates) are moved radially to it.
    pub input_limit: f64,
    /// Iteration limit.
    pub max_iterations: u32,
    /// Rows whose right-hand side is given at each call, after the fixed ones (the file's
    /// `runtime_rows`, in its order).
    pub runtime: Vec<RuntimeData>,
    /// Default half-widths of the rate box (original coordinates), if the file has one.
    pub rate_box: Option<Vec<f64>>,
    /// Iteration limit of the least-violation LP of `project_with` (runtime rows only).
    pub lp_iterations: u32,
    /// How far right-hand-side errors can move the projection (see
    /// [`geometry::conditioning`]), computed from `normals` and `offsets`; `None` when the
    /// vertices could not be enumerated.
    pub conditioning: Option<f64>,
    /// Accuracy of the explicit method's point location, relative to `scale + |z0|`:
    /// [`location_tol`] until its tree is built, then the tree's ([`SolverData::for_tree`]).
    pub explicit_location_tol: f64,
}

/// A row whose right-hand side is given at each call: `a . x <= b * inv_norm` in the
/// original coordinates for the right-hand side `b` as the file writes the row, and
/// `normal . z <= b * scale - shift` in solver coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct RuntimeData {
    /// File index of the row.
    pub source: usize,
    /// Unit normal, original coordinates.
    pub a: Vec<f64>,
    /// `1 / |A[source]|`.
    pub inv_norm: f64,
    /// The file's `b`, the default right-hand side.
    pub b: f64,
    /// Unit normal in solver coordinates.
    pub normal: Vec<f64>,
    /// See the type.
    pub scale: f64,
    /// See the type.
    pub shift: f64,
}

impl SolverData {
    /// Whether the solver has rows or a box given at each call (`project_with`).
    #[must_use]
    pub fn has_runtime_rows(&self) -> bool {
        !self.runtime.is_empty() || self.rate_box.is_some()
    }

    /// Every row of `project_with` in solver coordinates with its default offset: the fixed
    /// rows, the runtime rows, then the rate box around the safe point (`z_k <= ..` and
    /// `-z_k <= ..` for each variable).
    #[must_use]
    pub fn all_rows(&self) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut normals = self.normals.clone();
        let mut offsets = self.offsets.clone();
        for row in &self.runtime {
            normals.push(row.normal.clone());
            offsets.push(round(self.scalar, row.b * row.scale - row.shift));
        }
        for (k, delta) in self.rate_box.iter().flatten().enumerate() {
            let w = self.sqrt_w.as_ref().map_or(1.0, |w| w[k]);
            for sign in [1.0, -1.0] {
                let mut e = vec![0.0; self.n];
                e[k] = sign;
                normals.push(e);
                offsets.push(round(self.scalar, delta * w));
            }
        }
        (normals, offsets)
    }
}

/// [`geometry::conditioning`] of rows in solver coordinates (the safe point at the origin),
/// remembered for the last rows asked about on this thread: `qpgen check` and generation ask
/// for the same solver's data several times (the module, its worst case, each method), and for
/// thousands of rows the vertex enumeration behind it takes seconds in a debug build.
fn conditioning(normals: &[Vec<f64>], offsets: &[f64]) -> Option<f64> {
    type Memo = Option<(Vec<u64>, Option<f64>)>;
    thread_local! {
        static LAST: std::cell::RefCell<Memo> = const { std::cell::RefCell::new(None) };
    }
    let key: Vec<u64> = normals
        .iter()
        .flatten()
        .chain(offsets)
        .map(|v| v.to_bits())
        .chain([normals.len() as u64])
        .collect();
    if let Some(known) = LAST.with_borrow(|last| {
        last.as_ref()
            .and_then(|(k, value)| (*k == key).then_some(*value))
    }) {
        return known;
    }
    let n = normals.first().map_or(0, Vec::len);
    let value = geometry::conditioning(normals, offsets, &vec![0.0; n]);
    LAST.set(Some((key, value)));
    value
}

/// Accuracy of the explicit method's point location, relative to `scale + |z0|`, for a tree
/// built with the loose tolerances ([`Tolerances::LOOSE`](crate::math::explicit::Tolerances)):
/// the tree's merge budget (f64) or the rounding of the hyperplane tests (f32).
#[must_use]
pub fn location_tol(scalar: Scalar) -> f64 {
    match scalar {
        Scalar::F64 => 1e-9,
        Scalar::F32 => 2e-6,
    }
}

impl SolverData {
    /// This data with the explicit method's location accuracy of the tree `e`
    /// ([`Explicit::location_tol`](crate::math::explicit::Explicit::location_tol)).
    #[must_use]
    pub fn for_tree(&self, e: &crate::math::explicit::Explicit) -> SolverData {
        SolverData {
            explicit_location_tol: e.location_tol(self.scalar),
            ..self.clone()
        }
    }

    /// The accuracy bound of the contract: with status `Solved`, the distance (2-norm, solver
    /// coordinates) from the returned point to the exact projection onto the rows as computed
    /// in `f64` is at most this times `scale + |z0|_inf`, plus the rounding of the output.
    ///
    /// * Active set and interior point (whose crossover is the active set's iterations): the
    ///   point returned is the exact projection onto the polytope with offsets loosened by at
    ///   most `noise_rel (scale + |z0|)` (the stopping test), computed from rows rounded to
    ///   the scalar type (about `n eps` relative). [`geometry::conditioning`] turns offset
    ///   errors into distance: `sqrt(n) conditioning (noise_rel + 4 n eps)`. `None` without
    ///   the conditioning.
    ///   The interior-point method's polished points (from its second Newton step on) are the
    ///   exact projection of a point within `(sqrt(n) + n) polish_dual` of the input onto the
    ///   polytope loosened by `polish_primal`; an iterate that meets the stopping rule goes to
    ///   the crossover.
    /// * Explicit: every region's affine map is computed in `f64` and is 1-Lipschitz, so a
    ///   point placed in a neighbouring region within the location tolerance moves by at most
    ///   twice that: `2 location_tol + 4 n eps`, whatever the conditioning.
    #[must_use]
    #[allow(clippy::cast_precision_loss)]
    pub fn accuracy(&self, method: Method) -> Option<f64> {
        let n = self.n as f64;
        let eps = match self.scalar {
            Scalar::F64 => f64::EPSILON,
            Scalar::F32 => f64::from(f32::EPSILON),
        };
        let loosened = |k: f64, v: f64| n.sqrt() * k * (v + 4.0 * n * eps);
        let bound = match method {
            Method::Explicit => Some(2.0 * self.explicit_location_tol + 4.0 * n * eps),
            Method::ActiveSet => self.conditioning.map(|k| loosened(k, self.noise_rel)),
            Method::InteriorPoint => self.conditioning.map(|k| {
                let crossover = loosened(k, self.noise_rel);
                if self.max_iterations < 2 {
                    // The polish runs before the second Newton step: never here.
                    return crossover;
                }
                let p = IpmParams::for_scalar(self.scalar);
                let polished = (n.sqrt() + n) * p.polish_dual + loosened(k, p.polish_primal);
                crossover.max(polished)
            }),
        }?;
        // Rounded up to two significant digits (a decimal literal): the constant is a bound.
        let exponent = bound.log10().floor() - 1.0;
        let mantissa = (bound / 10_f64.powf(exponent)).ceil();
        format!("{mantissa}e{exponent}").parse().ok()
    }
}

/// Rounds `v` to the nearest value of `scalar`.
#[must_use]
#[allow(clippy::cast_possible_truncation)]
pub fn round(scalar: Scalar, v: f64) -> f64 {
    match scalar {
        Scalar::F32 => f64::from(v as f32),
        Scalar::F64 => v,
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn normalise(v: &[f64]) -> (Vec<f64>, f64) {
    let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    (v.iter().map(|x| x / norm).collect(), norm)
}

/// Checks that `v` is finite in `scalar`: finite itself and after rounding to `scalar` (an `f64`
/// beyond about `3.4e38` is infinite as an `f32`). `field` names the generated constant and
/// `why` says what in the file it comes from. Every constant of a generated solver passes this
/// (or [`check_positive`]) before any token is built: a literal cannot be NaN or infinite.
///
/// # Errors
/// A message naming `field`, the value, the scalar and `why`.
pub fn check_finite(scalar: Scalar, field: &str, v: f64, why: &str) -> Result<(), String> {
    if v.is_finite() && round(scalar, v).is_finite() {
        return Ok(());
    }
    let reason = if v.is_finite() {
        format!("{v:e} overflows {}", scalar.name())
    } else {
        format!("{v} is not finite")
    };
    Err(format!("{field}: {reason} ({why})"))
}

/// Checks that `v` is positive and normal in `scalar`: finite, and not flushed to zero or to a
/// subnormal by rounding (for constants that are divided by, or that must stay positive).
///
/// # Errors
/// As [`check_finite`], and a message when `v` is zero, negative or too small for `scalar`.
pub fn check_positive(scalar: Scalar, field: &str, v: f64, why: &str) -> Result<(), String> {
    check_finite(scalar, field, v, why)?;
    let min = match scalar {
        Scalar::F32 => f64::from(f32::MIN_POSITIVE),
        Scalar::F64 => f64::MIN_POSITIVE,
    };
    if round(scalar, v) >= min {
        return Ok(());
    }
    let reason = if v > 0.0 {
        format!(
            "{v:e} is below the smallest normal {} ({min:e})",
            scalar.name()
        )
    } else {
        format!("{v:e} is not positive")
    };
    Err(format!("{field}: {reason} ({why})"))
}

/// [`check_finite`] for every entry of a table; `field` is its name and entries are named
/// `field[i][k]`.
///
/// # Errors
/// The message of the first entry that is not finite in `scalar`.
pub fn check_table(
    scalar: Scalar,
    field: &str,
    rows: &[Vec<f64>],
    why: &str,
) -> Result<(), String> {
    for (i, row) in rows.iter().enumerate() {
        for (k, &v) in row.iter().enumerate() {
            check_finite(scalar, &format!("{field}[{i}][{k}]"), v, why)?;
        }
    }
    Ok(())
}

/// Why a table computed from the file's coordinates does not fit the scalar type.
const COORDINATES: &str = "the polytope's coordinates are too large for this scalar type";
/// Why a table computed from the weights does not fit the scalar type.
const WEIGHTS: &str = "the dynamic range of `weights` is too large for this scalar type";

/// Checks every constant of `data` (see [`check_finite`]): the rounded values, after the
/// file's numbers were checked before rounding.
fn check_constants(data: &SolverData) -> Result<(), String> {
    let s = data.scalar;
    let (coordinates, weights) = (COORDINATES, WEIGHTS);
    let size = "the polytope is too large or too small for this scalar type";
    check_table(s, "A", &data.a, coordinates)?;
    check_table(s, "B", std::slice::from_ref(&data.b), coordinates)?;
    check_table(
        s,
        "SAFE_POINT",
        std::slice::from_ref(&data.center),
        coordinates,
    )?;
    let normals_why = if data.sqrt_w.is_some() {
        weights
    } else {
        coordinates
    };
    check_table(s, "NORMALS", &data.normals, normals_why)?;
    for (i, &o) in data.offsets.iter().enumerate() {
        check_positive(
            s,
            &format!("OFFSETS[{i}] (row A[{}])", data.source_rows[i]),
            o,
            size,
        )?;
    }
    for (name, table) in [("SQRT_W", &data.sqrt_w), ("INV_SQRT_W", &data.inv_sqrt_w)] {
        for (k, &v) in table.iter().flatten().enumerate() {
            check_positive(s, &format!("{name}[{k}] (from weights[{k}])"), v, weights)?;
        }
    }
    check_positive(s, "SCALE", data.scale, size)?;
    check_positive(s, "FEAS_TOL", data.feas_tol, size)?;
    check_positive(s, "INPUT_LIMIT", data.input_limit, size)?;
    for (name, v) in [
        ("TOL_REL", data.tol_rel),
        ("NOISE_REL", data.noise_rel),
        ("TOL_DEP", data.tol_dep),
        ("TOL_DEP_SQ", data.tol_dep_sq),
    ] {
        check_positive(s, name, v, "a built-in tolerance")?;
    }
    Ok(())
}

/// Checks the validated polytope's numbers before rounding, so that a message shows the value
/// itself (see [`check_finite`]).
fn check_inputs(poly: &Polytope, scalar: Scalar) -> Result<(), String> {
    for (k, &v) in poly.center.iter().enumerate() {
        check_finite(scalar, &format!("SAFE_POINT[{k}]"), v, COORDINATES)?;
    }
    for (i, row) in poly.rows.iter().enumerate() {
        for (k, &v) in row.normal.iter().enumerate() {
            check_finite(
                scalar,
                &format!("A[{i}][{k}] (row A[{}])", row.source),
                v,
                COORDINATES,
            )?;
        }
        check_finite(
            scalar,
            &format!("B[{i}] (row A[{}])", row.source),
            row.offset,
            COORDINATES,
        )?;
    }
    Ok(())
}

/// Computes the solver constants of `poly` for `scalar`.
///
/// # Errors
/// A message when the safe point is too close to a facet to stay strictly inside after
/// rounding to `scalar`, or when a constant is not finite in `scalar` (or is flushed to zero
/// where it must be positive): see [`check_finite`] and [`check_positive`].
// One pass from the validated rows to the constants, in the order the solver needs them.
#[allow(clippy::many_single_char_names, clippy::too_many_lines)]
pub fn solver_data(
    poly: &Polytope,
    scalar: Scalar,
    max_iterations: Option<u32>,
) -> Result<SolverData, String> {
    let r = |v: f64| round(scalar, v);
    let n = poly.dim;
    let m = poly.rows.len();
    check_inputs(poly, scalar)?;
    let center: Vec<f64> = poly.center.iter().map(|&v| r(v)).collect();
    let a: Vec<Vec<f64>> = poly
        .rows
        .iter()
        .map(|row| row.normal.iter().map(|&v| r(v)).collect())
        .collect();
    let b: Vec<f64> = poly.rows.iter().map(|row| r(row.offset)).collect();

    // Weights scaled so that the largest is 1: the same minimiser, and sqrt(W) (y - c)
    // cannot overflow.
    let weights = poly.weights.as_ref().map(|w| {
        let max = w.iter().fold(0.0_f64, |acc, v| acc.max(*v));
        w.iter().map(|v| v / max).collect::<Vec<f64>>()
    });
    for (k, v) in weights.iter().flatten().enumerate() {
        check_positive(
            scalar,
            &format!("SQRT_W[{k}] (from weights[{k}])"),
            v.sqrt(),
            WEIGHTS,
        )?;
    }
    let sqrt_w = weights
        .as_ref()
        .map(|w| w.iter().map(|v| r(v.sqrt())).collect::<Vec<f64>>());
    let inv_sqrt_w = sqrt_w
        .as_ref()
        .map(|s| s.iter().map(|v| r(1.0 / v)).collect::<Vec<f64>>());

    // Row j in solver coordinates: (a_j W^-1/2) z <= b_j - a_j c, then normalised.
    let mut normals = Vec::with_capacity(m);
    let mut offsets = Vec::with_capacity(m);
    for row in &poly.rows {
        let scaled: Vec<f64> = match &inv_sqrt_w {
            Some(inv) => row.normal.iter().zip(inv).map(|(a, s)| a * s).collect(),
            None => row.normal.clone(),
        };
        let (unit, norm) = normalise(&scaled);
        let offset = (row.offset - dot(&row.normal, &center)) / norm;
        // Unweighted, the rows are already unit length (validation normalised them): the
        // solver uses the public table `A` itself, so that the contract names one table.
        normals.push(if inv_sqrt_w.is_some() {
            unit.iter().map(|&v| r(v)).collect::<Vec<f64>>()
        } else {
            row.normal.iter().map(|&v| r(v)).collect()
        });
        check_finite(
            scalar,
            &format!("OFFSETS (row A[{}])", row.source),
            offset,
            COORDINATES,
        )?;
        offsets.push(r(offset));
    }
    let scale = offsets.iter().fold(0.0_f64, |acc, v| acc.max(*v));
    // Stopping tolerance about 4.5 (f64) or 2 (f32) units of rounding: a violation v of a row
    // at an angle a to the working rows puts x about v / a from the projection, so it must be
    // as small as rounding allows. Rows dependent on the working rows are satisfied below a
    // noise level of about 64 units of rounding (adding them could only swap rows). Dependence
    // at an angle of 1e-10 (f64) or 1e-4 (f32) radians; feasibility guaranteed to 1e-11 (f64)
    // or 1e-5 (f32) of the polytope's size.
    let (tol_rel, noise_rel, tol_dep, tol_dep_sq, feas_rel) = match scalar {
        Scalar::F64 => (1e-15, 1.5e-14, 1e-10, 1e-20, 1e-11),
        Scalar::F32 => (2.5e-7, 8e-6, 1e-4, 1e-8, 1e-5),
    };
    let feas_tol = r(feas_rel * scale);
    for (row, &o) in poly.rows.iter().zip(&offsets) {
        if o <= 16.0 * feas_tol {
            return Err(format!(
                "the safe point is only {o:e} from the facet of A[{}]; after rounding to {} it \
                 is not safely inside (give an interior_point farther from the boundary)",
                row.source,
                scalar.name()
            ));
        }
    }
    let runtime = runtime_data(poly, scalar, &center, inv_sqrt_w.as_deref())?;
    let rate_box: Option<Vec<f64>> = poly
        .rate_box
        .as_ref()
        .map(|d| d.iter().map(|&v| r(v)).collect());
    let all_rows = m + runtime.len() + rate_box.as_ref().map_or(0, |_| 2 * n);
    let default_iterations = active_set_iterations(n, all_rows);
    let data = SolverData {
        scalar,
        n,
        m,
        a,
        b,
        source_rows: poly.rows.iter().map(|row| row.source).collect(),
        center,
        normals,
        offsets,
        sqrt_w,
        inv_sqrt_w,
        scale,
        tol_rel: r(tol_rel),
        noise_rel: r(noise_rel),
        tol_dep: r(tol_dep),
        tol_dep_sq: r(tol_dep_sq),
        feas_tol,
        input_limit: r(scale / noise_rel),
        max_iterations: max_iterations.unwrap_or(default_iterations),
        runtime,
        rate_box,
        lp_iterations: active_set_iterations(n + 1, all_rows + 1),
        conditioning: None,
        explicit_location_tol: location_tol(scalar),
    };
    let data = SolverData {
        conditioning: conditioning(&data.normals, &data.offsets),
        ..data
    };
    check_constants(&data)?;
    Ok(data)
}

/// The runtime rows of `poly` for `scalar`, around the rounded safe point `center`, with the
/// metric `1 / sqrt(W)` if weighted.
fn runtime_data(
    poly: &Polytope,
    scalar: Scalar,
    center: &[f64],
    inv_sqrt_w: Option<&[f64]>,
) -> Result<Vec<RuntimeData>, String> {
    let r = |v: f64| round(scalar, v);
    poly.runtime
        .iter()
        .map(|rt| {
            let row = &rt.row;
            let scaled: Vec<f64> = match inv_sqrt_w {
                Some(inv) => row.normal.iter().zip(inv).map(|(a, s)| a * s).collect(),
                None => row.normal.clone(),
            };
            let (unit, norm) = normalise(&scaled);
            let field = format!("RUNTIME_SCALE (row A[{}])", row.source);
            check_positive(scalar, &field, rt.inv_norm / norm, COORDINATES)?;
            let data = RuntimeData {
                source: row.source,
                a: row.normal.iter().map(|&v| r(v)).collect(),
                inv_norm: r(rt.inv_norm),
                b: r(row.offset / rt.inv_norm),
                normal: unit.iter().map(|&v| r(v)).collect(),
                scale: r(rt.inv_norm / norm),
                shift: r(dot(&row.normal, center) / norm),
            };
            check_finite(
                scalar,
                &format!("Params::DEFAULT.b (row A[{}])", row.source),
                data.b,
                COORDINATES,
            )?;
            Ok(data)
        })
        .collect()
}

/// The active-set solver's default iteration limit for `n` variables and `m` rows (also the
/// limit of the interior-point solver's crossover).
#[must_use]
pub fn active_set_iterations(n: usize, m: usize) -> u32 {
    u32::try_from(4 * (m + n)).unwrap_or(u32::MAX).max(20)
}

/// Default iteration limit (Newton steps) of the interior-point method.
pub const IPM_DEFAULT_ITERATIONS: u32 = 1;

/// Constants of the interior-point method that are not in [`SolverData`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IpmParams {
    /// Stop when the primal residual `N z + s - o` is below this (normalised coordinates,
    /// max norm), ...
    pub tol_primal: f64,
    /// ... the dual residual `z - q + N^T lambda` below this (loose: near degenerate solutions
    /// rounding grows it in `lambda` while `z` keeps converging), ...
    pub tol_dual: f64,
    /// ... and the duality gap `s . lambda` is below this.
    pub tol_gap: f64,
    /// Fraction of the step to the boundary of `s, lambda >= 0` taken.
    pub eta: f64,
    /// Smallest initial slack and multiplier.
    pub floor: f64,
    /// Smallest pivot of the `LDL^T` factorisation accepted (the matrix is `>= I` exactly).
    pub pivot_min: f64,
    /// `1 / eta`: a step to the boundary longer than this is cut to a full step.
    pub step_limit: f64,
    /// Dual tolerance of the polish: multipliers at least `-polish_dual`, stationarity
    /// residual at most `polish_dual` (a polished point is the exact projection of a point
    /// that close to the input, in scaled coordinates).
    pub polish_dual: f64,
    /// Primal tolerance of the polish: every row holds and the kept rows are tight to this
    /// (scaled coordinates; the active-set solver's noise level).
    pub polish_primal: f64,
    /// When no row has `lambda > s`, the polish guesses the rows whose `lambda / s` is at
    /// least this times the largest.
    pub guess_ratio: f64,
}

impl IpmParams {
    /// The parameters for `scalar`, rounded to it.
    #[must_use]
    pub fn for_scalar(scalar: Scalar) -> Self {
        let (tol_primal, tol_dual, tol_gap, eta, floor, polish_dual, polish_primal) = match scalar {
            Scalar::F64 => (1e-13, 1e-4, 1e-18, 0.99, 1e-8, 1e-10, 1.5e-14),
            Scalar::F32 => (1e-5, 1e-2, 1e-8, 0.99, 1e-4, 1e-5, 8e-6),
        };
        let r = |v: f64| round(scalar, v);
        IpmParams {
            tol_primal: r(tol_primal),
            tol_dual: r(tol_dual),
            tol_gap: r(tol_gap),
            eta: r(eta),
            floor: r(floor),
            pivot_min: r(1.0),
            step_limit: r(1.0 / eta),
            polish_dual: r(polish_dual),
            polish_primal: r(polish_primal),
            guess_ratio: r(0.1),
        }
    }
}

/// `1 / m`, the factor of the mean complementarity, rounded to `scalar`.
#[must_use]
#[allow(clippy::cast_precision_loss)]
pub fn inv_rows(scalar: Scalar, m: usize) -> f64 {
    round(scalar, 1.0 / m as f64)
}

/// `normals[i][j] * normals[i][k]` of each row `i`, for the pairs `j <= k` in the order (0, 0),
/// (0, 1), ..., (1, 1), ... (the interior-point method's `PRODUCTS`), rounded to the scalar.
#[must_use]
pub fn products(data: &SolverData) -> Vec<Vec<f64>> {
    products_of(data.scalar, &data.normals)
}

/// [`products`] of the rows `normals` (e.g. every row of `project_with`).
#[must_use]
pub fn products_of(scalar: Scalar, normals: &[Vec<f64>]) -> Vec<Vec<f64>> {
    normals
        .iter()
        .map(|row| {
            let n = row.len();
            let mut out = Vec::with_capacity(n * (n + 1) / 2);
            for j in 0..n {
                for k in j..n {
                    out.push(round(scalar, row[j] * row[k]));
                }
            }
            out
        })
        .collect()
}

/// The interior-point polish is tried only when at most this many rows are guessed active
/// (the generated `POLISH_MAX_ROWS`): `3 n`.
#[must_use]
pub fn polish_max_rows(n: usize) -> usize {
    3 * n
}
