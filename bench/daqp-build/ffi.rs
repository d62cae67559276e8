// The Rust side of `shim.c`'s C interface, declared once for both crates that link DAQP: the
// host benchmark (`bench/src/daqp.rs`, `f64`) and the QEMU benchmark
// (`firmware/examples/bench.rs`, `f32`, DAQP built with `DAQP_SINGLE_PRECISION`). The includer
// puts it in a module of its own, after `use core::ffi::{c_int, c_void};` and
// `type Float = ..;`, the C `c_float` of its DAQP build; it calls these only under
// `cfg(daqp)`, when its build script compiled DAQP.

extern "C" {
    /// Sets DAQP up for `a` (`m x n`, row-major), `b` (`m`) and weights `w` (`n`), with
    /// DAQP's default settings but `primal_tol` when that is positive; NULL on failure, with
    /// DAQP's setup flag in `flag`.
    pub fn qpgen_daqp_setup(
        n: c_int,
        m: c_int,
        a: *const Float,
        b: *const Float,
        w: *const Float,
        primal_tol: Float,
        flag: *mut c_int,
    ) -> *mut c_void;
    /// As `qpgen_daqp_setup`, with `ms` simple bounds on `x_0 .. x_ms` ahead of the rows,
    /// given per query by `qpgen_daqp_project_bounds`.
    #[allow(clippy::too_many_arguments)]
    pub fn qpgen_daqp_setup_bounded(
        n: c_int,
        ms: c_int,
        m: c_int,
        a: *const Float,
        b: *const Float,
        w: *const Float,
        primal_tol: Float,
        flag: *mut c_int,
    ) -> *mut c_void;
    /// Projects `y` (`n`) into `x` (`n`), from the previous working set when `warm` is
    /// nonzero; returns DAQP's exit flag (`EXIT_OPTIMAL` when it solved).
    pub fn qpgen_daqp_project(
        handle: *mut c_void,
        y: *const Float,
        x: *mut Float,
        warm: c_int,
        iterations: *mut c_int,
    ) -> c_int;
    /// `qpgen_daqp_project` with the simple bounds `lo`, `hi` (`ms` each) set first.
    pub fn qpgen_daqp_project_bounds(
        handle: *mut c_void,
        y: *const Float,
        lo: *const Float,
        hi: *const Float,
        x: *mut Float,
        warm: c_int,
        iterations: *mut c_int,
    ) -> c_int;
    /// Frees a handle.
    pub fn qpgen_daqp_free(handle: *mut c_void);
}

/// DAQP's exit flag for an optimal solution (`DAQP_EXIT_OPTIMAL` in its `constants.h`).
pub const EXIT_OPTIMAL: c_int = 1;
