//! Closed-loop host simulation of the orientation controller: the paper's
//! scenarios with three ways of turning the ideal joint reference into a servo command.
//!
//! # The loop
//!
//! Every `Ts = 25 ms`: the scenario gives the base attitude (the IMU, exact and noise-free, so
//! runs are deterministic) and the reference; a [`Controller`] computes `Theta*` and `theta*`;
//! the chosen [`Strategy`] picks the command; three [`Servo`]s move towards it; the actual joint
//! angles are then judged with the spec's feasibility model (FK, `zeta_F >= 0.3`, collision
//! rules C1-C3) and the achieved platform orientation (FK of the actual joints) is compared with
//! the desired one. The FK is warm-started from the previous step's pose, which follows the
//! robot's assembly mode along its continuous motion, and falls back to the continuation from
//! home of [`firmware_sim::feasibility::evaluate`] (the grid's definition) at the first step or when
//! Newton fails; [`SimOptions::check_fk_every`] cross-checks the two.
//!
//! Each strategy runs its own controller, servos and synthetic motor currents, so the collision
//! detector sees what that strategy's motion would produce.
//!
//! # Servo model
//!
//! Position-controlled, per joint, integrated with a 1 ms step: the commanded speed is
//! `sign(e) min(|e| / tau, sqrt(2 a_max |e|), v_max)` for the position error `e` (a first-order
//! lag with time constant `tau`, capped by the speed limit and by the speed from which the joint
//! can still stop at the target), and the actual speed follows it with at most `a_max`
//! acceleration. Defaults ([`ServoParams::DEFAULT`]): `tau = 50 ms`, `v_max = 3 rad/s`
//! (172 deg/s; a Dynamixel MX-106 does 4.7 rad/s without load at 12 V), `a_max = 30 rad/s^2`.
//! The model is kinematic: links in collision do not stop the joints (the collision model flags
//! those steps), and there is no load or compliance.
//!
//! # Motor currents
//!
//! A synthetic current per motor (mA): `120 + 30 v / v_max + 15 a / a_max + 40 sin(theta)` plus
//! +-1.5 mA of deterministic noise, and, while the actual configuration collides, a stall:
//! +80 mA a step for every motor, up to +400 mA. This only exercises the detector in the loop;
//! the collision counts of the summary come from the geometric model, not from the detector.

use std::time::Instant;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use firmware_sim::collision_model;
use firmware_sim::controller::{
    Controller, ControllerConfig, StepInput, StepOutput, StepStatus, MAX_RATE, TS,
};
use firmware_sim::feasibility::{self, FeasibilityOptions};
use firmware_sim::kinematics::{fk, ConditionNorm, FkError, Jacobian, Spm};
use firmware_sim::real::Real;

/// The paper's box of eq. 13, `S = [110, 150]^3` degrees.
pub const BOX_S: (f64, f64) = (110.0, 150.0);

/// A scenario of the paper's Sec. V-E.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scenario {
    /// (a) Inertial stabilisation (Fig. 7-8): level platform, the base tilted through large
    /// inclinations about a turning axis.
    Stabilisation,
    /// (b) Tracking a joystick orientation profile while the base moves (Fig. 10).
    Tracking,
}

impl Scenario {
    /// Both scenarios.
    pub const ALL: [Self; 2] = [Self::Stabilisation, Self::Tracking];

    /// The name used on the command line and in file names.
    pub fn name(self) -> &'static str {
        match self {
            Self::Stabilisation => "stabilisation",
            Self::Tracking => "tracking",
        }
    }

    /// Default length, seconds.
    pub fn duration(self) -> f64 {
        match self {
            Self::Stabilisation => 24.0,
            Self::Tracking => 24.0,
        }
    }

    /// Base attitude (body to world) and world-frame reference at time `t`.
    pub fn inputs(self, t: f64) -> (UnitQuaternion<f64>, UnitQuaternion<f64>) {
        match self {
            Self::Stabilisation => {
                // Inclination 0 -> 60 deg -> 0 (smooth) about a horizontal axis that turns
                // twice round, plus a slow yaw of the base.
                let incl = 60.0 * smooth_bump(t / self.duration());
                let azimuth = 2.0 * std::f64::consts::TAU * t / self.duration();
                let axis = Vector3::new(azimuth.cos(), azimuth.sin(), 0.0);
                let yaw = 20f64.to_radians() * (0.2 * t).sin();
                let att = rot(Vector3::z(), yaw) * rot(axis, incl.to_radians());
                (att, UnitQuaternion::identity())
            }
            Self::Tracking => {
                // The base rocks by up to about 19 deg; the joystick holds a sequence of
                // roll-pitch-yaw targets for 3 s each, moving between them in 0.6 s.
                let att = rot(Vector3::x(), 15f64.to_radians() * (0.9 * t).sin())
                    * rot(Vector3::y(), 12f64.to_radians() * (0.55 * t).sin());
                let [roll, pitch, yaw] = joystick(t);
                let reference = rot(Vector3::z(), yaw.to_radians())
                    * rot(Vector3::y(), pitch.to_radians())
                    * rot(Vector3::x(), roll.to_radians());
                (att, reference)
            }
        }
    }
}

impl core::str::FromStr for Scenario {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|sc| sc.name() == s)
            .ok_or_else(|| format!("unknown scenario {s:?} (stabilisation, tracking)"))
    }
}

/// `sin^2(pi s)` on `[0, 1]`, 0 outside: a smooth rise and fall.
fn smooth_bump(s: f64) -> f64 {
    if (0.0..=1.0).contains(&s) {
        (std::f64::consts::PI * s).sin().powi(2)
    } else {
        0.0
    }
}

/// Rotation by `angle` (radians) about `axis`.
fn rot(axis: Vector3<f64>, angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle)
}

/// The joystick's roll, pitch, yaw (degrees) at `t`: targets held for 3 s, cosine blends.
fn joystick(t: f64) -> [f64; 3] {
    const TARGETS: [[f64; 3]; 8] = [
        [0.0, 0.0, 0.0],
        [25.0, 0.0, 0.0],
        [20.0, 30.0, 10.0],
        [-15.0, 15.0, -15.0],
        [-40.0, -15.0, 30.0],
        [0.0, -20.0, 0.0],
        [30.0, 30.0, -40.0],
        [0.0, 0.0, 0.0],
    ];
    let hold = 3.0;
    let blend = 0.6;
    let k = (t / hold).floor().max(0.0) as usize;
    let (from, to) = match (TARGETS.get(k), TARGETS.get(k + 1)) {
        (Some(a), Some(b)) => (a, b),
        (Some(a), None) => (a, a),
        _ => (&TARGETS[TARGETS.len() - 1], &TARGETS[TARGETS.len() - 1]),
    };
    let local = t - k as f64 * hold - (hold - blend);
    let s = if local <= 0.0 {
        0.0
    } else {
        0.5 - 0.5 * (std::f64::consts::PI * (local / blend).min(1.0)).cos()
    };
    std::array::from_fn(|i| from[i] + s * (to[i] - from[i]))
}

/// How the joint command is chosen from the controller's output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    /// The ideal `Theta*`, unconstrained.
    Unconstrained,
    /// `Theta*` clipped to the box `S = [110, 150]^3` deg (paper eq. 13).
    BoxS,
    /// The controller's `theta*`, the projection onto `P`.
    ProjectionP,
    /// The controller's `theta*` with its slew-rate limit at the servos' speed
    /// ([`MAX_RATE`]): inside `P`, at most `MAX_RATE * Ts` per step.
    RateLimitedP,
}

impl Strategy {
    /// All of them, in the order of the summary.
    pub const ALL: [Self; 4] = [
        Self::Unconstrained,
        Self::BoxS,
        Self::ProjectionP,
        Self::RateLimitedP,
    ];

    /// A short name (CSV column prefix).
    pub fn name(self) -> &'static str {
        match self {
            Self::Unconstrained => "theta_ideal",
            Self::BoxS => "box_s",
            Self::ProjectionP => "proj_p",
            Self::RateLimitedP => "proj_p_rate",
        }
    }

    /// The label in plots and the summary.
    pub fn label(self) -> &'static str {
        match self {
            Self::Unconstrained => "Theta* (unconstrained)",
            Self::BoxS => "S (box [110,150]^3)",
            Self::ProjectionP => "theta* (projection onto P)",
            Self::RateLimitedP => "theta*, rate-limited 3 rad/s",
        }
    }

    /// The command (radians) for a controller output; `last` is the previous command of this
    /// strategy, held when the controller had no fresh `Theta*`.
    fn command(self, out: &StepOutput, last: [f64; 3]) -> [f64; 3] {
        let fresh = !matches!(
            out.status,
            StepStatus::Unreachable | StepStatus::InvalidInput
        );
        match self {
            Self::ProjectionP | Self::RateLimitedP => out.command.map(f64::from),
            Self::Unconstrained if fresh => out.ideal.map(f64::from),
            Self::BoxS if fresh => out
                .ideal
                .map(|t| f64::from(t).clamp(BOX_S.0.deg(), BOX_S.1.deg())),
            _ => last,
        }
    }
}

/// Servo limits and time constant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoParams {
    /// First-order lag time constant, s.
    pub tau: f64,
    /// Speed limit, rad/s.
    pub v_max: f64,
    /// Acceleration limit, rad/s^2.
    pub a_max: f64,
    /// Integration step, s.
    pub dt: f64,
}

impl ServoParams {
    /// `tau = 50 ms`, `v_max = 3 rad/s`, `a_max = 30 rad/s^2`, 1 ms integration.
    pub const DEFAULT: Self = Self {
        tau: 0.05,
        v_max: MAX_RATE as f64,
        a_max: 30.0,
        dt: 0.001,
    };
}

/// One position-controlled joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Servo {
    /// Angle, radians.
    pub position: f64,
    /// Speed, rad/s.
    pub velocity: f64,
    /// Acceleration of the last integration step, rad/s^2.
    pub acceleration: f64,
}

impl Servo {
    /// At rest at `position`.
    pub fn new(position: f64) -> Self {
        Self {
            position,
            velocity: 0.0,
            acceleration: 0.0,
        }
    }

    /// Moves towards `target` for `duration` seconds.
    pub fn advance(&mut self, p: &ServoParams, target: f64, duration: f64) {
        let steps = (duration / p.dt).round().max(1.0) as usize;
        let dt = duration / steps as f64;
        for _ in 0..steps {
            let e = target - self.position;
            let speed = (e.abs() / p.tau)
                .min((2.0 * p.a_max * e.abs()).sqrt())
                .min(p.v_max);
            let wanted = speed.copysign(e);
            let a = ((wanted - self.velocity) / dt).clamp(-p.a_max, p.a_max);
            self.velocity += a * dt;
            self.position += self.velocity * dt;
            self.acceleration = a;
        }
    }
}

/// Options of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimOptions {
    /// The scenario.
    pub scenario: Scenario,
    /// Length, seconds (default: the scenario's).
    pub duration: f64,
    /// The servos.
    pub servo: ServoParams,
    /// Measure the host time of each controller step (benchmark figure only).
    pub timing: bool,
    /// Every this many steps (0: never), also judge the actual configuration with the FK by
    /// continuation from home (the grid's definition) and count disagreements with the
    /// warm-started FK in [`SimRun::fk_mismatches`].
    pub check_fk_every: usize,
}

impl SimOptions {
    /// The scenario with its default length and servos, with timing.
    pub fn new(scenario: Scenario) -> Self {
        Self {
            scenario,
            duration: scenario.duration(),
            servo: ServoParams::DEFAULT,
            timing: true,
            check_fk_every: 0,
        }
    }
}

/// One strategy's state at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrategyStep {
    /// The command, degrees.
    pub command_deg: [f64; 3],
    /// The actual joint angles after the step, degrees.
    pub actual_deg: [f64; 3],
    /// `zeta_F` at the actual configuration (0 at a guarded singularity, NaN without FK).
    pub zeta: f64,
    /// The collision model fires at the actual configuration.
    pub collision: bool,
    /// `zeta_F < 0.3` (or an FK that converged onto a singular pose).
    pub singular: bool,
    /// FK from home failed.
    pub no_fk: bool,
    /// Angle between the achieved and the desired platform orientation, degrees (NaN without FK).
    pub error_deg: f64,
    /// The current-based detector fired on some motor.
    pub detected: bool,
    /// The controller's status.
    pub status: StepStatus,
}

impl StrategyStep {
    /// Collision, singular or no FK.
    pub fn infeasible(&self) -> bool {
        self.collision || self.singular || self.no_fk
    }
}

/// One control step of the run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRecord {
    /// Time, s.
    pub t: f64,
    /// Base attitude `[w, x, y, z]`.
    pub attitude: [f64; 4],
    /// Reference `[w, x, y, z]`.
    pub reference: [f64; 4],
    /// `Theta*`, degrees.
    pub ideal_deg: [f64; 3],
    /// Per strategy, in the order of [`Strategy::ALL`].
    pub strategies: [StrategyStep; 4],
}

/// A finished run.
#[derive(Clone, Debug, PartialEq)]
pub struct SimRun {
    /// Its options.
    pub options: SimOptions,
    /// One record per control step.
    pub steps: Vec<StepRecord>,
    /// Host time of each `Controller::step` of the P strategy, ns (empty without timing).
    pub step_ns: Vec<u64>,
    /// Checked steps in which the warm-started FK's verdict differed from the continuation's
    /// (see [`SimOptions::check_fk_every`]).
    pub fk_mismatches: usize,
}

/// Per-strategy totals of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrategySummary {
    /// The strategy.
    pub strategy: Strategy,
    /// Steps with a collision at the actual configuration.
    pub collision_steps: usize,
    /// Steps with `zeta_F < 0.3` at the actual configuration.
    pub singular_steps: usize,
    /// Steps without FK.
    pub no_fk_steps: usize,
    /// Steps with any of the three.
    pub infeasible_steps: usize,
    /// Steps in which the detector fired.
    pub detected_steps: usize,
    /// Mean orientation error, degrees (over the steps with FK).
    pub mean_error_deg: f64,
    /// Largest orientation error, degrees.
    pub max_error_deg: f64,
    /// Mean `|command - Theta*|` (Euclidean, degrees).
    pub mean_deviation_deg: f64,
    /// Steps in which the command differs from `Theta*` by more than 0.01 deg.
    pub constrained_steps: usize,
    /// Smallest `zeta_F` at the actual configuration (NaN steps without FK skipped).
    pub min_zeta: f64,
    /// Largest speed of the command, rad/s (Euclidean over the joints, backward difference).
    pub max_speed: f64,
    /// Largest acceleration of the command, rad/s^2 (second backward difference).
    pub max_acceleration: f64,
}

/// A command farther than this from `Theta*` (degrees) counts as constrained.
const CONSTRAINED_DEG: f64 = 0.01;

impl SimRun {
    /// Totals per strategy, in the order of [`Strategy::ALL`].
    pub fn summary(&self) -> [StrategySummary; 4] {
        std::array::from_fn(|k| {
            let steps = self.steps.iter().map(|r| (&r.strategies[k], &r.ideal_deg));
            let count =
                |f: &dyn Fn(&StrategyStep) -> bool| steps.clone().filter(|(s, _)| f(s)).count();
            let errors: Vec<f64> = steps
                .clone()
                .map(|(s, _)| s.error_deg)
                .filter(|e| e.is_finite())
                .collect();
            let deviations: Vec<f64> = steps
                .clone()
                .map(|(s, ideal)| dist(&s.command_deg, ideal))
                .collect();
            let (max_speed, max_acceleration) = self.command_rates(k);
            StrategySummary {
                strategy: Strategy::ALL[k],
                collision_steps: count(&|s| s.collision),
                singular_steps: count(&|s| s.singular),
                no_fk_steps: count(&|s| s.no_fk),
                infeasible_steps: count(&StrategyStep::infeasible),
                detected_steps: count(&|s| s.detected),
                mean_error_deg: mean(&errors),
                max_error_deg: errors.iter().copied().fold(0.0, f64::max),
                mean_deviation_deg: mean(&deviations),
                constrained_steps: deviations.iter().filter(|d| **d > CONSTRAINED_DEG).count(),
                min_zeta: steps
                    .clone()
                    .map(|(s, _)| s.zeta)
                    .filter(|z| !z.is_nan())
                    .fold(f64::INFINITY, f64::min),
                max_speed,
                max_acceleration,
            }
        })
    }

    /// The largest speed (rad/s) and acceleration (rad/s^2) of strategy `k`'s command, by
    /// backward differences over `Ts` (Euclidean over the joints).
    fn command_rates(&self, k: usize) -> (f64, f64) {
        let ts = f64::from(TS);
        let velocities: Vec<[f64; 3]> = self
            .steps
            .windows(2)
            .map(|w| {
                let (a, b) = (
                    &w[0].strategies[k].command_deg,
                    &w[1].strategies[k].command_deg,
                );
                std::array::from_fn(|j| (b[j] - a[j]).to_radians() / ts)
            })
            .collect();
        let norm = |v: &[f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let speed = velocities.iter().map(norm).fold(0.0, f64::max);
        let acceleration = velocities
            .windows(2)
            .map(|w| norm(&std::array::from_fn(|j| (w[1][j] - w[0][j]) / ts)))
            .fold(0.0, f64::max);
        (speed, acceleration)
    }

    /// Median, 99th percentile and maximum of the host step times, ns.
    pub fn step_time_stats(&self) -> Option<[u64; 3]> {
        let mut v = self.step_ns.clone();
        v.sort_unstable();
        let last = v.len().checked_sub(1)?;
        let at = |q: f64| v.get((last as f64 * q).round() as usize).copied();
        Some([at(0.5)?, at(0.99)?, *v.last()?])
    }

    /// Mean orientation error of `S` and of `P` over the steps in which at least one of them
    /// constrains `Theta*` (elsewhere both follow it and the errors coincide).
    pub fn error_where_constrained(&self) -> (f64, f64, usize) {
        let (box_k, p_k) = (1, 2);
        let rows: Vec<(f64, f64)> = self
            .steps
            .iter()
            .filter(|r| {
                dist(&r.strategies[box_k].command_deg, &r.ideal_deg) > CONSTRAINED_DEG
                    || dist(&r.strategies[p_k].command_deg, &r.ideal_deg) > CONSTRAINED_DEG
            })
            .map(|r| (r.strategies[box_k].error_deg, r.strategies[p_k].error_deg))
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .collect();
        let s: Vec<f64> = rows.iter().map(|r| r.0).collect();
        let p: Vec<f64> = rows.iter().map(|r| r.1).collect();
        (mean(&s), mean(&p), rows.len())
    }
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

fn wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

fn to_f32(q: &[f64; 4]) -> [f32; 4] {
    q.map(|c| c as f32)
}

/// Deterministic noise in `[-1, 1]` (a 32-bit LCG).
#[derive(Clone, Copy, Debug)]
struct Lcg(u32);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        f64::from(self.0 >> 8) / f64::from(1u32 << 24) * 2.0 - 1.0
    }
}

/// Stall current increase per step while the configuration collides, mA.
const STALL_RAMP_MA: f64 = 80.0;
/// Largest stall current increase (the servo's current limit), mA.
const STALL_MAX_MA: f64 = 400.0;

/// The synthetic motor current of a servo, mA.
fn current(servo: &Servo, p: &ServoParams, noise: &mut Lcg, stall_ma: f64) -> f32 {
    (120.0
        + 30.0 * servo.velocity / p.v_max
        + 15.0 * servo.acceleration / p.a_max
        + 40.0 * servo.position.sin()
        + 1.5 * noise.next()
        + stall_ma) as f32
}

/// The state of one strategy's loop.
struct Lane {
    strategy: Strategy,
    controller: Controller,
    servos: [Servo; 3],
    command: [f64; 3],
    noise: [Lcg; 3],
    stall_ma: f64,
    /// The last FK orientation of the actual joints (warm start).
    orientation: Option<UnitQuaternion<f64>>,
}

/// The verdict on an actual configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Judgement {
    orientation: Option<UnitQuaternion<f64>>,
    zeta: f64,
    collision: bool,
    singular: bool,
    no_fk: bool,
}

impl Judgement {
    fn flags(&self) -> (bool, bool, bool) {
        (self.collision, self.singular, self.no_fk)
    }
}

/// Judges the actual joints `theta` (radians): FK warm-started from `warm` (the previous
/// step's pose; the robot moves continuously, so this follows its assembly mode), falling back
/// to the continuation from home of [`feasibility::evaluate`] without a warm start or when
/// Newton fails; then `zeta_F` and the collision model at that pose.
fn judge(
    spm: &Spm<f64>,
    feas: &FeasibilityOptions<f64>,
    theta: &[f64; 3],
    warm: Option<&UnitQuaternion<f64>>,
) -> Judgement {
    let at = |q: UnitQuaternion<f64>, singular_pose: bool| {
        let w = spm.elbow_axes(theta);
        let v = spm.platform_axes(&q);
        let zeta = if singular_pose {
            0.0
        } else {
            Jacobian::from_axes(spm, &w, &v).conditioning(ConditionNorm::Frobenius)
        };
        Judgement {
            orientation: Some(q),
            zeta,
            collision: collision_model::check_axes(spm, &w, &v, &feas.collision).collides(),
            singular: !(zeta >= feas.zeta_min),
            no_fk: false,
        }
    };
    if let Some(q0) = warm {
        match fk(spm, theta, q0) {
            Ok(sol) => return at(sol.orientation, false),
            Err(FkError::Singular { orientation, .. }) => return at(orientation, true),
            Err(_) => {}
        }
    }
    let eval = feasibility::evaluate(spm, theta, feas);
    match (eval.fk, eval.pose) {
        (Ok(sol), _) => at(sol.orientation, false),
        (Err(FkError::Singular { orientation, .. }), _) => at(orientation, true),
        _ => Judgement {
            orientation: None,
            zeta: f64::NAN,
            collision: false,
            singular: false,
            no_fk: true,
        },
    }
}

/// Runs a scenario with all three strategies.
pub fn run(options: &SimOptions) -> SimRun {
    let spm = Spm::<f64>::agile_wrist();
    let feas = FeasibilityOptions::<f64>::default();
    let home = spm.theta_home();
    let rate_limited = ControllerConfig {
        max_rate: Some(MAX_RATE),
        ..ControllerConfig::agile_wrist()
    };
    let mut lanes = Strategy::ALL.map(|strategy| Lane {
        strategy,
        controller: match strategy {
            Strategy::RateLimitedP => Controller::with_config(rate_limited),
            _ => Controller::new(),
        },
        servos: home.map(Servo::new),
        command: home,
        noise: [Lcg(11), Lcg(23), Lcg(37)],
        stall_ma: 0.0,
        orientation: None,
    });
    let n = (options.duration / f64::from(TS)).round() as usize;
    let mut steps = Vec::with_capacity(n);
    let mut step_ns = Vec::with_capacity(if options.timing { n } else { 0 });
    let mut fk_mismatches = 0;
    for k in 0..n {
        let t = k as f64 * f64::from(TS);
        let (att, reference) = options.scenario.inputs(t);
        let desired = att.conjugate() * reference;
        let mut ideal_deg = [0.0; 3];
        let strategies = lanes.each_mut().map(|lane| {
            let currents: [f32; 3] = std::array::from_fn(|j| {
                current(
                    &lane.servos[j],
                    &options.servo,
                    &mut lane.noise[j],
                    lane.stall_ma,
                )
            });
            let input = StepInput {
                base_attitude: to_f32(&wxyz(&att)),
                reference: to_f32(&wxyz(&reference)),
                currents_ma: currents,
            };
            let start = Instant::now();
            let out = lane.controller.step(&input);
            let elapsed = start.elapsed();
            if options.timing && lane.strategy == Strategy::ProjectionP {
                step_ns.push(u64::try_from(elapsed.as_nanos()).unwrap_or(u64::MAX));
            }
            if lane.strategy == Strategy::ProjectionP {
                ideal_deg = out.ideal.map(|t| f64::from(t).to_deg());
            }
            lane.command = lane.strategy.command(&out, lane.command);
            for (servo, target) in lane.servos.iter_mut().zip(&lane.command) {
                servo.advance(&options.servo, *target, f64::from(TS));
            }
            let actual = lane.servos.map(|s| s.position);
            let judged = judge(&spm, &feas, &actual, lane.orientation.as_ref());
            if options.check_fk_every > 0 && k % options.check_fk_every == 0 {
                let reference = judge(&spm, &feas, &actual, None);
                if reference.flags() != judged.flags() {
                    fk_mismatches += 1;
                }
            }
            lane.orientation = judged.orientation.or(lane.orientation);
            let collision = judged.collision;
            lane.stall_ma = if collision {
                (lane.stall_ma + STALL_RAMP_MA).min(STALL_MAX_MA)
            } else {
                0.0
            };
            StrategyStep {
                command_deg: lane.command.map(Real::to_deg),
                actual_deg: actual.map(Real::to_deg),
                zeta: judged.zeta,
                collision,
                singular: judged.singular,
                no_fk: judged.no_fk,
                error_deg: judged
                    .orientation
                    .map_or(f64::NAN, |q| q.angle_to(&desired).to_deg()),
                detected: out.collision.iter().any(|&c| c),
                status: out.status,
            }
        });
        steps.push(StepRecord {
            t,
            attitude: wxyz(&att),
            reference: wxyz(&reference),
            ideal_deg,
            strategies,
        });
    }
    SimRun {
        options: *options,
        steps,
        step_ns,
        fk_mismatches,
    }
}

/// The run as CSV: time, inputs, `Theta*`, and per strategy command, actual angles, `zeta_F`,
/// flags and orientation error (angles in degrees).
pub fn csv(run: &SimRun) -> String {
    use std::fmt::Write as _;
    let mut out =
        String::from("t,att_w,att_x,att_y,att_z,ref_w,ref_x,ref_y,ref_z,ideal_1,ideal_2,ideal_3");
    for s in Strategy::ALL {
        let p = s.name();
        for col in [
            "cmd_1",
            "cmd_2",
            "cmd_3",
            "act_1",
            "act_2",
            "act_3",
            "zeta",
            "collision",
            "singular",
            "no_fk",
            "error_deg",
            "detected",
            "status",
        ] {
            let _ = write!(out, ",{p}_{col}");
        }
    }
    out.push('\n');
    for r in &run.steps {
        let _ = write!(out, "{:.3}", r.t);
        for v in r.attitude.iter().chain(&r.reference) {
            let _ = write!(out, ",{v:.6}");
        }
        for v in &r.ideal_deg {
            let _ = write!(out, ",{v:.4}");
        }
        for s in &r.strategies {
            for v in s.command_deg.iter().chain(&s.actual_deg) {
                let _ = write!(out, ",{v:.4}");
            }
            let _ = write!(
                out,
                ",{:.4},{},{},{},{:.4},{},{:?}",
                s.zeta,
                u8::from(s.collision),
                u8::from(s.singular),
                u8::from(s.no_fk),
                s.error_deg,
                u8::from(s.detected),
                s.status
            );
        }
        out.push('\n');
    }
    out
}

/// The joint-space view of `P`: its facets (degrees) as `(normals, offsets)`.
pub fn workspace_facets() -> (Vec<[f64; 3]>, Vec<f64>) {
    let normals = firmware_sim::workspace::A
        .iter()
        .map(|r| r.map(f64::from))
        .collect();
    let offsets = firmware_sim::workspace::B
        .iter()
        .map(|&b| f64::from(b))
        .collect();
    (normals, offsets)
}

/// Unit quaternion from `[w, x, y, z]` (for reading records back).
pub fn quaternion(q: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// Steps after the start or end of a collision episode during which detector firings belong
/// to it: the filter rings after the current steps of a stall and its release (its pole at
/// about -0.79 decays by a factor 10 in 10 steps).
pub const EPISODE_RINGING_STEPS: usize = 20;

/// Collision episodes of one strategy (runs of consecutive collision steps) and how the
/// current-based detector saw them. The currents of step `k` come from the motion up to step
/// `k - 1`, so the detector can see an episode that starts at step `k` at step `k + 1` first.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DetectorSummary {
    /// Runs of consecutive steps in collision.
    pub episodes: usize,
    /// Episodes that the detector flagged within two steps of their start.
    pub detected: usize,
    /// Detector firings farther than [`EPISODE_RINGING_STEPS`] from the start or end of any
    /// episode.
    pub false_alarms: usize,
}

impl SimRun {
    /// The detector against the collision model, for strategy index `k` of [`Strategy::ALL`].
    pub fn detector_summary(&self, k: usize) -> DetectorSummary {
        let mut out = DetectorSummary::default();
        let mut start = 0;
        let mut change: Option<usize> = None;
        let mut counted = true;
        let mut previous = false;
        for (i, r) in self.steps.iter().enumerate() {
            let s = &r.strategies[k];
            if s.detected {
                if previous && !counted && i - start <= 2 {
                    out.detected += 1;
                    counted = true;
                }
                if change.is_none_or(|c| i - c > EPISODE_RINGING_STEPS) {
                    out.false_alarms += 1;
                }
            }
            if s.collision != previous {
                change = Some(i);
            }
            if s.collision && !previous {
                out.episodes += 1;
                start = i;
                counted = false;
            }
            previous = s.collision;
        }
        out
    }
}

/// Vertices of `P` (degrees) from its facets.
pub fn workspace_vertices() -> Vec<[f64; 3]> {
    let (normals, offsets) = workspace_facets();
    let rows: Vec<Vec<f64>> = normals.iter().map(|n| n.to_vec()).collect();
    let interior = firmware_sim::workspace::SAFE_POINT.map(f64::from).to_vec();
    qpgen::math::geometry::vertices(&rows, &offsets, &interior)
        .unwrap_or_default()
        .into_iter()
        .filter_map(|v| <[f64; 3]>::try_from(v).ok())
        .collect()
}

/// Volumes of `P` and of `S`, deg^3.
pub fn volumes() -> (f64, f64) {
    let (normals, offsets) = workspace_facets();
    let rows: Vec<Vec<f64>> = normals.iter().map(|n| n.to_vec()).collect();
    let interior = firmware_sim::workspace::SAFE_POINT.map(f64::from).to_vec();
    let vertices: Vec<Vec<f64>> = workspace_vertices().iter().map(|v| v.to_vec()).collect();
    let p =
        qpgen::math::geometry::volume(&rows, &offsets, &interior, &vertices).unwrap_or(f64::NAN);
    (p, (BOX_S.1 - BOX_S.0).powi(3))
}

/// The faces of the box `S`.
fn box_faces() -> Vec<Vec<[f64; 3]>> {
    let (lo, hi) = BOX_S;
    let mut normals = Vec::new();
    let mut offsets = Vec::new();
    for axis in 0..3 {
        let mut n = [0.0; 3];
        n[axis] = 1.0;
        normals.push(n);
        offsets.push(hi);
        n[axis] = -1.0;
        normals.push(n);
        offsets.push(-lo);
    }
    let vertices: Vec<[f64; 3]> = (0..8)
        .map(|i| [0, 1, 2].map(|k| if (i >> k) & 1 == 1 { hi } else { lo }))
        .collect();
    qpgen_workspace::plot::polytope_faces(&normals, &offsets, &vertices, 1e-9)
}

/// The figures of a run as `(file name, SVG)`: the joint angles against time (paper Fig. 8)
/// with the orientation error, and the joint-space view of `Theta*`, `theta*` and `P` (Fig. 9).
pub fn plots(run: &SimRun) -> Vec<(String, String)> {
    use qpgen_workspace::plot::{
        charts_svg, polytope_faces, scenes_svg, Chart, Path3, PointSet3, Polytope3, Scene3, Series,
        Style, View,
    };
    let name = run.options.scenario.name();
    let t: Vec<f64> = run.steps.iter().map(|r| r.t).collect();
    let ideal_style = Style::line("black").with_dash("2 3").with_width(1.2);
    let p_style = Style::line("#d62728").with_width(1.8);
    let s_style = Style::dashed("#1f77b4").with_width(1.5);
    let mut charts: Vec<Chart> = (0..3)
        .map(|j| {
            let series = |f: &dyn Fn(&StepRecord) -> f64| run.steps.iter().map(f).collect();
            Chart {
                title: format!("joint {}", j + 1),
                x_label: "time [s]".into(),
                y_label: format!("theta{} [deg]", j + 1),
                series: vec![
                    Series::new(
                        "Theta* (IK)",
                        t.clone(),
                        series(&|r| r.ideal_deg[j]),
                        ideal_style.clone(),
                    ),
                    Series::new(
                        "S (box)",
                        t.clone(),
                        series(&|r| r.strategies[1].command_deg[j]),
                        s_style.clone(),
                    ),
                    Series::new(
                        "theta* (P)",
                        t.clone(),
                        series(&|r| r.strategies[2].command_deg[j]),
                        p_style.clone(),
                    ),
                ],
                hlines: vec![
                    (
                        BOX_S.0,
                        Style::dashed("#999999").with_width(0.8),
                        "110".into(),
                    ),
                    (
                        BOX_S.1,
                        Style::dashed("#999999").with_width(0.8),
                        "150".into(),
                    ),
                ],
                ..Chart::default()
            }
        })
        .collect();
    let error = |k: usize| {
        run.steps
            .iter()
            .map(|r| r.strategies[k].error_deg)
            .collect()
    };
    charts.push(Chart {
        title: "orientation error (achieved vs desired)".into(),
        x_label: "time [s]".into(),
        y_label: "error [deg]".into(),
        series: vec![
            Series::new("Theta*", t.clone(), error(0), ideal_style.clone()),
            Series::new("S", t.clone(), error(1), s_style.clone()),
            Series::new("P", t.clone(), error(2), p_style.clone()),
        ],
        ..Chart::default()
    });
    let joints = charts_svg(
        &charts,
        1,
        900.0,
        260.0,
        &format!("{name}: Theta*, theta* (P) and the S result per joint"),
    );

    // Fig. 9: P, S, the Theta* and theta* trajectories, and the step where the projection
    // moved Theta* farthest. Theta* far outside the plotted range (wrapped IK angles) is
    // left out of the cloud.
    let (normals, offsets) = workspace_facets();
    let faces = polytope_faces(&normals, &offsets, &workspace_vertices(), 1e-6);
    let in_view = |p: &[f64; 3]| p.iter().all(|x| (30.0..=240.0).contains(x));
    let ideal_pts: Vec<[f64; 3]> = run
        .steps
        .iter()
        .map(|r| r.ideal_deg)
        .filter(in_view)
        .collect();
    let p_pts: Vec<[f64; 3]> = run
        .steps
        .iter()
        .map(|r| r.strategies[2].command_deg)
        .collect();
    let farthest = run
        .steps
        .iter()
        .filter(|r| in_view(&r.ideal_deg))
        .max_by(|a, b| {
            dist(&a.ideal_deg, &a.strategies[2].command_deg)
                .total_cmp(&dist(&b.ideal_deg, &b.strategies[2].command_deg))
        });
    let mut points = vec![
        PointSet3 {
            radius: 1.5,
            max_points: Some(600),
            ..PointSet3::new("Theta* (IK)", ideal_pts, "#444444")
        },
        PointSet3 {
            radius: 1.5,
            max_points: Some(600),
            ..PointSet3::new("theta* (P)", p_pts.clone(), "#d62728")
        },
    ];
    let mut paths = vec![Path3::new(
        "theta* path",
        p_pts,
        Style::line("#d62728").with_width(0.8),
    )];
    let mut title = format!("{name}: Theta* projected onto P (joint space, deg)");
    if let Some(r) = farthest {
        let (a, b) = (r.ideal_deg, r.strategies[2].command_deg);
        paths.push(Path3::new(
            "projection",
            vec![a, b],
            Style::dashed("black").with_width(1.5),
        ));
        points.push(PointSet3 {
            radius: 4.0,
            ..PointSet3::new("largest correction", vec![a, b], "black")
        });
        title = format!(
            "{title}; largest: Theta* = [{:.1}, {:.1}, {:.1}] -> theta* = [{:.1}, {:.1}, {:.1}]",
            a[0], a[1], a[2], b[0], b[1], b[2]
        );
    }
    let scene = Scene3 {
        title: String::new(),
        axis_labels: ["theta1".into(), "theta2".into(), "theta3".into()],
        points,
        polytopes: vec![
            Polytope3::new("P", faces, "#2ca02c"),
            Polytope3 {
                fill_opacity: 0.05,
                edge: "#1f77b4".into(),
                ..Polytope3::new("S", box_faces(), "#1f77b4")
            },
        ],
        paths,
    };
    let views = [
        (scene.clone(), View::default()),
        (
            scene,
            View {
                azimuth_deg: 125.0,
                elevation_deg: 20.0,
            },
        ),
    ];
    let space = scenes_svg(&views, 2, 620.0, 560.0, &title);
    vec![
        (format!("{name}-joints.svg"), joints),
        (format!("{name}-joint-space.svg"), space),
    ]
}
