//! `spm-sim`: the closed-loop simulation of the Agile Wrist orientation controller (paper
//! Sec. V-E) with three strategies, unconstrained `Theta*`, the box `S` and the projection onto
//! `P`. Writes a CSV and two SVG figures per scenario and prints a summary.
//!
//! ```text
//! cargo run --release -p spm-sim --bin spm-sim -- --scenario stabilisation --out sim-out/
//! ```

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};
use spm_sim::sim::{self, Scenario, SimOptions, SimRun};

/// Simulate the SPM orientation controller in closed loop (Ts = 25 ms, servo model, IMU on the
/// base) and compare unconstrained Theta*, the box S (110 to 150 deg on every joint) and the projection onto
/// the workspace polytope P.
#[derive(Debug, Parser)]
#[command(name = "spm-sim", version)]
struct Args {
    /// The scenario to run.
    #[arg(long, value_enum, default_value_t = Which::All)]
    scenario: Which,
    /// Output directory for `<scenario>.csv`, `<scenario>-joints.svg` and
    /// `<scenario>-joint-space.svg` (created if missing).
    #[arg(long, value_name = "DIR", default_value = "sim-out")]
    out: PathBuf,
    /// Length of each run in seconds (default: 24 s per scenario).
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// Every N steps, also judge the actual configurations with the FK by continuation from
    /// home and report disagreements with the warm-started FK (0: never).
    #[arg(long, value_name = "N", default_value_t = 0)]
    check_fk_every: usize,
    /// Print the summary only; write no files.
    #[arg(long)]
    no_files: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Which {
    /// (a) Inertial stabilisation with large base inclinations (paper Figs. 7-8).
    Stabilisation,
    /// (b) Joystick orientation tracking while the base moves (paper Fig. 10).
    Tracking,
    /// Both.
    All,
}

fn main() {
    if let Err(err) = run() {
        eprintln!("spm-sim: error: {err:#}");
        std::process::exit(1);
    }
}

fn run() -> Result<()> {
    let args = Args::parse();
    let scenarios: Vec<Scenario> = match args.scenario {
        Which::Stabilisation => vec![Scenario::Stabilisation],
        Which::Tracking => vec![Scenario::Tracking],
        Which::All => Scenario::ALL.to_vec(),
    };
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0 && d <= 3600.0) {
            bail!("--duration must be in (0, 3600] seconds, got {d}");
        }
    }
    if !args.no_files {
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("cannot create {}", args.out.display()))?;
    }
    let (vol_p, vol_s) = sim::volumes();
    println!(
        "workspace P: {} facets, volume {vol_p:.0} deg^3; box S: volume {vol_s:.0} deg^3 (P/S = {:.3})",
        firmware_sim::workspace::N_CONSTRAINTS,
        vol_p / vol_s
    );
    for scenario in scenarios {
        let mut options = SimOptions::new(scenario);
        if let Some(d) = args.duration {
            options.duration = d;
        }
        options.check_fk_every = args.check_fk_every;
        let result = sim::run(&options);
        print!("{}", report(&result));
        if !args.no_files {
            write(
                &args.out,
                &format!("{}.csv", scenario.name()),
                &sim::csv(&result),
            )?;
            for (name, svg) in sim::plots(&result) {
                write(&args.out, &name, &svg)?;
            }
            println!(
                "  wrote {}{{.csv,-joints.svg,-joint-space.svg}}",
                args.out.join(scenario.name()).display()
            );
        }
    }
    Ok(())
}

fn write(dir: &Path, name: &str, text: &str) -> Result<()> {
    let path = dir.join(name);
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// The printed summary of one run.
fn report(run: &SimRun) -> String {
    let mut s = String::new();
    let n = run.steps.len();
    let _ = writeln!(
        s,
        "\nscenario {}: {n} steps of 25 ms ({:.1} s); errors in deg, zeta = zeta_F at the actual joints",
        run.options.scenario.name(),
        run.options.duration
    );
    let _ = writeln!(
        s,
        "  {:<28} {:>9} {:>8} {:>6} {:>10} {:>8} {:>9} {:>8} {:>11} {:>16} {:>9} {:>10}",
        "strategy",
        "collision",
        "singular",
        "no-FK",
        "infeasible",
        "min zeta",
        "mean err",
        "max err",
        "constrained",
        "det. ep/hit/false",
        "max rad/s",
        "max rad/s2"
    );
    for (k, st) in run.summary().iter().enumerate() {
        let d = run.detector_summary(k);
        let _ = writeln!(
            s,
            "  {:<28} {:>9} {:>8} {:>6} {:>10} {:>8.3} {:>9.2} {:>8.2} {:>11} {:>16} {:>9.2} {:>10.1}",
            st.strategy.label(),
            st.collision_steps,
            st.singular_steps,
            st.no_fk_steps,
            st.infeasible_steps,
            st.min_zeta,
            st.mean_error_deg,
            st.max_error_deg,
            st.constrained_steps,
            format!("{}/{}/{}", d.episodes, d.detected, d.false_alarms),
            st.max_speed,
            st.max_acceleration,
        );
    }
    let (err_s, err_p, rows) = run.error_where_constrained();
    let gain = if err_s > 0.0 {
        100.0 * (err_s - err_p) / err_s
    } else {
        0.0
    };
    let _ = writeln!(
        s,
        "  orientation error (deg) over the {rows} steps where S or P constrains Theta*: S mean {err_s:.2}, P mean {err_p:.2}; P is {gain:.1}% less conservative than S"
    );
    if run.options.check_fk_every > 0 {
        let _ = writeln!(
            s,
            "  FK cross-check every {} steps: {} disagreements between warm-started FK and continuation from home",
            run.options.check_fk_every, run.fk_mismatches
        );
    }
    if let Some([median, p99, max]) = run.step_time_stats() {
        let _ = writeln!(
            s,
            "  host time per control step (P controller, {} build): median {median} ns, p99 {p99} ns, max {max} ns over {} steps",
            if cfg!(debug_assertions) { "debug" } else { "release" },
            run.step_ns.len()
        );
    }
    s
}
