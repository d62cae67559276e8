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
    use core::hint::black_box;

    use cortex_m::peripheral::syst::SystClkSource;
    use cortex_m::peripheral::SYST;
    use cortex_m_rt::{entry, exception, ExceptionFrame};
    use cortex_m_semihosting::{debug, hio, hprintln};
    use spm_firmware::report::{self, Stopwatch};

    /// SysTick is a 24-bit down-counter.
    const SYST_MASK: u32 = 0x00ff_ffff;

    /// Instructions per iteration of `cortex_m::asm::delay`'s loop (`subs`, `bne`); `delay(n)`
    /// runs `n + 1` iterations (cortex-m 0.7.7 and later).
    const DELAY_LOOP_INSTRUCTIONS: u32 = 2;

    /// Calibration length: `delay(2 N)` runs `2 N` more loop instructions than `delay(N)`.
    const CALIBRATION_N: u32 = 100_000;

    /// SysTick on the processor clock, reload at the maximum; counts converted to instructions
    /// with the calibrated factor `instructions / ticks`, the stopwatch's own cost removed.
    struct SysTickStopwatch {
        instructions: u64,
        ticks: u64,
        overhead_ticks: u32,
    }

    fn ticks_between(start: u32, end: u32) -> u32 {
        start.wrapping_sub(end) & SYST_MASK
    }

    impl Stopwatch for SysTickStopwatch {
        fn start(&mut self) -> u32 {
            SYST::get_current()
        }
        fn instructions_since(&mut self, start: u32) -> u32 {
            let ticks =
                ticks_between(start, SYST::get_current()).saturating_sub(self.overhead_ticks);
            u32::try_from(u64::from(ticks) * self.instructions / self.ticks.max(1))
                .unwrap_or(u32::MAX)
        }
    }

    /// Ticks taken by `f`.
    fn ticks_of(f: impl FnOnce()) -> u32 {
        let start = SYST::get_current();
        f();
        ticks_between(start, SYST::get_current())
    }

    /// Collects a line and writes it with one semihosting call.
    struct LineWriter {
        stream: hio::HostStream,
        buf: [u8; 256],
        len: usize,
    }

    impl LineWriter {
        fn flush(&mut self) -> fmt::Result {
            let bytes = self.buf.get(..self.len).unwrap_or(&[]);
            self.len = 0;
            self.stream.write_all(bytes).map_err(|()| fmt::Error)
        }
    }

    impl Write for LineWriter {
        fn write_str(&mut self, s: &str) -> fmt::Result {
            for &byte in s.as_bytes() {
                if self.len == self.buf.len() {
                    self.flush()?;
                }
                if let Some(slot) = self.buf.get_mut(self.len) {
                    *slot = byte;
                    self.len += 1;
                }
                if byte == b'\n' {
                    self.flush()?;
                }
            }
            Ok(())
        }
    }

    #[entry]
    fn main() -> ! {
        let passed = run().unwrap_or(false);
        debug::exit(if passed {
            debug::EXIT_SUCCESS
        } else {
            debug::EXIT_FAILURE
        });
        loop {
            cortex_m::asm::wfi();
        }
    }

    fn run() -> Result<bool, fmt::Error> {
        let Some(mut peripherals) = cortex_m::Peripherals::take() else {
            return Ok(false);
        };
        let Ok(stream) = hio::hstdout() else {
            return Ok(false);
        };
        let mut out = LineWriter {
            stream,
            buf: [0; 256],
            len: 0,
        };
        peripherals.DCB.enable_trace();
        peripherals.DWT.enable_cycle_counter();
        let ctrl = peripherals.DWT.ctrl.read();
        let c0 = cortex_m::peripheral::DWT::cycle_count();
        cortex_m::asm::delay(1000);
        let c1 = cortex_m::peripheral::DWT::cycle_count();
        writeln!(out, "dwt ctrl={ctrl:#x} cyccnt {c0} -> {c1}")?;
        let syst = &mut peripherals.SYST;
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(SYST_MASK);
        syst.clear_current();
        syst.enable_counter();

        // Calibration: the difference of two delay loops is a known number of instructions.
        let overhead_ticks = ticks_of(|| black_box(()));
        let short = ticks_of(|| cortex_m::asm::delay(CALIBRATION_N));
        let long = ticks_of(|| cortex_m::asm::delay(2 * CALIBRATION_N));
        let instructions = DELAY_LOOP_INSTRUCTIONS * CALIBRATION_N;
        let ticks = long.saturating_sub(short);
        writeln!(
            out,
            "calibration delay({CALIBRATION_N}) {short} ticks, delay({}) {long} ticks: \
             {instructions} instructions in {ticks} ticks, {:.4} instructions per tick; \
             stopwatch overhead {overhead_ticks} ticks",
            2 * CALIBRATION_N,
            f64::from(instructions) / f64::from(ticks.max(1)),
        )?;
        let mut watch = SysTickStopwatch {
            instructions: u64::from(instructions),
            ticks: u64::from(ticks),
            overhead_ticks,
        };
        let verdict = report::run(&mut out, &mut watch)?;
        let rate = report::run_rate_limited(&mut out, &mut watch)?;
        let passed = verdict.outside == 0 && rate.outside == 0 && rate.over == 0;
        writeln!(out, "result {}", if passed { "pass" } else { "FAIL" })?;
        Ok(passed)
    }

    #[exception]
    unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
        hprintln!("HardFault: {:?}", frame);
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
        }
    }

    #[panic_handler]
    fn panic(info: &core::panic::PanicInfo<'_>) -> ! {
        hprintln!("panic: {}", info);
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
        }
    }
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
