qpgen_macros::projector!(path = "tests/ui/fixtures/bad_json.json", scalar = f32);

fn main() {}
