//! Small dense LPs `max c'x s.t. A x <= b`, solved with Clarabel at tight tolerances.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Result of [`maximize`].
#[derive(Clone, Debug, PartialEq)]
pub enum LpOutcome {
    /// An optimal point and the optimal value.
    Optimal {
        /// Maximiser.
        x: Vec<f64>,
        /// `c' x`.
        value: f64,
    },
    /// No point satisfies the constraints.
    Infeasible,
    /// The objective grows without bound.
    Unbounded,
    /// The solver stopped without a certificate; the status in words.
    Failed(String),
}

/// Maximises `c' x` subject to `rows[i] . x <= rhs[i]` (dense rows of equal length `c.len()`).
#[must_use]
#[allow(clippy::many_single_char_names)]
pub fn maximize(c: &[f64], rows: &[Vec<f64>], rhs: &[f64]) -> LpOutcome {
    let n = c.len();
    let m = rows.len();
    // Column-major sparse copy of the dense rows.
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for col in 0..n {
        for (i, row) in rows.iter().enumerate() {
            let v = row[col];
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(m, n, colptr, rowval, nzval);
    let p = CscMatrix::<f64>::zeros((n, n));
    let q: Vec<f64> = c.iter().map(|v| -v).collect();
    let cones = [SupportedConeT::NonnegativeConeT(m)];
    let Ok(settings) = DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .tol_gap_abs(1e-11)
        .tol_gap_rel(1e-11)
        .tol_feas(1e-11)
        .max_iter(400)
        .build()
    else {
        return LpOutcome::Failed("invalid settings".into());
    };
    let mut solver = match DefaultSolver::new(&p, &q, &a, rhs, &cones, settings) {
        Ok(s) => s,
        Err(e) => return LpOutcome::Failed(format!("setup: {e}")),
    };
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            let value = c.iter().zip(&sol.x).map(|(a, b)| a * b).sum();
            LpOutcome::Optimal {
                x: sol.x.clone(),
                value,
            }
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            LpOutcome::Infeasible
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => LpOutcome::Unbounded,
        other => LpOutcome::Failed(format!("{other:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_lp() {
        let rows = vec![
            vec![1.0, 0.0],
            vec![0.0, 1.0],
            vec![-1.0, 0.0],
            vec![0.0, -1.0],
        ];
        let rhs = [1.0, 2.0, 3.0, 4.0];
        match maximize(&[1.0, 1.0], &rows, &rhs) {
            LpOutcome::Optimal { value, .. } => assert!((value - 3.0).abs() < 1e-8, "{value}"),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            maximize(&[1.0, 0.0], &rows[1..], &rhs[1..]),
            LpOutcome::Unbounded
        );
        let empty = vec![vec![1.0], vec![-1.0]];
        assert_eq!(
            maximize(&[1.0], &empty, &[-1.0, -1.0]),
            LpOutcome::Infeasible
        );
    }
}
