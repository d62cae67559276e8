//! The SPM orientation controller for the Agile Wrist: kinematics, feasibility of joint
//! configurations, and the projection of the joint reference onto the workspace polytope.
//!
//! ```
//! use firmware_sim::kinematics::{ik, Spm};
//! use firmware_sim::real::Real;
//! use nalgebra::UnitQuaternion;
//!
//! let spm = Spm::<f64>::agile_wrist();
//! let theta = ik(&spm, &UnitQuaternion::identity()).unwrap();
//! assert!(theta.iter().all(|t| (t.to_deg() - 135.0).abs() < 1e-9));
//! ```
//!
//! # Modules
//!
//! * [`kinematics`]: geometry, inverse kinematics, forward kinematics, Jacobian and conditioning
//!   index of a symmetric 3-RRR spherical parallel manipulator.
//! * [`collision_model`]: the geometric self-collision model (rules C1-C3).
//! * [`feasibility`]: FK from home + conditioning + collisions, the verdict on a configuration.
//! * [`workspace`] and [`constrain`]: the projection step on the generated `f32` solver.
//! * [`orientation`]: `q = q_base (x) q_ref` from the IMU attitude and the reference.
//! * [`detector`]: the current-based collision detector (high-pass filter, eq. 7 threshold).
//! * [`approx`]: fast `f32` square root, `hypot`, `atan2` and `acos` (stated error bounds) for the
//!   `f32` inverse kinematics of the control step.
//! * [`controller`]: the control step, attitude and reference in, joint command (inside the
//!   workspace polytope) out.
//!
//! # Conventions
//!
//! The kinematics follow `spm-kinematics.md` (the project's specification) exactly:
//!
//! * base frame: `+z` normal to the base towards the top platform, `y` in the plane of `z` and
//!   `u_1`; legs numbered counter-clockwise about `+z`, `eta_i = (i - 1) 120 deg`;
//! * `theta_i` is a right-handed rotation about the base axis `u_i` (pointing from the centre to
//!   the motor); `theta_i = 0` puts the elbow axis `w_i` in the plane of `z` and `u_i`, on the
//!   `+z` side;
//! * every angle in the API is in **radians** ([`real::Real::deg`] and [`real::Real::to_deg`]
//!   convert); the grid tool and its files use degrees;
//! * orientations are Hamilton unit quaternions ([`nalgebra::UnitQuaternion`]), active, of the top
//!   platform relative to its home pose, in the base frame: `v_i = q v_home,i q*`;
//! * IK uses the fixed working mode `sigma = (-1, -1, -1)` and wraps each `theta_i` into
//!   `[theta_home,i - 180 deg, theta_home,i + 180 deg)`; for the Agile Wrist
//!   `theta_home = [135, 135, 135] deg`;
//! * `J = A^-1 B` maps joint rates to the platform's angular velocity in the base frame;
//! * legs in error values are numbered 1, 2, 3.
//!
//! Everything is generic over [`real::Real`] (`f64` and `f32`); the validation values of the
//! spec are checked in `f64`. The library is `no_std`, allocation-free, has no `unsafe` and
//! returns errors as values.
//!
//! The host tools built on it, the grid classifier (`spm-grid`) and the closed-loop simulator
//! (`spm-sim`), are in the `spm-sim` crate.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
// `!(x >= limit)` is deliberate throughout: a NaN fails every such test and so counts as
// infeasible, unreachable or singular, never as fine.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod approx;
pub mod collision_model;
pub mod controller;
pub mod detector;
pub mod feasibility;
pub mod kinematics;
pub mod orientation;
pub mod real;

/// The workspace polytope of the Agile Wrist (`polytopes/agile_wrist.json`, joint angles in
/// degrees): the generated explicit `f32` solver, the method with the best certified worst case
/// for three joints. Its point-location tree has an exact depth of 12, so a call makes at most
/// 12 hyperplane tests and at most one scan of the 25 rows; its header states the worst case on
/// the Cortex-M4F (`WORST_CASE_INSTRUCTIONS_CORTEX_M4F`), and under QEMU the scenario's
/// projections cost at most 728 instructions (the active-set solver's: 1,917).
pub use generated::agile_wrist_f32_explicit as workspace;

/// Projects an ideal joint reference (degrees) onto the workspace polytope. (`solver` keeps
/// the active rows of its last result; the explicit method needs no warm start.)
pub fn constrain(solver: &mut workspace::Solver, reference: &[f32; 3]) -> workspace::Solution {
    solver.project(reference)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn home_is_inside_and_far_points_are_projected() {
        let mut solver = workspace::Solver::new();
        let home = constrain(&mut solver, &[135.0, 135.0, 135.0]);
        assert_eq!(home.status, workspace::Status::Inside);
        let far = constrain(&mut solver, &[250.0, 40.0, 135.0]);
        assert_eq!(far.status, workspace::Status::Solved);
        for (row, b) in workspace::A.iter().zip(workspace::B) {
            let ax: f32 = row.iter().zip(&far.x).map(|(a, x)| a * x).sum();
            assert!(ax <= b + 1e-3, "{ax} > {b}");
        }
    }
}
