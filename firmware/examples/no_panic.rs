//! Link-time proof that the committed solvers and the firmware's control step have no panic
//! path.
//!
//! For the bare-metal target this is a firmware image whose only work is to call every
//! committed solver of the `generated` crate (cold and warm start) and
//! `firmware_sim::controller::Controller::step`, on inputs the optimiser cannot see
//! ([`core::hint::black_box`]), and whose panic handler calls a function that does not exist.
//! If any panic path survives optimisation (a bounds check, an overflow check, an unwrap, in a
//! solver, in the step or in anything they inline or call), the handler is reachable and the
//! link fails with the function's name. The release profile of the workspace is a
//! whole-program build (`lto = "fat"`, one codegen unit), which the proof needs:
//!
//! ```sh
//! cargo build --release -p spm-firmware --example no_panic --target thumbv7em-none-eabihf
//! ```
//!
//! panic = "abort" on this target, so this is the panic-never approach (the `no-panic` crate's
//! check needs unwinding). One image proves everything at once; it does not say which call
//! has the panic path: comment calls out to find it. On the host the example is an empty
//! program.
#![cfg_attr(all(target_arch = "arm", target_os = "none"), no_std, no_main)]

#[cfg(all(target_arch = "arm", target_os = "none"))]
mod target {
    use core::hint::black_box;

    use cortex_m_rt::entry;
    use firmware_sim::controller::{Controller, ControllerConfig, StepInput, MAX_RATE};
    /// Calls `project` and `Solver::project` of each committed solver
    /// (`generated::for_each_solver`) on an input the optimiser cannot see, and keeps the
    /// results alive.
    macro_rules! solve_all {
        ($($module:ident: $polytope:literal, $scalar:literal, $method:literal;)*) => {$({
            use generated::$module;
            let y: [$module::Real; $module::N_VARS] = black_box([0.0; $module::N_VARS]);
            black_box($module::project(&y));
            let mut solver = black_box($module::Solver::new());
            black_box(solver.project(&y));
            black_box(solver.project(&black_box(y)));
        })*};
    }

    /// Calls `project_with` and `Solver::project_with` of each committed solver named, on an
    /// input and parameters the optimiser cannot see.
    macro_rules! solve_with {
        ($($module:ident),*) => {$({
            use generated::$module as m;
            let y = black_box([0.0; m::N_VARS]);
            let params = black_box(m::Params::DEFAULT);
            black_box(m::project_with(&y, &params));
            let mut solver = black_box(m::Solver::new());
            black_box(solver.project_with(&y, &params));
        })*};
    }

    #[entry]
    fn main() -> ! {
        // The settings hidden from the optimiser: the step with and without the rate limit.
        let config = black_box(ControllerConfig {
            max_rate: Some(MAX_RATE),
            ..ControllerConfig::agile_wrist()
        });
        let mut controller = Controller::with_config(config);
        loop {
            generated::for_each_solver!(solve_all);
            // Rows given at each call (the committed solvers with runtime rows).
            solve_with!(arm6_velocity, arm6_velocity_ipm);
            let input: StepInput = black_box(StepInput {
                base_attitude: [1.0, 0.0, 0.0, 0.0],
                reference: [1.0, 0.0, 0.0, 0.0],
                currents_ma: [0.0; 3],
            });
            black_box(black_box(&mut controller).step(&input));
        }
    }

    #[panic_handler]
    fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
        extern "Rust" {
            // Deliberately undefined: referencing it fails the link.
            #[link_name = "\n\nerror: a committed solver or the control step has a panic path (spm-firmware examples/no_panic.rs)\n"]
            fn panic_path_in_a_solver_or_the_control_step() -> !;
        }
        // SAFETY: never executed; the link fails if this is reachable at all.
        unsafe { panic_path_in_a_solver_or_the_control_step() }
    }
}

#[cfg(not(all(target_arch = "arm", target_os = "none")))]
fn main() {}
