qpgen_macros::projector!(path = "polytope.json", method = "simplex");

fn main() {}
