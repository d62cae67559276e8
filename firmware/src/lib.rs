//! The Agile Wrist's orientation controller as Cortex-M4F firmware: the control step, the
//! scenario embedded at build time, and the report the firmware prints under QEMU.
//!
//! The library builds for the host too: the host test (`tests/test_qemu.rs`) runs the same
//! control step on the same inputs and compares the firmware's commands with it.
//!
//! ```
//! use spm_firmware::control::{control_step, ControlState, StepInput, StepStatus};
//! use spm_firmware::report::in_workspace;
//!
//! let mut state = ControlState::new();
//! let input = StepInput {
//!     base_attitude: [1.0, 0.0, 0.0, 0.0],
//!     reference: [1.0, 0.0, 0.0, 0.0],
//!     currents_ma: [0.0; 3],
//! };
//! let output = control_step(&mut state, &input);
//! assert_eq!(output.status, StepStatus::Tracking);
//! assert!(in_workspace(&output.command));
//! ```
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod control;
pub mod report;
pub mod scenario;

#[cfg(test)]
mod tests {
    use crate::control::{control_step, ControlState, StepStatus};
    use crate::report::{self, in_workspace, parse_step_line, NoStopwatch};
    use crate::scenario;
    use firmware_sim::workspace::Status;

    #[test]
    fn the_scenario_covers_every_case() {
        let mut state = ControlState::new();
        let (mut inside, mut solved, mut unreachable, mut invalid) = (0, 0, 0, 0);
        for input in scenario::inputs() {
            let output = control_step(&mut state, &input);
            assert!(in_workspace(&output.command), "{output:?}");
            match (output.status, output.projection) {
                (StepStatus::Tracking, Status::Inside) => inside += 1,
                (StepStatus::Tracking, Status::Solved) => solved += 1,
                (StepStatus::Unreachable(_), _) => unreachable += 1,
                (StepStatus::InvalidInput, _) => invalid += 1,
                other => panic!("unexpected {other:?}"),
            }
        }
        println!("inside {inside}, solved {solved}, unreachable {unreachable}, invalid {invalid}");
        assert_eq!(inside + solved + unreachable + invalid, scenario::STEPS);
        assert!(inside >= 50 && solved >= 50, "{inside} {solved}");
        // Steps 230, 240 and 250 (degenerate orientations).
        assert_eq!(unreachable, 3);
        // Steps 50 (NaN attitude), 120 (zero reference) and 200 (infinite reference).
        assert_eq!(invalid, 3);
    }

    #[test]
    fn report_lines_parse_back() {
        let mut text = String::new();
        let verdict = report::run(&mut text, &mut NoStopwatch).unwrap();
        assert_eq!(verdict.outside, 0);
        assert_eq!(verdict.mismatched, 0);
        let mut state = ControlState::new();
        let lines: Vec<_> = text.lines().filter_map(parse_step_line).collect();
        assert_eq!(lines.len(), scenario::STEPS);
        for ((k, input), line) in scenario::inputs().enumerate().zip(&lines) {
            let output = control_step(&mut state, &input);
            assert_eq!(line.step, k);
            assert_eq!(
                line.command.map(f32::to_bits),
                output.command.map(f32::to_bits)
            );
            assert_eq!(
                line.statuses,
                format!("{:?} {:?}", output.projection, output.status)
            );
            assert_eq!(
                line.projection_instructions.is_some(),
                output.status == StepStatus::Tracking
            );
        }
        assert!(parse_step_line("summary step n=1 median=0 max=0").is_none());
        assert!(parse_step_line("step 1 zz 0 0 proj=- step=0 deg=0,0,0 Inside Tracking").is_none());
    }

    #[test]
    fn a_point_outside_the_workspace_is_detected() {
        assert!(!in_workspace(&[0.0, 0.0, 0.0]));
        assert!(!in_workspace(&[f32::NAN, 2.356, 2.356]));
        assert!(in_workspace(&[2.356, 2.356, 2.356]));
    }
}
