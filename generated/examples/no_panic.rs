//! Link-time proof that the generated solvers cannot panic.
//!
//! Each wrapper is marked `#[no_panic]` in optimised builds: if the optimiser cannot remove
//! every panic path from a solver call (an index out of bounds, an overflow, an unwrap), the
//! link fails. Build with `cargo build --release -p generated --example no_panic`; CI does.
//! In debug builds the attribute is off (no optimisation, so no proof is possible).

use generated::{
    agile_wrist, agile_wrist_f32, arm6_velocity, box_cut, hull28, hull28_explicit, hull28_f32,
    hull28_ipm,
};

macro_rules! wrappers {
    ($($module:ident => $cold:ident, $warm:ident;)*) => {$(
        #[cfg_attr(not(debug_assertions), no_panic::no_panic)]
        fn $cold(y: &[$module::Real; $module::N_VARS]) -> $module::Solution {
            $module::project(y)
        }

        #[cfg_attr(not(debug_assertions), no_panic::no_panic)]
        fn $warm(solver: &mut $module::Solver, y: &[$module::Real; $module::N_VARS]) -> $module::Solution {
            solver.project(y)
        }
    )*};
}

wrappers! {
    agile_wrist => agile_wrist_cold, agile_wrist_warm;
    agile_wrist_f32 => agile_wrist_f32_cold, agile_wrist_f32_warm;
    hull28 => hull28_cold, hull28_warm;
    hull28_f32 => hull28_f32_cold, hull28_f32_warm;
    box_cut => box_cut_cold, box_cut_warm;
    arm6_velocity => arm6_cold, arm6_warm;
    hull28_explicit => hull28_explicit_cold, hull28_explicit_warm;
    hull28_ipm => hull28_ipm_cold, hull28_ipm_warm;
}

fn main() {
    // Inputs from the environment so that nothing is constant-folded away.
    let v: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(200.0);
    let mut w64 = agile_wrist::Solver::new();
    let mut w32 = agile_wrist_f32::Solver::new();
    let mut s64 = hull28::Solver::new();
    let mut s32 = hull28_f32::Solver::new();
    let mut sb = box_cut::Solver::new();
    let mut sa = arm6_velocity::Solver::new();
    let mut se = hull28_explicit::Solver::new();
    let mut si = hull28_ipm::Solver::new();
    #[allow(clippy::cast_possible_truncation)]
    let v32 = v as f32;
    let results = [
        agile_wrist_cold(&[v, 135.0, 135.0]).x[0],
        agile_wrist_warm(&mut w64, &[v, 135.0, 135.0]).x[0],
        f64::from(agile_wrist_f32_cold(&[v32, 135.0, 135.0]).x[0]),
        f64::from(agile_wrist_f32_warm(&mut w32, &[v32, 135.0, 135.0]).x[0]),
        hull28_cold(&[v, 135.0, 135.0]).x[0],
        hull28_warm(&mut s64, &[v, 135.0, 135.0]).x[0],
        f64::from(hull28_f32_cold(&[v32, 135.0, 135.0]).x[0]),
        f64::from(hull28_f32_warm(&mut s32, &[v32, 135.0, 135.0]).x[0]),
        box_cut_cold(&[v, 135.0, 135.0]).x[0],
        box_cut_warm(&mut sb, &[v, 135.0, 135.0]).x[0],
        arm6_cold(&[v, v, v, v, v, v]).x[0],
        arm6_warm(&mut sa, &[v, -v, v, -v, v, -v]).x[0],
        hull28_explicit_cold(&[v, 135.0, 135.0]).x[0],
        hull28_explicit_warm(&mut se, &[v, 135.0, 135.0]).x[0],
        hull28_ipm_cold(&[v, 135.0, 135.0]).x[0],
        hull28_ipm_warm(&mut si, &[v, 135.0, 135.0]).x[0],
    ];
    println!("{results:?}");
}
