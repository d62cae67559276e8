//! Design parameters and the fixed joint axes of a symmetric 3-RRR SPM (spec Secs. 1-3).

use nalgebra::{UnitQuaternion, Vector3};

use super::ik::{self, IkError, WORKING_MODE};
use crate::real::Real;

/// Design parameters of a symmetric 3-RRR spherical parallel manipulator, in radians.
///
/// The names follow `spm-kinematics.md`, Sec. 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpmParams<T> {
    /// Arc from the base axis `u_i` to the elbow axis `w_i` (the proximal link).
    pub alpha1: T,
    /// Arc from the elbow axis `w_i` to the platform axis `v_i` (the distal link).
    pub alpha2: T,
    /// Angle between `+z` and `v_home,i` (the top pyramid).
    pub beta: T,
    /// Angle between `-z` and `u_i` (the base pyramid).
    pub gamma: T,
    /// Azimuth offset of `v_home,i` relative to `u_i`.
    pub psi0: T,
}

/// `acos(1/sqrt 3)` in radians: the pyramid angle at which the three axes are mutually orthogonal.
const ORTHOGONAL_PYRAMID: f64 = 0.955_316_618_124_509_2;

impl SpmParams<f64> {
    /// The Agile Wrist: `alpha1 = alpha2 = 90 deg`, `beta = gamma = acos(1/sqrt 3)`, `psi0 = -60 deg`.
    pub const AGILE_WRIST: Self = Self {
        alpha1: core::f64::consts::FRAC_PI_2,
        alpha2: core::f64::consts::FRAC_PI_2,
        beta: ORTHOGONAL_PYRAMID,
        gamma: ORTHOGONAL_PYRAMID,
        psi0: -core::f64::consts::FRAC_PI_3,
    };
}

impl SpmParams<f32> {
    /// The Agile Wrist in `f32` (see [`SpmParams::<f64>::AGILE_WRIST`]).
    #[allow(clippy::cast_possible_truncation)] // rounding the f64 design values to f32 is the intent
    pub const AGILE_WRIST: Self = Self {
        alpha1: core::f32::consts::FRAC_PI_2,
        alpha2: core::f32::consts::FRAC_PI_2,
        beta: ORTHOGONAL_PYRAMID as f32,
        gamma: ORTHOGONAL_PYRAMID as f32,
        psi0: -core::f32::consts::FRAC_PI_3,
    };
}

impl<T: Real> SpmParams<T> {
    /// Builds the parameters from angles in degrees.
    pub fn from_degrees(alpha1: T, alpha2: T, beta: T, gamma: T, psi0: T) -> Self {
        Self {
            alpha1: alpha1.deg(),
            alpha2: alpha2.deg(),
            beta: beta.deg(),
            gamma: gamma.deg(),
            psi0: psi0.deg(),
        }
    }

    /// The Agile Wrist in any scalar type (the `f64` design values, converted).
    pub fn agile_wrist() -> Self {
        let p = SpmParams::<f64>::AGILE_WRIST;
        Self {
            alpha1: T::lit(p.alpha1),
            alpha2: T::lit(p.alpha2),
            beta: T::lit(p.beta),
            gamma: T::lit(p.gamma),
            psi0: T::lit(p.psi0),
        }
    }
}

impl<T: Real> Default for SpmParams<T> {
    /// The Agile Wrist.
    fn default() -> Self {
        Self::agile_wrist()
    }
}

/// The fixed axes of one leg (spec Sec. 2), unit vectors in the base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg<T: Real> {
    /// Azimuth of the leg about `+z`: `eta_i = (i - 1) 120 deg`.
    pub eta: T,
    /// Base (actuated) joint axis `u_i`, from the centre towards the motor.
    pub u: Vector3<T>,
    /// `a_i`: in the plane of `z` and `u_i`, orthogonal to `u_i`; `w_i(0)` lies along it.
    pub a: Vector3<T>,
    /// `b_i = u_i x a_i`: horizontal; `w_i(90 deg)` lies along it.
    pub b: Vector3<T>,
    /// Platform joint axis at the home orientation, `v_home,i`.
    pub v_home: Vector3<T>,
    /// Joint angle at the home orientation (IK of the identity), radians.
    pub theta_home: T,
}

/// A symmetric 3-RRR SPM: its parameters and the derived fixed axes.
///
/// Build it once ([`Spm::new`], [`Spm::agile_wrist`]); every kinematics function takes it by
/// reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spm<T: Real> {
    /// The design parameters.
    pub params: SpmParams<T>,
    /// The three legs, numbered counter-clockwise about `+z` (index 0 is leg 1).
    pub legs: [Leg<T>; 3],
    /// `cos(alpha1)`.
    pub c1: T,
    /// `sin(alpha1)`.
    pub s1: T,
    /// `cos(alpha2)`.
    pub c2: T,
    /// `sin(alpha2)`.
    pub s2: T,
}

impl<T: Real> Spm<T> {
    /// Derives the axes of `params` and the home configuration `theta_home = IK(identity)`.
    ///
    /// Each `theta_home,i` is wrapped into `[-180 deg, 180 deg)`. Fails if the identity
    /// orientation is not reachable in the working mode `sigma = (-1, -1, -1)`.
    pub fn new(params: SpmParams<T>) -> Result<Self, IkError> {
        let mut spm = Self::with_home(params, [T::zero(); 3]);
        let home = ik::ik_with_mode(&spm, &UnitQuaternion::identity(), WORKING_MODE)?;
        let set = |leg: &mut Leg<T>, t: T| leg.theta_home = t;
        let [l1, l2, l3] = &mut spm.legs;
        let [h1, h2, h3] = home;
        set(l1, h1);
        set(l2, h2);
        set(l3, h3);
        Ok(spm)
    }

    /// The Agile Wrist ([`SpmParams::agile_wrist`]); `theta_home = [135, 135, 135] deg`.
    pub fn agile_wrist() -> Self {
        let params = SpmParams::agile_wrist();
        match Self::new(params) {
            Ok(spm) => spm,
            // Not reached: the identity is reachable for the Agile Wrist (spec Sec. 10, I1).
            Err(_) => Self::with_home(params, [T::lit(135.0).deg(); 3]),
        }
    }

    /// The axes of `params` with a given home configuration (radians, before wrapping).
    fn with_home(params: SpmParams<T>, home: [T; 3]) -> Self {
        let (sg, cg) = params.gamma.sin_cos();
        let (sb, cb) = params.beta.sin_cos();
        let third = T::two_pi() / T::lit(3.0);
        let leg = |k: u8, home: T| {
            let eta = third * T::lit(f64::from(k));
            let (se, ce) = eta.sin_cos();
            let (sp, cp) = (eta + params.psi0).sin_cos();
            Leg {
                eta,
                u: Vector3::new(-se * sg, ce * sg, -cg),
                a: Vector3::new(-se * cg, ce * cg, sg),
                b: Vector3::new(ce, se, T::zero()),
                v_home: Vector3::new(-sp * sb, cp * sb, cb),
                theta_home: home,
            }
        };
        let [h1, h2, h3] = home;
        let (s1, c1) = params.alpha1.sin_cos();
        let (s2, c2) = params.alpha2.sin_cos();
        Self {
            params,
            legs: [leg(0, h1), leg(1, h2), leg(2, h3)],
            c1,
            s1,
            c2,
            s2,
        }
    }

    /// The home configuration `theta_home`, radians.
    pub fn theta_home(&self) -> [T; 3] {
        self.legs.map(|l| l.theta_home)
    }

    /// Elbow axis `w_i(theta_i) = cos(alpha1) u_i + sin(alpha1) (cos(theta_i) a_i + sin(theta_i) b_i)`.
    pub fn elbow(&self, leg: &Leg<T>, theta: T) -> Vector3<T> {
        let (s, c) = theta.sin_cos();
        leg.u * self.c1 + (leg.a * c + leg.b * s) * self.s1
    }

    /// The three elbow axes `w_i(theta_i)` (spec Sec. 3).
    pub fn elbow_axes(&self, theta: &[T; 3]) -> [Vector3<T>; 3] {
        zip3(&self.legs, theta, |leg, t| self.elbow(leg, *t))
    }

    /// The three platform axes `v_i = R(q) v_home,i` (spec Sec. 4).
    pub fn platform_axes(&self, q: &UnitQuaternion<T>) -> [Vector3<T>; 3] {
        let r = q.to_rotation_matrix();
        self.legs.each_ref().map(|l| r * l.v_home)
    }
}

impl<T: Real> Default for Spm<T> {
    /// The Agile Wrist.
    fn default() -> Self {
        Self::agile_wrist()
    }
}

/// Maps two per-leg arrays to a third, leg by leg (no indexing).
pub(crate) fn zip3<A, B, R>(a: &[A; 3], b: &[B; 3], mut f: impl FnMut(&A, &B) -> R) -> [R; 3] {
    let [a1, a2, a3] = a;
    let [b1, b2, b3] = b;
    [f(a1, b1), f(a2, b2), f(a3, b3)]
}

/// Wraps `x` into `[centre - pi, centre + pi)`.
pub(crate) fn wrap_around<T: Real>(x: T, centre: T) -> T {
    let low = centre - T::pi();
    let two_pi = T::two_pi();
    let mut y = x - low;
    y -= (y / two_pi).floor() * two_pi;
    if y >= two_pi {
        y -= two_pi;
    }
    if y < T::zero() {
        y = T::zero();
    }
    y + low
}
