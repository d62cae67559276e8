//! The generated solvers' algorithms, run in-process on a polytope's constants.
//!
//! The algorithms are written once, in the `qpgen-runtime` crate: the generator embeds that
//! source in every generated module, and this module runs the same source, compiled in
//! `qpgen-runtime` (its `engine` module), on the same constants ([`SolverData`]). On the same input both return the same
//! status, iteration count and output bits, by construction; the tests crate checks it on a
//! sample of queries against the committed modules.
//!
//! `qpgen-runtime` instantiates its algorithms for each scalar type and for
//! `1..=qpgen_runtime::MAX_DIM` variables; [`engine`] picks the instance of a polytope. The
//! instances are compiled there, once, rather than in every crate that runs them.

use std::sync::Arc;

pub use qpgen_runtime::engine::{Engine, Run, Status};
use qpgen_runtime::engine::{IpmConstants, RuntimeTables, Tables};

use super::solver_data::{
    active_set_iterations, check_table, inv_rows, polish_max_rows, products, products_of,
    IpmParams, SolverData,
};
use crate::options::{Method, Scalar};

/// The factor of the pull-back into the polytope: 16 units of rounding below 1.
#[must_use]
pub fn pullback(scalar: Scalar) -> f64 {
    match scalar {
        Scalar::F32 => 1.0 - 16.0 * f64::from(f32::EPSILON),
        Scalar::F64 => 1.0 - 16.0 * f64::EPSILON,
    }
}

/// The runtime instance for the solver constants `data`; `None` for more than
/// `qpgen_runtime::MAX_DIM` variables.
#[must_use]
pub fn engine(data: &SolverData) -> Option<Box<dyn Engine>> {
    let p = IpmParams::for_scalar(data.scalar);
    let products = products(data);
    let (all_normals, all_offsets) = data.all_rows();
    let scale: Vec<f64> = data.runtime.iter().map(|r| r.scale).collect();
    let shift: Vec<f64> = data.runtime.iter().map(|r| r.shift).collect();
    let all_products = products_of(data.scalar, &all_normals);
    let runtime = data.has_runtime_rows().then_some(RuntimeTables {
        normals: &all_normals,
        offsets: &all_offsets,
        products: &all_products,
        inv_m: inv_rows(data.scalar, all_normals.len()),
        scale: &scale,
        shift: &shift,
        lp_limit: data.lp_iterations,
        rate_box: data.rate_box.is_some(),
    });
    let tables = Tables {
        safe_point: &data.center,
        weights: data.sqrt_w.as_deref().zip(data.inv_sqrt_w.as_deref()),
        normals: &data.normals,
        offsets: &data.offsets,
        scale: data.scale,
        tol_rel: data.tol_rel,
        noise_rel: data.noise_rel,
        tol_dep_sq: data.tol_dep_sq,
        input_limit: data.input_limit,
        feas_tol: data.feas_tol,
        pullback: pullback(data.scalar),
        products: &products,
        runtime,
        ipm: IpmConstants {
            inv_m: inv_rows(data.scalar, data.m),
            tol_primal: p.tol_primal,
            tol_dual: p.tol_dual,
            tol_gap: p.tol_gap,
            eta: p.eta,
            step_limit: p.step_limit,
            floor: p.floor,
            pivot_min: p.pivot_min,
            polish_tol: p.polish_primal,
            polish_dual_tol: p.polish_dual,
            guess_ratio: p.guess_ratio,
            polish_max_rows: polish_max_rows(data.n),
        },
    };
    match data.scalar {
        Scalar::F64 => qpgen_runtime::engine::new_f64(&tables),
        Scalar::F32 => qpgen_runtime::engine::new_f32(&tables),
    }
}

/// The solver of [`SolverData`] run in-process, as the generated `project` (cold start) of a
/// method: the runtime instance of its scalar type and dimension, with its iteration limits.
#[derive(Clone)]
pub struct Runner {
    engine: Arc<dyn Engine>,
    max_iterations: u32,
    /// Limit of the interior-point method's crossover; `None` stops at the last iterate.
    crossover_iterations: Option<u32>,
    /// The same for `project_with`, whose crossover counts every row (see
    /// [`crossover_with_iterations`]).
    crossover_with: Option<u32>,
}

/// Iteration limit of the interior-point method's crossover in `project_with`: the active-set
/// solver's default limit for every row (the generated `CROSSOVER_ITERATIONS_WITH`).
#[must_use]
pub fn crossover_with_iterations(data: &SolverData) -> u32 {
    active_set_iterations(data.n, data.all_rows().0.len())
}

impl Runner {
    /// The solver built from `data`; `None` for more than `qpgen_runtime::MAX_DIM` variables.
    #[must_use]
    pub fn new(data: &SolverData) -> Option<Self> {
        Some(Runner {
            engine: engine(data)?.into(),
            max_iterations: data.max_iterations,
            crossover_iterations: Some(active_set_iterations(data.n, data.m)),
            crossover_with: Some(crossover_with_iterations(data)),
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
        self.crossover_with = None;
        self
    }

    /// Runs the active-set method's `project_with` (cold start) on `y` with the runtime
    /// right-hand sides `b` and the rate box `rate` (centre, half-widths), rounded to the
    /// solver's type first.
    #[must_use]
    pub fn run_with(&self, y: &[f64], b: &[f64], rate: Option<(&[f64], &[f64])>) -> Run {
        self.engine.project_with(self.max_iterations, y, b, rate)
    }

    /// Runs `method`'s `project_with` as [`Runner::run_with`]; `None` for the explicit method,
    /// which has none.
    #[must_use]
    pub fn run_with_method(
        &self,
        method: Method,
        y: &[f64],
        b: &[f64],
        rate: Option<(&[f64], &[f64])>,
    ) -> Option<Run> {
        match method {
            Method::ActiveSet => Some(self.run_with(y, b, rate)),
            Method::InteriorPoint => Some(self.engine.interior_point_with(
                self.max_iterations,
                self.crossover_with,
                y,
                b,
                rate,
            )),
            Method::Explicit => None,
        }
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
    let f = ipm_engine(data)?.start_factors();
    check_table(data.scalar, "START_FACTORS", &f, why)?;
    Ok((p, f))
}

/// [`ipm_tables`] for every row of `project_with` (the generated `PRODUCTS_WITH` and
/// `START_FACTORS_WITH`); `Ok(None)` without runtime rows.
///
/// # Errors
/// As [`ipm_tables`].
pub fn ipm_tables_with(data: &SolverData) -> Result<Option<(Table, Table)>, String> {
    if !data.has_runtime_rows() {
        return Ok(None);
    }
    let why = "the rows in solver coordinates are not representable in this scalar type";
    let p = products_of(data.scalar, &data.all_rows().0);
    check_table(data.scalar, "PRODUCTS_WITH", &p, why)?;
    let Some(f) = ipm_engine(data)?.start_factors_with() else {
        return Ok(None);
    };
    check_table(data.scalar, "START_FACTORS_WITH", &f, why)?;
    Ok(Some((p, f)))
}

/// The engine that computes the interior-point method's start factors.
fn ipm_engine(data: &SolverData) -> Result<Box<dyn Engine>, String> {
    engine(data).ok_or_else(|| {
        format!(
            "the interior-point method supports at most {} variables (the polytope has {})",
            qpgen_runtime::MAX_DIM,
            data.n
        )
    })
}
