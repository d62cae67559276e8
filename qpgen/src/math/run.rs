//! The generated solvers' algorithms, run in-process on a polytope's constants.
//!
//! The algorithms are written once, in the `qpgen-runtime` crate: the generator embeds that
//! source in every generated module, and this module runs the same source, compiled into the
//! generator, on the same constants ([`SolverData`]). On the same input both return the same
//! status, iteration count and output bits, by construction; the tests crate checks it on a
//! sample of queries against the committed modules.
//!
//! `qpgen-runtime` instantiates its algorithms for each scalar type and for
//! `1..=qpgen_runtime::MAX_DIM` variables; [`engine`] picks the instance of a polytope.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};
use std::sync::Arc;

use super::solver_data::{
    active_set_iterations, check_table, inv_rows, polish_max_rows, products, IpmParams, SolverData,
};
use crate::options::{Method, Scalar};

/// The arithmetic of a generated solver's `Real`.
pub trait Float:
    Copy
    + Debug
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Send
    + Sync
    + 'static
{
    /// `0`.
    const ZERO: Self;
    /// `1`.
    const ONE: Self;
    /// `+inf`.
    const INFINITY: Self;
    /// `-inf`.
    const NEG_INFINITY: Self;
    /// Rounds an `f64` to this type (`as`).
    fn from_f64(v: f64) -> Self;
    /// Widens to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Whether the value is neither infinite nor NaN.
    fn is_finite(self) -> bool;
    /// Whether the value is NaN.
    fn is_nan(self) -> bool;
    /// The standard library's `max` (NaN-ignoring).
    #[must_use]
    fn max(self, other: Self) -> Self;
}

macro_rules! float_impl {
    ($t:ty) => {
        impl Float for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const INFINITY: Self = <$t>::INFINITY;
            const NEG_INFINITY: Self = <$t>::NEG_INFINITY;
            #[allow(clippy::cast_possible_truncation)]
            fn from_f64(v: f64) -> Self {
                v as $t
            }
            fn to_f64(self) -> f64 {
                f64::from(self)
            }
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            fn is_nan(self) -> bool {
                <$t>::is_nan(self)
            }
            fn max(self, other: Self) -> Self {
                <$t>::max(self, other)
            }
        }
    };
}

float_impl!(f32);
float_impl!(f64);

/// Status of a call, as the generated `Status`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    /// The input was inside.
    Inside,
    /// Converged.
    Solved,
    /// The iteration limit was reached.
    MaxIterations,
    /// A numerical problem stopped the solver.
    NumericalError,
    /// NaN or infinite input.
    InvalidInput,
}

/// What one call returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// The output point in the original coordinates, widened to `f64`.
    pub x: Vec<f64>,
    /// Status.
    pub status: Status,
    /// Iterations.
    pub iterations: u32,
}

/// The runtime's algorithms on one polytope, in its scalar type and dimension. Points are
/// `f64` slices of length `n`, rounded to the scalar type on the way in (as `as` does) and
/// widened exactly on the way out.
pub trait Engine: Send + Sync {
    /// The active-set method's `project` from a cold start, at most `limit` iterations.
    fn active_set(&self, limit: u32, y: &[f64]) -> Run;
    /// The most violated row at `z` (solver coordinates) and its violation.
    fn most_violated(&self, z: &[f64]) -> (usize, f64);
    /// The feasibility guarantee on `z` (solver coordinates): the status to return.
    fn make_feasible(&self, z: &mut [f64], status: Status, violation: Option<f64>) -> Status;
    /// The dual active-set solve from the unconstrained minimiser `z`, warm-started from
    /// `active`: see `qpgen_runtime::f64::d1::crossover`.
    fn crossover(
        &self,
        z: &mut [f64],
        mag_first: (f64, (usize, f64)),
        active: &[usize],
        limit: u32,
    ) -> (Status, u32, Option<f64>);
    /// The interior-point method's `project`, at most `limit` Newton steps, then the crossover
    /// of at most `crossover` iterations (`None`: the last iterate, made feasible).
    fn interior_point(&self, limit: u32, crossover: Option<u32>, y: &[f64]) -> Run;
    /// The interior-point method's factors of `I + N^T N` (row-major, `L` below the diagonal,
    /// `D` on it), computed by the runtime in the solver's type: the generated `START_FACTORS`.
    fn start_factors(&self) -> Vec<Vec<f64>>;
}

/// The constants of [`SolverData`] in the solver's type, shaped for a runtime instance of `N`
/// variables (`P = N (N + 1) / 2` pairs of them).
struct Typed<R, const N: usize, const P: usize> {
    safe_point: [R; N],
    weights: Option<([R; N], [R; N])>,
    normals: Vec<[R; N]>,
    offsets: Vec<R>,
    /// `scale, tol_rel, noise_rel, tol_dep_sq, input_limit, feas_tol, pullback`.
    constants: [R; 7],
    /// The interior-point method's products of the rows' entries (see [`products`]).
    products: Vec<[R; P]>,
    /// Its factors of `I + N^T N`, set by the instance (`with_start_factors`).
    start_factors: [[R; N]; N],
    /// Its constants: `inv_m, tol_primal, tol_dual, tol_gap, eta, step_limit, floor,
    /// pivot_min, polish_tol, polish_dual_tol, guess_ratio`.
    ipm: [R; 11],
    /// Its `polish_max_rows`.
    polish_max_rows: usize,
}

fn array<R: Float, const N: usize>(v: &[f64]) -> [R; N] {
    let mut out = [R::ZERO; N];
    for (o, x) in out.iter_mut().zip(v) {
        *o = R::from_f64(*x);
    }
    out
}

impl<R: Float, const N: usize, const P: usize> Typed<R, N, P> {
    fn new(data: &SolverData) -> Self {
        let p = IpmParams::for_scalar(data.scalar);
        Typed {
            safe_point: array(&data.center),
            weights: data
                .sqrt_w
                .as_ref()
                .zip(data.inv_sqrt_w.as_ref())
                .map(|(w, inv)| (array(w), array(inv))),
            normals: data.normals.iter().map(|row| array(row)).collect(),
            offsets: data.offsets.iter().map(|&v| R::from_f64(v)).collect(),
            constants: [
                data.scale,
                data.tol_rel,
                data.noise_rel,
                data.tol_dep_sq,
                data.input_limit,
                data.feas_tol,
                pullback(data.scalar),
            ]
            .map(R::from_f64),
            products: products(data).iter().map(|row| array(row)).collect(),
            start_factors: [[R::ZERO; N]; N],
            ipm: [
                inv_rows(data.scalar, data.m),
                p.tol_primal,
                p.tol_dual,
                p.tol_gap,
                p.eta,
                p.step_limit,
                p.floor,
                p.pivot_min,
                p.polish_primal,
                p.polish_dual,
                p.guess_ratio,
            ]
            .map(R::from_f64),
            polish_max_rows: polish_max_rows(data.n),
        }
    }
}

/// The factor of the pull-back into the polytope: 16 units of rounding below 1.
#[must_use]
pub fn pullback(scalar: Scalar) -> f64 {
    match scalar {
        Scalar::F32 => 1.0 - 16.0 * f64::from(f32::EPSILON),
        Scalar::F64 => 1.0 - 16.0 * f64::EPSILON,
    }
}

macro_rules! engines {
    ($real:ident: $($n:literal => $d:ident),*) => {$(
        impl Typed<$real, $n, { $n * ($n + 1) / 2 }> {
            /// Sets the interior-point method's start factors, computed by the instance.
            fn with_start_factors(mut self) -> Self {
                self.start_factors = qpgen_runtime::$real::$d::interior_point::start_factors(
                    &self.products,
                    self.ipm[7],
                );
                self
            }

            fn ipm(&self, limit: u32, crossover: Option<u32>) -> qpgen_runtime::$real::$d::interior_point::Ipm<'_> {
                let [inv_m, tol_primal, tol_dual, tol_gap, eta, step_limit, floor, pivot_min, polish_tol, polish_dual_tol, guess_ratio] =
                    self.ipm;
                qpgen_runtime::$real::$d::interior_point::Ipm {
                    products: &self.products,
                    start_factors: self.start_factors,
                    inv_m,
                    max_iterations: limit,
                    crossover_iterations: crossover,
                    tol_primal,
                    tol_dual,
                    tol_gap,
                    eta,
                    step_limit,
                    floor,
                    pivot_min,
                    polish_tol,
                    polish_dual_tol,
                    guess_ratio,
                    polish_max_rows: self.polish_max_rows,
                }
            }

            fn problem(&self) -> qpgen_runtime::$real::$d::Problem<'_> {
                use qpgen_runtime::$real::$d as m;
                let [scale, tol_rel, noise_rel, tol_dep_sq, input_limit, feas_tol, pullback] =
                    self.constants;
                m::Problem {
                    safe_point: self.safe_point,
                    weights: self.weights.map(|(sqrt, inv_sqrt)| m::Weights { sqrt, inv_sqrt }),
                    normals: &self.normals,
                    offsets: &self.offsets,
                    scale,
                    tol_rel,
                    noise_rel,
                    tol_dep_sq,
                    input_limit,
                    feas_tol,
                    pullback,
                }
            }

            fn status(s: qpgen_runtime::$real::$d::Status) -> Status {
                use qpgen_runtime::$real::$d::Status as S;
                match s {
                    S::Inside => Status::Inside,
                    S::Solved => Status::Solved,
                    S::MaxIterations => Status::MaxIterations,
                    S::NumericalError => Status::NumericalError,
                    S::InvalidInput => Status::InvalidInput,
                }
            }

            fn runtime_status(s: Status) -> qpgen_runtime::$real::$d::Status {
                use qpgen_runtime::$real::$d::Status as S;
                match s {
                    Status::Inside => S::Inside,
                    Status::Solved => S::Solved,
                    Status::MaxIterations => S::MaxIterations,
                    Status::NumericalError => S::NumericalError,
                    Status::InvalidInput => S::InvalidInput,
                }
            }
        }

        impl Engine for Typed<$real, $n, { $n * ($n + 1) / 2 }> {
            fn interior_point(&self, limit: u32, crossover: Option<u32>, y: &[f64]) -> Run {
                use qpgen_runtime::$real::$d::interior_point as ipm;
                let mut rows = vec![ipm::RowState::ZERO; self.offsets.len()];
                let sol = ipm::project(&self.problem(), &self.ipm(limit, crossover), &mut rows, &array(y));
                Run {
                    x: sol.x.iter().map(|v| v.to_f64()).collect(),
                    status: Self::status(sol.status),
                    iterations: sol.iterations,
                }
            }

            fn start_factors(&self) -> Vec<Vec<f64>> {
                self.start_factors
                    .iter()
                    .map(|row| row.iter().map(|v| v.to_f64()).collect())
                    .collect()
            }

            fn active_set(&self, limit: u32, y: &[f64]) -> Run {
                let sol = qpgen_runtime::$real::$d::active_set(&self.problem(), limit, &array(y));
                Run {
                    x: sol.x.iter().map(|v| v.to_f64()).collect(),
                    status: Self::status(sol.status),
                    iterations: sol.iterations,
                }
            }

            fn most_violated(&self, z: &[f64]) -> (usize, f64) {
                let (index, v) = qpgen_runtime::$real::$d::most_violated(&self.problem(), &array(z));
                (index, v.to_f64())
            }

            fn make_feasible(&self, z: &mut [f64], status: Status, violation: Option<f64>) -> Status {
                let mut typed: [$real; $n] = array(z);
                let status = qpgen_runtime::$real::$d::make_feasible(
                    &self.problem(),
                    &mut typed,
                    Self::runtime_status(status),
                    violation.map(<$real>::from_f64),
                );
                for (o, v) in z.iter_mut().zip(typed) {
                    *o = v.to_f64();
                }
                Self::status(status)
            }

            fn crossover(
                &self,
                z: &mut [f64],
                (mag, first): (f64, (usize, f64)),
                active: &[usize],
                limit: u32,
            ) -> (Status, u32, Option<f64>) {
                let mut typed: [$real; $n] = array(z);
                let (status, iterations, last) = qpgen_runtime::$real::$d::crossover(
                    &self.problem(),
                    &mut typed,
                    (<$real>::from_f64(mag), (first.0, <$real>::from_f64(first.1))),
                    active,
                    limit,
                );
                for (o, v) in z.iter_mut().zip(typed) {
                    *o = v.to_f64();
                }
                (Self::status(status), iterations, last.map(Float::to_f64))
            }
        }
    )*};
}

engines!(f64: 1 => d1, 2 => d2, 3 => d3, 4 => d4, 5 => d5, 6 => d6, 7 => d7, 8 => d8,
    9 => d9, 10 => d10, 11 => d11, 12 => d12, 13 => d13, 14 => d14, 15 => d15, 16 => d16);
engines!(f32: 1 => d1, 2 => d2, 3 => d3, 4 => d4, 5 => d5, 6 => d6, 7 => d7, 8 => d8,
    9 => d9, 10 => d10, 11 => d11, 12 => d12, 13 => d13, 14 => d14, 15 => d15, 16 => d16);

/// The runtime instance for the solver constants `data`; `None` for more than
/// `qpgen_runtime::MAX_DIM` variables.
#[must_use]
pub fn engine(data: &SolverData) -> Option<Box<dyn Engine>> {
    macro_rules! pick {
        ($($n:literal),*) => {
            match (data.scalar, data.n) {
                $(
                    (Scalar::F64, $n) => Some(Box::new(
                        Typed::<f64, $n, { $n * ($n + 1) / 2 }>::new(data).with_start_factors(),
                    ) as Box<dyn Engine>),
                    (Scalar::F32, $n) => Some(Box::new(
                        Typed::<f32, $n, { $n * ($n + 1) / 2 }>::new(data).with_start_factors(),
                    ) as Box<dyn Engine>),
                )*
                _ => None,
            }
        };
    }
    pick!(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16)
}

/// The solver of [`SolverData`] run in-process, as the generated `project` (cold start) of a
/// method: the runtime instance of its scalar type and dimension, with its iteration limits.
#[derive(Clone)]
pub struct Runner {
    engine: Arc<dyn Engine>,
    max_iterations: u32,
    /// Limit of the interior-point method's crossover; `None` stops at the last iterate.
    crossover_iterations: Option<u32>,
}

impl Runner {
    /// The solver built from `data`; `None` for more than `qpgen_runtime::MAX_DIM` variables.
    #[must_use]
    pub fn new(data: &SolverData) -> Option<Self> {
        Some(Runner {
            engine: engine(data)?.into(),
            max_iterations: data.max_iterations,
            crossover_iterations: Some(active_set_iterations(data.n, data.m)),
        })
    }

    /// The same solver with another iteration limit (for accuracy studies).
    #[must_use]
    pub fn with_max_iterations(mut self, limit: u32) -> Self {
        self.max_iterations = limit;
        self
    }

    /// The same solver with the interior-point crossover off: a call that reaches the
    /// iteration limit returns its last iterate (made feasible), for accuracy studies of the
    /// Newton steps alone. The generated solvers always cross over.
    #[must_use]
    pub fn without_crossover(mut self) -> Self {
        self.crossover_iterations = None;
        self
    }

    /// Runs `method`'s `project` on `y`, rounded to the solver's type first (as `as` does);
    /// `None` for the explicit method, whose worst case is exact and needs no run.
    #[must_use]
    pub fn run(&self, method: Method, y: &[f64]) -> Option<Run> {
        match method {
            Method::ActiveSet => Some(self.engine.active_set(self.max_iterations, y)),
            Method::InteriorPoint => Some(self.engine.interior_point(
                self.max_iterations,
                self.crossover_iterations,
                y,
            )),
            Method::Explicit => None,
        }
    }
}

/// A table of constants, row by row.
pub type Table = Vec<Vec<f64>>;

/// The interior-point method's tables: the [`products`] of the rows' entries and the start
/// factors ([`Engine::start_factors`], computed by the runtime), each checked to be finite in
/// the solver's scalar (see [`check_table`]).
///
/// # Errors
/// A message naming the first entry that is not finite in the scalar, or saying that the
/// polytope has more variables than the runtime's instances (which compute the start factors).
pub fn ipm_tables(data: &SolverData) -> Result<(Table, Table), String> {
    let why = "the rows in solver coordinates are not representable in this scalar type";
    let p = products(data);
    check_table(data.scalar, "PRODUCTS", &p, why)?;
    let engine = engine(data).ok_or_else(|| {
        format!(
            "the interior-point method supports at most {} variables (the polytope has {})",
            qpgen_runtime::MAX_DIM,
            data.n
        )
    })?;
    let f = engine.start_factors();
    check_table(data.scalar, "START_FACTORS", &f, why)?;
    Ok((p, f))
}
