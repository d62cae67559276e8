//! `spm-grid`: classifies a joint-space grid of the Agile Wrist into feasible and forbidden
//! configurations (FK from home by continuation, conditioning index, collision model; see
//! `spm-kinematics.md`) and writes the labelled grid (JSON, version 1) and optionally a CSV.
//!
//! ```text
//! cargo run --release -p spm-sim --bin spm-grid -- -o grids/agile_wrist_grid.json
//! ```

use std::fmt::Write as _;
use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};
use firmware_sim::collision_model::CollisionParams;
use firmware_sim::feasibility::FeasibilityOptions;
use firmware_sim::kinematics::{ConditionNorm, Continuation, Spm, SpmParams};
use firmware_sim::real::Real;
use qpgen_workspace::grid::{GridFileOut, Number as Num};
use serde::Serialize;
use spm_sim::grid::{
    classify, Classification, Counts, Grid, GridOptions, Progress, SPEC_COUNTS,
    SPEC_COUNT_TOLERANCE,
};

/// Classify the joint-space grid of the Agile Wrist SPM into feasible and forbidden configurations.
///
/// A point is forbidden if the FK from home by continuation fails, the conditioning index is
/// below --zeta-min, or the collision model (rules C1-C3) reports a collision. All angles are in
/// degrees. The same bounds apply to theta1, theta2 and theta3, so the cyclic symmetry of the
/// legs is used (one evaluation per orbit) unless --no-symmetry is given.
#[derive(Debug, Parser)]
#[command(name = "spm-grid", version)]
struct Args {
    /// Write the labelled grid (JSON, version 1) to this file.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Also write `theta1,theta2,theta3,label` rows (label `feasible` or `forbidden`).
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Lower bound of every joint angle.
    #[arg(long, default_value_t = 60.0, allow_negative_numbers = true)]
    lower: f64,
    /// Upper bound of every joint angle (the last grid value is the largest on-grid value up to it).
    #[arg(long, default_value_t = 170.0, allow_negative_numbers = true)]
    upper: f64,
    /// Grid spacing.
    #[arg(long, default_value_t = 2.0)]
    step: f64,
    /// Minimum conditioning index of a feasible configuration.
    #[arg(long, default_value_t = 0.3)]
    zeta_min: f64,
    /// Norm of the conditioning index.
    #[arg(long, value_enum, default_value_t = Norm::Frobenius)]
    norm: Norm,
    /// Elbow housing radius rho_E.
    #[arg(long, default_value_t = 12.0)]
    rho_e: f64,
    /// Distal link half-width h_D.
    #[arg(long, default_value_t = 7.0)]
    h_d: f64,
    /// Clearance added to the distance limits.
    #[arg(long, default_value_t = 6.0)]
    clearance: f64,
    /// Lower hinge stop phi_min.
    #[arg(long, default_value_t = 20.0)]
    phi_min: f64,
    /// Upper hinge stop phi_max.
    #[arg(long, default_value_t = 140.0)]
    phi_max: f64,
    /// Continuation stages from home.
    #[arg(long, default_value_t = Continuation::DEFAULT.stages)]
    stages: u32,
    /// Newton steps per continuation stage (at most).
    #[arg(long, default_value_t = Continuation::DEFAULT.steps_per_stage)]
    steps_per_stage: u32,
    /// Extra Newton steps at the last stage.
    #[arg(long, default_value_t = Continuation::DEFAULT.final_steps)]
    final_steps: u32,
    /// Worker threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Evaluate every point instead of one per symmetry orbit.
    #[arg(long)]
    no_symmetry: bool,
    /// Fail unless the counts match spm-kinematics.md Sec. 9 within 0.1% (default settings only).
    #[arg(long)]
    check_spec: bool,
}

/// The `--norm` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Norm {
    /// Weighted Frobenius norm, zeta_F (the spec's default).
    Frobenius,
    /// 2-norm, zeta_2 = s_min / s_max.
    Spectral,
}

impl Norm {
    fn condition_norm(self) -> ConditionNorm {
        match self {
            Self::Frobenius => ConditionNorm::Frobenius,
            Self::Spectral => ConditionNorm::Spectral,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::Frobenius => "frobenius",
            Self::Spectral => "spectral",
        }
    }
}

#[derive(Serialize)]
struct Provenance<'a> {
    tool: &'a str,
    command: String,
    params: Params<'a>,
    counts: CountsOut,
}

#[derive(Serialize)]
struct Params<'a> {
    spec: &'a str,
    robot: &'a str,
    alpha1: Num,
    alpha2: Num,
    beta: Num,
    gamma: Num,
    psi0: Num,
    working_mode: [i8; 3],
    zeta_min: Num,
    norm: &'a str,
    collision: CollisionOut,
    continuation: ContinuationOut,
    symmetry: bool,
}

/// [`Continuation`], as written into the provenance.
#[derive(Serialize)]
struct ContinuationOut {
    stages: u32,
    steps_per_stage: u32,
    final_steps: u32,
}

impl From<Continuation> for ContinuationOut {
    fn from(c: Continuation) -> Self {
        Self {
            stages: c.stages,
            steps_per_stage: c.steps_per_stage,
            final_steps: c.final_steps,
        }
    }
}

#[derive(Serialize)]
struct CollisionOut {
    rho_e: Num,
    h_d: Num,
    clearance: Num,
    phi_min: Num,
    phi_max: Num,
}

#[derive(Serialize)]
struct CountsOut {
    #[serde(flatten)]
    counts: Counts,
    evaluated: usize,
}

fn main() {
    if let Err(err) = run() {
        eprintln!("spm-grid: error: {err:#}");
        std::process::exit(1);
    }
}

fn run() -> Result<()> {
    let args = Args::parse();
    let grid = Grid::cube(args.lower, args.upper, args.step).context("invalid grid")?;
    let [axis, _, _] = grid.axes();
    if (axis.upper() - args.upper).abs() > 1e-9 * args.step {
        eprintln!(
            "spm-grid: note: {} is not on the grid; the last value is {}",
            args.upper,
            axis.upper()
        );
    }
    if !(args.zeta_min.is_finite() && (0.0..=1.0).contains(&args.zeta_min)) {
        bail!("--zeta-min must lie in [0, 1], got {}", args.zeta_min);
    }
    let angles = [
        args.rho_e,
        args.h_d,
        args.clearance,
        args.phi_min,
        args.phi_max,
    ];
    if angles.iter().any(|a| !a.is_finite()) || args.phi_min > args.phi_max {
        bail!("collision parameters must be finite, with --phi-min <= --phi-max");
    }
    if args.stages == 0 {
        bail!("--stages must be at least 1");
    }
    let spm = Spm::<f64>::agile_wrist();
    let options = GridOptions {
        feasibility: FeasibilityOptions {
            zeta_min: args.zeta_min,
            norm: args.norm.condition_norm(),
            collision: CollisionParams::from_degrees(
                args.rho_e,
                args.h_d,
                args.clearance,
                args.phi_min,
                args.phi_max,
            ),
            continuation: Continuation {
                stages: args.stages,
                steps_per_stage: args.steps_per_stage,
                final_steps: args.final_steps,
            },
        },
        threads: args.threads,
        use_symmetry: !args.no_symmetry,
    };

    let start = Instant::now();
    let progress = Progress::default();
    let finished = AtomicBool::new(false);
    let result = std::thread::scope(|s| {
        if std::io::stderr().is_terminal() {
            s.spawn(|| show_progress(&progress, &finished, start));
        }
        let result = classify(&spm, &grid, &options, Some(&progress));
        finished.store(true, Ordering::Relaxed);
        result
    });
    let elapsed = start.elapsed();

    let defaults = is_default(&args);
    print_summary(&result, &options, elapsed, defaults);
    if args.check_spec {
        if !defaults {
            bail!("--check-spec needs the default grid and model settings");
        }
        let off = result.counts.spec_mismatches();
        if !off.is_empty() {
            bail!("counts differ from spm-kinematics.md Sec. 9 by more than 0.1%: {off:?}");
        }
        println!("counts match spm-kinematics.md Sec. 9 within 0.1%");
    }
    if let Some(path) = &args.output {
        let json = grid_json(&spm, &result, &args, &options)?;
        write_atomic(path, json.as_bytes())?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.csv {
        write_atomic(path, csv(&result).as_bytes())?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Whether the settings are the spec's (then the spec's counts apply).
fn is_default(args: &Args) -> bool {
    let d = Args::parse_from(["spm-grid"]);
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
    same(args.lower, d.lower)
        && same(args.upper, d.upper)
        && same(args.step, d.step)
        && same(args.zeta_min, d.zeta_min)
        && args.norm == d.norm
        && same(args.rho_e, d.rho_e)
        && same(args.h_d, d.h_d)
        && same(args.clearance, d.clearance)
        && same(args.phi_min, d.phi_min)
        && same(args.phi_max, d.phi_max)
}

/// Draws a progress bar on stderr until `finished`.
fn show_progress(progress: &Progress, finished: &AtomicBool, start: Instant) {
    const WIDTH: usize = 40;
    let mut stderr = std::io::stderr();
    loop {
        let done_flag = finished.load(Ordering::Relaxed);
        let total = progress.total.load(Ordering::Relaxed).max(1);
        let done = progress.done.load(Ordering::Relaxed).min(total);
        let filled = done * WIDTH / total;
        let bar: String = (0..WIDTH)
            .map(|k| if k < filled { '=' } else { ' ' })
            .collect();
        let _ = write!(
            stderr,
            "\r[{bar}] {:3}% {done}/{total} points {:.1} s",
            done * 100 / total,
            start.elapsed().as_secs_f64()
        );
        let _ = stderr.flush();
        if done_flag {
            let _ = writeln!(stderr);
            return;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Prints the counts (and the spec's, for the default settings) on stdout.
fn print_summary(
    result: &Classification,
    options: &GridOptions,
    elapsed: Duration,
    defaults: bool,
) {
    let c = &result.counts;
    let zmin = options.feasibility.zeta_min;
    let spec = |name: &str| {
        SPEC_COUNTS
            .iter()
            .find(|(n, _)| defaults && *n == name)
            .map_or(String::new(), |(_, v)| format!("{v:>9}"))
    };
    let rows: [(&str, String, usize); 15] = [
        ("zeta_f_low", format!("zeta_F < {zmin}"), c.zeta_f_low),
        ("zeta_2_low", format!("zeta_2 < {zmin}"), c.zeta_2_low),
        ("c1", "C1 elbow vs distal".into(), c.c1),
        ("c2", "C2 distal vs distal".into(), c.c2),
        ("c3_above_max", "C3 phi > phi_max".into(), c.c3_above_max),
        ("c3_below_min", "C3 phi < phi_min".into(), c.c3_below_min),
        ("c3", "C3 either stop".into(), c.c3),
        ("collision", "any collision".into(), c.collision),
        ("no_fk", "no FK (not converged)".into(), c.no_fk),
        (
            "singular_pose",
            "FK on a singular pose".into(),
            c.singular_pose,
        ),
        ("only_c3", "infeasible by C3 only".into(), c.only_c3),
        ("only_c1", "infeasible by C1 only".into(), c.only_c1),
        ("infeasible", "infeasible".into(), c.infeasible),
        ("feasible", "feasible".into(), c.feasible),
        ("points", "grid points".into(), c.points),
    ];
    let mut out = String::new();
    let spec_head = if defaults { "spec" } else { "" };
    let _ = writeln!(
        out,
        "{:<24} {:>9} {:>8} {spec_head:>9}",
        "", "count", "fraction"
    );
    for (name, label, count) in rows {
        let fraction = count as f64 / c.points.max(1) as f64;
        let _ = writeln!(out, "{label:<24} {count:>9} {fraction:>8.4} {}", spec(name));
    }
    let _ = writeln!(
        out,
        "evaluated {} points ({}), {} threads, {:.2} s",
        result.evaluated,
        if result.used_symmetry {
            "one per cyclic-symmetry orbit"
        } else {
            "all"
        },
        match options.threads {
            0 => std::thread::available_parallelism().map_or(1, usize::from),
            t => t,
        },
        elapsed.as_secs_f64()
    );
    if defaults {
        let _ = writeln!(
            out,
            "(spec column: spm-kinematics.md Sec. 9; tolerance {}%)",
            SPEC_COUNT_TOLERANCE * 100.0
        );
    }
    print!("{out}");
}

/// The command line as typed, with the program's directory dropped.
fn command_line() -> String {
    let mut args = std::env::args();
    let program = args
        .next()
        .map(|p| {
            Path::new(&p)
                .file_name()
                .map_or(p.clone(), |f| f.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| "spm-grid".into());
    std::iter::once(program)
        .chain(args.map(|a| shell_quote(&a)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Quotes an argument for a POSIX shell when it needs it.
fn shell_quote(arg: &str) -> String {
    let plain = !arg.is_empty()
        && arg
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain {
        arg.to_owned()
    } else {
        format!("'{}'", arg.replace('\'', r"'\''"))
    }
}

fn grid_json(
    spm: &Spm<f64>,
    result: &Classification,
    args: &Args,
    options: &GridOptions,
) -> Result<String> {
    let p = spm.params;
    let f = &options.feasibility;
    let deg = |x: f64| Num::tidy(x.to_deg());
    let lower = result.grid.axes().map(|a| Num::tidy(a.lower));
    let upper = result.grid.axes().map(|a| Num::tidy(a.upper()));
    let step = result.grid.axes().map(|a| Num::tidy(a.step));
    let home = spm.theta_home().map(deg);
    let labels = result.labels();
    let file = GridFileOut {
        variables: &["theta1", "theta2", "theta3"],
        unit: "deg",
        lower: &lower,
        upper: &upper,
        step: &step,
        home: Some(&home),
        labels: &labels,
        provenance: Provenance {
            tool: "spm-sim spm-grid",
            command: command_line(),
            params: Params {
                spec: "spm-kinematics.md",
                robot: if p == SpmParams::<f64>::AGILE_WRIST {
                    "Agile Wrist"
                } else {
                    "custom"
                },
                alpha1: deg(p.alpha1),
                alpha2: deg(p.alpha2),
                beta: deg(p.beta),
                gamma: deg(p.gamma),
                psi0: deg(p.psi0),
                working_mode: [-1, -1, -1],
                zeta_min: Num(f.zeta_min),
                norm: args.norm.name(),
                collision: CollisionOut {
                    rho_e: Num(args.rho_e),
                    h_d: Num(args.h_d),
                    clearance: Num(args.clearance),
                    phi_min: Num(args.phi_min),
                    phi_max: Num(args.phi_max),
                },
                continuation: f.continuation.into(),
                symmetry: result.used_symmetry,
            },
            counts: CountsOut {
                counts: result.counts,
                evaluated: result.evaluated,
            },
        },
    };
    file.to_json().context("serialising the grid")
}

fn csv(result: &Classification) -> String {
    let grid = &result.grid;
    let mut out = String::with_capacity(24 * result.flags.len() + 32);
    out.push_str("theta1,theta2,theta3,label\n");
    for (p, f) in result.flags.iter().enumerate() {
        let [a, b, c] = grid.point(grid.indices(p)).map(|x| (x * 1e9).round() / 1e9);
        let label = if f.feasible() {
            "feasible"
        } else {
            "forbidden"
        };
        let _ = writeln!(out, "{a},{b},{c},{label}");
    }
    out
}

/// Creates the directory of `path` if needed, then writes `bytes` there atomically
/// ([`qpgen::write_atomically`]).
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    Ok(qpgen::write_atomically(path, bytes)?)
}
