//! The scalar type of the kinematics: `f64` (validation, grids) or `f32` (the Cortex-M4F FPU).
//!
//! Every kinematics function is generic over [`Real`], which is nalgebra's [`RealField`] (its
//! `sin`, `atan2`, `sqrt`, ... come from `libm` in `no_std` builds) plus the numerical guards of
//! `spm-kinematics.md` as associated constants. The `f64` constants are the spec's values; the
//! `f32` ones are scaled to single precision (about `1e8` times the `f64` guards) so that the same
//! code runs on the controller. The inverse kinematics evaluates its `atan2`, `acos` and `hypot`
//! through [`Real::ik_atan2`], [`Real::ik_acos`] and [`Real::ik_hypot`]: libm's in `f64`, the fast
//! approximations of [`crate::approx`] in `f32` (the control step's arithmetic).

use nalgebra::RealField;

/// A real scalar for the SPM kinematics, with the numerical guards of the spec.
pub trait Real: RealField + Copy {
    /// IK: `rho_i = hypot(P_i, Q_i)` below this means `v_i` is parallel to `u_i` (spec Sec. 5, `1e-12`).
    const DEGENERATE_RHO: Self;
    /// IK: relative slack on `|K_i| <= rho_i` before a leg counts as unreachable (spec Sec. 5, `1e-12`).
    const REACH_SLACK: Self;
    /// FK: Newton stops when `max |r_i|` is below this (spec Sec. 6, `1e-13`).
    const FK_STOP: Self;
    /// FK: a final residual above this means no FK solution (spec Sec. 6, `1e-9`).
    const FK_ACCEPT: Self;
    /// Singularity guard: `min |B_ii|` or `|det A|` below this is singular (spec Secs. 6-7, `1e-9`).
    const SINGULAR_GUARD: Self;
    /// Collision model: a distance or hinge angle within this of its limit (radians) counts as
    /// reaching the limit, which is a collision (the conservative side). Exact ties occur on the
    /// spec's grid (`d_ED = t - 45 deg` on the diagonal `(t, t, t)`, so 25 deg at `t = 70`), and
    /// rounding would otherwise break them differently for cyclically permuted configurations.
    const ANGLE_TIE: Self;
    /// Continuation stages: residual below which a stage stops early (cheap, loose; the final
    /// stage iterates to [`Real::FK_STOP`]).
    const STAGE_STOP: Self;

    /// Converts an `f64` constant to this type (rounding for `f32`).
    fn lit(x: f64) -> Self {
        nalgebra::convert(x)
    }

    /// Converts to `f64` (exact for `f32` and `f64`).
    fn to_f64(self) -> f64;

    /// `atan2(self, x)` as the inverse kinematics computes it: libm's (the default, `f64`) or
    /// the fast [`approx::atan2`](crate::approx::atan2) (`f32`).
    fn ik_atan2(self, x: Self) -> Self {
        self.atan2(x)
    }

    /// `acos(self)` as the inverse kinematics computes it: libm's (the default, `f64`) or the
    /// fast [`approx::acos`](crate::approx::acos) (`f32`).
    fn ik_acos(self) -> Self {
        self.acos()
    }

    /// `hypot(self, y)` as the inverse kinematics computes it: libm's (the default, `f64`) or
    /// the fast [`approx::hypot`](crate::approx::hypot) (`f32`).
    fn ik_hypot(self, y: Self) -> Self {
        self.hypot(y)
    }

    /// Degrees to radians.
    fn deg(self) -> Self {
        self * Self::pi() / Self::lit(180.0)
    }

    /// Radians to degrees.
    fn to_deg(self) -> Self {
        self * Self::lit(180.0) / Self::pi()
    }
}

impl Real for f64 {
    const DEGENERATE_RHO: f64 = 1e-12;
    const REACH_SLACK: f64 = 1e-12;
    const FK_STOP: f64 = 1e-13;
    const FK_ACCEPT: f64 = 1e-9;
    const SINGULAR_GUARD: f64 = 1e-9;
    const STAGE_STOP: f64 = 1e-11;
    const ANGLE_TIE: f64 = 1e-9;

    fn to_f64(self) -> f64 {
        self
    }
}

impl Real for f32 {
    const DEGENERATE_RHO: f32 = 1e-6;
    const REACH_SLACK: f32 = 1e-6;
    const FK_STOP: f32 = 2e-7;
    const FK_ACCEPT: f32 = 1e-5;
    const SINGULAR_GUARD: f32 = 1e-5;
    const STAGE_STOP: f32 = 1e-6;
    const ANGLE_TIE: f32 = 2e-5;

    fn to_f64(self) -> f64 {
        f64::from(self)
    }

    fn ik_atan2(self, x: f32) -> f32 {
        crate::approx::atan2(self, x)
    }

    fn ik_acos(self) -> f32 {
        crate::approx::acos(self)
    }

    fn ik_hypot(self, y: f32) -> f32 {
        crate::approx::hypot(self, y)
    }
}
