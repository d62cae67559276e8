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
rustfmt --edition 2021 --check qpgen-runtime/src/*.rs

step "clippy (warnings denied; the [lints] tables of qpgen, qpgen-runtime, qpgen-workspace and generated add pedantic)"
cargo clippy --workspace --all-targets -- -D warnings
# The firmware's target code, which the host pass does not see.
cargo clippy -p spm-firmware --lib --bins --examples --target thumbv7em-none-eabihf -- -D warnings

step "tests (unit, CLI goldens, freshness of the committed solvers, grid and workspace polytopes, property tests against Clarabel, full-grid SPM classification, firmware under QEMU vs host)"
cargo test --workspace

step "example: a 6-DOF joint-velocity loop with position limits given each cycle (project_with)"
cargo run --quiet -p generated --example arm6_velocity_loop

step "docs"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet

step "no_std build for Cortex-M4F: the usage example (Builder and projector!, debug)"
cargo build -p qpgen-usage --target thumbv7em-none-eabihf

step "link-time proof that every committed solver and the firmware's control step have no panic path (thumbv7em, release: fat LTO)"
cargo build --release -p spm-firmware --example no_panic --target thumbv7em-none-eabihf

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

step "all checks passed"
