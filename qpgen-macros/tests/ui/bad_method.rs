qpgen_macros::projector!(path = "polytope.json", method = "interior-point");

fn main() {}
