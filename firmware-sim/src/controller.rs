//! The control step of the paper's Fig. 3: base attitude and reference in, joint command out.
//!
//! One call of [`Controller::step`] (every `Ts = 25 ms`):
//!
//! 1. Collision detector ([`crate::detector`]) on the motor currents, with speed and acceleration
//!    estimated from the last commands (backward differences over `Ts`).
//! 2. Orientation ([`crate::orientation`]): `q = q_att* (x) q_ref`, the platform orientation in
//!    the base frame.
//! 3. Inverse kinematics ([`crate::kinematics::ik()`], `f32`): the ideal joint reference `Theta*`.
//! 4. Projection onto the workspace polytope `P` ([`crate::workspace`], in degrees) with the
//!    generated `f32` solver, warm-started from the previous step: `theta*`.
//! 5. A final membership check of the command against `A x <= B + FEAS_TOL`.
//!
//! # Failure behaviour
//!
//! The command is always a point of `P` (within the workspace's `FEAS_TOL`): it is either the
//! projection, a feasible point the solver returned, or the previous command. [`StepStatus`]
//! says which:
//!
//! | situation | command | `ideal` | status |
//! | --- | --- | --- | --- |
//! | `Theta*` inside `P` | `Theta*` | `Theta*` | [`StepStatus::Ok`] |
//! | `Theta*` outside `P` | its projection | `Theta*` | [`StepStatus::Projected`] |
//! | solver hit its iteration limit or a numerical problem | the solver's feasible point | `Theta*` | [`StepStatus::SolverFallback`] |
//! | attitude or reference NaN, infinite or not unit | previous command | previous command | [`StepStatus::InvalidInput`] |
//! | orientation out of reach (IK fails) | previous command | previous command | [`StepStatus::Unreachable`] |
//! | result fails the membership check (never observed) | previous command | `Theta*` | [`StepStatus::Held`] |
//!
//! Before the first step the command is the home configuration (or the workspace's safe point
//! if home were outside `P`). The collision flags are reported, not acted on: the paper's
//! reaction (reverse and return home) is the application's decision.
//!
//! No heap, no panics, no `std`; all state (solver warm start, detector filters, last command)
//! lives in [`Controller`]. `firmware/examples/no_panic.rs` (in `spm-firmware`) proves the absence of
//! panic paths at link time.
//!
//! ```
//! use firmware_sim::controller::{in_workspace, Controller, StepInput, StepStatus};
//!
//! let mut controller = Controller::new();
//! // The base tilted by 60 deg about x (IMU attitude, body to world), platform to be level.
//! let (s, c) = (30f32.to_radians().sin(), 30f32.to_radians().cos());
//! let out = controller.step(&StepInput {
//!     base_attitude: [c, s, 0.0, 0.0],
//!     reference: [1.0, 0.0, 0.0, 0.0],
//!     currents_ma: [120.0; 3],
//! });
//! assert_eq!(out.status, StepStatus::Projected);
//! assert!(in_workspace(&out.command_deg));
//! // A NaN attitude holds the last command.
//! let held = controller.step(&StepInput { base_attitude: [f32::NAN; 4], ..StepInput {
//!     base_attitude: [1.0, 0.0, 0.0, 0.0], reference: [1.0, 0.0, 0.0, 0.0], currents_ma: [120.0; 3] } });
//! assert_eq!(held.status, StepStatus::InvalidInput);
//! assert_eq!(held.command, out.command);
//! ```

use crate::detector::{Detection, Detector, DetectorParams};
use crate::kinematics::{ik, IkError, Spm};
use crate::orientation::{self, OrientationError};
use crate::real::Real;
use crate::workspace;

/// The paper's control period, seconds.
pub const TS: f32 = 0.025;

/// Inputs of one control step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInput {
    /// IMU attitude of the base (body to world), unit quaternion `[w, x, y, z]`.
    pub base_attitude: [f32; 4],
    /// Reference orientation `q_ref` of the top platform in the world, `[w, x, y, z]`.
    pub reference: [f32; 4],
    /// Motor currents, mA.
    pub currents_ma: [f32; 3],
}

/// What a step did, see the table in the [module docs](self).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum StepStatus {
    /// `Theta*` was inside `P` and is the command.
    Ok = 0,
    /// `Theta*` was outside `P`; the command is its projection.
    Projected = 1,
    /// IK found no solution in the working mode; the previous command is held.
    Unreachable = 2,
    /// The attitude or the reference was NaN, infinite or not a unit quaternion; the previous
    /// command is held.
    InvalidInput = 3,
    /// The solver stopped early (`MaxIterations` or `NumericalError`); the command is the
    /// feasible, not optimal, point it returned.
    SolverFallback = 4,
    /// The result failed the final membership check; the previous command is held.
    Held = 5,
}

impl StepStatus {
    /// Whether the command follows this step's input (statuses `Ok`, `Projected`,
    /// `SolverFallback`) rather than holding the previous one.
    pub const fn is_fresh(self) -> bool {
        matches!(self, Self::Ok | Self::Projected | Self::SolverFallback)
    }
}

/// Outputs of one control step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutput {
    /// The joint command `theta*`, radians, always inside `P`.
    pub command: [f32; 3],
    /// `Theta*` from IK, radians, or the previous command if IK failed or the input was invalid.
    pub ideal: [f32; 3],
    /// What happened.
    pub status: StepStatus,
    /// The solver's status; `InvalidInput` also when no projection was attempted (statuses
    /// `Unreachable` and `InvalidInput` of the step).
    pub projection: workspace::Status,
    /// Per motor: the current-based collision detector fired in this step.
    pub collision: [bool; 3],
    /// The command in degrees, the coordinates of `P` (what the membership check tested).
    pub command_deg: [f32; 3],
    /// Solver iterations of this step (0 without a projection).
    pub iterations: u32,
    /// The detector's filtered currents and thresholds.
    pub detection: Detection,
    /// The IK error of an `Unreachable` step.
    pub ik_error: Option<IkError>,
    /// The orientation error of an `InvalidInput` step.
    pub input_error: Option<OrientationError>,
}

/// Settings of the controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig {
    /// The manipulator.
    pub spm: Spm<f32>,
    /// The collision detector.
    pub detector: DetectorParams,
    /// The control period, seconds (for the speed and acceleration estimates).
    pub ts: f32,
}

impl ControllerConfig {
    /// The Agile Wrist, the paper's detector and `Ts = 25 ms`.
    pub fn agile_wrist() -> Self {
        Self {
            spm: Spm::agile_wrist(),
            detector: DetectorParams::DEFAULT,
            ts: TS,
        }
    }
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self::agile_wrist()
    }
}

/// The orientation controller: all state between steps.
#[derive(Clone, Copy, Debug)]
pub struct Controller {
    config: ControllerConfig,
    solver: workspace::Solver,
    detector: Detector,
    /// Last command, degrees (inside `P`).
    command_deg: [f32; 3],
    /// Last command, radians.
    command: [f32; 3],
    /// Previous step's command-rate estimate, rad/s.
    velocity: [f32; 3],
    /// The command before the last one, radians.
    previous: [f32; 3],
}

impl Default for Controller {
    fn default() -> Self {
        Self::new()
    }
}

/// Whether `x` (degrees) satisfies `A x <= B + FEAS_TOL`, row by row, in `f32`.
pub fn in_workspace(x: &[f32; 3]) -> bool {
    workspace::A.iter().zip(&workspace::B).all(|(row, b)| {
        let ax = row[0] * x[0] + row[1] * x[1] + row[2] * x[2];
        ax <= b + workspace::FEAS_TOL
    })
}

/// Radians to degrees, element-wise (the conversion [`in_workspace`] callers should use).
pub fn to_deg(x: &[f32; 3]) -> [f32; 3] {
    x.map(Real::to_deg)
}

/// Degrees to radians, element-wise.
pub fn to_rad(x: &[f32; 3]) -> [f32; 3] {
    x.map(Real::deg)
}

impl Controller {
    /// The Agile Wrist controller with default settings, commanding the home configuration.
    pub fn new() -> Self {
        Self::with_config(ControllerConfig::agile_wrist())
    }

    /// A controller with `config`, commanding the home configuration `theta_home` (or the
    /// workspace's safe point if home fails the membership check).
    pub fn with_config(config: ControllerConfig) -> Self {
        let home = config.spm.theta_home();
        let mut command = home;
        let mut command_deg = to_deg(&home);
        if !in_workspace(&command_deg) {
            command_deg = workspace::SAFE_POINT;
            command = to_rad(&command_deg);
            // The conversion round trip may move the point by an ulp; the safe point is
            // strictly inside, so this cannot leave `P`.
            command_deg = to_deg(&command);
        }
        Self {
            config,
            solver: workspace::Solver::new(),
            detector: Detector::new(config.detector),
            command_deg,
            command,
            velocity: [0.0; 3],
            previous: command,
        }
    }

    /// The settings.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The last command, radians.
    pub fn command(&self) -> [f32; 3] {
        self.command
    }

    /// One control step.
    pub fn step(&mut self, input: &StepInput) -> StepOutput {
        let detection = self.detect(&input.currents_ma);
        let held = StepOutput {
            command: self.command,
            ideal: self.command,
            status: StepStatus::InvalidInput,
            projection: workspace::Status::InvalidInput,
            collision: detection.collision,
            command_deg: self.command_deg,
            iterations: 0,
            detection,
            ik_error: None,
            input_error: None,
        };
        let out = match orientation::platform_orientation(&input.base_attitude, &input.reference) {
            Err(e) => StepOutput {
                input_error: Some(e),
                ..held
            },
            Ok(q) => match ik(&self.config.spm, &q) {
                Err(e) => StepOutput {
                    status: StepStatus::Unreachable,
                    ik_error: Some(e),
                    ..held
                },
                Ok(ideal) => self.constrain(ideal, held),
            },
        };
        self.advance(out.command);
        out
    }

    /// Projection of `Theta*` (radians) and the membership check; `held` is the output that
    /// keeps the previous command.
    fn constrain(&mut self, ideal: [f32; 3], held: StepOutput) -> StepOutput {
        let solution = crate::constrain(&mut self.solver, &to_deg(&ideal));
        let status = match solution.status {
            workspace::Status::Inside => StepStatus::Ok,
            workspace::Status::Solved => StepStatus::Projected,
            workspace::Status::MaxIterations | workspace::Status::NumericalError => {
                StepStatus::SolverFallback
            }
            // IK returns finite angles, so this does not happen; hold rather than jump to
            // the safe point.
            workspace::Status::InvalidInput => {
                return StepOutput {
                    ideal,
                    projection: solution.status,
                    ..held
                }
            }
        };
        let command = if status == StepStatus::Ok {
            ideal
        } else {
            to_rad(&solution.x)
        };
        let command_deg = to_deg(&command);
        if !in_workspace(&command_deg) {
            return StepOutput {
                ideal,
                status: StepStatus::Held,
                projection: solution.status,
                iterations: solution.iterations,
                ..held
            };
        }
        StepOutput {
            command,
            ideal,
            status,
            projection: solution.status,
            command_deg,
            iterations: solution.iterations,
            ..held
        }
    }

    /// The detector, with speed and acceleration estimated from the last two commands.
    fn detect(&mut self, currents_ma: &[f32; 3]) -> Detection {
        let ts = self.config.ts;
        let mut velocity = [0.0; 3];
        let mut acceleration = [0.0; 3];
        for (((v, a), (c, p)), v_old) in velocity
            .iter_mut()
            .zip(acceleration.iter_mut())
            .zip(self.command.iter().zip(&self.previous))
            .zip(&self.velocity)
        {
            *v = (c - p) / ts;
            *a = (*v - v_old) / ts;
        }
        self.velocity = velocity;
        self.detector.update(currents_ma, &velocity, &acceleration)
    }

    /// Records the step's command.
    fn advance(&mut self, command: [f32; 3]) {
        self.previous = self.command;
        self.command = command;
        self.command_deg = to_deg(&command);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::orientation::to_wxyz;
    use nalgebra::{Unit, UnitQuaternion, Vector3};

    const LEVEL: [f32; 4] = [1.0, 0.0, 0.0, 0.0];

    fn input(att: [f32; 4], reference: [f32; 4]) -> StepInput {
        StepInput {
            base_attitude: att,
            reference,
            currents_ma: [100.0; 3],
        }
    }

    fn tilt(axis: [f32; 3], deg: f32) -> [f32; 4] {
        to_wxyz(&UnitQuaternion::from_axis_angle(
            &Unit::new_normalize(Vector3::from(axis)),
            deg.to_radians(),
        ))
    }

    /// An orientation that turns the platform axis `v_1` onto the motor axis `u_1`.
    fn degenerate() -> [f32; 4] {
        let spm = Spm::<f32>::agile_wrist();
        let leg = &spm.legs[0];
        let q = UnitQuaternion::rotation_between(&leg.v_home, &leg.u).unwrap();
        to_wxyz(&q)
    }

    fn assert_inside(out: &StepOutput) {
        let deg = to_deg(&out.command);
        assert!(in_workspace(&deg), "{out:?}");
        assert_eq!(deg, out.command_deg);
        // The check the firmware's contract states, also in f64 with the same tolerance.
        for (row, b) in workspace::A.iter().zip(workspace::B) {
            let ax: f64 = row
                .iter()
                .zip(&deg)
                .map(|(a, x)| f64::from(*a) * f64::from(*x))
                .sum();
            assert!(
                ax <= f64::from(b) + f64::from(workspace::FEAS_TOL),
                "{ax} > {b}"
            );
        }
    }

    #[test]
    fn home_and_small_tilts_pass_through() {
        let mut c = Controller::new();
        assert!(c
            .command()
            .iter()
            .all(|t| (t.to_deg() - 135.0).abs() < 1e-4));
        let out = c.step(&input(LEVEL, LEVEL));
        assert_eq!(out.status, StepStatus::Ok);
        assert_eq!(out.projection, workspace::Status::Inside);
        assert_eq!(out.command, out.ideal);
        let out = c.step(&input(tilt([1.0, 0.0, 0.0], 10.0), LEVEL));
        assert_eq!(out.status, StepStatus::Ok);
        assert!(out.command.iter().any(|t| (t.to_deg() - 135.0).abs() > 1.0));
        assert_inside(&out);
    }

    #[test]
    fn large_inclination_is_projected_onto_the_boundary() {
        let mut c = Controller::new();
        let out = c.step(&input(tilt([1.0, 0.3, 0.0], 60.0), LEVEL));
        assert_eq!(out.status, StepStatus::Projected, "{out:?}");
        assert_eq!(out.projection, workspace::Status::Solved);
        assert_inside(&out);
        // The projection is the nearest point: no closer point of P along the segment to
        // Theta* (the segment leaves P right at the command).
        let ideal = to_deg(&out.ideal);
        let beyond: [f32; 3] =
            core::array::from_fn(|i| out.command_deg[i] + 0.01 * (ideal[i] - out.command_deg[i]));
        assert!(!in_workspace(&beyond));
    }

    #[test]
    fn invalid_input_and_unreachable_hold_the_last_command() {
        let mut c = Controller::new();
        let first = c.step(&input(tilt([0.0, 1.0, 0.0], 5.0), LEVEL));
        assert_eq!(first.status, StepStatus::Ok);
        for bad in [
            [f32::NAN, 0.0, 0.0, 0.0],
            [1.0, f32::INFINITY, 0.0, 0.0],
            [0.0; 4],
            [2.0, 0.0, 0.0, 0.0],
        ] {
            for inp in [input(bad, LEVEL), input(LEVEL, bad)] {
                let out = c.step(&inp);
                assert_eq!(out.status, StepStatus::InvalidInput);
                assert!(out.input_error.is_some());
                assert_eq!(out.command, first.command);
                assert_eq!(out.ideal, first.command);
            }
        }
        // With alpha1 = alpha2 = 90 deg every leg reaches every axis except its own motor
        // axis: v_1 = u_1 leaves theta_1 undetermined.
        let out = c.step(&input(LEVEL, degenerate()));
        assert_eq!(out.status, StepStatus::Unreachable, "{out:?}");
        assert_eq!(out.ik_error, Some(IkError::Degenerate(1)));
        assert_eq!(out.command, first.command);
        assert_eq!(out.ideal, first.command);
    }

    #[test]
    fn command_is_always_inside_for_random_and_adversarial_input() {
        // Deterministic pseudo-random quaternions (xorshift), mixed with special values.
        let mut state = 0x2545_f491_u32;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as f32 / u32::MAX as f32 * 2.0 - 1.0
        };
        let specials = [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.0,
            -0.0,
            f32::MAX,
            f32::MIN_POSITIVE,
            1e-30,
        ];
        let mut c = Controller::new();
        let mut counts = [0usize; 6];
        for k in 0..3000 {
            let mut q = |scale: f32| {
                let v = [next(), next(), next(), next()];
                let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
                v.map(|x| x / n * scale)
            };
            // Mostly tilts up to large angles; every 7th step an adversarial component.
            let mut att = q(1.0);
            let reference = match k % 11 {
                0 => degenerate(),
                1 | 4 | 7 => LEVEL,
                _ => q(1.0),
            };
            if k % 11 == 0 {
                att = LEVEL;
            }
            if k % 7 == 0 {
                att[k % 4] = specials[k % specials.len()];
            }
            let currents = [next() * 1e3, specials[k % specials.len()], next()];
            let out = c.step(&StepInput {
                base_attitude: att,
                reference,
                currents_ma: currents,
            });
            assert_inside(&out);
            counts[out.status as usize] += 1;
        }
        // Every path was exercised except the (never expected) fallback ones.
        assert!(
            counts[0] > 0 && counts[1] > 0 && counts[2] > 0 && counts[3] > 0,
            "{counts:?}"
        );
        assert_eq!(counts[5], 0, "{counts:?}");
    }

    #[test]
    fn collision_flags_follow_the_currents() {
        let mut c = Controller::new();
        for _ in 0..20 {
            let out = c.step(&input(LEVEL, LEVEL));
            assert_eq!(out.collision, [false; 3]);
        }
        let out = c.step(&StepInput {
            currents_ma: [100.0, 400.0, 100.0],
            ..input(LEVEL, LEVEL)
        });
        assert_eq!(out.collision, [false, true, false]);
    }
}
