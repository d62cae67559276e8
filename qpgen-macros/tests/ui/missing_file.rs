qpgen_macros::projector!(path = "tests/ui/fixtures/does_not_exist.json");

fn main() {}
