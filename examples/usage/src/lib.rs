//! The three ways to use a qpgen solver, side by side, for the `hull28` polytope in `f32` (the
//! Agile Wrist's joint-space workspace, for a Cortex-M4F).
//!
//! ```
//! use qpgen_usage::{built, committed, expanded};
//! let y = [200.0, 135.0, 135.0];
//! let (a, b, c) = (
//!     committed::hull28_f32::project(&y),
//!     built::hull28_f32::project(&y),
//!     expanded::hull28_f32::project(&y),
//! );
//! assert_eq!(a.x, b.x);
//! assert_eq!(a.x, c.x);
//! ```
//!
//! All three modules come from the same generator with the same options, so they are the same
//! code; the tests check that bit for bit. The crate is `no_std` and builds for
//! `thumbv7em-none-eabihf`.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

/// Way 1: committed source. The `generated` crate commits `generated/src/hull28_f32.rs` (written
/// by `qpgen polytopes/hull28.json --scalar f32 --module hull28_f32 -o ...`) and `include!`s
/// it; firmware depends on that crate as on any other.
pub mod committed {
    pub use generated::hull28_f32;
}

/// Way 2: a build script. `build.rs` runs `qpgen::Builder`, which writes
/// `$OUT_DIR/hull28_f32.rs`; it is included from there.
pub mod built {
    include!(concat!(env!("OUT_DIR"), "/hull28_f32.rs"));
}

/// Way 3: the proc macro. `projector!` expands the solver here from the polytope file.
pub mod expanded {
    qpgen_macros::projector!(
        path = "../../polytopes/hull28.json",
        scalar = f32,
        module = hull28_f32
    );
}

/// One control tick: projects the joint-angle reference `y` (deg) onto the safe workspace,
/// warm-started from the previous tick's active set, and returns the command.
#[must_use]
pub fn constrain(solver: &mut built::hull28_f32::Solver, y: &[f32; 3]) -> [f32; 3] {
    solver.project(y).x
}

#[cfg(test)]
mod tests {
    use super::{built, committed, expanded};
    use proptest::prelude::*;

    /// The outcome of one solve, comparable across the three modules (each has its own types).
    type Outcome = (String, [u32; 3], u32, Vec<usize>);

    macro_rules! solve {
        ($module:path, $solver:expr, $y:expr) => {{
            use $module as m;
            let sol: m::Solution = $solver.project($y);
            (
                format!("{:?}", sol.status),
                sol.x.map(f32::to_bits),
                sol.iterations,
                $solver.active_set().to_vec(),
            )
        }};
    }

    /// Solves `queries` in order with one warm-started solver per module and cold, and checks
    /// that the three modules agree bit for bit on every result.
    fn agree(queries: &[[f32; 3]]) {
        let mut a = committed::hull28_f32::Solver::new();
        let mut b = built::hull28_f32::Solver::new();
        let mut c = expanded::hull28_f32::Solver::new();
        for y in queries {
            let oa: Outcome = solve!(committed::hull28_f32, a, y);
            let ob: Outcome = solve!(built::hull28_f32, b, y);
            let oc: Outcome = solve!(expanded::hull28_f32, c, y);
            assert_eq!(oa, ob, "build script vs committed at {y:?}");
            assert_eq!(oa, oc, "proc macro vs committed at {y:?}");
            let cold = (
                committed::hull28_f32::project(y).x.map(f32::to_bits),
                built::hull28_f32::project(y).x.map(f32::to_bits),
                expanded::hull28_f32::project(y).x.map(f32::to_bits),
            );
            assert_eq!((cold.0, cold.0), (cold.1, cold.2), "cold start at {y:?}");
        }
    }

    fn bits<const N: usize>(v: [f32; N]) -> [u32; N] {
        v.map(f32::to_bits)
    }

    #[test]
    fn constants_are_identical() {
        use built::hull28_f32 as b;
        use committed::hull28_f32 as a;
        use expanded::hull28_f32 as c;
        assert_eq!((a::N_VARS, a::N_CONSTRAINTS), (b::N_VARS, b::N_CONSTRAINTS));
        assert_eq!((a::N_VARS, a::N_CONSTRAINTS), (c::N_VARS, c::N_CONSTRAINTS));
        assert_eq!((a::VARIABLES, a::VARIABLES), (b::VARIABLES, c::VARIABLES));
        let rows = |m: [[f32; 3]; 28]| m.map(bits);
        assert_eq!(rows(a::A), rows(b::A));
        assert_eq!(rows(a::A), rows(c::A));
        assert_eq!((bits(a::B), bits(a::B)), (bits(b::B), bits(c::B)));
        let point = (bits(a::SAFE_POINT), bits(a::SAFE_POINT));
        assert_eq!(point, (bits(b::SAFE_POINT), bits(c::SAFE_POINT)));
        let scalars = |v: [f32; 4]| bits(v);
        let sa = scalars([a::FEAS_TOL, a::SCALE, a::TOL_REL, a::INPUT_LIMIT]);
        assert_eq!(
            sa,
            scalars([b::FEAS_TOL, b::SCALE, b::TOL_REL, b::INPUT_LIMIT])
        );
        assert_eq!(
            sa,
            scalars([c::FEAS_TOL, c::SCALE, c::TOL_REL, c::INPUT_LIMIT])
        );
        assert_eq!(
            (a::MAX_ITERATIONS, a::MAX_ITERATIONS),
            (b::MAX_ITERATIONS, c::MAX_ITERATIONS)
        );
    }

    #[test]
    fn projections_are_identical_on_a_grid_and_special_inputs() {
        let mut queries = Vec::new();
        for i in 0..12 {
            for j in 0..12 {
                for k in 0..12 {
                    let t = |n: i32| 40.0 + 15.0 * n as f32;
                    queries.push([t(i), t(j), t(k)]);
                }
            }
        }
        for v in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e30, -1e30, 0.0] {
            queries.push([v, 135.0, 135.0]);
            queries.push([135.0, v, v]);
        }
        queries.push(committed::hull28_f32::SAFE_POINT);
        agree(&queries);
        // The grid reaches well outside the polytope: most queries needed a projection.
        let solved = queries
            .iter()
            .filter(|y| {
                committed::hull28_f32::project(y).status == committed::hull28_f32::Status::Solved
            })
            .count();
        assert!(solved > queries.len() / 2, "{solved} of {}", queries.len());
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]
        #[test]
        fn projections_are_identical_on_trajectories(
            start in prop::array::uniform3(0.0f32..270.0),
            steps in prop::collection::vec(prop::array::uniform3(-20.0f32..20.0), 1..20),
        ) {
            let mut y = start;
            let mut queries = vec![y];
            for s in steps {
                for (yi, si) in y.iter_mut().zip(s) {
                    *yi += si;
                }
                queries.push(y);
            }
            agree(&queries);
        }
    }

    #[test]
    fn constrain_keeps_the_command_inside() {
        use built::hull28_f32 as m;
        let mut solver = m::Solver::new();
        for y in [
            [200.0, 120.0, 135.0],
            [135.0, 135.0, 135.0],
            [0.0, 0.0, 0.0],
        ] {
            let x = super::constrain(&mut solver, &y);
            for (row, b) in m::A.iter().zip(m::B) {
                let ax: f32 = row.iter().zip(&x).map(|(a, x)| a * x).sum();
                assert!(ax <= b + m::FEAS_TOL, "{x:?} violates a row");
            }
        }
    }
}
