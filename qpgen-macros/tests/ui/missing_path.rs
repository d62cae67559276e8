qpgen_macros::projector!(scalar = f32, module = wrist);

fn main() {}
