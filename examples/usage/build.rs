//! Way 2: generate the solver into `OUT_DIR` at build time (`src/lib.rs` `include!`s it).

use qpgen::{Builder, Scalar};

fn main() {
    // Writes $OUT_DIR/hull28_f32.rs and prints cargo:rerun-if-changed for the polytope file.
    let result = Builder::new("../../polytopes/hull28.json")
        .source_name("polytopes/hull28.json")
        .scalar(Scalar::F32)
        .module_name("hull28_f32")
        .compile();
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
