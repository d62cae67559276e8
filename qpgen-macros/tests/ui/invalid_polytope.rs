qpgen_macros::projector!(path = "tests/ui/fixtures/ragged_row.json", module = ragged);

fn main() {}
