#!/usr/bin/env bash
# Runs every check of the workspace: the README's test command and what CI runs.
# Needs the thumbv7em-none-eabihf target (`rustup target add thumbv7em-none-eabihf`) and
# qemu-system-arm (the firmware test skips without it, except under CI).
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s (at %ds)\n' "$*" "$SECONDS"; }

step "format"
cargo fmt --all -- --check
# The runtime's algorithm files are `include!`d, which `cargo fmt` does not follow.
rustfmt --edition 2021 --check qpgen-runtime/src/{types,common,dual,active_set,interior_point}.rs

step "clippy (warnings denied; pedantic on qpgen, qpgen-runtime, qpgen-workspace and the generated solvers)"
cargo clippy --workspace --all-targets -- -D warnings
cargo clippy -p qpgen -p qpgen-runtime -p qpgen-workspace -p generated --lib --bins -- -D warnings -W clippy::pedantic
cargo clippy -p spm-firmware --lib --bins --examples --target thumbv7em-none-eabihf -- -D warnings

step "tests (unit, CLI goldens, freshness, property tests against Clarabel, firmware under QEMU vs host)"
cargo test --workspace

step "full-grid SPM classification against the spec's counts (release: about 1 s)"
cargo test --release -p spm-sim --lib grid

step "the committed grid and workspace polytope are what their commands produce (release, ~1 min)"
cargo build --release -q -p qpgen-workspace --bin qpgen-workspace
cargo build --release -q -p spm-sim --bin spm-grid
root=$(pwd)
scratch=$(mktemp -d)
mkdir -p "$scratch/grids" "$scratch/polytopes"
(
  cd "$scratch"
  "$root/target/release/spm-grid" -o grids/agile_wrist_grid.json
  "$root/target/release/qpgen-workspace" inner-approx grids/agile_wrist_grid.json --max-facets 28 \
    --full-output polytopes/agile_wrist_full.json -o polytopes/agile_wrist.json -q
)
for f in grids/agile_wrist_grid.json polytopes/agile_wrist.json polytopes/agile_wrist_full.json; do
  cmp "$scratch/$f" "$f" || { echo "$f is stale: regenerate it with the command in its provenance" >&2; exit 1; }
done
rm -rf "$scratch"

step "docs"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet

step "no_std build of the generated solvers, the controller and the usage example for Cortex-M4F"
cargo build -p generated -p firmware-sim -p qpgen-usage --target thumbv7em-none-eabihf
cargo build --release -p generated -p firmware-sim --target thumbv7em-none-eabihf

step "link-time proof that the solvers and the control step have no panic path"
cargo build --profile no-panic -p generated --example no_panic
cargo build --profile no-panic -p firmware-sim --example no_panic_step

step "link-time proof that the firmware's control step has no panic path (thumbv7em)"
cargo build --profile no-panic -p spm-firmware --example no_panic_control_step --target thumbv7em-none-eabihf

step "firmware under QEMU (mps2-an386, -icount shift=5): instruction counts, f32"
if command -v qemu-system-arm >/dev/null; then
  # The firmware prints one line per step; keep the calibration and the figures.
  cargo run --quiet --release -p spm-firmware --config firmware/.cargo/config.toml |
    grep -E '^(calibration|summary|result)'
elif [ -n "${CI:-}" ]; then
  echo "qemu-system-arm is missing (.ci/run installs it)" >&2
  exit 1
else
  echo "skipped: qemu-system-arm not installed"
fi

step "committed solvers are fresh (each file's own regenerate command, with --check)"
for file in generated/src/*.rs; do
  [ "$file" = generated/src/lib.rs ] && continue
  args=$(sed -n '2s|^// Regenerate with: qpgen ||p' "$file")
  [ -n "$args" ] || { echo "$file: no regenerate command on line 2" >&2; exit 1; }
  # shellcheck disable=SC2086 # the arguments are split on purpose
  cargo run --quiet -p qpgen -- $args --check
done

step "all checks passed"
