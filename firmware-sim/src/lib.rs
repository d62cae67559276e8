//! The SPM orientation controller. So far only the projection step: the joint reference is
//! projected onto the workspace polytope with the generated `f32` solver.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]

pub use generated::hull28_f32 as workspace;

/// Projects an ideal joint reference (degrees) onto the workspace polytope, warm-started.
pub fn constrain(solver: &mut workspace::Solver, reference: &[f32; 3]) -> workspace::Solution {
    solver.project(reference)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn home_is_inside_and_far_points_are_projected() {
        let mut solver = workspace::Solver::new();
        let home = constrain(&mut solver, &[135.0, 135.0, 135.0]);
        assert_eq!(home.status, workspace::Status::Inside);
        let far = constrain(&mut solver, &[250.0, 40.0, 135.0]);
        assert_eq!(far.status, workspace::Status::Solved);
        for (row, b) in workspace::A.iter().zip(workspace::B) {
            let ax: f32 = row.iter().zip(&far.x).map(|(a, x)| a * x).sum();
            assert!(ax <= b + 1e-3, "{ax} > {b}");
        }
    }
}
