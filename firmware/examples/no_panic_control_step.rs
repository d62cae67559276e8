//! Link-time proof that the firmware's control step, `firmware_sim::controller::Controller::step`,
//! has no panic path.
//!
//! For the bare-metal target this is a firmware image whose only work is the control step, on
//! inputs the optimiser cannot see ([`core::hint::black_box`]), and whose panic handler calls a
//! function that does not exist. If any panic path survives optimisation (a bounds check, an
//! overflow check, an unwrap, in the step or in anything it inlines or calls), the handler is
//! reachable and the link fails with the function's name. Build it with whole-program
//! optimisation, the `no-panic` profile of the workspace:
//!
//! ```sh
//! cargo build --profile no-panic -p spm-firmware --example no_panic_control_step --target thumbv7em-none-eabihf
//! ```
//!
//! (panic = "abort" on this target, so the `no-panic` crate's unwinding-based check does not
//! apply; this is the panic-never approach.) On the host the example is an empty program.
#![cfg_attr(all(target_arch = "arm", target_os = "none"), no_std, no_main)]

#[cfg(all(target_arch = "arm", target_os = "none"))]
mod target {
    use core::hint::black_box;

    use cortex_m_rt::entry;
    use firmware_sim::controller::{Controller, StepInput};

    #[entry]
    fn main() -> ! {
        let mut controller = Controller::new();
        loop {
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
            #[link_name = "\n\nerror: the firmware control step has a panic path (spm-firmware examples/no_panic_control_step.rs)\n"]
            fn panic_path_in_the_control_step() -> !;
        }
        // SAFETY: never executed; the link fails if this is reachable at all.
        unsafe { panic_path_in_the_control_step() }
    }
}

#[cfg(not(all(target_arch = "arm", target_os = "none")))]
fn main() {}
