qpgen_macros::projector!(path = "tests/ui/fixtures/nan.json");

fn main() {}
