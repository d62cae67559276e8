//! Feasibility of a joint configuration (spec Secs. 6-8): FK from home by continuation, the
//! conditioning index against `zeta_min`, and the collision model.

use nalgebra::UnitQuaternion;

use crate::collision_model::{self, CollisionCheck, CollisionParams, CollisionRule};
use crate::kinematics::Spm;
use crate::kinematics::{fk_from_home, ConditionNorm, Continuation, FkError, FkSolution, Jacobian};
use crate::real::Real;

/// The paper's threshold on the conditioning index.
pub const ZETA_MIN: f64 = 0.3;

/// What makes a configuration feasible.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeasibilityOptions<T> {
    /// Configurations with `zeta < zeta_min` are singular (default 0.3).
    pub zeta_min: T,
    /// The norm of the conditioning index (default [`ConditionNorm::Frobenius`]).
    pub norm: ConditionNorm,
    /// The collision model's sizes.
    pub collision: CollisionParams<T>,
    /// The FK continuation from home.
    pub continuation: Continuation,
}

impl<T: Real> Default for FeasibilityOptions<T> {
    /// The spec's settings: `zeta_F >= 0.3`, the calibrated collision model, 40 stages.
    fn default() -> Self {
        Self {
            zeta_min: T::lit(ZETA_MIN),
            norm: ConditionNorm::Frobenius,
            collision: CollisionParams::agile_wrist(),
            continuation: Continuation::DEFAULT,
        }
    }
}

/// Why a configuration is infeasible.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Infeasible<T> {
    /// FK from home by continuation failed (no convergence, or a non-finite input).
    NoFk,
    /// The conditioning index is below `zeta_min` (0 for a pose rejected by the FK's singularity
    /// guards).
    Singular(T),
    /// The collision model reports a collision (the first rule that fires, C1, C2, C3).
    Collision(CollisionRule),
}

/// The verdict on a configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Feasibility<T> {
    /// FK converged, `zeta >= zeta_min` and no collision.
    Feasible,
    /// The first reason found, in the order FK, singularity, collision.
    Infeasible(Infeasible<T>),
}

impl<T> Feasibility<T> {
    /// Whether the configuration is feasible.
    pub fn is_feasible(&self) -> bool {
        matches!(self, Self::Feasible)
    }
}

/// Everything the classification computes at one configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation<T: Real> {
    /// The FK from home by continuation.
    pub fk: Result<FkSolution<T>, FkError<T>>,
    /// Conditioning and collisions at the FK orientation; for a failed FK, at the last Newton
    /// iterate (diagnostic only), and `None` if there is none.
    pub pose: Option<PoseMeasures<T>>,
}

/// Conditioning and collision measures at one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseMeasures<T: Real> {
    /// The orientation they were computed at.
    pub orientation: UnitQuaternion<T>,
    /// `zeta_F` (weighted Frobenius), 0 at a guarded singularity.
    pub zeta_frobenius: T,
    /// `zeta_2 = s_min / s_max`, 0 at a guarded singularity.
    pub zeta_spectral: T,
    /// The collision model.
    pub collision: CollisionCheck<T>,
}

impl<T: Real> PoseMeasures<T> {
    /// The conditioning index in the chosen norm.
    pub fn zeta(&self, norm: ConditionNorm) -> T {
        match norm {
            ConditionNorm::Frobenius => self.zeta_frobenius,
            ConditionNorm::Spectral => self.zeta_spectral,
        }
    }
}

impl<T: Real> Evaluation<T> {
    /// The verdict under `options` (only `zeta_min` and `norm` are read; the collision flags were
    /// fixed by the options passed to [`evaluate`]).
    pub fn feasibility(&self, options: &FeasibilityOptions<T>) -> Feasibility<T> {
        match (&self.fk, &self.pose) {
            (Err(FkError::Singular { .. }), _) => {
                Feasibility::Infeasible(Infeasible::Singular(T::zero()))
            }
            (Err(_), _) | (Ok(_), None) => Feasibility::Infeasible(Infeasible::NoFk),
            (Ok(_), Some(pose)) => {
                let zeta = pose.zeta(options.norm);
                if !(zeta >= options.zeta_min) {
                    Feasibility::Infeasible(Infeasible::Singular(zeta))
                } else if let Some(rule) = pose.collision.rule() {
                    Feasibility::Infeasible(Infeasible::Collision(rule))
                } else {
                    Feasibility::Feasible
                }
            }
        }
    }
}

/// Evaluates a configuration `theta` (radians): FK from home, both conditioning indices and the
/// collision model.
pub fn evaluate<T: Real>(
    spm: &Spm<T>,
    theta: &[T; 3],
    options: &FeasibilityOptions<T>,
) -> Evaluation<T> {
    let fk = fk_from_home(spm, theta, &options.continuation);
    let orientation = match &fk {
        Ok(solution) => Some(solution.orientation),
        Err(error) => error.last_orientation(),
    };
    let pose = orientation.map(|q| {
        let w = spm.elbow_axes(theta);
        let v = spm.platform_axes(&q);
        let jac = Jacobian::from_axes(spm, &w, &v);
        PoseMeasures {
            orientation: q,
            zeta_frobenius: jac.conditioning(ConditionNorm::Frobenius),
            zeta_spectral: jac.conditioning(ConditionNorm::Spectral),
            collision: collision_model::check_axes(spm, &w, &v, &options.collision),
        }
    });
    Evaluation { fk, pose }
}

/// Classifies a configuration `theta` (radians) as feasible or not, with the reason.
pub fn feasibility<T: Real>(
    spm: &Spm<T>,
    theta: &[T; 3],
    options: &FeasibilityOptions<T>,
) -> Feasibility<T> {
    evaluate(spm, theta, options).feasibility(options)
}
