//! The control step: base attitude and reference in, joint command out.
//!
//! This is a stand-in for `firmware_sim::controller::Controller::step`, which is being written
//! on another branch with the same input and output fields. When it lands, the swap is:
//! delete this module, and in `report.rs` use `firmware_sim::controller::{Controller,
//! StepInput, StepOutput}` with `Controller::new()` and `controller.step(&input)` in place of
//! [`ControlState::new`] and [`control_step`].

use firmware_sim::kinematics::{ik, IkError, Spm};
use firmware_sim::real::Real;
use firmware_sim::workspace;
use nalgebra::{Quaternion, UnitQuaternion};

/// What the controller reads each period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInput {
    /// The IMU's attitude of the base, a quaternion `[w, x, y, z]` (normalised here).
    pub base_attitude: [f32; 4],
    /// The orientation reference of the platform relative to the base, `[w, x, y, z]`.
    pub reference: [f32; 4],
    /// The three motor currents, mA (read by the collision detector, not by this stand-in).
    pub currents_ma: [f32; 3],
}

/// Why the command is what it is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepStatus {
    /// The orientation is reachable: the command is the projection of the ideal configuration
    /// onto the workspace polytope.
    Tracking,
    /// An input was NaN or infinite, or a quaternion had (almost) zero length: the previous
    /// command is held.
    InvalidInput,
    /// The inverse kinematics has no solution in the working mode: the previous command is held.
    Unreachable(IkError),
}

/// What the controller writes each period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutput {
    /// The joint command `theta*`, radians; always inside the workspace polytope.
    pub command: [f32; 3],
    /// The ideal configuration `Theta* = IK(q_base q_ref)`, radians; NaN when there is none.
    pub ideal: [f32; 3],
    /// Why the command is what it is.
    pub status: StepStatus,
    /// The projection's status. A held command is a previous output of the projection (or the
    /// safe point), so it is inside `P` and reported as `Inside`.
    pub projection: workspace::Status,
    /// Collision flags per motor (always `false` here: the detector comes with the controller).
    pub collision: [bool; 3],
}

/// The controller's state: the manipulator, the solver's warm start and the last command.
#[derive(Clone, Copy, Debug)]
pub struct ControlState {
    spm: Spm<f32>,
    solver: workspace::Solver,
    command: [f32; 3],
}

impl ControlState {
    /// The Agile Wrist at its safe point (the polytope's interior point, the home configuration).
    pub fn new() -> Self {
        Self {
            spm: Spm::agile_wrist(),
            solver: workspace::Solver::new(),
            command: workspace::SAFE_POINT.map(Real::deg),
        }
    }

    /// A step that keeps the previous command.
    fn hold(&self, status: StepStatus) -> StepOutput {
        StepOutput {
            command: self.command,
            ideal: [f32::NAN; 3],
            status,
            projection: workspace::Status::Inside,
            collision: [false; 3],
        }
    }
}

impl Default for ControlState {
    fn default() -> Self {
        Self::new()
    }
}

/// One control period (becomes `Controller::step` when the controller lands): compose the
/// orientation `q = q_base q_ref`, IK to `Theta*`, project onto the workspace polytope (in
/// degrees) with the warm-started solver. Unusable inputs and unreachable orientations hold the
/// previous command. No heap, no panic (proved at link time by `examples/no_panic_control_step.rs`).
pub fn control_step(state: &mut ControlState, input: &StepInput) -> StepOutput {
    let Some(q) = compose(&input.base_attitude, &input.reference) else {
        return state.hold(StepStatus::InvalidInput);
    };
    let theta = match ik(&state.spm, &q) {
        Ok(theta) => theta,
        Err(IkError::NonFinite) => return state.hold(StepStatus::InvalidInput),
        Err(error) => return state.hold(StepStatus::Unreachable(error)),
    };
    let solution = firmware_sim::constrain(&mut state.solver, &ideal_degrees(&theta));
    let command = solution.x.map(Real::deg);
    state.command = command;
    StepOutput {
        command,
        ideal: theta,
        status: StepStatus::Tracking,
        projection: solution.status,
        collision: [false; 3],
    }
}

/// The ideal configuration in the polytope's unit (degrees).
pub fn ideal_degrees(theta: &[f32; 3]) -> [f32; 3] {
    theta.map(Real::to_deg)
}

/// Quaternions shorter than this are not rotations (an IMU's output has length about 1).
const MIN_NORM: f32 = 1e-3;

/// `q_base q_ref`, each normalised; `None` for a non-finite or (almost) zero quaternion.
fn compose(base: &[f32; 4], reference: &[f32; 4]) -> Option<UnitQuaternion<f32>> {
    let unit = |[w, x, y, z]: [f32; 4]| {
        let q = Quaternion::new(w, x, y, z);
        let norm = q.norm();
        // False for NaN and infinite norms too.
        (norm.is_finite() && norm >= MIN_NORM).then(|| UnitQuaternion::new_unchecked(q / norm))
    };
    Some(unit(*base)? * unit(*reference)?)
}
