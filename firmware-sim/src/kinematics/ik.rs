//! Inverse kinematics, leg by leg, in a fixed working mode (spec Sec. 5).

use nalgebra::{UnitQuaternion, Vector3};

use super::geometry::{wrap_around, zip3, Leg, Spm};
use crate::real::Real;

/// Why the inverse kinematics has no solution. Legs are numbered 1, 2, 3 as in the spec.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IkError {
    /// The platform axis `v_i` is out of reach of leg `i`: `|K_i| > hypot(P_i, Q_i)`.
    Unreachable(u8),
    /// `v_i` is parallel to `u_i`: every `theta_i` satisfies the leg's constraint.
    Degenerate(u8),
    /// The orientation had a NaN or infinite component.
    NonFinite,
}

impl core::fmt::Display for IkError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Unreachable(leg) => write!(f, "orientation out of reach of leg {leg}"),
            Self::Degenerate(leg) => write!(f, "leg {leg} is degenerate (v parallel to u)"),
            Self::NonFinite => f.write_str("orientation is not finite"),
        }
    }
}

/// Which of the two IK roots of a leg: the sign `sigma_i` of `B_ii = (u_i x w_i) . v_i` at the root.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Branch {
    /// `sigma_i = -1`: the root kept by the controller (the Agile Wrist home has `B_ii = -1`).
    Minus,
    /// `sigma_i = +1`: the mirror root.
    Plus,
}

/// The working mode used throughout: `sigma = (-1, -1, -1)`.
pub const WORKING_MODE: [Branch; 3] = [Branch::Minus; 3];

/// IK in the working mode [`WORKING_MODE`]: joint angles (radians) that put the top platform at
/// orientation `q`, each wrapped into `[theta_home,i - 180 deg, theta_home,i + 180 deg)`.
pub fn ik<T: Real>(spm: &Spm<T>, q: &UnitQuaternion<T>) -> Result<[T; 3], IkError> {
    ik_with_mode(spm, q, WORKING_MODE)
}

/// IK in a chosen working mode (one [`Branch`] per leg); otherwise as [`ik`].
pub fn ik_with_mode<T: Real>(
    spm: &Spm<T>,
    q: &UnitQuaternion<T>,
    mode: [Branch; 3],
) -> Result<[T; 3], IkError> {
    ik_axes(spm, &spm.platform_axes(q), mode)
}

/// IK from the three platform axes `v_i` (unit vectors, base frame) in a chosen working mode.
pub fn ik_axes<T: Real>(
    spm: &Spm<T>,
    v: &[Vector3<T>; 3],
    mode: [Branch; 3],
) -> Result<[T; 3], IkError> {
    let [v1, v2, v3] = v;
    let [m1, m2, m3] = mode;
    let [l1, l2, l3] = &spm.legs;
    Ok([
        leg_angle(spm, l1, v1, m1, 1)?,
        leg_angle(spm, l2, v2, m2, 2)?,
        leg_angle(spm, l3, v3, m3, 3)?,
    ])
}

/// The IK coefficients of one leg: `K + P cos(theta) + Q sin(theta) = 0` (spec Sec. 5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegEquation<T> {
    /// `K_i = cos(alpha1) (u_i . v_i) - cos(alpha2)`.
    pub k: T,
    /// `P_i = sin(alpha1) (a_i . v_i)`.
    pub p: T,
    /// `Q_i = sin(alpha1) (b_i . v_i)`.
    pub q: T,
}

impl<T: Real> LegEquation<T> {
    /// The coefficients of leg `leg` for platform axis `v`.
    pub fn new(spm: &Spm<T>, leg: &Leg<T>, v: &Vector3<T>) -> Self {
        Self {
            k: spm.c1 * leg.u.dot(v) - spm.c2,
            p: spm.s1 * leg.a.dot(v),
            q: spm.s1 * leg.b.dot(v),
        }
    }

    /// The discriminant `D_i = P_i^2 + Q_i^2 - K_i^2`; the leg reaches `v_i` iff `D_i >= 0`.
    pub fn discriminant(&self) -> T {
        self.p * self.p + self.q * self.q - self.k * self.k
    }
}

/// The IK coefficients of all three legs for the platform axes `v`.
pub fn leg_equations<T: Real>(spm: &Spm<T>, v: &[Vector3<T>; 3]) -> [LegEquation<T>; 3] {
    zip3(&spm.legs, v, |leg, v| LegEquation::new(spm, leg, v))
}

/// `theta = atan2(Q, P) - sigma acos(-K / rho)`, wrapped about the leg's home angle (`atan2`,
/// `acos` and `hypot` through [`Real`]: libm's in `f64`, [`crate::approx`]'s in `f32`).
fn leg_angle<T: Real>(
    spm: &Spm<T>,
    leg: &Leg<T>,
    v: &Vector3<T>,
    branch: Branch,
    number: u8,
) -> Result<T, IkError> {
    let e = LegEquation::new(spm, leg, v);
    let rho = e.p.ik_hypot(e.q);
    if !(rho.is_finite() && e.k.is_finite()) {
        return Err(IkError::NonFinite);
    }
    if rho < T::DEGENERATE_RHO {
        return Err(IkError::Degenerate(number));
    }
    if e.k.abs() > rho * (T::one() + T::REACH_SLACK) {
        return Err(IkError::Unreachable(number));
    }
    let half_width = (-e.k / rho).clamp(-T::one(), T::one()).ik_acos();
    let centre = e.q.ik_atan2(e.p);
    let theta = match branch {
        Branch::Minus => centre + half_width,
        Branch::Plus => centre - half_width,
    };
    Ok(wrap_around(theta, leg.theta_home))
}
