//! Memory of one committed solver on the Cortex-M4F: an image that calls one solver of the
//! `generated` crate, so that its flash cost is the image's size minus that of the same image
//! with the solver replaced by a stub, and that measures the solver's worst stack use under
//! QEMU. `scripts/memory.sh` builds and runs every solver at opt-level 3 and "s" and prints the
//! table of `firmware/README.md`.
//!
//! The solver is chosen at compile time by the environment variable `SPM_MEMORY_SOLVER` (a
//! module name of [`solvers!`]'s list); `SPM_MEMORY_STUB=1` replaces its `project` and
//! `Solver::project` with stubs that return their input, leaving the rest of the image (input
//! generation, bookkeeping, printing) the same. Without `SPM_MEMORY_SOLVER` the image prints the
//! list of solvers and exits. For example:
//!
//! ```sh
//! SPM_MEMORY_SOLVER=hull28_f32 cargo run --release -p spm-firmware --example memory \
//!     --config firmware/.cargo/config.toml
//! ```
//!
//! Stack: each solver call goes through a function pointer the optimiser cannot see, so the
//! solver runs in frames of its own below the caller's stack pointer. The stack below is
//! painted with a pattern, the solver runs on every input of [`for_each_input`] (cold start,
//! then one warm-started `Solver` over the same sequence), and the lowest word that no longer
//! holds the pattern gives the bytes used below the call's stack pointer: the solver's own
//! frames and everything it calls, without the harness. Two patterns are used, so a word the
//! solver happens to write with the pattern's value is still seen. On the host the example is
//! an empty program.
#![cfg_attr(all(target_arch = "arm", target_os = "none"), no_std, no_main)]

#[cfg(all(target_arch = "arm", target_os = "none"))]
mod target {
    use core::any::type_name;
    use core::hint::black_box;
    use core::ptr::{read_volatile, with_exposed_provenance_mut, write_volatile};

    use cortex_m::register::msp;
    use cortex_m_rt::entry;
    use cortex_m_semihosting::hprintln;

    /// The module measured by this image (`SPM_MEMORY_SOLVER`); empty: print the list.
    const SELECTED: &str = match option_env!("SPM_MEMORY_SOLVER") {
        Some(name) => name,
        None => "",
    };

    /// Whether the solver's calls are stubs (`SPM_MEMORY_STUB=1`): the reference image whose
    /// size is subtracted.
    const STUB: bool = match option_env!("SPM_MEMORY_STUB") {
        Some(value) => same(value, "1"),
        None => false,
    };

    /// Measures the stack of one module's `project` (cold) and `Solver::project` (warm) over
    /// every input, and prints one `measured` line.
    macro_rules! measure {
        ($module:ident) => {{
            use generated::$module::{
                Real, Solution, Solver, Status, A, N_VARS, SAFE_POINT, SCALE,
            };
            let cold: fn(&[Real; N_VARS]) -> Solution = if STUB {
                |y| Solution {
                    x: *y,
                    status: Status::Inside,
                    iterations: 0,
                }
            } else {
                generated::$module::project
            };
            let warm: fn(&mut Solver, &[Real; N_VARS]) -> Solution = if STUB {
                |_, y| Solution {
                    x: *y,
                    status: Status::Inside,
                    iterations: 0,
                }
            } else {
                Solver::project
            };
            let mut tally = Tally::default();
            let mut cold_bytes = [None; PATTERNS.len()];
            let mut warm_bytes = [None; PATTERNS.len()];
            for ((&pattern, cold_bytes), warm_bytes) in
                PATTERNS.iter().zip(&mut cold_bytes).zip(&mut warm_bytes)
            {
                *cold_bytes = high_water(pattern, &mut |call_sp| {
                    for_each_input(&SAFE_POINT, SCALE, &A, |y| {
                        *call_sp = (*call_sp).min(msp::read());
                        let s = black_box(cold)(black_box(y));
                        tally.add(s.iterations, s.status.is_optimal());
                    });
                });
                let mut solver = Solver::new();
                *warm_bytes = high_water(pattern, &mut |call_sp| {
                    for_each_input(&SAFE_POINT, SCALE, &A, |y| {
                        *call_sp = (*call_sp).min(msp::read());
                        let s = black_box(warm)(black_box(&mut solver), black_box(y));
                        tally.add(s.iterations, s.status.is_optimal());
                    });
                });
            }
            report(
                stringify!($module),
                most(cold_bytes),
                most(warm_bytes),
                &tally,
                core::mem::size_of::<Solver>(),
            )
        }};
    }

    /// The committed solvers (`generated::for_each_solver`), each with its method:
    /// `scripts/memory.sh` reads the list from the image built without `SPM_MEMORY_SOLVER`.
    macro_rules! solvers {
        ($($module:ident: $polytope:literal, $scalar:literal, $method:literal;)*) => {
            const _: () = assert!(
                SELECTED.is_empty() $(|| same(SELECTED, stringify!($module)))*,
                "SPM_MEMORY_SOLVER is not a solver of the list in firmware/examples/memory.rs"
            );

            fn run() -> bool {
                if SELECTED.is_empty() {
                    $(hprintln!(
                        "solver {} {} {} {} {}",
                        stringify!($module),
                        $method,
                        type_name::<generated::$module::Real>(),
                        generated::$module::N_VARS,
                        generated::$module::N_CONSTRAINTS,
                    );)*
                    return true;
                }
                $(if const { same(SELECTED, stringify!($module)) } {
                    return measure!($module);
                })*
                false
            }
        };
    }

    generated::for_each_solver!(solvers);

    /// Whether two names are equal (`==` on `str` is not `const`).
    const fn same(a: &str, b: &str) -> bool {
        let (a, b) = (a.as_bytes(), b.as_bytes());
        if a.len() != b.len() {
            return false;
        }
        let mut i = 0;
        while i < a.len() {
            if a[i] != b[i] {
                return false;
            }
            i += 1;
        }
        true
    }

    /// The largest of the figures; `None` if one is missing.
    fn most(figures: [Option<u32>; PATTERNS.len()]) -> Option<u32> {
        figures
            .into_iter()
            .try_fold(0, |most, figure| figure.map(|f| most.max(f)))
    }

    /// The two paint patterns.
    const PATTERNS: [u32; 2] = [0xa5a5_c3c3, 0x5a5a_3c3c];

    /// Bytes painted below the stack pointer of [`high_water`]: the limit of what can be
    /// measured (the stack of a solver is far smaller; a run that reaches it fails).
    const PAINT_BYTES: usize = 32 * 1024;

    extern "C" {
        /// Lowest address of the stack (cortex-m-rt's linker script: the end of `.bss`).
        static _stack_end: u32;
    }

    /// Paints `PAINT_BYTES` below the stack pointer with `pattern`, runs `body` (which lowers
    /// its argument to the stack pointer at its solver calls) and returns the bytes between
    /// that stack pointer and the lowest overwritten word; `None` if the painted region was
    /// used up or the stack pointer was not recorded.
    #[inline(never)]
    fn high_water(pattern: u32, body: &mut dyn FnMut(&mut u32)) -> Option<u32> {
        let sp = usize::try_from(msp::read()).ok()?;
        let stack_end = (&raw const _stack_end).addr();
        let bottom = sp.checked_sub(PAINT_BYTES).filter(|&b| b >= stack_end)?;
        // SAFETY: `bottom..sp` is the unused part of the stack, between the end of the static
        // data and the stack pointer: no Rust object lives there, no interrupt is enabled, and
        // this loop keeps its state in registers of this frame (above `sp`).
        for addr in (bottom..sp).step_by(4) {
            unsafe { write_volatile(with_exposed_provenance_mut::<u32>(addr), pattern) };
        }
        let mut call_sp = u32::MAX;
        black_box(&mut *body)(&mut call_sp);
        // SAFETY: as above; the solver frames that used the region have returned.
        let lowest = (bottom..sp).step_by(4).find(
            |&addr| unsafe { read_volatile(with_exposed_provenance_mut::<u32>(addr)) } != pattern,
        )?;
        if lowest == bottom {
            return None;
        }
        usize::try_from(call_sp)
            .ok()?
            .checked_sub(lowest)
            .and_then(|bytes| u32::try_from(bytes).ok())
    }

    /// The scalar types of the solvers. Inputs are computed in `f32` (the FPU's type) and
    /// converted, so that the harness of an `f64` solver pulls in no `f64` software routines
    /// but the two conversions: the solver's are then counted in its size.
    trait Scalar: Copy {
        /// NaN, infinities, the largest finite values and the smallest normal ones.
        const SPECIAL: [Self; 7];
        fn from_f32(v: f32) -> Self;
        fn to_f32(self) -> f32;
    }

    impl Scalar for f32 {
        const SPECIAL: [Self; 7] = [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            f32::MIN,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
        ];
        fn from_f32(v: f32) -> Self {
            v
        }
        fn to_f32(self) -> f32 {
            self
        }
    }

    impl Scalar for f64 {
        const SPECIAL: [Self; 7] = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
        ];
        fn from_f32(v: f32) -> Self {
            f64::from(v)
        }
        #[allow(clippy::cast_possible_truncation)]
        fn to_f32(self) -> f32 {
            self as f32
        }
    }

    /// Distances from the safe point, in units of the polytope's `SCALE`: just inside and
    /// outside the facets, far outside, and beyond the solvers' `INPUT_LIMIT`.
    const RADII: [f32; 8] = [0.9, 1.05, 1.5, 3.0, 30.0, 1e4, 1e12, 1e30];

    /// The radii of the sums of two normals (there are many of them).
    const PAIR_RADII: [f32; 3] = [1.05, 3.0, 1e30];

    /// The radius of the sums of three normals (there are even more).
    const TRIPLE_RADII: [f32; 1] = [3.0];

    /// Random directions.
    const RANDOM_POINTS: usize = 100;

    /// Calls `f` on the safe point, on it with one or every component replaced by a special
    /// value, along every facet normal (at every radius), along the sums of two and of three
    /// normals (towards edges and vertices, at [`PAIR_RADII`] and [`TRIPLE_RADII`]), and along
    /// random directions at every radius.
    fn for_each_input<R: Scalar, const N: usize>(
        safe: &[R; N],
        scale: R,
        rows: &[[R; N]],
        mut f: impl FnMut(&[R; N]),
    ) {
        f(safe);
        for v in R::SPECIAL {
            for i in 0..N {
                let mut y = *safe;
                if let Some(c) = y.get_mut(i) {
                    *c = v;
                }
                f(&y);
            }
            f(&[v; N]);
        }
        let safe32 = safe.map(R::to_f32);
        let scale32 = scale.to_f32();
        let mut along = |d: &[f32; N], radii: &[f32]| {
            for &r in radii {
                let mut y = *safe;
                for ((y, s), d) in y.iter_mut().zip(&safe32).zip(d) {
                    *y = R::from_f32(s + r * scale32 * d);
                }
                f(&y);
            }
        };
        for (i, a) in rows.iter().enumerate() {
            let a = a.map(R::to_f32);
            along(&a, &RADII);
            for (j, b) in rows.iter().enumerate().skip(i + 1) {
                let ab: [f32; N] = core::array::from_fn(|k| a[k] + b[k].to_f32());
                along(&ab, &PAIR_RADII);
                for c in rows.iter().skip(j + 1) {
                    along(
                        &core::array::from_fn(|k| ab[k] + c[k].to_f32()),
                        &TRIPLE_RADII,
                    );
                }
            }
        }
        let mut state = 0x2545_f491_u32;
        for _ in 0..RANDOM_POINTS {
            along(
                &core::array::from_fn(|_| {
                    // xorshift32
                    state ^= state << 13;
                    state ^= state >> 17;
                    state ^= state << 5;
                    #[allow(clippy::cast_possible_wrap, clippy::cast_precision_loss)]
                    let unit = (state as i32) as f32 * (1.0 / 2_147_483_648.0);
                    unit
                }),
                &RADII,
            );
        }
    }

    /// Calls, the most iterations of one call and the calls with a result that is not the
    /// projection (`MaxIterations`, `NumericalError`, `InvalidInput`).
    #[derive(Default)]
    struct Tally {
        calls: u32,
        max_iterations: u32,
        not_optimal: u32,
    }

    impl Tally {
        fn add(&mut self, iterations: u32, optimal: bool) {
            self.calls += 1;
            self.max_iterations = self.max_iterations.max(iterations);
            self.not_optimal += u32::from(!optimal);
        }
    }

    /// Prints the `measured` line; false if a stack figure is missing.
    fn report(
        name: &str,
        cold: Option<u32>,
        warm: Option<u32>,
        tally: &Tally,
        state: usize,
    ) -> bool {
        let (Some(cold), Some(warm)) = (cold, warm) else {
            hprintln!(
                "measured {} stack not measured (painted region used up)",
                name
            );
            return false;
        };
        hprintln!(
            "measured {} stub={} stack_cold={} stack_warm={} state={} calls={} max_iterations={} not_optimal={}",
            name,
            u8::from(STUB),
            cold,
            warm,
            state,
            tally.calls,
            tally.max_iterations,
            tally.not_optimal,
        );
        true
    }

    #[entry]
    fn main() -> ! {
        spm_firmware::qemu::exit(run())
    }

    spm_firmware::exit_handlers!(brief);
}

#[cfg(not(all(target_arch = "arm", target_os = "none")))]
fn main() {}
