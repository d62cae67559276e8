//! Compile-time front end of qpgen. The `projector!` macro is not implemented yet; until it
//! is, use the committed solvers in the `generated` crate or `qpgen::generate_file` from a
//! build script.
