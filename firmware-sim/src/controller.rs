//! The control step of the paper's Fig. 3: base attitude and reference in, joint command out.
//!
//! One call of [`Controller::step`] (every `Ts = 25 ms`):
//!
//! 1. Collision detector ([`crate::detector`]) on the motor currents, with speed and acceleration
//!    estimated from the last commands (backward differences over `Ts`).
//! 2. Orientation ([`crate::orientation`]): `q = q_att* (x) q_ref`, the platform orientation in
//!    the base frame.
//! 3. Inverse kinematics ([`crate::kinematics::ik()`], `f32`, with the fast `atan2`, `acos` and
//!    `hypot` of [`crate::approx`]): the ideal joint reference `Theta*`.
//! 4. Projection onto the workspace polytope `P` ([`crate::workspace`], in degrees) with the
//!    generated explicit `f32` solver (a fixed point-location tree, exact worst case): `theta*`.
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
//! # The rate limit
//!
//! With [`ControllerConfig::max_rate`] set, the command moves at most `step = max_rate * ts`
//! per call (Euclidean norm over the joints, radians), and it stays in `P`. Before the
//! projection, `Theta*` is moved onto the ball of radius `step` around the previous command
//! `c` if it lies outside it ([`toward`]); then it is projected onto `P` as without the limit.
//! Why both hold: `c` is in `P`, so it is its own projection, and the Euclidean projection
//! onto a convex set is nonexpansive, so the projected point is at most `step` from `c`. The
//! solver's accuracy (its `ACCURACY`) may add a little; a last [`toward`] shortens the step to
//! `step` exactly, along the segment from `c` to the projected point, and that segment lies in
//! `P` because both ends do. The result is a point of `P` within `step` of `c` (up to the
//! rounding of the angles), though not always the nearest such point to `Theta*`: that would
//! be the projection onto `P` intersected with the ball, which needs constraints that change
//! every step. This way the projection runs on the fixed polytope, so the solver's worst case
//! is unchanged and the limit adds a constant cost (a few multiplications and at most two
//! square roots). [`StepOutput::rate_limited`] reports a step the limit changed.
//!
//! Before the first step the command is the home configuration (or the workspace's safe point
//! if home were outside `P`). The collision flags are reported, not acted on: the paper's
//! reaction (reverse and return home) is the application's decision.
//!
//! No heap, no panics, no `std`; all state (solver, detector filters, last command)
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

/// The speed limit of the Agile Wrist's servos as the closed-loop simulator models them, rad/s:
/// the slew-rate limit a controller with [`ControllerConfig::max_rate`] would use.
pub const MAX_RATE: f32 = 3.0;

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
    /// The rate limit moved `Theta*` (it was farther than `max_rate * ts` from the previous
    /// command) or shortened the projected step.
    pub rate_limited: bool,
}

/// Settings of the controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig {
    /// The manipulator.
    pub spm: Spm<f32>,
    /// The collision detector.
    pub detector: DetectorParams,
    /// The control period, seconds (for the speed and acceleration estimates and the rate
    /// limit).
    pub ts: f32,
    /// Slew-rate limit of the command, rad/s (Euclidean norm over the three joints, so that
    /// every joint also moves at most this fast); `None` for no limit. See
    /// [the rate limit](self#the-rate-limit).
    pub max_rate: Option<f32>,
}

impl ControllerConfig {
    /// The Agile Wrist, the paper's detector and `Ts = 25 ms`.
    pub fn agile_wrist() -> Self {
        Self {
            spm: Spm::agile_wrist(),
            detector: DetectorParams::DEFAULT,
            ts: TS,
            max_rate: None,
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

/// How far a step that [`toward`] shortened to `step` can still exceed it (radians): the
/// rounding of angles up to 2.4 rad, where an `f32` ulp is 2.4e-7, four ulps in each of the
/// three coordinates.
pub const STEP_ROUNDING: f32 = 4.0 * 1.732_050_8 * 2.4e-7;

/// The Euclidean distance between two joint configurations (the norm of the rate limit).
pub fn distance(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    nalgebra::ComplexField::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
}

/// The point of the segment from `from` to `to` at distance at most `step` (Euclidean) from
/// `from`: `to` itself when it is that close, else the point at distance `step` (a few units
/// of rounding less, and up to the rounding of its coordinates); and whether `to` was moved.
/// A `to` with a NaN is not moved (the caller's checks catch it).
pub fn toward(from: &[f32; 3], to: &[f32; 3], step: f32) -> ([f32; 3], bool) {
    let d = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
    let squared = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    // Squared lengths compared: the square root (a libm call) only when clamping.
    if !(squared > step * step) {
        return (*to, false);
    }
    let scale = step / nalgebra::ComplexField::sqrt(squared) * (1.0 - 4.0 * f32::EPSILON);
    (
        [
            from[0] + d[0] * scale,
            from[1] + d[1] * scale,
            from[2] + d[2] * scale,
        ],
        true,
    )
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
            rate_limited: false,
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

    /// Projection of `Theta*` (radians), the rate limit and the membership check; `held` is
    /// the output that keeps the previous command.
    fn constrain(&mut self, ideal: [f32; 3], held: StepOutput) -> StepOutput {
        let step = self.config.max_rate.map(|rate| rate * self.config.ts);
        let (target, clamped) = match step {
            Some(step) => toward(&self.command, &ideal, step),
            None => (ideal, false),
        };
        let solution = crate::constrain(&mut self.solver, &to_deg(&target));
        let status = match solution.status {
            workspace::Status::Inside => StepStatus::Ok,
            workspace::Status::Solved => StepStatus::Projected,
            // `Infeasible` comes only from `project_with`, which the controller does not call.
            workspace::Status::MaxIterations
            | workspace::Status::NumericalError
            | workspace::Status::Infeasible => StepStatus::SolverFallback,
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
        let mut command = if status == StepStatus::Ok {
            target
        } else {
            to_rad(&solution.x)
        };
        let mut shortened = false;
        if let Some(step) = step {
            // The projection is nonexpansive and the previous command is in `P`, so the step
            // is at most `step` up to the solver's accuracy; this makes it exact, on the
            // segment between two points of `P`.
            (command, shortened) = toward(&self.command, &command, step);
        }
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
            rate_limited: clamped || shortened,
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

    /// Deterministic pseudo-random inputs (xorshift): tilts up to large angles, the level
    /// pose, an orientation IK cannot reach, and every 7th step a NaN, infinite, zero, huge or
    /// tiny component in the attitude and the currents.
    fn adversarial_inputs(count: usize) -> Vec<StepInput> {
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
        (0..count)
            .map(|k| {
                let mut q = |scale: f32| {
                    let v = [next(), next(), next(), next()];
                    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt();
                    v.map(|x| x / n * scale)
                };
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
                StepInput {
                    base_attitude: att,
                    reference,
                    currents_ma: [next() * 1e3, specials[k % specials.len()], next()],
                }
            })
            .collect()
    }

    #[test]
    fn command_is_always_inside_for_random_and_adversarial_input() {
        let mut c = Controller::new();
        let mut counts = [0usize; 6];
        for input in adversarial_inputs(3000) {
            let out = c.step(&input);
            assert_inside(&out);
            assert!(!out.rate_limited);
            counts[out.status as usize] += 1;
        }
        // Every path was exercised except the (never expected) fallback ones.
        assert!(
            counts[0] > 0 && counts[1] > 0 && counts[2] > 0 && counts[3] > 0,
            "{counts:?}"
        );
        assert_eq!(counts[5], 0, "{counts:?}");
    }

    /// The distance between two commands (radians, Euclidean), in `f64`.
    fn distance_f64(a: &[f32; 3], b: &[f32; 3]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (f64::from(*x) - f64::from(*y)).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    #[test]
    fn rate_limit_keeps_every_step_short_and_the_command_inside() {
        // 60 deg/s: 1.5 deg per 25 ms step, far less than the random inputs' jumps.
        let rate = 60f32.to_radians();
        let config = ControllerConfig {
            max_rate: Some(rate),
            ..ControllerConfig::agile_wrist()
        };
        let step = f64::from(rate * config.ts);
        let slack = f64::from(STEP_ROUNDING);
        let mut limited = Controller::with_config(config);
        let mut free = Controller::new();
        let (mut longest_free, mut steps_limited) = (0.0_f64, 0);
        for input in adversarial_inputs(3000) {
            let before = limited.command();
            let out = limited.step(&input);
            assert_inside(&out);
            let moved = distance_f64(&out.command, &before);
            assert!(moved <= step + slack, "{moved} > {step}: {out:?}");
            steps_limited += usize::from(out.rate_limited);
            let before = free.command();
            let out = free.step(&input);
            longest_free = longest_free.max(distance_f64(&out.command, &before));
        }
        // The inputs would make the unlimited command jump, and the limit acted.
        assert!(longest_free > 10.0 * step, "{longest_free}");
        assert!(steps_limited > 1000, "{steps_limited}");
    }

    #[test]
    fn toward_moves_only_points_farther_than_the_step() {
        let from = [2.0, 2.5, 2.2];
        assert_eq!(
            toward(&from, &[2.1, 2.5, 2.2], 0.2),
            ([2.1, 2.5, 2.2], false)
        );
        let (p, moved) = toward(&from, &[3.0, 2.5, 2.2], 0.2);
        assert!(moved);
        assert!((distance_f64(&p, &from) - 0.2).abs() < 1e-6, "{p:?}");
        assert!(p[1] == 2.5 && p[2] == 2.2 && p[0] > 2.0);
        let nan = [f32::NAN, 0.0, 0.0];
        assert!(!toward(&from, &nan, 0.2).1);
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
