//! Pure `f64` computations on polytopes: LPs, vertices, volumes, hulls, solver constants.
//! No tokens and no IO here.

pub mod box_intersect;
pub mod explicit;
pub mod facet_reduce;
pub mod geometry;
pub mod hull;
pub mod inner_approx;
pub mod lp;
pub mod run;
pub mod simulate;
pub mod solver_data;
pub mod worst_case;
