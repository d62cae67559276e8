//! The firmware: runs the embedded scenario through the control step on the Cortex-M4F, prints
//! one line per step with the instruction counts (semihosting) and exits with a semihosting
//! status: success when every command was inside the workspace polytope.
//!
//! Run it under QEMU from the repository root (see firmware/README.md):
//! `cargo run --release -p spm-firmware --config firmware/.cargo/config.toml`.
//!
//! Built for the host, the same binary runs the scenario natively and prints the same lines
//! with zero instruction counts.
#![cfg_attr(all(target_arch = "arm", target_os = "none"), no_std, no_main)]
#![deny(missing_docs)]

#[cfg(all(target_arch = "arm", target_os = "none"))]
mod target {
    use core::fmt::{self, Write};

    use cortex_m_rt::entry;
    use spm_firmware::qemu::{self, LineWriter, SysTickStopwatch};
    use spm_firmware::report;

    #[entry]
    fn main() -> ! {
        qemu::exit(run().unwrap_or(false))
    }

    fn run() -> Result<bool, fmt::Error> {
        let Some(mut peripherals) = cortex_m::Peripherals::take() else {
            return Ok(false);
        };
        let Some(mut out) = LineWriter::stdout() else {
            return Ok(false);
        };
        peripherals.DCB.enable_trace();
        peripherals.DWT.enable_cycle_counter();
        let ctrl = peripherals.DWT.ctrl.read();
        let c0 = cortex_m::peripheral::DWT::cycle_count();
        cortex_m::asm::delay(1000);
        let c1 = cortex_m::peripheral::DWT::cycle_count();
        writeln!(out, "dwt ctrl={ctrl:#x} cyccnt {c0} -> {c1}")?;
        let mut watch = SysTickStopwatch::calibrate(&mut peripherals.SYST, &mut out)?;
        let verdict = report::run(&mut out, &mut watch)?;
        let rate = report::run_rate_limited(&mut out, &mut watch)?;
        // Every command in the workspace, the timed copy agreeing with the controller, no
        // projection over the stated worst case, no step over the rate limit.
        let passed = verdict.outside == 0
            && verdict.mismatched == 0
            && verdict.over_bound == 0
            && rate.outside == 0
            && rate.over == 0;
        writeln!(out, "result {}", if passed { "pass" } else { "FAIL" })?;
        Ok(passed)
    }

    spm_firmware::exit_handlers!();
}

/// The host build: the same scenario and report, natively, with zero instruction counts.
#[cfg(not(all(target_arch = "arm", target_os = "none")))]
fn main() -> std::process::ExitCode {
    use spm_firmware::report::{run, run_rate_limited, NoStopwatch};
    let mut text = String::new();
    let verdicts = run(&mut text, &mut NoStopwatch)
        .and_then(|v| run_rate_limited(&mut text, &mut NoStopwatch).map(|r| (v, r)));
    match verdicts {
        Ok((verdict, rate)) => {
            print!("{text}");
            if verdict.outside == 0 && rate.outside == 0 && rate.over == 0 {
                std::process::ExitCode::SUCCESS
            } else {
                std::process::ExitCode::FAILURE
            }
        }
        Err(error) => {
            eprintln!("spm-firmware: {error}");
            std::process::ExitCode::FAILURE
        }
    }
}
