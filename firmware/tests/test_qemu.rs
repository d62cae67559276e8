//! Builds the firmware for `thumbv7em-none-eabihf` (release), runs it under
//! `qemu-system-arm -machine mps2-an386` with a timeout, and checks its report against the host
//! build of the same control step ([`Controller::step`]) on the same inputs:
//!
//! * QEMU exits with semihosting status 0 (every command inside the polytope, no fault);
//! * the calibration confirms 1.25 instructions per SysTick tick at `-icount shift=5`;
//! * one line per scenario step; each command is inside the workspace polytope and within
//!   [`TOL_RAD`] of the host's, with the same statuses and the same collision flags;
//! * instruction counts are present where a projection ran, and only there;
//! * the firmware's own check of the timed projection copy found no mismatch;
//! * no projection, of the scenario or of the solver's `HARD_INPUTS` (the inputs whose walks
//!   end on the tree's costliest and deepest paths), took more instructions than the
//!   solver's stated worst case, `WORST_CASE_INSTRUCTIONS_CORTEX_M4F`.
//!
//! Needs `qemu-system-arm` and the target (`rustup target add thumbv7em-none-eabihf`). Without
//! QEMU the test is skipped with a message, except under CI (`CI` set), where it fails.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use firmware_sim::controller::Controller;
use firmware_sim::workspace;
use spm_firmware::report::{in_workspace, parse_step_line, projection_ran};
use spm_firmware::scenario;

/// Largest accepted difference between the firmware's and the host's command, radians. Both
/// run the same `f32` code with libm's software sin/cos/atan2 and IEEE-exact `+ - * / sqrt`,
/// so they agree bit for bit today (the test prints the largest difference); the margin,
/// 16 ulps of pi (about 5e-6 rad = 3e-4 deg), allows a compiler or libm update to round a few
/// operations differently, while a real divergence (a wrong formula, a different branch of the
/// IK, a different active set) moves the command by orders of magnitude more.
const TOL_RAD: f32 = 16.0 * 2.384_185_8e-7;

/// Wall-clock limit on the QEMU run (it takes about a second).
const TIMEOUT: Duration = Duration::from_secs(120);

const TARGET: &str = "thumbv7em-none-eabihf";

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the firmware crate is inside the workspace")
        .to_path_buf()
}

/// Whether QEMU can be run; panics under CI when it cannot.
fn qemu_available() -> bool {
    let found = Command::new("qemu-system-arm")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !found {
        assert!(
            std::env::var_os("CI").is_none(),
            "qemu-system-arm is not installed (CI must install it: see .ci/run)"
        );
        eprintln!("SKIPPED: qemu-system-arm not found (apt-get install qemu-system-arm)");
    }
    found
}

/// Builds the firmware and returns the path of its ELF file.
fn build_firmware() -> PathBuf {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let output = Command::new(cargo)
        .current_dir(workspace_root())
        .args([
            "build",
            "--release",
            "-p",
            "spm-firmware",
            "--bin",
            "spm-firmware",
        ])
        .args(["--target", TARGET, "--message-format=json"])
        .stderr(Stdio::inherit())
        .output()
        .expect("run cargo");
    assert!(
        output.status.success(),
        "building the firmware failed (is the target installed? `rustup target add {TARGET}`)"
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    stdout
        .lines()
        .filter_map(|line| serde_json::from_str::<serde_json::Value>(line).ok())
        .filter(|message| message["target"]["name"] == "spm-firmware")
        .find_map(|message| message["executable"].as_str().map(PathBuf::from))
        .expect("cargo reported the firmware's executable")
}

/// The QEMU command line of `firmware/.cargo/config.toml` (one source for the runner).
fn runner() -> Vec<String> {
    let config = workspace_root().join("firmware/.cargo/config.toml");
    let text = std::fs::read_to_string(&config).expect("read firmware/.cargo/config.toml");
    let line = text
        .lines()
        .find_map(|l| l.trim().strip_prefix("runner = "))
        .expect("a runner line");
    line.trim_matches('"')
        .split_whitespace()
        .map(str::to_owned)
        .collect()
}

/// Runs the ELF under QEMU; returns its exit status and standard output.
fn run_qemu(elf: &Path) -> (std::process::ExitStatus, String) {
    let runner = runner();
    let (program, args) = runner.split_first().expect("a non-empty runner");
    let mut child = Command::new(program)
        .args(args)
        .arg(elf)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start qemu-system-arm");
    let mut stdout = child.stdout.take().expect("piped stdout");
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        stdout.read_to_string(&mut text).map(|_| text)
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for qemu") {
            break status;
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("QEMU did not finish within {TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let text = reader.join().expect("reader thread").expect("utf-8 output");
    (status, text)
}

/// The calibration line's instructions per tick.
fn calibration(text: &str) -> f64 {
    let line = text
        .lines()
        .find(|l| l.starts_with("calibration "))
        .expect("a calibration line");
    let (before, _) = line
        .split_once(" instructions per tick")
        .expect("instructions per tick");
    before
        .rsplit(' ')
        .next()
        .and_then(|s| s.parse().ok())
        .expect("a number")
}

#[test]
fn firmware_under_qemu_matches_the_host() {
    if !qemu_available() {
        return;
    }
    let elf = build_firmware();
    let (status, text) = run_qemu(&elf);
    assert!(
        status.success(),
        "the firmware failed ({status}); output:\n{text}"
    );
    assert!(text.contains("\nresult pass\n"), "no pass line:\n{text}");
    assert!(
        text.contains("\nsummary outside=0 mismatched=0\n"),
        "the timed projection copy disagrees with the controller:\n{text}"
    );

    let hard = text
        .lines()
        .find(|l| l.starts_with("summary hard-inputs projection "))
        .unwrap_or_else(|| panic!("no hard-inputs summary:\n{text}"));
    let bound = workspace::WORST_CASE_INSTRUCTIONS_CORTEX_M4F;
    assert!(
        hard.contains(&format!(" n={} ", workspace::HARD_INPUTS.len()))
            && hard.ends_with(&format!(" bound={bound} over-bound=0")),
        "a projection took more than the stated worst case of {bound} instructions:\n{text}"
    );
    let hard_lines = text.lines().filter(|l| l.starts_with("hard ")).count();
    assert_eq!(
        hard_lines,
        workspace::HARD_INPUTS.len(),
        "one line per hard input"
    );

    let factor = calibration(&text);
    assert!(
        (factor - 1.25).abs() < 1e-3,
        "expected 1.25 instructions per tick (2^5 ns per instruction, 25 MHz SysTick), got {factor}"
    );

    let lines: Vec<_> = text.lines().filter_map(parse_step_line).collect();
    assert_eq!(lines.len(), scenario::STEPS, "one line per step:\n{text}");

    let mut controller = Controller::new();
    let mut max_diff = 0.0f32;
    let mut collisions = 0;
    for ((k, input), line) in scenario::inputs().enumerate().zip(&lines) {
        assert_eq!(line.step, k);
        let host = controller.step(&input);
        assert!(
            in_workspace(&line.command),
            "step {k}: firmware command {:?} is outside the workspace",
            line.command
        );
        for (fw, h) in line.command.iter().zip(&host.command) {
            let diff = (fw - h).abs();
            assert!(
                diff <= TOL_RAD,
                "step {k}: firmware {:?} vs host {:?}",
                line.command,
                host.command
            );
            max_diff = max_diff.max(diff);
        }
        let host_statuses = format!("{:?} {:?}", host.projection, host.status);
        assert_eq!(
            line.statuses, host_statuses,
            "step {k}: firmware statuses vs host"
        );
        assert_eq!(
            line.collision, host.collision,
            "step {k}: firmware collision flags vs host"
        );
        collisions += usize::from(line.collision.iter().any(|&c| c));
        assert_eq!(
            line.projection_instructions.is_some(),
            projection_ran(&host),
            "step {k}: a projection count exactly when a projection ran"
        );
        assert!(line.step_instructions > 0, "step {k}: no instruction count");
    }
    // The rate-limited pass: every command inside, no step over the limit, and the limit
    // acting on the same steps as in the host build.
    let rate_line = |text: &str| {
        text.lines()
            .find(|l| l.starts_with("summary rate-limited limit="))
            .map(|l| l.split(" longest=").nth(1).unwrap_or_default().to_string())
    };
    let mut host_text = String::new();
    spm_firmware::report::run_rate_limited(&mut host_text, &mut spm_firmware::report::NoStopwatch)
        .expect("host rate-limited run");
    let (fw_rate, host_rate) = (rate_line(&text), rate_line(&host_text));
    assert!(
        fw_rate
            .as_deref()
            .is_some_and(|l| l.ends_with(" outside=0 over=0")),
        "rate-limited pass: {fw_rate:?}\n{text}"
    );
    assert_eq!(fw_rate, host_rate, "rate-limited pass, firmware vs host");
    for summary in text.lines().filter(|l| l.starts_with("summary ")) {
        println!("{summary}");
    }
    assert!(
        collisions > 0,
        "the scenario's current spikes raised no flag"
    );
    println!("steps with a collision flag: {collisions}");
    println!("largest firmware-host command difference: {max_diff:e} rad (tolerance {TOL_RAD:e})");
}
