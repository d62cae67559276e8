//! The algorithms behind one object for any scalar type and dimension, for the generator's
//! in-process runs (the worst-case search, `qpgen check`, the tests): [`new_f64`] and
//! [`new_f32`] pick the instance of a polytope's dimension and fill it with its constants.
//!
//! This module (feature `engine`) needs `alloc`; the algorithm files the generator embeds do
//! not use it. It lives here, not in the generator, so that the 32 instances are compiled once
//! for every crate that runs them.

use alloc::boxed::Box;
use alloc::vec::Vec;

pub use crate::status::Status;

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

/// A polytope's constants in `f64`, rounded to the instance's type on the way in (as `as`
/// does): the fields of the runtime's `Problem` and `interior_point::Ipm`.
#[derive(Clone, Copy, Debug)]
pub struct Tables<'a> {
    /// `Problem::safe_point`.
    pub safe_point: &'a [f64],
    /// `Problem::weights`: `(sqrt(W), 1 / sqrt(W))`.
    pub weights: Option<(&'a [f64], &'a [f64])>,
    /// `Problem::normals`.
    pub normals: &'a [Vec<f64>],
    /// `Problem::offsets`.
    pub offsets: &'a [f64],
    /// `Problem::scale`.
    pub scale: f64,
    /// `Problem::tol_rel`.
    pub tol_rel: f64,
    /// `Problem::noise_rel`.
    pub noise_rel: f64,
    /// `Problem::tol_dep_sq`.
    pub tol_dep_sq: f64,
    /// `Problem::input_limit`.
    pub input_limit: f64,
    /// `Problem::feas_tol`.
    pub feas_tol: f64,
    /// `Problem::pullback`.
    pub pullback: f64,
    /// `Ipm::products`.
    pub products: &'a [Vec<f64>],
    /// The rows of `project_with`, for a solver with runtime rows.
    pub runtime: Option<RuntimeTables<'a>>,
    /// The other constants of `Ipm`.
    pub ipm: IpmConstants,
}

/// The tables of `project_with`: every row (the fixed ones first, as `Tables::normals`), the
/// default offsets, the fields of the runtime's `Runtime` and the interior-point method's
/// tables of every row (the start factors are computed by the instance).
#[derive(Clone, Copy, Debug)]
pub struct RuntimeTables<'a> {
    /// Every row in solver coordinates.
    pub normals: &'a [Vec<f64>],
    /// Their default offsets.
    pub offsets: &'a [f64],
    /// `Ipm::products` of every row.
    pub products: &'a [Vec<f64>],
    /// `Ipm::inv_m` of every row: `1 / normals.len()`.
    pub inv_m: f64,
    /// `Runtime::scale`.
    pub scale: &'a [f64],
    /// `Runtime::shift`.
    pub shift: &'a [f64],
    /// `Runtime::lp_limit`.
    pub lp_limit: u32,
    /// Whether the last `2 n` rows are a rate box.
    pub rate_box: bool,
}

/// The constants of the interior-point method's `Ipm` (the iteration limits are arguments of
/// [`Engine::interior_point`]; the start factors are computed by the instance).
#[derive(Clone, Copy, Debug)]
#[allow(missing_docs)]
pub struct IpmConstants {
    pub inv_m: f64,
    pub tol_primal: f64,
    pub tol_dual: f64,
    pub tol_gap: f64,
    pub eta: f64,
    pub step_limit: f64,
    pub floor: f64,
    pub pivot_min: f64,
    pub polish_tol: f64,
    pub polish_dual_tol: f64,
    pub guess_ratio: f64,
    pub polish_max_rows: usize,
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
    /// `active`: see [`crate::f64::d1::crossover`].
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
    /// `project_with` from a cold start, at most `limit` iterations: `b` holds the runtime
    /// rows' right-hand sides and `rate` the box's centre and half-widths (ignored without a
    /// box). Without runtime rows, the fixed projection.
    fn project_with(&self, limit: u32, y: &[f64], b: &[f64], rate: Option<(&[f64], &[f64])>)
        -> Run;
    /// The interior-point method's `project_with`, at most `limit` Newton steps and a
    /// crossover of at most `crossover` iterations per solve (`None`: the last iterate), with
    /// `b` and `rate` as for [`Engine::project_with`]. Without runtime rows, the fixed
    /// projection.
    fn interior_point_with(
        &self,
        limit: u32,
        crossover: Option<u32>,
        y: &[f64],
        b: &[f64],
        rate: Option<(&[f64], &[f64])>,
    ) -> Run;
    /// The interior-point method's factors of `I + N^T N` (row-major, `L` below the diagonal,
    /// `D` on it), computed in the solver's type: the generated `START_FACTORS`.
    fn start_factors(&self) -> Vec<Vec<f64>>;
    /// The same factors for every row of `project_with` (the generated `START_FACTORS_WITH`);
    /// `None` without runtime rows.
    fn start_factors_with(&self) -> Option<Vec<Vec<f64>>>;
}

macro_rules! select {
    ($(#[$doc:meta])* $name:ident, $scalar:ident: $($n:literal => $d:ident),*) => {
        $(#[$doc])*
        #[must_use]
        pub fn $name(tables: &Tables<'_>) -> Option<Box<dyn Engine>> {
            match tables.safe_point.len() {
                $($n => Some(Box::new(crate::$scalar::$d::engine::Instance::new(tables))),)*
                _ => None,
            }
        }
    };
}

select!(
    /// The `f64` instance for `tables`' dimension; `None` beyond [`crate::MAX_DIM`] variables.
    new_f64, f64: 1 => d1, 2 => d2, 3 => d3, 4 => d4, 5 => d5, 6 => d6, 7 => d7, 8 => d8,
    9 => d9, 10 => d10, 11 => d11, 12 => d12, 13 => d13, 14 => d14, 15 => d15, 16 => d16
);
select!(
    /// The `f32` instance for `tables`' dimension; `None` beyond [`crate::MAX_DIM`] variables.
    new_f32, f32: 1 => d1, 2 => d2, 3 => d3, 4 => d4, 5 => d5, 6 => d6, 7 => d7, 8 => d8,
    9 => d9, 10 => d10, 11 => d11, 12 => d12, 13 => d13, 14 => d14, 15 => d15, 16 => d16
);

/// The instance of one scalar type and dimension: its module's items are in scope.
macro_rules! instance_engine {
    () => {
        /// The in-process engine of this scalar type and dimension (see [`crate::engine`]).
        #[cfg(feature = "engine")]
        pub mod engine {
            #[allow(clippy::wildcard_imports)]
            use super::*;
            use crate::engine::{Run, Tables};
            use alloc::vec::Vec;

            #[allow(clippy::cast_possible_truncation, clippy::unnecessary_cast)]
            fn real(v: f64) -> Real {
                v as Real
            }

            fn array(v: &[f64]) -> [Real; N_VARS] {
                let mut out = [0.0; N_VARS];
                for (o, x) in out.iter_mut().zip(v) {
                    *o = real(*x);
                }
                out
            }

            fn widen(x: &[Real]) -> Vec<f64> {
                x.iter().map(|&v| f64::from(v)).collect()
            }

            /// A polytope's constants in this instance's type.
            pub struct Instance {
                safe_point: [Real; N_VARS],
                weights: Option<Weights>,
                normals: Vec<[Real; N_VARS]>,
                offsets: Vec<Real>,
                /// `scale, tol_rel, noise_rel, tol_dep_sq, input_limit, feas_tol, pullback`.
                constants: [Real; 7],
                products: Vec<[Real; interior_point::N_PAIRS]>,
                start_factors: [[Real; N_VARS]; N_VARS],
                ipm: crate::engine::IpmConstants,
                runtime: Option<RuntimeInstance>,
            }

            /// The tables of `project_with` in this instance's type.
            struct RuntimeInstance {
                normals: Vec<[Real; N_VARS]>,
                offsets: Vec<Real>,
                products: Vec<[Real; interior_point::N_PAIRS]>,
                start_factors: [[Real; N_VARS]; N_VARS],
                inv_m: Real,
                scale: Vec<Real>,
                shift: Vec<Real>,
                lp_limit: u32,
                rate_box: bool,
            }

            /// The interior-point method's products of each row, in `Real`.
            fn typed_products(rows: &[Vec<f64>]) -> Vec<[Real; interior_point::N_PAIRS]> {
                rows.iter()
                    .map(|row| {
                        let mut out = [0.0; interior_point::N_PAIRS];
                        for (o, x) in out.iter_mut().zip(row) {
                            *o = real(*x);
                        }
                        out
                    })
                    .collect()
            }

            impl Instance {
                /// The constants of `tables`, rounded to `Real`; the start factors computed.
                #[must_use]
                pub fn new(t: &Tables<'_>) -> Self {
                    let pivot_min = real(t.ipm.pivot_min);
                    let products = typed_products(t.products);
                    let start_factors = interior_point::start_factors(&products, pivot_min);
                    Instance {
                        safe_point: array(t.safe_point),
                        weights: t.weights.map(|(sqrt, inv_sqrt)| Weights {
                            sqrt: array(sqrt),
                            inv_sqrt: array(inv_sqrt),
                        }),
                        normals: t.normals.iter().map(|row| array(row)).collect(),
                        offsets: t.offsets.iter().map(|&v| real(v)).collect(),
                        constants: [
                            t.scale,
                            t.tol_rel,
                            t.noise_rel,
                            t.tol_dep_sq,
                            t.input_limit,
                            t.feas_tol,
                            t.pullback,
                        ]
                        .map(real),
                        products,
                        start_factors,
                        ipm: t.ipm,
                        runtime: t.runtime.map(|r| {
                            let products = typed_products(r.products);
                            let start_factors = interior_point::start_factors(&products, pivot_min);
                            RuntimeInstance {
                            normals: r.normals.iter().map(|row| array(row)).collect(),
                            offsets: r.offsets.iter().map(|&v| real(v)).collect(),
                            products,
                            start_factors,
                            inv_m: real(r.inv_m),
                            scale: r.scale.iter().map(|&v| real(v)).collect(),
                            shift: r.shift.iter().map(|&v| real(v)).collect(),
                            lp_limit: r.lp_limit,
                            rate_box: r.rate_box,
                        }}),
                    }
                }

                fn problem(&self) -> Problem<'_> {
                    let [scale, tol_rel, noise_rel, tol_dep_sq, input_limit, feas_tol, pullback] =
                        self.constants;
                    Problem {
                        safe_point: self.safe_point,
                        weights: self.weights,
                        normals: &self.normals,
                        offsets: &self.offsets,
                        scale,
                        tol_rel,
                        noise_rel,
                        tol_dep_sq,
                        input_limit,
                        feas_tol,
                        pullback,
                        axis_box: false,
                    }
                }

                fn ipm(&self, limit: u32, crossover: Option<u32>) -> interior_point::Ipm<'_> {
                    let c = &self.ipm;
                    interior_point::Ipm {
                        products: &self.products,
                        start_factors: self.start_factors,
                        inv_m: real(c.inv_m),
                        max_iterations: limit,
                        crossover_iterations: crossover,
                        tol_primal: real(c.tol_primal),
                        tol_dual: real(c.tol_dual),
                        tol_gap: real(c.tol_gap),
                        eta: real(c.eta),
                        step_limit: real(c.step_limit),
                        floor: real(c.floor),
                        pivot_min: real(c.pivot_min),
                        polish_tol: real(c.polish_tol),
                        polish_dual_tol: real(c.polish_dual_tol),
                        guess_ratio: real(c.guess_ratio),
                        polish_max_rows: c.polish_max_rows,
                    }
                }
            }

            impl crate::engine::Engine for Instance {
                fn active_set(&self, limit: u32, y: &[f64]) -> Run {
                    let sol = super::active_set(&self.problem(), limit, &array(y));
                    Run {
                        x: widen(&sol.x),
                        status: sol.status,
                        iterations: sol.iterations,
                    }
                }

                fn most_violated(&self, z: &[f64]) -> (usize, f64) {
                    let (index, v) = super::most_violated(&self.problem(), &array(z));
                    (index, f64::from(v))
                }

                fn make_feasible(&self, z: &mut [f64], s: Status, violation: Option<f64>) -> Status {
                    let mut typed = array(z);
                    let result = super::make_feasible(
                        &self.problem(),
                        &mut typed,
                        s,
                        violation.map(real),
                    );
                    for (o, v) in z.iter_mut().zip(typed) {
                        *o = f64::from(v);
                    }
                    result
                }

                fn crossover(
                    &self,
                    z: &mut [f64],
                    (mag, first): (f64, (usize, f64)),
                    active: &[usize],
                    limit: u32,
                ) -> (Status, u32, Option<f64>) {
                    let mut typed = array(z);
                    let (s, iterations, last) = super::crossover(
                        &self.problem(),
                        &mut typed,
                        (real(mag), (first.0, real(first.1))),
                        active,
                        limit,
                    );
                    for (o, v) in z.iter_mut().zip(typed) {
                        *o = f64::from(v);
                    }
                    (s, iterations, last.map(f64::from))
                }

                fn interior_point(&self, limit: u32, crossover: Option<u32>, y: &[f64]) -> Run {
                    let mut rows = alloc::vec![interior_point::RowState::ZERO; self.offsets.len()];
                    let sol = interior_point::project(
                        &self.problem(),
                        &self.ipm(limit, crossover),
                        &mut rows,
                        &array(y),
                    );
                    Run {
                        x: widen(&sol.x),
                        status: sol.status,
                        iterations: sol.iterations,
                    }
                }

                fn project_with(
                    &self,
                    limit: u32,
                    y: &[f64],
                    b: &[f64],
                    rate: Option<(&[f64], &[f64])>,
                ) -> Run {
                    let Some(r) = &self.runtime else {
                        return self.active_set(limit, y);
                    };
                    self.with_parameters(r, y, b, rate, |problem, runtime, y, b, rate, offsets| {
                        Solver::new().project_with_on(problem, runtime, limit, y, b, rate, offsets)
                    })
                }

                fn interior_point_with(
                    &self,
                    limit: u32,
                    crossover: Option<u32>,
                    y: &[f64],
                    b: &[f64],
                    rate: Option<(&[f64], &[f64])>,
                ) -> Run {
                    let Some(r) = &self.runtime else {
                        return self.interior_point(limit, crossover, y);
                    };
                    let ipm = interior_point::Ipm {
                        products: &r.products,
                        start_factors: r.start_factors,
                        inv_m: r.inv_m,
                        ..self.ipm(limit, crossover)
                    };
                    let mut rows = alloc::vec![interior_point::RowState::ZERO; r.offsets.len()];
                    self.with_parameters(r, y, b, rate, |problem, runtime, y, b, rate, offsets| {
                        interior_point::project_with(
                            problem, &ipm, &mut rows, runtime, y, b, rate, offsets,
                        )
                    })
                }

                fn start_factors(&self) -> Vec<Vec<f64>> {
                    self.start_factors.iter().map(|row| widen(row)).collect()
                }

                fn start_factors_with(&self) -> Option<Vec<Vec<f64>>> {
                    let r = self.runtime.as_ref()?;
                    Some(r.start_factors.iter().map(|row| widen(row)).collect())
                }
            }

            impl Instance {
                /// Runs `call` on the arguments of a `project_with` call in this instance's type:
                /// every row, the runtime rows, the point, the parameters (`rate` ignored without
                /// a box) and the offsets to fill.
                fn with_parameters(
                    &self,
                    r: &RuntimeInstance,
                    y: &[f64],
                    b: &[f64],
                    rate: Option<(&[f64], &[f64])>,
                    call: impl FnOnce(
                        &Problem<'_>,
                        &Runtime<'_>,
                        &[Real; N_VARS],
                        &[Real],
                        Option<(&[Real; N_VARS], &[Real; N_VARS])>,
                        &mut [Real],
                    ) -> Solution,
                ) -> Run {
                    let problem = Problem {
                        normals: &r.normals,
                        offsets: &r.offsets,
                        ..self.problem()
                    };
                    let runtime = Runtime {
                        fixed: self.offsets.len(),
                        scale: &r.scale,
                        shift: &r.shift,
                        lp_limit: r.lp_limit,
                    };
                    let b: Vec<Real> = b.iter().map(|&v| real(v)).collect();
                    let rate = rate.map(|(c, d)| (array(c), array(d)));
                    let rate = if r.rate_box { rate.as_ref().map(|(c, d)| (c, d)) } else { None };
                    let mut offsets = r.offsets.clone();
                    let sol = call(&problem, &runtime, &array(y), &b, rate, &mut offsets);
                    Run {
                        x: widen(&sol.x),
                        status: sol.status,
                        iterations: sol.iterations,
                    }
                }
            }
        }
    };
}
