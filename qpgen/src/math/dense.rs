//! Dense linear algebra of the generator, through nalgebra: square solves and inverses (LU with
//! partial pivoting).
//!
//! The matrices are small (at most 16 columns) and built once per call from the callers'
//! `Vec<f64>` rows. Like the rest of [`crate::math`], nothing here panics on inputs of
//! inconsistent shape: the functions return `None` instead.

use nalgebra::{DMatrix, DVector, Dyn, LU};

/// The LU factorisation (partial pivoting) of a square matrix that is regular to a relative
/// pivot tolerance.
pub struct Lu {
    lu: LU<f64, Dyn, Dyn>,
    n: usize,
}

impl Lu {
    /// Factors the `n x n` matrix whose rows are `rows` (`n` of them, each of length `n`).
    ///
    /// `None` when the shape is wrong (or `n = 0`), when the largest absolute entry is zero or
    /// not a number, or when a pivot is at most `rel` times that entry. The pivots are those of
    /// Gaussian elimination with partial pivoting (the diagonal of `U`), so the test is the
    /// one of a hand-written elimination that stops at a small pivot.
    pub fn new<'a>(rows: impl IntoIterator<Item = &'a [f64]>, rel: f64) -> Option<Self> {
        let rows: Vec<&[f64]> = rows.into_iter().collect();
        let n = rows.len();
        if n == 0 || rows.iter().any(|r| r.len() != n) {
            return None;
        }
        let m = DMatrix::from_fn(n, n, |i, j| rows[i][j]);
        let largest = m.amax();
        if largest.is_nan() || largest <= 0.0 {
            return None;
        }
        let lu = m.lu();
        let regular = lu.u().diagonal().iter().all(|p| p.abs() > rel * largest);
        regular.then_some(Self { lu, n })
    }

    /// The solution `x` of `M x = rhs`; `None` when `rhs` has the wrong length or an entry of
    /// `x` is not finite (overflow).
    #[must_use]
    pub fn solve(&self, rhs: &[f64]) -> Option<Vec<f64>> {
        if rhs.len() != self.n {
            return None;
        }
        let x = self.lu.solve(&DVector::from_column_slice(rhs))?;
        x.iter()
            .all(|v| v.is_finite())
            .then(|| x.as_slice().to_vec())
    }

    /// The Frobenius norm of `M^-1`; `None` when it is not finite.
    #[must_use]
    pub fn inverse_frobenius(&self) -> Option<f64> {
        let norm = self.lu.try_inverse()?.norm();
        norm.is_finite().then_some(norm)
    }
}

/// Solves the square system whose rows are `(a_i, b_i)`, `a_i . x = b_i`: [`Lu::new`] with the
/// relative pivot tolerance `rel`, then [`Lu::solve`].
pub fn solve<'a>(rows: impl IntoIterator<Item = (&'a [f64], f64)>, rel: f64) -> Option<Vec<f64>> {
    let (a, b): (Vec<&[f64]>, Vec<f64>) = rows.into_iter().unzip();
    Lu::new(a, rel)?.solve(&b)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dist(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .fold(0.0_f64, |acc, (x, y)| acc.max((x - y).abs()))
    }

    #[test]
    fn solves_with_row_exchange_and_rejects_singular() {
        let x = solve([(&[0.0, 2.0][..], 4.0), (&[1.0, 1.0][..], 3.0)], 1e-12).unwrap();
        assert!(dist(&x, &[1.0, 2.0]) < 1e-12);
        assert_eq!(
            solve([(&[1.0, 2.0][..], 1.0), (&[2.0, 4.0][..], 2.0)], 1e-10),
            None
        );
        // The tolerance is relative to the largest entry: a scaled regular system stays regular.
        let x = solve([(&[0.0, 2e-8][..], 4e-8), (&[1e-8, 1e-8][..], 3e-8)], 1e-10).unwrap();
        assert!(dist(&x, &[1.0, 2.0]) < 1e-12);
        // A pivot of 1e-11 of the largest entry is singular at 1e-10, regular at 1e-12.
        let rows = [(&[1.0, 1.0][..], 2.0), (&[1.0, 1.0 + 1e-11][..], 2.0)];
        assert_eq!(solve(rows, 1e-10), None);
        assert!(solve(rows, 1e-12).is_some());
    }

    #[test]
    fn rejects_bad_shapes_and_zero_matrices() {
        assert_eq!(solve([(&[1.0, 2.0][..], 1.0)], 1e-12), None);
        assert_eq!(solve(std::iter::empty(), 1e-12), None);
        assert_eq!(solve([(&[0.0][..], 1.0)], 1e-12), None);
        assert_eq!(solve([(&[f64::NAN][..], 1.0)], 1e-12), None);
        let lu = Lu::new([&[2.0][..]], 1e-12).unwrap();
        assert_eq!(lu.solve(&[1.0, 2.0]), None);
        assert_eq!(lu.solve(&[1.0]), Some(vec![0.5]));
    }

    #[test]
    fn inverse_frobenius_of_a_diagonal_matrix() {
        let lu = Lu::new([&[2.0, 0.0][..], &[0.0, 0.5][..]], 1e-12).unwrap();
        let norm = lu.inverse_frobenius().unwrap();
        assert!((norm - (0.25_f64 + 4.0).sqrt()).abs() < 1e-12);
    }
}
