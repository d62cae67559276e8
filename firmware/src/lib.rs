//! The Agile Wrist's orientation controller as Cortex-M4F firmware: the scenario embedded at
//! build time and the report the firmware prints under QEMU. The control step is
//! [`firmware_sim::controller::Controller::step`], the same code the host library runs.
//!
//! The library builds for the host too: the host test (`tests/test_qemu.rs`) runs the same
//! control step on the same inputs and compares the firmware's commands with it.
//!
//! ```
//! use firmware_sim::controller::{Controller, StepInput, StepStatus};
//! use spm_firmware::report::in_workspace;
//!
//! let mut controller = Controller::new();
//! let input = StepInput {
//!     base_attitude: [1.0, 0.0, 0.0, 0.0],
//!     reference: [1.0, 0.0, 0.0, 0.0],
//!     currents_ma: [0.0; 3],
//! };
//! let output = controller.step(&input);
//! assert_eq!(output.status, StepStatus::Ok);
//! assert!(in_workspace(&output.command));
//! ```
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

#[cfg(all(target_arch = "arm", target_os = "none"))]
pub mod qemu;
pub mod report;
pub mod scenario;

#[cfg(test)]
mod tests {
    use crate::report::{self, in_workspace, parse_step_line, projection_ran, NoStopwatch};
    use crate::scenario;
    use firmware_sim::controller::{Controller, StepStatus};
    use firmware_sim::kinematics::IkError;
    use firmware_sim::orientation::OrientationError;
    use firmware_sim::workspace::Status;

    #[test]
    fn the_scenario_covers_every_case() {
        let mut controller = Controller::new();
        let (mut ok, mut projected, mut unreachable) = (Vec::new(), 0, Vec::new());
        let (mut non_finite, mut not_unit, mut collisions) = (Vec::new(), Vec::new(), Vec::new());
        for (k, input) in scenario::inputs().enumerate() {
            let output = controller.step(&input);
            assert!(in_workspace(&output.command), "step {k}: {output:?}");
            match (output.status, output.projection) {
                (StepStatus::Ok, Status::Inside) => ok.push(k),
                (StepStatus::Projected, Status::Solved) => projected += 1,
                (StepStatus::Unreachable, Status::InvalidInput) => {
                    assert!(
                        matches!(output.ik_error, Some(IkError::Degenerate(_))),
                        "step {k}: {output:?}"
                    );
                    unreachable.push(k);
                }
                (StepStatus::InvalidInput, Status::InvalidInput) => match output.input_error {
                    Some(OrientationError::NonFinite) => non_finite.push(k),
                    Some(OrientationError::NotUnit) => not_unit.push(k),
                    None => panic!("step {k}: held without an input error: {output:?}"),
                },
                other => panic!("step {k}: unexpected {other:?}"),
            }
            if output.collision.iter().any(|&c| c) {
                collisions.push((k, output.collision));
            }
        }
        println!(
            "ok {}, projected {projected}, unreachable {unreachable:?}, non-finite {non_finite:?}, \
             not unit {not_unit:?}, collisions {collisions:?}",
            ok.len()
        );
        assert_eq!(
            ok.len() + projected + unreachable.len() + non_finite.len() + not_unit.len(),
            scenario::STEPS
        );
        assert!(
            ok.len() >= 50 && projected >= 50,
            "{} {projected}",
            ok.len()
        );
        // Degenerate orientations (some platform axis v_i on its motor axis u_i).
        assert_eq!(unreachable, [230, 240, 250]);
        // A NaN attitude, an infinite reference component; a zero reference and an attitude of
        // norm 1.5 (step 130's, 0.5 % off unit norm, is accepted).
        assert_eq!(non_finite, [50, 200]);
        assert_eq!(not_unit, [120, 135]);
        // The current spikes, and nothing else: smooth currents, the NaN current of step 210
        // and the large commanded motions stay below the time-varying threshold. A one-step
        // spike rings in the third-order high-pass filter, so the flags of the spiked motors
        // stay up for some steps after it (and only those motors' flags).
        let spikes = [
            (150, [false, true, false]),
            (180, [true, false, false]),
            (260, [false, false, true]),
            (285, [true, true, true]),
        ];
        let rising: Vec<_> = collisions
            .iter()
            .filter(|(k, _)| !collisions.iter().any(|(j, _)| j + 1 == *k))
            .copied()
            .collect();
        assert_eq!(rising, spikes, "{collisions:?}");
        for (k, flags) in &collisions {
            let (start, spiked) = spikes
                .iter()
                .rev()
                .find(|(s, _)| s <= k)
                .unwrap_or_else(|| panic!("step {k}: a collision before any spike"));
            assert!(
                k - start < 20,
                "step {k}: flags {flags:?} long after {start}"
            );
            assert_eq!(
                flags, spiked,
                "step {k}: another motor than the spiked ones"
            );
        }
    }

    #[test]
    fn report_lines_parse_back() {
        let mut text = String::new();
        let verdict = report::run(&mut text, &mut NoStopwatch).unwrap();
        assert_eq!(verdict.outside, 0);
        assert_eq!(verdict.mismatched, 0);
        let mut controller = Controller::new();
        let lines: Vec<_> = text.lines().filter_map(parse_step_line).collect();
        assert_eq!(lines.len(), scenario::STEPS);
        for ((k, input), line) in scenario::inputs().enumerate().zip(&lines) {
            let output = controller.step(&input);
            assert_eq!(line.step, k);
            assert_eq!(
                line.command.map(f32::to_bits),
                output.command.map(f32::to_bits)
            );
            assert_eq!(line.collision, output.collision);
            assert_eq!(
                line.statuses,
                format!("{:?} {:?}", output.projection, output.status)
            );
            assert_eq!(
                line.projection_instructions.is_some(),
                projection_ran(&output)
            );
            assert_eq!(projection_ran(&output), output.status.is_fresh());
        }
        assert!(parse_step_line("summary step n=1 median=0 max=0").is_none());
        assert!(parse_step_line(
            "step 1 zz 0 0 proj=- step=0 deg=0,0,0 col=000 InvalidInput InvalidInput"
        )
        .is_none());
        assert!(parse_step_line(
            "step 1 0 0 0 proj=- step=0 deg=0,0,0 col=02 InvalidInput InvalidInput"
        )
        .is_none());
        assert!(parse_step_line(
            "step 1 0 0 0 proj=- step=0 deg=0,0,0 col=010 InvalidInput InvalidInput"
        )
        .is_some_and(|l| l.collision == [false, true, false]));
    }

    #[test]
    fn a_point_outside_the_workspace_is_detected() {
        assert!(!in_workspace(&[0.0, 0.0, 0.0]));
        assert!(!in_workspace(&[f32::NAN, 2.356, 2.356]));
        assert!(in_workspace(&[2.356, 2.356, 2.356]));
    }
}
