#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! * [`grid`]: the parallel classification of a joint-space grid with the controller's
//!   feasibility model ([`firmware_sim::feasibility`]).
//! * [`sim`]: the closed-loop simulator behind the `spm-sim` binary (plots with
//!   [`qpgen_workspace::plot`]).
#![forbid(unsafe_code)]
#![deny(missing_docs)]
// `!(x >= limit)` is deliberate throughout: a NaN fails every such test and so counts as
// infeasible, unreachable or singular, never as fine.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod grid;
pub mod sim;
