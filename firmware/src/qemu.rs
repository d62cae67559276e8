//! The target side of the QEMU runs (`thumbv7em-none-eabihf` only): SysTick as an instruction
//! counter, calibrated against a delay loop of known length, and semihosting output one line
//! per host call. Used by the firmware (`src/main.rs`) and the QEMU benchmark
//! (`examples/bench.rs`).

use core::fmt::{self, Write};
use core::hint::black_box;

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_semihosting::hio;

use crate::report::Stopwatch;

/// SysTick is a 24-bit down-counter.
const SYST_MASK: u32 = 0x00ff_ffff;

/// Instructions per iteration of `cortex_m::asm::delay`'s loop (`subs`, `bne`); `delay(n)`
/// runs `n + 1` iterations (cortex-m 0.7.7 and later).
const DELAY_LOOP_INSTRUCTIONS: u32 = 2;

/// Calibration length: `delay(2 N)` runs `2 N` more loop instructions than `delay(N)`.
const CALIBRATION_N: u32 = 100_000;

/// SysTick on the processor clock, reload at the maximum; counts converted to instructions
/// with the calibrated factor `instructions / ticks`, the stopwatch's own cost removed.
pub struct SysTickStopwatch {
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
        let ticks = ticks_between(start, SYST::get_current()).saturating_sub(self.overhead_ticks);
        u32::try_from(u64::from(ticks) * self.instructions / self.ticks.max(1)).unwrap_or(u32::MAX)
    }
}

/// Ticks taken by `f`.
fn ticks_of(f: impl FnOnce()) -> u32 {
    let start = SYST::get_current();
    f();
    ticks_between(start, SYST::get_current())
}

impl SysTickStopwatch {
    /// Starts SysTick on the processor clock and calibrates it: the difference of two delay
    /// loops is a known number of instructions. Writes the `calibration` line to `out`.
    ///
    /// # Errors
    /// When `out` fails.
    pub fn calibrate<W: Write>(syst: &mut SYST, out: &mut W) -> Result<Self, fmt::Error> {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(SYST_MASK);
        syst.clear_current();
        syst.enable_counter();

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
        Ok(SysTickStopwatch {
            instructions: u64::from(instructions),
            ticks: u64::from(ticks),
            overhead_ticks,
        })
    }
}

/// Collects a line and writes it with one semihosting call.
pub struct LineWriter {
    stream: hio::HostStream,
    buf: [u8; 256],
    len: usize,
}

impl LineWriter {
    /// The host's standard output; `None` without a semihosting host.
    pub fn stdout() -> Option<Self> {
        Some(LineWriter {
            stream: hio::hstdout().ok()?,
            buf: [0; 256],
            len: 0,
        })
    }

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

/// Ends the QEMU run: semihosting exit with success when `passed`, failure otherwise.
pub fn exit(passed: bool) -> ! {
    use cortex_m_semihosting::debug;
    debug::exit(if passed {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::wfi();
    }
}

/// Defines an image's `HardFault` and panic handlers: each prints what happened over
/// semihosting and ends the QEMU run as failed ([`exit`]). `exit_handlers!(brief)` prints only
/// which of the two it was, so that no formatting code is linked (the memory measurement).
/// The image depends on `cortex-m-rt` and `cortex-m-semihosting`, as every image here does.
#[macro_export]
macro_rules! exit_handlers {
    () => {
        $crate::exit_handlers!(@define frame info
            cortex_m_semihosting::hprintln!("HardFault: {:?}", frame),
            cortex_m_semihosting::hprintln!("panic: {}", info));
    };
    (brief) => {
        $crate::exit_handlers!(@define _frame _info
            cortex_m_semihosting::hprintln!("HardFault"),
            cortex_m_semihosting::hprintln!("panic"));
    };
    (@define $frame:ident $info:ident $fault:expr, $panic:expr) => {
        // cortex-m-rt requires the HardFault handler to be declared `unsafe`.
        #[allow(unsafe_code)]
        #[cortex_m_rt::exception]
        unsafe fn HardFault($frame: &cortex_m_rt::ExceptionFrame) -> ! {
            $fault;
            $crate::qemu::exit(false)
        }

        #[panic_handler]
        fn panic($info: &core::panic::PanicInfo<'_>) -> ! {
            $panic;
            $crate::qemu::exit(false)
        }
    };
}
