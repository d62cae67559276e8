//! Kinematics of a symmetric 3-RRR spherical parallel manipulator, following
//! `spm-kinematics.md`: [`geometry`] (parameters and fixed axes), [`mod@ik`] (per-leg closed form,
//! fixed working mode), [`mod@fk`] (Newton on SO(3), warm start or continuation from home) and
//! [`jacobian`] (`J = A^-1 B` and the conditioning index).
//!
//! Angles are radians; orientations are [`nalgebra::UnitQuaternion`]s (Hamilton, scalar first in
//! the spec's notation `[w, x, y, z]`) of the top platform relative to its home pose, in the base
//! frame.

pub mod fk;
pub mod geometry;
pub mod ik;
pub mod jacobian;

pub use fk::{fk, fk_from_home, Continuation, FkError, FkSolution};
pub use geometry::{Leg, Spm, SpmParams};
pub use ik::{ik, ik_with_mode, Branch, IkError, WORKING_MODE};
pub use jacobian::{ConditionNorm, Jacobian};
