#!/usr/bin/env bash
# Memory of every committed solver on thumbv7em-none-eabihf (Cortex-M4F): .text, .rodata and
# worst-case stack at opt-level 3 and "s" (fat LTO, one codegen unit), printed as the markdown
# table of firmware/README.md ("Memory of the solvers"). Sizes are those of the image of
# firmware/examples/memory.rs with the solver minus the same image with a stub in its place.
# The stack is given twice: the high-water mark that image measures under QEMU, and a static
# bound from its disassembly (the largest sum of prologue frames along direct calls from the
# solver's `project` and `Solver::project`). Progress goes to stderr, the table to stdout.
#
# Needs the target, qemu-system-arm, llvm-size and llvm-objdump (`rustup component add
# llvm-tools`, or LLVM's own). Not part of CI: it builds 33 images and runs 17 of them under
# QEMU (a few minutes).
set -euo pipefail
cd "$(dirname "$0")/.."

target=thumbv7em-none-eabihf
qemu=(qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nographic
  -semihosting-config enable=on,target=native -kernel)
command -v qemu-system-arm >/dev/null || { echo "qemu-system-arm not found" >&2; exit 1; }

# tool <name>: rustup's llvm-tools copy of an LLVM tool, else the one on PATH.
tool() {
  local path
  path="$(rustc --print sysroot)/lib/rustlib/$(rustc -vV | sed -n 's/^host: //p')/bin/$1"
  [ -x "$path" ] || path=$(command -v "$1") ||
    { echo "$1 not found: rustup component add llvm-tools" >&2; exit 1; }
  echo "$path"
}
size=$(tool llvm-size)
objdump=$(tool llvm-objdump)

scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT

# build <profile> <opt-level> <solver or ""> <stub 0|1>: builds the image, prints its copy's path.
build() {
  local profile=$1 opt=$2 solver=$3 stub=$4
  SPM_MEMORY_SOLVER=$solver SPM_MEMORY_STUB=$stub cargo build --quiet -p spm-firmware \
    --example memory --target "$target" --profile "$profile" \
    --config "profile.$profile.inherits=\"release\"" --config "profile.$profile.opt-level=$opt" \
    --config "profile.$profile.lto=\"fat\"" --config "profile.$profile.codegen-units=1" >&2
  local elf="$scratch/${solver:-list}-$profile-$stub.elf"
  cp "${CARGO_TARGET_DIR:-target}/$target/$profile/examples/memory" "$elf"
  echo "$elf"
}

# run <elf>: the image's output under QEMU; fails on a failure exit.
run() { timeout 900 "${qemu[@]}" "$1"; }

# sections <elf>: the sizes of .text .rodata .data .bss.
sections() {
  "$size" -A "$1" | awk '{ s[$1] = $2 } END { print s[".text"]+0, s[".rodata"]+0, s[".data"]+0, s[".bss"]+0 }'
}

# static_stack <elf> <module>: the largest stack of the module's `project` and `Solver::project`
# in the image, from its disassembly: a function's frame is what the pushes and `sub sp` of its
# first 16 instructions reserve (immediates in decimal or, from LLVM 15 on, hex), its stack is its frame plus the largest stack of the functions
# it calls or tail-calls directly. Prints "?" if a function on the way makes an indirect call,
# is recursive, or the functions are not found (their names are matched in legacy mangling).
static_stack() {
  "$objdump" -d --no-show-raw-insn "$1" | awk -v module="$2" '
    function number(text,   value, i) {
      if (text !~ /^0x/) return text + 0
      for (i = 3; i <= length(text); i++) value = 16 * value + index("0123456789abcdef", substr(text, i, 1)) - 1
      return value
    }
    function count(ops) { sub(/^[^{]*\{/, "", ops); sub(/\}.*/, "", ops); return split(ops, regs, ",") }
    function depth(f,   best, d, i, k, callee) {
      if (f in memo) return memo[f]
      if (f in visiting || indirect[f]) { unknown = 1; return 0 }
      visiting[f] = 1
      k = split(calls[f], callee, " ")
      for (i = 1; i <= k; i++) { d = depth(callee[i]); if (d > best) best = d }
      delete visiting[f]
      return memo[f] = frame[f] + best
    }
    /^[0-9a-f]+ <\$/ { next }
    /^[0-9a-f]+ <.*>:$/ { fn = substr($2, 2, length($2) - 3); frame[fn] = 0; n[fn] = 0; next }
    fn != "" && /\t/ {
      split($0, part, "\t"); ins = part[2]; ops = part[3]
      if (n[fn]++ < 16) {
        if (ins == "push" || ins == "push.w") frame[fn] += 4 * count(ops)
        else if (ins == "vpush") frame[fn] += 8 * count(ops)
        else if (ins ~ /^sub(\.w|w)?$/ && ops ~ /^sp, (sp, )?#/) {
          match(ops, /#(0x[0-9a-f]+|[0-9]+)/); frame[fn] += number(substr(ops, RSTART + 1, RLENGTH - 1))
        }
      }
      if ((ins == "bl" || ins == "b" || ins == "b.w") && match(ops, /<[^>+]*>/)) {
        callee = substr(ops, RSTART + 1, RLENGTH - 2)
        if (callee != fn) calls[fn] = calls[fn] " " callee
      }
      if (ins ~ /^blx/ || ins == "bx" && ops !~ /^lr/) indirect[fn] = 1
    }
    END {
      root = "^_ZN9generated" length(module) module "(6Solver)?7project17h"
      for (f in frame) if (f ~ root) { found++; d = depth(f); if (d > most) most = d }
      print (found == 2 && !unknown) ? most : "?"
    }'
}

# Thousands separators: 12345 -> 12,345.
commas() { echo "$1" | sed -e ':a' -e 's/\([0-9]\)\([0-9]\{3\}\)\($\|,\)/\1,\2\3/' -e 'ta'; }

# The solver list, from the image itself.
mapfile -t solvers < <(run "$(build memory-o3 3 "" 0)" | awk '$1 == "solver" { print $2, $3, $4, $5, $6 }')
[ "${#solvers[@]}" -gt 0 ] || { echo "the list image printed no solver" >&2; exit 1; }

declare -A cell
for opt in 3 s; do
  profile="memory-o$opt"
  [ "$opt" = s ] && level='"s"' || level=3
  for line in "${solvers[@]}"; do
    read -r name _ <<<"$line"
    echo "== $name, opt-level $opt ($SECONDS s)" >&2
    stub_elf=$(build "$profile" "$level" "$name" 1)
    elf=$(build "$profile" "$level" "$name" 0)
    read -r t0 r0 d0 b0 < <(sections "$stub_elf")
    read -r t1 r1 d1 b1 < <(sections "$elf")
    if [ "$d0 $b0" != "$d1 $b1" ]; then
      echo "warning: $name has static RAM: .data $d0 -> $d1, .bss $b0 -> $b1" >&2
    fi
    out=$(run "$elf")
    echo "$out" >&2
    measured=$(echo "$out" | awk -v n="$name" '$1 == "measured" && $2 == n')
    cold=$(echo "$measured" | sed -n 's/.* stack_cold=\([0-9]*\).*/\1/p')
    warm=$(echo "$measured" | sed -n 's/.* stack_warm=\([0-9]*\).*/\1/p')
    [ -n "$cold" ] && [ -n "$warm" ] || { echo "$name: no stack figures" >&2; exit 1; }
    painted=$((cold > warm ? cold : warm))
    bound=$(static_stack "$elf" "$name")
    if [ "$bound" = "?" ] || [ "$painted" -gt "$bound" ]; then
      echo "warning: $name: painted $painted bytes, static bound $bound" >&2
    fi
    cell[$name,$opt]="$(commas $((t1 - t0))) | $(commas $((r1 - r0))) | $(commas $painted) / $(commas "$bound")"
  done
done

echo '| solver | method | scalar | n x m | .text (3) | .rodata (3) | stack (3) | .text (s) | .rodata (s) | stack (s) |'
echo '|---|---|---|---|---:|---:|---:|---:|---:|---:|'
for line in "${solvers[@]}"; do
  read -r name method scalar n m <<<"$line"
  echo "| \`$name\` | $method | $scalar | $n x $m | ${cell[$name,3]} | ${cell[$name,s]} |"
done
