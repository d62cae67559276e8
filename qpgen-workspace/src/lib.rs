#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! * [`grid`]: labelled grids (the grid file, explicit points, CSV), read and checked once.
//! * [`inner_approx`]: Algorithm 1 and the independent verification against a grid.
//! * [`facet_reduce`]: fewer facets for a little volume, still free of forbidden cells.
//! * [`box_intersect`]: exact tests of a polytope against a box (a forbidden cell).
//! * [`hull`]: the incremental 2-D and 3-D convex hull of Algorithm 1.
//! * [`plot`]: SVG charts and 3-D scenes.
//!
//! Parsing, validation and the geometry that generation also needs (vertices, volumes, LPs)
//! stay in [`qpgen`].

pub mod box_intersect;
pub mod facet_reduce;
pub mod grid;
pub mod hull;
pub mod inner_approx;
pub mod plot;
