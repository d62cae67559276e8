qpgen_macros::projector!(path = "polytope.json", scalar = f16);

fn main() {}
