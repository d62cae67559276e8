//! Runs the scenario through the control step ([`Controller::step`]) and reports each step, one
//! line each, and the instruction-count figures; also parses those lines (for the host test).
//!
//! A step line is
//!
//! ```text
//! step <k> <c1> <c2> <c3> proj=<n|-> step=<n> deg=<d1>,<d2>,<d3> col=<f1><f2><f3> <projection status> <step status>
//! ```
//!
//! with the command `c_i` as the hexadecimal bits of its `f32` (radians, exact), the
//! instruction counts of the projection (`-` when none ran) and of the whole control step, the
//! command in degrees for reading, the collision flags of the three motors (`0` or `1` each),
//! then the `Debug` forms of the two statuses.

use core::fmt::{self, Write};
use core::hint::black_box;

use firmware_sim::controller::{
    distance, to_deg, to_rad, Controller, ControllerConfig, StepInput, StepOutput, MAX_RATE,
    STEP_ROUNDING,
};
use firmware_sim::real::Real;
use firmware_sim::workspace;

use crate::scenario;

/// The ideal configuration `Theta*` (radians) in the polytope's unit, degrees: the same
/// conversion the controller applies before its projection
/// ([`firmware_sim::controller::to_deg`]), so that the timed copy of the projection sees
/// bit for bit the controller's input.
pub fn ideal_degrees(theta: &[f32; 3]) -> [f32; 3] {
    to_deg(theta)
}

/// Whether the step ran a projection: it did unless the input was rejected or the IK failed
/// (then `ideal` is the previous command, not an IK result).
pub fn projection_ran(output: &StepOutput) -> bool {
    output.input_error.is_none() && output.ik_error.is_none()
}

/// Counts instructions between two points of the program.
pub trait Stopwatch {
    /// A timestamp, to pass to [`Stopwatch::instructions_since`].
    fn start(&mut self) -> u32;
    /// Instructions executed since `start` returned `start`.
    fn instructions_since(&mut self, start: u32) -> u32;
}

/// A stopwatch that always reads zero (the host, where instructions are not counted).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoStopwatch;

impl Stopwatch for NoStopwatch {
    fn start(&mut self) -> u32 {
        0
    }
    fn instructions_since(&mut self, _start: u32) -> u32 {
        0
    }
}

/// The figures over a run, and whether every command was in the workspace.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Verdict {
    /// Steps whose command is outside the workspace polytope (or not finite); must be 0.
    pub outside: usize,
    /// Steps with a projection where the timed copy of the projection disagrees with the
    /// controller: another solver status, or (for a fresh command) another command than the
    /// controller's rule gives (`Theta*` itself when inside `P`, else the solution). 0 unless
    /// the controller's projection input or warm start differs from the copy's.
    pub mismatched: usize,
    /// Instructions per projection (steps where the controller ran one).
    pub projection: Figures,
    /// Instructions per control step (all steps).
    pub step: Figures,
    /// Instructions per projection of the solver's hard inputs ([`workspace::HARD_INPUTS`]).
    pub hard: Figures,
    /// Projections (scenario and hard inputs) that took more instructions than the solver's
    /// stated worst case, [`workspace::WORST_CASE_INSTRUCTIONS_CORTEX_M4F`]; must be 0 on the
    /// target (the host counts zero).
    pub over_bound: usize,
}

/// Median and maximum of a set of counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Figures {
    /// How many counts.
    pub count: usize,
    /// The median (the upper one for an even count).
    pub median: u32,
    /// The maximum.
    pub max: u32,
}

impl Figures {
    /// The figures of `counts` (sorted in place).
    pub fn of(counts: &mut [u32]) -> Self {
        counts.sort_unstable();
        Self {
            count: counts.len(),
            median: counts.get(counts.len() / 2).copied().unwrap_or(0),
            max: counts.last().copied().unwrap_or(0),
        }
    }
}

impl fmt::Display for Figures {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "n={} median={} max={}",
            self.count, self.median, self.max
        )
    }
}

/// One control step and the instructions it took, fenced with [`black_box`] so that the
/// compiler cannot move the work across the stopwatch reads.
fn timed_step<S: Stopwatch>(
    watch: &mut S,
    controller: &mut Controller,
    input: &StepInput,
) -> (StepOutput, u32) {
    let t0 = watch.start();
    let output = black_box(controller).step(black_box(input));
    black_box(&output);
    (output, watch.instructions_since(t0))
}

/// Runs every step of the scenario: times the control step and, on a copy of the solver that
/// sees the same inputs (so the same warm start), the projection; writes one line per step and
/// the summary lines. The timed regions are fenced with [`black_box`] so that the compiler
/// cannot move the work across the stopwatch reads.
pub fn run<W: Write, S: Stopwatch>(out: &mut W, watch: &mut S) -> Result<Verdict, fmt::Error> {
    let mut controller = Controller::new();
    let mut shadow = workspace::Solver::new();
    let mut projection_counts = [0u32; scenario::STEPS];
    let mut step_counts = [0u32; scenario::STEPS];
    let mut n_projection = 0;
    let mut outside = 0;
    let mut mismatched = 0;
    for ((k, input), step_count) in scenario::inputs().enumerate().zip(&mut step_counts) {
        let output;
        (output, *step_count) = timed_step(watch, &mut controller, &input);

        let mut projection_count = None;
        if projection_ran(&output) {
            let reference = ideal_degrees(&output.ideal);
            let t1 = watch.start();
            let solution = firmware_sim::constrain(black_box(&mut shadow), black_box(&reference));
            black_box(&solution);
            let count = watch.instructions_since(t1);
            if let Some(slot) = projection_counts.get_mut(n_projection) {
                *slot = count;
                n_projection += 1;
            }
            projection_count = Some(count);
            let expected = match solution.status {
                workspace::Status::Inside => output.ideal,
                _ => to_rad(&solution.x),
            };
            if solution.status != output.projection
                || (output.status.is_fresh() && expected != output.command)
            {
                mismatched += 1;
            }
        }
        if !in_workspace(&output.command) {
            outside += 1;
        }
        let c = output.command;
        write!(
            out,
            "step {k} {:08x} {:08x} {:08x} proj=",
            c[0].to_bits(),
            c[1].to_bits(),
            c[2].to_bits()
        )?;
        match projection_count {
            Some(n) => write!(out, "{n}")?,
            None => out.write_char('-')?,
        }
        let d = c.map(Real::to_deg);
        let [f1, f2, f3] = output.collision.map(u8::from);
        writeln!(
            out,
            " step={step_count} deg={:.3},{:.3},{:.3} col={f1}{f2}{f3} {:?} {:?}",
            d[0], d[1], d[2], output.projection, output.status
        )?;
    }
    let bound = workspace::WORST_CASE_INSTRUCTIONS_CORTEX_M4F;
    let mut over_bound = projection_counts
        .iter()
        .take(n_projection)
        .filter(|&&c| c > bound)
        .count();
    let mut hard_counts = [0u32; workspace::HARD_INPUTS.len()];
    for (i, (input, count)) in workspace::HARD_INPUTS
        .iter()
        .zip(&mut hard_counts)
        .enumerate()
    {
        let t = watch.start();
        let solution = firmware_sim::constrain(black_box(&mut shadow), black_box(input));
        black_box(&solution);
        *count = watch.instructions_since(t);
        over_bound += usize::from(*count > bound);
        writeln!(
            out,
            "hard {i} proj={count} tests={} {:?}",
            solution.iterations, solution.status
        )?;
    }
    let verdict = Verdict {
        outside,
        mismatched,
        projection: Figures::of(projection_counts.get_mut(..n_projection).unwrap_or(&mut [])),
        step: Figures::of(&mut step_counts),
        hard: Figures::of(&mut hard_counts),
        over_bound,
    };
    writeln!(
        out,
        "summary projection {} bound={bound}",
        verdict.projection
    )?;
    writeln!(
        out,
        "summary hard-inputs projection {} bound={bound} over-bound={over_bound}",
        verdict.hard
    )?;
    writeln!(out, "summary step {}", verdict.step)?;
    writeln!(
        out,
        "summary outside={} mismatched={}",
        verdict.outside, verdict.mismatched
    )?;
    Ok(verdict)
}

/// What the rate-limited pass found: every command in the workspace and no step longer than
/// the limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RateVerdict {
    /// Steps whose command is outside the workspace polytope (or not finite); must be 0.
    pub outside: usize,
    /// Steps that moved the command farther than the limit (plus the rounding of the angles);
    /// must be 0.
    pub over: usize,
    /// Steps the limit changed.
    pub limited: usize,
    /// The longest step, radians (Euclidean).
    pub longest: f32,
    /// The limit per step, radians: [`MAX_RATE`] times the control period.
    pub limit: f32,
    /// Instructions per control step.
    pub step: Figures,
}

/// Runs the scenario again through a controller with the slew-rate limit
/// ([`ControllerConfig::max_rate`] = [`MAX_RATE`]), timing each step, and writes its summary
/// lines (`summary rate-limited ...`).
pub fn run_rate_limited<W: Write, S: Stopwatch>(
    out: &mut W,
    watch: &mut S,
) -> Result<RateVerdict, fmt::Error> {
    let config = ControllerConfig {
        max_rate: Some(MAX_RATE),
        ..ControllerConfig::agile_wrist()
    };
    let limit = MAX_RATE * config.ts;
    let mut controller = Controller::with_config(config);
    let mut step_counts = [0u32; scenario::STEPS];
    let (mut outside, mut over, mut limited, mut longest) = (0, 0, 0, 0.0_f32);
    for (input, step_count) in scenario::inputs().zip(&mut step_counts) {
        let before = controller.command();
        let output;
        (output, *step_count) = timed_step(watch, &mut controller, &input);
        if !in_workspace(&output.command) {
            outside += 1;
        }
        let moved = distance(&before, &output.command);
        if moved.is_nan() || moved > limit + STEP_ROUNDING {
            over += 1;
        }
        longest = longest.max(moved);
        limited += usize::from(output.rate_limited);
    }
    let verdict = RateVerdict {
        outside,
        over,
        limited,
        longest,
        limit,
        step: Figures::of(&mut step_counts),
    };
    writeln!(out, "summary rate-limited step {}", verdict.step)?;
    writeln!(
        out,
        "summary rate-limited limit={:.4} rad/step longest={:.4} limited={} outside={} over={}",
        verdict.limit, verdict.longest, verdict.limited, verdict.outside, verdict.over
    )?;
    Ok(verdict)
}

/// Slack on top of [`workspace::FEAS_TOL`] for a command that went from degrees to radians
/// and back: a few `f32` ulps at 135 deg (1.5e-5 deg each).
pub const ROUND_TRIP_SLACK_DEG: f32 = 1e-4;

/// Whether `command` (radians) is finite and inside the workspace polytope: every row of
/// `A (x - SAFE_POINT) <= B - A SAFE_POINT + FEAS_TOL` (the solver's contract) holds with
/// [`ROUND_TRIP_SLACK_DEG`] added.
pub fn in_workspace(command: &[f32; 3]) -> bool {
    let x = command.map(Real::to_deg);
    let c = workspace::SAFE_POINT;
    x.iter().all(|v| v.is_finite())
        && workspace::A.iter().zip(workspace::B).all(|(a, b)| {
            let dot = |p: [f32; 3]| a[0] * p[0] + a[1] * p[1] + a[2] * p[2];
            let centred = [x[0] - c[0], x[1] - c[1], x[2] - c[2]];
            dot(centred) <= b - dot(c) + workspace::FEAS_TOL + ROUND_TRIP_SLACK_DEG
        })
}

/// One step line, parsed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepLine<'a> {
    /// The step number.
    pub step: usize,
    /// The command, radians (bit-exact).
    pub command: [f32; 3],
    /// Instructions of the projection, if one ran.
    pub projection_instructions: Option<u32>,
    /// Instructions of the whole control step.
    pub step_instructions: u32,
    /// The collision flags of the three motors.
    pub collision: [bool; 3],
    /// The `Debug` forms of the projection status and the step status.
    pub statuses: &'a str,
}

/// Parses a step line; `None` for any other line or a malformed one.
pub fn parse_step_line(line: &str) -> Option<StepLine<'_>> {
    let mut fields = line.trim_end().splitn(10, ' ');
    if fields.next()? != "step" {
        return None;
    }
    let step = fields.next()?.parse().ok()?;
    let mut command = [0.0f32; 3];
    for c in &mut command {
        *c = f32::from_bits(u32::from_str_radix(fields.next()?, 16).ok()?);
    }
    let projection_instructions = match fields.next()?.strip_prefix("proj=")? {
        "-" => None,
        n => Some(n.parse().ok()?),
    };
    let step_instructions = fields.next()?.strip_prefix("step=")?.parse().ok()?;
    fields.next()?.strip_prefix("deg=")?;
    let mut collision = [false; 3];
    let flags = fields.next()?.strip_prefix("col=")?.as_bytes();
    if flags.len() != 3 {
        return None;
    }
    for (c, flag) in collision.iter_mut().zip(flags) {
        *c = match flag {
            b'0' => false,
            b'1' => true,
            _ => return None,
        };
    }
    Some(StepLine {
        step,
        command,
        projection_instructions,
        step_instructions,
        collision,
        statuses: fields.next()?,
    })
}
