//! The control step's `f32` inverse kinematics, with the fast `atan2`, `acos` and `hypot` of
//! `firmware_sim::approx`, against the exact `f64` inverse kinematics (libm) at every point of
//! the committed joint-space grid (`grids/agile_wrist_grid.json`), and against the same `f32`
//! formula evaluated with `std`'s `f32` functions (correctly rounded or nearly: the IK as it was
//! before the approximations).

use std::f32::consts::{PI, TAU};
use std::path::Path;

use firmware_sim::kinematics::ik::leg_equations;
use firmware_sim::kinematics::{fk_from_home, ik, Continuation, FkError, Spm};
use firmware_sim::real::Real;
use nalgebra::UnitQuaternion;

/// The committed grid, relative to this crate.
const GRID: &str = "../grids/agile_wrist_grid.json";

/// A leg counts as well conditioned when `c_i = rho_i sin(h_i) = sqrt(D_i) >= 0.1`, with
/// `rho_i = hypot(P_i, Q_i)` and `h_i = acos(-K_i / rho_i)` the half-width of its two IK roots.
/// `theta_i = atan2(Q_i, P_i) + h_i` moves by about `1 / c_i` times a rounding error of
/// `K_i`, `P_i`, `Q_i`: `atan2` by `1 / rho_i` (at `rho_i = 0`, `v_i = +-u_i`, the leg is
/// degenerate) and `acos` by `1 / sin(h_i)` (at `sin(h_i) = 0` the roots merge, `B_ii = 0`, a
/// serial singularity).
const WELL_CONDITIONED: f64 = 0.1;

/// Bound on the joint-angle error (deg) of the fast `f32` IK on well-conditioned legs. The
/// largest error on the grid is 1.15e-4 deg (2.0e-6 rad), exactly the `std` `f32` formula's:
/// it comes from the `f32` rounding of the orientation and of the platform axes, not from the
/// approximations.
const MAX_ERROR_DEG: f64 = 1.5e-4;

/// Bound on `c_i` times the joint-angle error (deg) over every leg of every pose: the error
/// grows like `1 / c_i` towards a degenerate leg or a serial singularity (largest product on
/// the grid 2.2e-5 deg, the `std` `f32` formula's too).
const MAX_SCALED_ERROR_DEG: f64 = 3e-5;

/// Bound on the difference (deg) between the fast and the `std` `f32` IK on well-conditioned
/// legs: the bounds of `approx::atan2` (1.8e-7 rad) and `approx::acos` (2.7e-7 rad; its argument
/// `-K_i / rho_i` is near 0 for the Agile Wrist, where `acos` has slope 1, so `hypot`'s ulp
/// adds nothing visible) plus one rounding of `theta_i` (2.4e-7 rad): 6.9e-7 rad. The largest
/// difference on the grid is 1.4e-5 deg (2.4e-7 rad).
const MAX_APPROXIMATION_DEG: f64 = 4e-5;

/// The values of grid axis `i` (degrees), from the grid file's `lower`, `upper` and `step`.
fn axis(grid: &serde_json::Value, i: usize) -> Vec<f64> {
    let field = |name: &str| grid[name][i].as_f64().expect("a number");
    let (lower, upper, step) = (field("lower"), field("upper"), field("step"));
    (0..)
        .map(|k| lower + step * f64::from(k))
        .take_while(|t| *t <= upper + 1e-9 * step)
        .collect()
}

/// The IK's formula in `f32` with `std`'s `hypot`, `acos` and `atan2` (the IK's guards, the
/// working mode `sigma = -1` and the wrap about home included); `None` where it finds no root.
fn ik_std_f32(spm: &Spm<f32>, q: &UnitQuaternion<f32>) -> Option<[f32; 3]> {
    let equations = leg_equations(spm, &spm.platform_axes(q));
    let mut theta = [0.0; 3];
    for ((t, e), leg) in theta.iter_mut().zip(&equations).zip(&spm.legs) {
        let rho = e.p.hypot(e.q);
        if !(rho >= f32::DEGENERATE_RHO && e.k.abs() <= rho * (1.0 + f32::REACH_SLACK)) {
            return None;
        }
        let angle = e.q.atan2(e.p) + (-e.k / rho).clamp(-1.0, 1.0).acos();
        let low = leg.theta_home - PI;
        *t = low + (angle - low).rem_euclid(TAU);
    }
    Some(theta)
}

/// Worst errors (deg) of one `f32` IK against the exact `f64` IK.
#[derive(Debug, Default)]
struct Worst {
    /// Poses where it found no solution but the `f64` IK did.
    failed: usize,
    /// The largest error on a well-conditioned leg.
    well_conditioned: f64,
    /// The largest `c_i` times the error, over all legs.
    scaled: f64,
}

impl Worst {
    fn add(&mut self, theta: Option<[f32; 3]>, exact: &[f64; 3], conditioning: &[f64; 3]) {
        let Some(theta) = theta else {
            self.failed += 1;
            return;
        };
        for ((t, x), c) in theta.iter().zip(exact).zip(conditioning) {
            let error = (f64::from(*t) - x).abs().to_deg();
            if *c >= WELL_CONDITIONED {
                self.well_conditioned = self.well_conditioned.max(error);
            }
            self.scaled = self.scaled.max(error * c);
        }
    }
}

#[test]
fn f32_ik_agrees_with_f64_over_the_committed_grid() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(GRID);
    let text = std::fs::read_to_string(&path).expect("read the committed grid");
    let grid: serde_json::Value = serde_json::from_str(&text).expect("grid JSON");
    let axes = [axis(&grid, 0), axis(&grid, 1), axis(&grid, 2)];
    let spm64 = Spm::<f64>::agile_wrist();
    let spm32 = Spm::<f32>::agile_wrist();
    let (mut fast, mut reference) = (Worst::default(), Worst::default());
    let (mut poses, mut no_f64_ik, mut round_trip) = (0usize, 0usize, 0.0_f64);
    // The largest difference (deg) between the fast and the std f32 IK on well-conditioned legs.
    let mut apart = 0.0_f64;
    for &t1 in &axes[0] {
        for &t2 in &axes[1] {
            for &t3 in &axes[2] {
                poses += 1;
                let theta = [t1, t2, t3].map(f64::deg);
                // The grid has an FK solution at every point; at singular ones it is reported
                // with the orientation Newton converged to (not always in the working mode).
                let (q64, regular) = match fk_from_home(&spm64, &theta, &Continuation::DEFAULT) {
                    Ok(solution) => (solution.orientation, true),
                    Err(FkError::Singular { orientation, .. }) => (orientation, false),
                    Err(e) => panic!("no FK at {:?}: {e}", [t1, t2, t3]),
                };
                // Some singular poses have a degenerate leg (v_i = +-u_i): no IK in f64 either.
                let Ok(exact) = ik(&spm64, &q64) else {
                    no_f64_ik += 1;
                    continue;
                };
                let conditioning = leg_equations(&spm64, &spm64.platform_axes(&q64))
                    .map(|e| e.discriminant().max(0.0).sqrt());
                if regular {
                    let back = exact.iter().zip(&theta).map(|(a, b)| (a - b).abs());
                    round_trip = back.fold(round_trip, f64::max);
                }
                let q32: UnitQuaternion<f32> = nalgebra::convert(q64);
                let (theta_fast, theta_std) = (ik(&spm32, &q32).ok(), ik_std_f32(&spm32, &q32));
                if let (Some(a), Some(b)) = (theta_fast, theta_std) {
                    for ((a, b), c) in a.iter().zip(&b).zip(&conditioning) {
                        if *c >= WELL_CONDITIONED {
                            apart = apart.max(f64::from(a - b).abs().to_deg());
                        }
                    }
                }
                fast.add(theta_fast, &exact, &conditioning);
                reference.add(theta_std, &exact, &conditioning);
            }
        }
    }
    println!(
        "{poses} poses, {no_f64_ik} without f64 IK; errors in deg:\n  fast f32 IK {fast:?}\n  \
         std f32 formula {reference:?}\n  fast vs std f32 {apart:.1e}\n  f64 round trip {:.1e}",
        round_trip.to_deg()
    );
    assert_eq!(poses, grid["labels"].as_str().map_or(0, str::len));
    // The f64 IK inverts the f64 FK at the regular poses ...
    assert!(round_trip.to_deg() < 1e-4, "{round_trip}");
    // ... and the fast f32 IK stays within the bounds, as close as the std f32 formula.
    assert!(
        fast.well_conditioned <= MAX_ERROR_DEG,
        "{}",
        fast.well_conditioned
    );
    assert!(fast.scaled <= MAX_SCALED_ERROR_DEG, "{}", fast.scaled);
    assert!(
        fast.well_conditioned <= 2.0 * reference.well_conditioned,
        "{fast:?} {reference:?}"
    );
    assert!(apart <= MAX_APPROXIMATION_DEG, "{apart}");
    // It fails only next to a serial singularity, where the f32 orientation is out of reach by
    // its rounding; as often as the std f32 formula, within a few poses.
    assert!(
        fast.failed <= reference.failed + 10,
        "{fast:?} {reference:?}"
    );
}
