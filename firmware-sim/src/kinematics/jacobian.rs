//! The velocity Jacobian `J = A^-1 B` and its conditioning index (spec Sec. 7).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::geometry::{zip3, Spm};
use crate::real::Real;

/// The two matrices of the velocity relation `A omega = B theta_dot` at one pose.
///
/// `A` has rows `(w_i x v_i)^T`; `B = diag((u_i x w_i) . v_i)`. `omega` is the platform's angular
/// velocity in the base frame, so `omega = J theta_dot` with `J = A^-1 B`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jacobian<T: Real> {
    /// The spec's `A`, rows `(w_i x v_i)^T`.
    pub a: Matrix3<T>,
    /// The diagonal of the spec's `B`: `B_ii = (u_i x w_i) . v_i = dF_i / dtheta_i`.
    pub b: Vector3<T>,
}

/// Which matrix norm the conditioning index uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ConditionNorm {
    /// `zeta_F = 1 / (|J|_W |J^-1|_W)` with the weighted Frobenius norm `|M|_W = sqrt(tr(M M^T) / 3)`
    /// (Gosselin-Angeles). The spec's default.
    #[default]
    Frobenius,
    /// `zeta_2 = s_min / s_max`, the inverse 2-norm condition number.
    Spectral,
}

impl<T: Real> Jacobian<T> {
    /// The Jacobian at joint angles `theta` (radians) and platform orientation `q`.
    ///
    /// `q` must be an FK solution of `theta` for the result to be the velocity Jacobian.
    pub fn new(spm: &Spm<T>, theta: &[T; 3], q: &UnitQuaternion<T>) -> Self {
        Self::from_axes(spm, &spm.elbow_axes(theta), &spm.platform_axes(q))
    }

    /// The Jacobian from the elbow axes `w_i` and the platform axes `v_i`.
    pub fn from_axes(spm: &Spm<T>, w: &[Vector3<T>; 3], v: &[Vector3<T>; 3]) -> Self {
        let [r1, r2, r3] = zip3(w, v, |w, v| w.cross(v).transpose());
        let wu = zip3(&spm.legs, w, |leg, w| leg.u.cross(w));
        let [b1, b2, b3] = zip3(&wu, v, |uw, v| uw.dot(v));
        Self {
            a: Matrix3::from_rows(&[r1, r2, r3]),
            b: Vector3::new(b1, b2, b3),
        }
    }

    /// `det A`; zero at a type-2 (parallel) singularity.
    pub fn det_a(&self) -> T {
        self.a.determinant()
    }

    /// `min_i |B_ii|`; zero at a type-1 (serial) singularity.
    pub fn min_abs_b(&self) -> T {
        let [b1, b2, b3] = [self.b.x, self.b.y, self.b.z].map(|b| b.abs());
        b1.min(b2).min(b3)
    }

    /// Whether the pose is singular by the spec's guards: `min |B_ii| < 1e-9` or `|det A| < 1e-9`
    /// ([`Real::SINGULAR_GUARD`]), or a value is not finite.
    pub fn is_singular(&self) -> bool {
        let d = self.det_a().abs();
        let regular = self
            .b
            .iter()
            .all(|b| b.abs() >= T::SINGULAR_GUARD && b.is_finite());
        !(regular && d >= T::SINGULAR_GUARD && d.is_finite())
    }

    /// `J = A^-1 B`, or `None` if `A` is not invertible.
    pub fn matrix(&self) -> Option<Matrix3<T>> {
        self.a
            .try_inverse()
            .map(|inv| inv * Matrix3::from_diagonal(&self.b))
    }

    /// `J^-1 = B^-1 A`, or `None` if some `B_ii` is zero.
    pub fn inverse(&self) -> Option<Matrix3<T>> {
        if self.b.iter().any(|b| *b == T::zero() || !b.is_finite()) {
            return None;
        }
        Some(Matrix3::from_diagonal(&self.b.map(|b| T::one() / b)) * self.a)
    }

    /// The conditioning index `zeta` in `[0, 1]` (1 = isotropic, 0 = singular).
    ///
    /// Zero when [`Jacobian::is_singular`] holds. See [`ConditionNorm`] for the two definitions.
    pub fn conditioning(&self, norm: ConditionNorm) -> T {
        if self.is_singular() {
            return T::zero();
        }
        let (Some(j), Some(j_inv)) = (self.matrix(), self.inverse()) else {
            return T::zero();
        };
        let zeta = match norm {
            ConditionNorm::Frobenius => {
                T::lit(3.0) / (j.norm_squared() * j_inv.norm_squared()).sqrt()
            }
            ConditionNorm::Spectral => {
                // s_min(J) = 1 / s_max(J^-1): both from the (accurate) largest eigenvalue.
                let big = largest_eigenvalue(&(j.transpose() * j));
                let small_inv = largest_eigenvalue(&(j_inv.transpose() * j_inv));
                T::one() / (big * small_inv).sqrt()
            }
        };
        if zeta.is_finite() {
            zeta.min(T::one())
        } else {
            T::zero()
        }
    }
}

/// Eigenvalues of a symmetric 3x3 matrix, largest first, in closed form (the trigonometric
/// solution of the characteristic cubic). Only the upper triangle of `m` is read.
///
/// The largest eigenvalue is accurate to rounding relative to `|m|`; the smallest loses relative
/// accuracy when `m` is ill-conditioned (use the largest eigenvalue of the inverse then).
pub fn symmetric_eigenvalues<T: Real>(m: &Matrix3<T>) -> [T; 3] {
    let (m00, m11, m22) = (m.m11, m.m22, m.m33);
    let (m01, m02, m12) = (m.m12, m.m13, m.m23);
    let off = m01 * m01 + m02 * m02 + m12 * m12;
    let mean = (m00 + m11 + m22) / T::lit(3.0);
    let spread = (m00 - mean) * (m00 - mean)
        + (m11 - mean) * (m11 - mean)
        + (m22 - mean) * (m22 - mean)
        + T::lit(2.0) * off;
    let p = (spread / T::lit(6.0)).sqrt();
    if !(p > T::zero()) {
        return [mean; 3];
    }
    let b00 = (m00 - mean) / p;
    let b11 = (m11 - mean) / p;
    let b22 = (m22 - mean) / p;
    let (b01, b02, b12) = (m01 / p, m02 / p, m12 / p);
    let det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
        + b02 * (b01 * b12 - b11 * b02);
    let r = (det / T::lit(2.0)).clamp(-T::one(), T::one());
    let phi = r.acos() / T::lit(3.0);
    let two_p = T::lit(2.0) * p;
    let largest = mean + two_p * phi.cos();
    let smallest = mean + two_p * (phi + T::two_pi() / T::lit(3.0)).cos();
    let middle = T::lit(3.0) * mean - largest - smallest;
    [largest, middle, smallest]
}

/// The largest eigenvalue of a symmetric 3x3 matrix (see [`symmetric_eigenvalues`]).
pub fn largest_eigenvalue<T: Real>(m: &Matrix3<T>) -> T {
    let [largest, _, _] = symmetric_eigenvalues(m);
    largest
}

/// The singular values of a 3x3 matrix, largest first (square roots of the eigenvalues of `M^T M`).
pub fn singular_values<T: Real>(m: &Matrix3<T>) -> [T; 3] {
    symmetric_eigenvalues(&(m.transpose() * m)).map(|l| l.max(T::zero()).sqrt())
}
