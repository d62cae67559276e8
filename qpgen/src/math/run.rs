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

use super::solver_data::SolverData;
use crate::options::Scalar;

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
}

/// The constants of [`SolverData`] in the solver's type, shaped for a runtime instance.
struct Typed<R, const N: usize> {
    safe_point: [R; N],
    weights: Option<([R; N], [R; N])>,
    normals: Vec<[R; N]>,
    offsets: Vec<R>,
    /// `scale, tol_rel, noise_rel, tol_dep_sq, input_limit, feas_tol, pullback`.
    constants: [R; 7],
}

fn array<R: Float, const N: usize>(v: &[f64]) -> [R; N] {
    let mut out = [R::ZERO; N];
    for (o, x) in out.iter_mut().zip(v) {
        *o = R::from_f64(*x);
    }
    out
}

impl<R: Float, const N: usize> Typed<R, N> {
    fn new(data: &SolverData) -> Self {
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
        impl Typed<$real, $n> {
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

        impl Engine for Typed<$real, $n> {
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
                    (Scalar::F64, $n) => Some(Box::new(Typed::<f64, $n>::new(data)) as Box<dyn Engine>),
                    (Scalar::F32, $n) => Some(Box::new(Typed::<f32, $n>::new(data)) as Box<dyn Engine>),
                )*
                _ => None,
            }
        };
    }
    pick!(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16)
}
