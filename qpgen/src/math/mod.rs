//! Pure `f64` computations on polytopes: LPs, vertices, volumes, hulls, solver constants.
//! No tokens and no IO here.

pub mod dense;
pub mod explicit;
pub mod geometry;
pub mod lp;
pub mod rng;
pub mod run;
pub mod solver_data;
pub mod worst_case;
