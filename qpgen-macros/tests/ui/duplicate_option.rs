qpgen_macros::projector!(path = "polytope.json", scalar = f32, scalar = f64);

fn main() {}
