//! The closed-loop simulator's scenarios: the projection onto P keeps the actual configuration
//! feasible, the unconstrained reference does not, and P is less conservative than the box S.

use std::path::Path;
use std::process::Command;

use firmware_sim::workspace;
use spm_sim::sim::{self, Scenario, SimOptions, SimRun, Strategy};

/// Index of a strategy in the records.
fn index(s: Strategy) -> usize {
    Strategy::ALL.iter().position(|x| *x == s).unwrap()
}

fn run(scenario: Scenario) -> SimRun {
    let options = SimOptions {
        timing: false,
        check_fk_every: 40,
        ..SimOptions::new(scenario)
    };
    sim::run(&options)
}

fn check_scenario(scenario: Scenario) {
    let result = run(scenario);
    let summary = result.summary();
    let ideal = &summary[index(Strategy::Unconstrained)];
    let boxed = &summary[index(Strategy::BoxS)];
    let p = &summary[index(Strategy::ProjectionP)];
    let name = scenario.name();
    // The warm-started FK that judges the steps agrees with the grid's continuation from home.
    assert_eq!(result.fk_mismatches, 0, "{name}");
    // The scenario drives Theta* out of the feasible set: the check below is not vacuous.
    assert!(
        ideal.infeasible_steps > 0,
        "{name}: Theta* never infeasible: {ideal:?}"
    );
    assert_eq!(
        (p.collision_steps, p.singular_steps, p.no_fk_steps),
        (0, 0, 0),
        "{name}: P strategy infeasible: {p:?}"
    );
    // The paper's box is feasible too (it is one of the facts the collision model was
    // calibrated on), only more conservative.
    assert_eq!(boxed.infeasible_steps, 0, "{name}: {boxed:?}");
    let (err_s, err_p, rows) = result.error_where_constrained();
    assert!(rows > 100, "{name}: constrained only {rows} steps");
    assert!(
        err_p < err_s,
        "{name}: P ({err_p}) not better than S ({err_s})"
    );
    // The rate-limited P is as safe, and its command never faster than the limit (backward
    // differences of the f32 commands, so a few ulps over).
    let rate = &summary[index(Strategy::RateLimitedP)];
    assert_eq!(rate.infeasible_steps, 0, "{name}: {rate:?}");
    let limit = f64::from(firmware_sim::controller::MAX_RATE);
    assert!(rate.max_speed <= limit * (1.0 + 1e-4), "{name}: {rate:?}");
    // Every P command lies in P, with and without the rate limit. The records hold the f32
    // command converted to degrees in f64; 1e-3 deg covers the difference from the
    // controller's own f32 conversion.
    for r in &result.steps {
        for strategy in [Strategy::ProjectionP, Strategy::RateLimitedP] {
            let x = r.strategies[index(strategy)].command_deg;
            for (row, b) in workspace::A.iter().zip(workspace::B) {
                let ax: f64 = row.iter().zip(&x).map(|(a, x)| f64::from(*a) * x).sum();
                assert!(
                    ax <= f64::from(b) + f64::from(workspace::FEAS_TOL) + 1e-3,
                    "{strategy:?} t {}: {x:?}",
                    r.t
                );
            }
        }
    }
    // The detector saw each collision episode of Theta* (synthetic stall currents).
    let det = result.detector_summary(index(Strategy::Unconstrained));
    assert!(
        det.episodes > 0 && det.detected == det.episodes,
        "{name}: {det:?}"
    );
}

#[test]
fn stabilisation_projection_avoids_collisions_and_singularities() {
    check_scenario(Scenario::Stabilisation);
}

#[test]
fn tracking_projection_avoids_collisions_and_singularities() {
    check_scenario(Scenario::Tracking);
    // The joystick's jumps are faster than the servos: there the limit acts.
    let summary = run(Scenario::Tracking).summary();
    let (p, rate) = (
        &summary[index(Strategy::ProjectionP)],
        &summary[index(Strategy::RateLimitedP)],
    );
    assert!(
        p.max_speed > 1.2 * rate.max_speed,
        "the limit did not act: {p:?} {rate:?}"
    );
}

#[test]
fn runs_are_deterministic_and_files_are_complete() {
    let options = SimOptions {
        duration: 3.0,
        timing: false,
        ..SimOptions::new(Scenario::Tracking)
    };
    let a = sim::run(&options);
    let b = sim::run(&options);
    assert_eq!(a, b);
    assert_eq!(a.step_time_stats(), None, "timing was off");
    assert_eq!(a.steps.len(), 120);
    let csv = sim::csv(&a);
    assert_eq!(csv.lines().count(), 121);
    let columns = csv.lines().next().unwrap().split(',').count();
    assert!(csv.lines().all(|l| l.split(',').count() == columns));
    let plots = sim::plots(&a);
    assert_eq!(plots.len(), 2);
    for (name, svg) in &plots {
        assert!(name.starts_with("tracking-") && name.ends_with(".svg"));
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{name}"
        );
    }
    assert_eq!(sim::plots(&b), plots);
}

#[test]
fn the_binary_writes_csv_and_plots_and_prints_the_summary() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("spm_sim_small");
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_spm-sim"))
        .args(["--scenario", "stabilisation", "--duration", "2", "--out"])
        .arg(&dir)
        .output()
        .expect("run spm-sim");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("scenario stabilisation: 80 steps"),
        "{stdout}"
    );
    assert!(stdout.contains("theta* (projection onto P)"), "{stdout}");
    assert!(stdout.contains("host time per control step"), "{stdout}");
    for f in [
        "stabilisation.csv",
        "stabilisation-joints.svg",
        "stabilisation-joint-space.svg",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let bad = Command::new(env!("CARGO_BIN_EXE_spm-sim"))
        .args(["--duration", "0", "--no-files"])
        .output()
        .expect("run spm-sim");
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--duration"));
}
