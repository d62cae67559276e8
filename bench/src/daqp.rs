//! DAQP 0.11 (D. Arnström's dual active-set QP solver, C) as a reference solver.
//!
//! `build.rs` (through `qpgen-daqp-build`) fetches DAQP's C sources (or takes them from `QPGEN_DAQP_SRC`), compiles them
//! at `-O3` with our C interface `bench/daqp-build/shim.c` and sets `cfg(daqp)`. That interface
//! (declared for Rust once, in `bench/daqp-build/ffi.rs`) hands out one opaque pointer, so no
//! DAQP struct layout is mirrored in Rust. Without `cfg(daqp)`, [`Daqp::new`] returns the reason the build script gave.
//!
//! The problem is `min 1/2 x' W x - (W y)' x  s.t.  A x <= b` (lower bounds `-inf`), set up
//! once per polytope; a query writes `f = -W y`, updates the part of DAQP's LDP that depends
//! on `f`, and solves, from an empty working set ([`Start::Cold`]) or from the previous
//! solve's ([`Start::Warm`]).

use super::Polytope;

/// Where the working set of a solve starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Start {
    /// Empty (every row inactive).
    Cold,
    /// The working set, and its factorisation, that the previous solve ended with.
    Warm,
}

/// What the build script said: where DAQP came from, or why it was skipped.
pub(super) const BUILD_NOTE: &str = env!("QPGEN_DAQP_BUILD");

/// DAQP's feasibility tolerance (`primal_tol`) in the per-polytope tables and in the second
/// DAQP row of the method comparison. Its default, 1e-6, lets DAQP return a point that
/// violates a row by up to 1e-6 (a few 1e-6 from the projection, measured); the generated
/// active-set solvers' `FEAS_TOL` is 3.8e-10 on hull28 and their points are within about
/// 1e-12 of the projection. With 1e-10 DAQP meets about the same bound.
pub(super) const TIGHT_PRIMAL_TOL: f64 = 1e-10;

pub(super) use ffi::EXIT_OPTIMAL;

/// Name of a DAQP exit flag (`DAQP_EXIT_*` in DAQP's `constants.h`).
pub(super) fn flag_name(flag: i32) -> String {
    match flag {
        5 => "feasible".into(),
        4 => "optimal inexact".into(),
        3 => "constrained point".into(),
        2 => "soft optimal".into(),
        1 => "optimal".into(),
        -1 => "infeasible".into(),
        -2 => "cycle".into(),
        -3 => "unbounded".into(),
        -4 => "iteration limit".into(),
        -5 => "nonconvex".into(),
        -6 => "overdetermined initial".into(),
        -7 => "time limit".into(),
        -8 => "unsupported".into(),
        other => format!("flag {other}"),
    }
}

/// The C interface of `bench/daqp-build/shim.c` (`c_float` is `double`).
#[allow(unsafe_code, dead_code)]
mod ffi {
    use core::ffi::{c_int, c_void};
    type Float = f64;
    include!(concat!(env!("CARGO_MANIFEST_DIR"), "/daqp-build/ffi.rs"));
}

/// DAQP set up for one polytope.
pub(super) struct Daqp {
    /// The handle of `qpgen_daqp_setup`, never null.
    #[cfg(daqp)]
    handle: core::ptr::NonNull<core::ffi::c_void>,
    /// Without DAQP there is no value of this type.
    #[cfg(not(daqp))]
    never: core::convert::Infallible,
    /// Number of variables.
    n: usize,
}

impl Daqp {
    /// Sets DAQP up for `p` (`H = W`, the rows `A`, upper bounds `b`, lower bounds `-inf`),
    /// with DAQP's default settings, but its feasibility tolerance `primal_tol` when given
    /// (the default, 1e-6, accepts a point that violates a row by up to that). With `bounds`,
    /// a box on every variable comes first, its bounds given per query ([`Daqp::project_bounds`]).
    #[cfg(daqp)]
    #[allow(unsafe_code)]
    pub(super) fn new(p: &Polytope, primal_tol: Option<f64>) -> Result<Daqp, String> {
        Self::setup(p, primal_tol, false)
    }

    /// [`Daqp::new`] with a box on every variable whose bounds each query gives
    /// (DAQP's simple bounds, the way DAQP takes bounds at run time).
    #[cfg(daqp)]
    pub(super) fn with_box(p: &Polytope, primal_tol: Option<f64>) -> Result<Daqp, String> {
        Self::setup(p, primal_tol, true)
    }

    #[cfg(daqp)]
    #[allow(unsafe_code)]
    fn setup(p: &Polytope, primal_tol: Option<f64>, bounds: bool) -> Result<Daqp, String> {
        let n = p.n;
        let m = p.a.len();
        assert!(p.a.iter().all(|r| r.len() == n) && p.b.len() == m && p.weights.len() == n);
        let a: Vec<f64> = p.a.iter().flatten().copied().collect();
        let dims = (i32::try_from(n), i32::try_from(m));
        let (Ok(nc), Ok(mc)) = dims else {
            return Err("dimensions too large for C int".into());
        };
        let mut flag = 0;
        // SAFETY: `a` holds `m * n` values, `b` `m` and the weights `n`, as the interface
        // reads them; it copies them, so they need not outlive the call; `flag` is a valid
        // place for one int.
        let raw = unsafe {
            ffi::qpgen_daqp_setup_bounded(
                nc,
                if bounds { nc } else { 0 },
                mc,
                a.as_ptr(),
                p.b.as_ptr(),
                p.weights.as_ptr(),
                primal_tol.unwrap_or(0.0),
                &mut flag,
            )
        };
        match core::ptr::NonNull::new(raw) {
            Some(handle) => Ok(Daqp { handle, n }),
            None => Err(format!("setup failed (flag {flag})")),
        }
    }

    /// Without DAQP: the reason the build script gave.
    #[cfg(not(daqp))]
    pub(super) fn new(_p: &Polytope, _primal_tol: Option<f64>) -> Result<Daqp, String> {
        Err(BUILD_NOTE.to_owned())
    }

    /// Without DAQP: the reason the build script gave.
    #[cfg(not(daqp))]
    pub(super) fn with_box(_p: &Polytope, _primal_tol: Option<f64>) -> Result<Daqp, String> {
        Err(BUILD_NOTE.to_owned())
    }

    /// [`Daqp::project`] with the box of [`Daqp::with_box`] set to `lo <= x <= hi` first.
    #[cfg(daqp)]
    #[allow(unsafe_code)]
    #[inline]
    pub(super) fn project_bounds(
        &mut self,
        y: &[f64],
        (lo, hi): (&[f64], &[f64]),
        x: &mut [f64],
        start: Start,
    ) -> (i32, u32) {
        assert!(y.len() == self.n && x.len() == self.n && lo.len() == self.n && hi.len() == self.n);
        let mut iterations = 0;
        // SAFETY: as in `project`; `lo` and `hi` hold `n` values, read during the call only.
        let flag = unsafe {
            ffi::qpgen_daqp_project_bounds(
                self.handle.as_ptr(),
                y.as_ptr(),
                lo.as_ptr(),
                hi.as_ptr(),
                x.as_mut_ptr(),
                i32::from(start == Start::Warm),
                &mut iterations,
            )
        };
        (flag, u32::try_from(iterations).unwrap_or(0))
    }

    /// Without DAQP there is no solver to call.
    #[cfg(not(daqp))]
    pub(super) fn project_bounds(
        &mut self,
        _y: &[f64],
        _bounds: (&[f64], &[f64]),
        _x: &mut [f64],
        _start: Start,
    ) -> (i32, u32) {
        match self.never {}
    }

    /// Projects `y` into `x` (both of length `n`); returns DAQP's exit flag
    /// ([`EXIT_OPTIMAL`] when it solved) and its iterations.
    #[cfg(daqp)]
    #[allow(unsafe_code)]
    #[inline]
    pub(super) fn project(&mut self, y: &[f64], x: &mut [f64], start: Start) -> (i32, u32) {
        assert!(y.len() == self.n && x.len() == self.n);
        let mut iterations = 0;
        // SAFETY: the handle is live (freed only in `drop`) and `&mut self` makes this its
        // only user; `y` and `x` hold `n` values, as the interface reads and writes them,
        // and are not kept after the call.
        let flag = unsafe {
            ffi::qpgen_daqp_project(
                self.handle.as_ptr(),
                y.as_ptr(),
                x.as_mut_ptr(),
                i32::from(start == Start::Warm),
                &mut iterations,
            )
        };
        (flag, u32::try_from(iterations).unwrap_or(0))
    }

    /// Without DAQP there is no solver to call.
    #[cfg(not(daqp))]
    pub(super) fn project(&mut self, _y: &[f64], _x: &mut [f64], _start: Start) -> (i32, u32) {
        let _ = self.n;
        match self.never {}
    }
}

#[cfg(daqp)]
impl Drop for Daqp {
    #[allow(unsafe_code)]
    fn drop(&mut self) {
        // SAFETY: the handle came from `qpgen_daqp_setup` and is freed once, here.
        unsafe { ffi::qpgen_daqp_free(self.handle.as_ptr()) }
    }
}
