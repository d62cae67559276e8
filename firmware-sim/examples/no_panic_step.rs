//! Link-time proof that the controller's constructor and control step cannot panic.
//!
//! [`Controller::new`] and [`Controller::step`] are wrapped in `#[no_panic]` functions in
//! optimised builds: if the optimiser cannot remove every panic path from them (an index out of
//! bounds, an unwrap, an overflow check), the link fails. Build with
//! `cargo build --profile no-panic -p firmware-sim --example no_panic_step`; in debug builds the
//! attribute is off (no optimisation, so no proof is possible).

use firmware_sim::controller::{Controller, StepInput, StepOutput};

#[cfg_attr(not(debug_assertions), no_panic::no_panic)]
fn new() -> Controller {
    Controller::new()
}

#[cfg_attr(not(debug_assertions), no_panic::no_panic)]
fn step(controller: &mut Controller, input: &StepInput) -> StepOutput {
    controller.step(input)
}

fn main() {
    // Inputs from the environment so that nothing is constant-folded away.
    let v: f32 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.3);
    let mut controller = new();
    let input = StepInput {
        base_attitude: [(1.0 - v * v).sqrt(), v, 0.0, 0.0],
        reference: [1.0, 0.0, 0.0, 0.0],
        currents_ma: [100.0, 100.0 + v, 100.0],
    };
    let out = step(&mut controller, &input);
    println!("{:?} {:?}", out.status, out.command);
}
