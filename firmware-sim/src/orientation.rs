//! Orientation input of the controller: the platform orientation seen from the base, from the
//! IMU attitude of the base and the reference (paper eqs. 1-2, spec Sec. 4).
//!
//! # Convention
//!
//! Quaternions are Hamilton, written `[w, x, y, z]`, and *active*: `q` turns a vector `v` into
//! `q (x) v (x) q*`.
//!
//! * `q_att` (the IMU's attitude of the base) turns base-frame vectors into world-frame vectors,
//!   the usual "body to world" output of an AHRS. The IMU frame is taken to be the SPM base
//!   frame (mount the sensor aligned, or pre-multiply a fixed mounting rotation).
//! * `q_ref` is the desired orientation of the top platform relative to its home pose, expressed
//!   in the world frame (`q_ref = 1`: level, as at home with a level base).
//! * The paper's `q_base` of eq. 1 is the rotation that takes the world into the base frame,
//!   i.e. `q_base = q_att*`. The composed orientation
//!
//!   `q = q_base (x) q_ref = q_att* (x) q_ref`
//!
//!   is the top platform's orientation relative to its home pose *in the base frame*, which is
//!   what the inverse kinematics consumes (`v_i = q (x) v_home,i (x) q*`, eq. 2). The platform
//!   then ends up at `q_att (x) q = q_ref` in the world: it holds the reference whatever the
//!   base does (inertial stabilisation for `q_ref = 1`).
//!
//! # Input checks
//!
//! Both quaternions must be finite and of unit norm within [`UNIT_NORM_TOL`] (relative); they
//! are then normalised. Anything else is rejected with an [`OrientationError`], never used.

use nalgebra::{Quaternion, UnitQuaternion};

/// Accepted deviation of a quaternion's norm from 1 (absolute, on the norm, not its square).
/// An attitude filter or a joystick mapping delivers norms within about `1e-6` of 1 in `f32`; a
/// norm off by more than 1 % points to a wrong or corrupted message.
pub const UNIT_NORM_TOL: f32 = 0.01;

/// Why an orientation input was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OrientationError {
    /// A component is NaN or infinite.
    NonFinite,
    /// The norm differs from 1 by more than [`UNIT_NORM_TOL`].
    NotUnit,
}

impl core::fmt::Display for OrientationError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NonFinite => f.write_str("quaternion has a NaN or infinite component"),
            Self::NotUnit => f.write_str("quaternion is not of unit norm"),
        }
    }
}

/// A checked unit quaternion from `[w, x, y, z]`: finite, norm within [`UNIT_NORM_TOL`] of 1,
/// then normalised.
pub fn unit_quaternion(wxyz: &[f32; 4]) -> Result<UnitQuaternion<f32>, OrientationError> {
    let [w, x, y, z] = *wxyz;
    if !wxyz.iter().all(|c| c.is_finite()) {
        return Err(OrientationError::NonFinite);
    }
    let q = Quaternion::new(w, x, y, z);
    // Components are finite, but their squares may overflow: then `norm` is infinite and the
    // test below rejects it.
    let norm = q.norm();
    if !((norm - 1.0).abs() <= UNIT_NORM_TOL) {
        return Err(OrientationError::NotUnit);
    }
    Ok(UnitQuaternion::new_unchecked(q / norm))
}

/// The platform orientation in the base frame, `q = q_att* (x) q_ref` (see the module docs),
/// from the IMU attitude of the base and the world-frame reference, both `[w, x, y, z]`.
pub fn platform_orientation(
    base_attitude: &[f32; 4],
    reference: &[f32; 4],
) -> Result<UnitQuaternion<f32>, OrientationError> {
    let att = unit_quaternion(base_attitude)?;
    let reference = unit_quaternion(reference)?;
    Ok(compose(&att, &reference))
}

/// `q_att* (x) q_ref`, renormalised (the product of two unit quaternions drifts by rounding).
pub fn compose(att: &UnitQuaternion<f32>, reference: &UnitQuaternion<f32>) -> UnitQuaternion<f32> {
    UnitQuaternion::new_normalize(att.conjugate().into_inner() * reference.into_inner())
}

/// `[w, x, y, z]` of a unit quaternion.
pub fn to_wxyz(q: &UnitQuaternion<f32>) -> [f32; 4] {
    [q.w, q.i, q.j, q.k]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn rot(axis: [f32; 3], deg: f32) -> UnitQuaternion<f32> {
        UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::from(axis)),
            deg.to_radians(),
        )
    }

    #[test]
    fn level_base_passes_the_reference_through() {
        let r = rot([1.0, 2.0, 0.5], 30.0);
        let q = platform_orientation(&[1.0, 0.0, 0.0, 0.0], &to_wxyz(&r)).unwrap();
        assert!(q.angle_to(&r) < 1e-6);
    }

    #[test]
    fn platform_holds_the_reference_in_the_world() {
        for (i, (axis, deg)) in [([1.0, 0.0, 0.0], 40.0), ([0.3, -1.0, 0.2], 65.0)]
            .into_iter()
            .enumerate()
        {
            let att = rot(axis, deg);
            let reference = rot([0.0, 1.0, 1.0], 10.0 * i as f32);
            let q = platform_orientation(&to_wxyz(&att), &to_wxyz(&reference)).unwrap();
            // Platform in the world = base attitude composed with platform-in-base.
            assert!((att * q).angle_to(&reference) < 1e-5);
            // Stabilisation: with q_ref = 1 the platform normal stays vertical in the world.
            let q = platform_orientation(&to_wxyz(&att), &[1.0, 0.0, 0.0, 0.0]).unwrap();
            let normal = att * (q * Vector3::z());
            assert!((normal - Vector3::z()).norm() < 1e-5);
            // ... while it is tilted against the base by the base's inclination.
            assert!((q.angle() - deg.to_radians()).abs() < 1e-5);
        }
    }

    #[test]
    fn the_composition_is_not_the_other_order() {
        // q_att* (x) q_ref differs from q_ref (x) q_att* for non-commuting rotations: this pins
        // the order of eq. 1.
        let att = rot([1.0, 0.0, 0.0], 50.0);
        let reference = rot([0.0, 1.0, 0.0], 40.0);
        let q = compose(&att, &reference);
        let other = reference * att.conjugate();
        assert!(q.angle_to(&other) > 0.1);
        assert!((att * q).angle_to(&reference) < 1e-6);
    }

    #[test]
    fn rejects_non_finite_and_non_unit_input() {
        let one = [1.0, 0.0, 0.0, 0.0];
        for bad in [
            [f32::NAN, 0.0, 0.0, 0.0],
            [1.0, f32::INFINITY, 0.0, 0.0],
            [0.0, 0.0, f32::NEG_INFINITY, 0.0],
        ] {
            assert_eq!(
                platform_orientation(&bad, &one),
                Err(OrientationError::NonFinite)
            );
            assert_eq!(
                platform_orientation(&one, &bad),
                Err(OrientationError::NonFinite)
            );
        }
        for bad in [
            [0.0; 4],
            [2.0, 0.0, 0.0, 0.0],
            [0.5, 0.5, 0.0, 0.0],
            [3e38, 3e38, 0.0, 0.0],
        ] {
            assert_eq!(
                platform_orientation(&bad, &one),
                Err(OrientationError::NotUnit)
            );
            assert_eq!(
                platform_orientation(&one, &bad),
                Err(OrientationError::NotUnit)
            );
        }
        // Slightly off unit norm is accepted and normalised.
        let q = unit_quaternion(&[1.005, 0.0, 0.0, 0.0]).unwrap();
        assert!((q.into_inner().norm() - 1.0).abs() < 1e-6);
    }
}
