//! One joint-velocity control loop of a 6-DOF arm on `generated::arm6_velocity`: the fixed
//! rows are the joint speed limits and their couplings, the runtime rows the joint position
//! limits over a look-ahead `H`, given every cycle from the measured position `q`:
//!
//! `qd_k <= (q_max_k - q_k) / H` and `-qd_k <= (q_k - q_min_k) / H`.
//!
//! A proportional controller asks for the velocity towards a goal beyond the limits of some
//! joints; `project_with` returns the closest safe velocity (in the file's weighted metric).
//! At one cycle the measurement jumps past a limit (a glitch): the position rows then ask for
//! a return faster than the speed limits allow, cannot hold together with them, and the
//! answer is `Infeasible`: inside the speed limits, back towards the range as fast as they
//! allow. Every runtime row is then loosened by the same least violation `t`, so the other
//! joints may move past their limits by up to `t DT` per infeasible cycle. The loop checks
//! every cycle that the command is inside the fixed rows, and that no joint is ever farther
//! past its limit than those cycles allow (the sum of `t DT`), and exits with an error
//! otherwise.
//!
//! Run: `cargo run -p generated --example arm6_velocity_loop`.

use generated::arm6_velocity as arm;

/// Position limits (deg), symmetric: `q_min = -Q_MAX`, as in `polytopes/arm6_velocity.json`.
const Q_MAX: [f64; 6] = [170.0, 120.0, 150.0, 190.0, 120.0, 360.0];
/// Look-ahead of the position rows (s), as in the file's defaults.
const H: f64 = 0.5;
/// Control period (s).
const DT: f64 = 0.004;
/// Proportional gain (1/s).
const KP: f64 = 4.0;
/// Cycles run.
const CYCLES: usize = 2000;
/// The cycle at which the measured position jumps past a limit.
const GLITCH: usize = 1200;

/// The runtime rows' right-hand sides at `q`, in the file's order: for each joint the upper
/// row, then the lower one (rows 23 to 34 of the file).
fn position_rows(q: &[f64; 6]) -> [f64; 12] {
    let mut b = [0.0; 12];
    for k in 0..6 {
        b[2 * k] = (Q_MAX[k] - q[k]) / H;
        b[2 * k + 1] = (q[k] + Q_MAX[k]) / H;
    }
    b
}

fn main() {
    assert_eq!(arm::N_RUNTIME, 12, "the file's runtime rows");
    let goal = [200.0, -150.0, 30.0, 0.0, 100.0, -400.0];
    let mut q = [0.0_f64; 6];
    let mut solver = arm::Solver::new();
    let mut counts = [0usize; 3];
    let mut worst_over = f64::NEG_INFINITY;
    // How far past its limit a joint may be: the sum of `t DT` over the infeasible cycles.
    let mut allowed = 0.0_f64;
    for cycle in 0..CYCLES {
        if cycle == GLITCH {
            q[1] = Q_MAX[1] + 80.0;
        }
        let wanted: [f64; 6] = core::array::from_fn(|k| KP * (goal[k] - q[k]));
        let params = arm::Params {
            b: position_rows(&q),
        };
        let sol = solver.project_with(&wanted, &params);
        let slot = match sol.status {
            arm::Status::Inside => 0,
            arm::Status::Solved => 1,
            arm::Status::Infeasible => 2,
            other => {
                eprintln!("cycle {cycle}: status {other:?}");
                std::process::exit(1);
            }
        };
        counts[slot] += 1;
        if sol.status == arm::Status::Infeasible {
            // The command's largest violation of a position row, in deg/s (unit rows).
            let t = (0..6)
                .map(|k| (sol.x[k] - params.b[2 * k]).max(-sol.x[k] - params.b[2 * k + 1]))
                .fold(0.0, f64::max);
            allowed += t * DT;
        }
        if cycle == GLITCH {
            println!(
                "cycle {cycle}: q2 measured {:.0} deg (limit {}): {:?}, qd2 = {:.1} deg/s",
                q[1], Q_MAX[1], sol.status, sol.x[1]
            );
        }
        for (row, bound) in arm::A.iter().zip(arm::B) {
            let v: f64 = row.iter().zip(&sol.x).map(|(a, x)| a * x).sum();
            if v > bound + arm::FEAS_TOL {
                eprintln!("cycle {cycle}: speed row violated: {v} > {bound}");
                std::process::exit(1);
            }
        }
        for k in 0..6 {
            q[k] += sol.x[k] * DT;
            if k != 1 || cycle < GLITCH {
                worst_over = worst_over.max(q[k].abs() - Q_MAX[k]);
            }
        }
    }
    println!(
        "{CYCLES} cycles: Inside {}, Solved {}, Infeasible {}; q at the end {:?} deg",
        counts[0],
        counts[1],
        counts[2],
        q.map(f64::round)
    );
    println!(
        "farthest past a position limit (the glitched joint after the glitch aside): {worst_over:.3e} deg, \
         allowed by the infeasible cycles: {allowed:.3e} deg"
    );
    if worst_over > allowed + 1e-9 || counts[2] == 0 {
        eprintln!("a position limit was crossed by more than the relaxation allows, or the glitch was not infeasible");
        std::process::exit(1);
    }
}
