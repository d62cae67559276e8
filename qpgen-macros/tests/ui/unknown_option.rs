qpgen_macros::projector!(path = "polytope.json", scalr = f32);

fn main() {}
