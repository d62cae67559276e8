#!/usr/bin/env bash
# The QEMU benchmark (firmware/examples/bench.rs): instructions per projection of every method
# for agile_wrist f32 and of DAQP 0.11 (C, single precision, built with arm-none-eabi-gcc) on
# the random, trajectory and hard query sets, on QEMU's mps2-an386 (Cortex-M4F) with
# -icount shift=5. Prints the calibration, where DAQP came from (or why it was skipped) and one
# Markdown table per set; exits with the firmware's status (failure if a generated solver
# returned a point outside P).
#
#   bash scripts/qemu-bench.sh          # under QEMU
#   bash scripts/qemu-bench.sh --host   # the same program natively: outputs checked, counts 0
#
# Needs the target (rustup target add thumbv7em-none-eabihf) and qemu-system-arm; DAQP needs
# gcc-arm-none-eabi and libnewlib-arm-none-eabi (apt) and pip with access to PyPI, else the
# benchmark runs without it. Not part of CI: the build runs the generator in the build script
# (the query sets, the interior-point solver) and wants the Arm compiler for DAQP; after the
# build, the run takes under a second.
set -euo pipefail
cd "$(dirname "$0")/.."

features=(--features qemu-bench)
case "${1:-}" in
  --host)
    exec cargo run --quiet --release -p spm-firmware --example bench "${features[@]}"
    ;;
  "") ;;
  *)
    echo "usage: bash scripts/qemu-bench.sh [--host]" >&2
    exit 2
    ;;
esac
command -v qemu-system-arm >/dev/null || { echo "qemu-system-arm not found" >&2; exit 1; }
command -v arm-none-eabi-gcc >/dev/null ||
  echo "note: arm-none-eabi-gcc not found: DAQP is skipped (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)" >&2
cargo run --quiet --release -p spm-firmware --example bench "${features[@]}" \
  --config firmware/.cargo/config.toml
