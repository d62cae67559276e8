qpgen_macros::projector!(path = concat!("polytopes/", "box_cut.json"));

fn main() {}
