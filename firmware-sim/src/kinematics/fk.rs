//! Forward kinematics: Newton's method on SO(3), warm-started or by continuation from home
//! (spec Sec. 6).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::geometry::{zip3, Spm};
use super::jacobian::Jacobian;
use crate::real::Real;

/// Iteration limit of the warm-started [`fk`] (the spec allows 20-30; 3-5 are typical).
pub const FK_MAX_ITERATIONS: u32 = 30;

/// A forward kinematics solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FkSolution<T: Real> {
    /// Orientation `q` of the top platform relative to its home pose.
    pub orientation: UnitQuaternion<T>,
    /// Newton steps taken (over all stages of a continuation).
    pub iterations: u32,
    /// Final residual `max_i |w_i . v_i - cos(alpha2)|`.
    pub residual: T,
}

/// Why the forward kinematics failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FkError<T: Real> {
    /// The joint angles or the start orientation were not finite.
    NonFinite,
    /// A Newton step met an exactly singular matrix `A`; `last` is the iterate there.
    SingularStep {
        /// The iterate at which `A` was singular.
        last: UnitQuaternion<T>,
    },
    /// The residual stayed above [`Real::FK_ACCEPT`] (`1e-9`): no FK solution was found.
    NotConverged {
        /// The final iterate.
        last: UnitQuaternion<T>,
        /// Its residual.
        residual: T,
    },
    /// Newton converged onto a singular pose (`min |B_ii|` or `|det A|` below `1e-9`), for example
    /// a self-motion pose with every `v_i` parallel to `+-u_i`. The configuration counts as singular.
    Singular {
        /// The converged orientation.
        orientation: UnitQuaternion<T>,
        /// `min_i |B_ii|` there.
        min_abs_b: T,
        /// `det A` there.
        det_a: T,
    },
}

impl<T: Real> FkError<T> {
    /// The last orientation Newton reached, if any (for diagnostics of failed points).
    pub fn last_orientation(&self) -> Option<UnitQuaternion<T>> {
        match *self {
            Self::NonFinite => None,
            Self::SingularStep { last } | Self::NotConverged { last, .. } => Some(last),
            Self::Singular { orientation, .. } => Some(orientation),
        }
    }
}

impl<T: Real> core::fmt::Display for FkError<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NonFinite => f.write_str("joint angles or start orientation not finite"),
            Self::SingularStep { .. } => f.write_str("singular Newton step (det A = 0)"),
            Self::NotConverged { residual, .. } => {
                write!(f, "no convergence (residual {})", residual.to_f64())
            }
            Self::Singular {
                min_abs_b, det_a, ..
            } => write!(
                f,
                "converged onto a singular pose (min |B_ii| = {}, det A = {})",
                min_abs_b.to_f64(),
                det_a.to_f64()
            ),
        }
    }
}

/// Options of the FK by continuation from home ([`fk_from_home`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Continuation {
    /// Number of stages: `theta(s) = theta_home + s (theta - theta_home)`, `s = k / stages`.
    pub stages: u32,
    /// Newton steps per stage at most (a stage stops early below [`Real::STAGE_STOP`]).
    pub steps_per_stage: u32,
    /// Extra Newton steps allowed at `s = 1`, which iterates to [`Real::FK_STOP`].
    pub final_steps: u32,
}

impl Continuation {
    /// The spec's continuation: 40 stages, up to 3 steps each, 20 extra at the end.
    pub const DEFAULT: Self = Self {
        stages: 40,
        steps_per_stage: 3,
        final_steps: 20,
    };
}

impl Default for Continuation {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The constraint residuals `r_i = w_i . v_i - cos(alpha2)`.
pub fn residuals<T: Real>(spm: &Spm<T>, w: &[Vector3<T>; 3], v: &[Vector3<T>; 3]) -> [T; 3] {
    zip3(w, v, |w, v| w.dot(v) - spm.c2)
}

/// FK warm-started from `q_start` (the previous sample, or the IK orientation): Newton on SO(3)
/// until `max |r_i| < 1e-13`, at most [`FK_MAX_ITERATIONS`] steps. `theta` in radians.
///
/// Returns the solution Newton converges to, which is the assembly mode nearest `q_start`.
/// Rejects a residual above `1e-9` and singular poses (see [`FkError`]).
pub fn fk<T: Real>(
    spm: &Spm<T>,
    theta: &[T; 3],
    q_start: &UnitQuaternion<T>,
) -> Result<FkSolution<T>, FkError<T>> {
    if !(theta.iter().all(|t| t.is_finite()) && q_start.coords.iter().all(|c| c.is_finite())) {
        return Err(FkError::NonFinite);
    }
    let w = spm.elbow_axes(theta);
    let (q, residual, iterations) = newton(spm, &w, *q_start, FK_MAX_ITERATIONS, T::FK_STOP)?;
    accept(spm, &w, q, residual, iterations)
}

/// FK by continuation from home along the straight joint-space segment (spec Sec. 6): the
/// assembly mode connected to the home pose. `theta` in radians. This is what the grids use.
pub fn fk_from_home<T: Real>(
    spm: &Spm<T>,
    theta: &[T; 3],
    continuation: &Continuation,
) -> Result<FkSolution<T>, FkError<T>> {
    if !theta.iter().all(|t| t.is_finite()) {
        return Err(FkError::NonFinite);
    }
    let home = spm.theta_home();
    let stages = continuation.stages.max(1);
    let mut q = UnitQuaternion::identity();
    let mut total = 0u32;
    let mut last = None;
    for k in 1..=stages {
        let final_stage = k == stages;
        let w = if final_stage {
            spm.elbow_axes(theta)
        } else {
            let s = T::lit(f64::from(k)) / T::lit(f64::from(stages));
            spm.elbow_axes(&zip3(&home, theta, |h, t| *h + s * (*t - *h)))
        };
        let (steps, stop) = if final_stage {
            (
                continuation
                    .steps_per_stage
                    .saturating_add(continuation.final_steps),
                T::FK_STOP,
            )
        } else {
            (continuation.steps_per_stage, T::STAGE_STOP)
        };
        let (q_next, residual, n) = newton(spm, &w, q, steps, stop)?;
        q = q_next;
        total = total.saturating_add(n);
        if final_stage {
            last = Some((w, residual));
        }
    }
    match last {
        Some((w, residual)) => accept(spm, &w, q, residual, total),
        None => Err(FkError::NonFinite), // not reached: stages >= 1
    }
}

/// Checks a Newton result against the acceptance tolerance and the singularity guards.
fn accept<T: Real>(
    spm: &Spm<T>,
    w: &[Vector3<T>; 3],
    q: UnitQuaternion<T>,
    residual: T,
    iterations: u32,
) -> Result<FkSolution<T>, FkError<T>> {
    if !(residual <= T::FK_ACCEPT) {
        return Err(FkError::NotConverged { last: q, residual });
    }
    let jac = Jacobian::from_axes(spm, w, &spm.platform_axes(&q));
    if jac.is_singular() {
        return Err(FkError::Singular {
            orientation: q,
            min_abs_b: jac.min_abs_b(),
            det_a: jac.det_a(),
        });
    }
    Ok(FkSolution {
        orientation: q,
        iterations,
        residual,
    })
}

/// Newton on SO(3) for fixed elbow axes `w`: `d = A^-1 r`, `q <- Exp(d) q`, at most `max_steps`
/// steps, stopping when `max |r_i| < stop`. Returns the iterate, its residual and the steps taken.
fn newton<T: Real>(
    spm: &Spm<T>,
    w: &[Vector3<T>; 3],
    mut q: UnitQuaternion<T>,
    max_steps: u32,
    stop: T,
) -> Result<(UnitQuaternion<T>, T, u32), FkError<T>> {
    let mut steps = 0u32;
    loop {
        let v = spm.platform_axes(&q);
        let [r1, r2, r3] = residuals(spm, w, &v);
        let residual = r1.abs().max(r2.abs()).max(r3.abs());
        if !(residual.is_finite() && r1.is_finite() && r2.is_finite() && r3.is_finite()) {
            return Err(FkError::NonFinite);
        }
        if residual < stop || steps >= max_steps {
            return Ok((q, residual, steps));
        }
        let [a1, a2, a3] = zip3(w, &v, |w, v| w.cross(v).transpose());
        let Some(a_inv) = Matrix3::from_rows(&[a1, a2, a3]).try_inverse() else {
            return Err(FkError::SingularStep { last: q });
        };
        let d = a_inv * Vector3::new(r1, r2, r3);
        q = UnitQuaternion::from_scaled_axis(d) * q;
        q.renormalize_fast();
        steps += 1;
    }
}
