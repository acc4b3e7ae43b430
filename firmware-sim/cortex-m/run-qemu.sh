#!/usr/bin/env bash
# Builds the firmware image for Cortex-M4F (QEMU mps2-an386) and Cortex-M0 (QEMU microbit),
# runs the test sequence on each, and fails unless each prints a trace hash equal to the host's
# (computed at build time from the same model). Prints flash and static RAM of each image.
#   ACC_MODEL=path/to/policy.q8.accp firmware-sim/cortex-m/run-qemu.sh   (default: the golden fixture)
#   ACC_LEAD=scene.csv firmware-sim/cortex-m/run-qemu.sh   (a scenario's scene instead of the test
#   sequence, from `acc-eval scenario-lead`: its lead, cuts and reading errors; the minimal image
#   and the panic-never proof, which do not depend on the scene, are skipped)
set -euo pipefail
# Paths given relative to the caller's directory, before the script moves to its own.
for v in ACC_MODEL ACC_LEAD; do
  [ -z "${!v:-}" ] || [[ ${!v} == /* ]] || export "$v=$PWD/${!v}"
done
cd "$(dirname "$0")"
command -v qemu-system-arm >/dev/null || { echo "qemu-system-arm not installed (apt-get install -y qemu-system-arm)"; exit 2; }
SIZE=$(command -v llvm-size || command -v size)
status=0
run() { # target feature machine cpu
  local target=$1 feature=$2 machine=$3 cpu=$4
  cargo build --quiet --release --features "$feature" --target "$target" --bin acc-firmware
  local elf="target/$target/release/acc-firmware"
  echo "-- $cpu ($machine), $(basename "${ACC_MODEL:-golden-16x16-wide.q8.accp}"), lead: $(basename "${ACC_LEAD:-the test sequence}")"
  "$SIZE" -A "$elf" | awk '/^\.(text|rodata|vector_table)/ {flash += $2} /^\.(data)/ {flash += $2; ram += $2} /^\.(bss|uninit)/ {ram += $2} END {printf "   flash %d bytes, static RAM %d bytes (stack not included)\n", flash, ram}'
  if timeout 600 qemu-system-arm -machine "$machine" -cpu "$cpu" -nographic -monitor none \
      -semihosting-config enable=on,target=native -kernel "$elf"; then
    echo "   exit 0: trace hash matches the host"
  else
    echo "   FAILED: trace hash differs from the host's, or the image did not finish"
    status=1
  fi
}
rustup target add thumbv7em-none-eabihf thumbv6m-none-eabi >/dev/null 2>&1 || true
run thumbv7em-none-eabihf m4 mps2-an386 cortex-m4
run thumbv6m-none-eabi m0 microbit cortex-m0
[ -z "${ACC_LEAD:-}" ] || exit $status
echo "-- the minimal deployable image (controller and model only), one measured step"
for t in "thumbv7em-none-eabihf m4 mps2-an386 cortex-m4" "thumbv6m-none-eabi m0 microbit cortex-m0"; do
  set -- $t
  cargo build --quiet --release --features "$2" --target "$1" --bin minimal
  elf="target/$1/release/minimal"
  flash=$("$SIZE" -A "$elf" | awk '/^\.(text|rodata|vector_table|data)/ {f += $2} END {print f}')
  cargo build --quiet --release --features "$2,measure" --target "$1" --bin minimal
  if out=$(timeout 60 qemu-system-arm -machine "$3" -cpu "$4" -nographic -monitor none \
      -semihosting-config enable=on,target=native -kernel "$elf"); then
    echo "   $4: flash $flash bytes, $(echo "$out" | sed 's/^stack 0*/stack high-water /') bytes"
  else
    echo "   $4: FAILED: the minimal image did not finish its step"
    status=1
  fi
done
echo "-- no panic on the control step (panic-never: the build links only if no panic path is reachable)"
for t in "thumbv7em-none-eabihf m4" "thumbv6m-none-eabi m0"; do
  set -- $t
  if cargo build --quiet --release --features "$2" --target "$1" --bin panic_never 2>/dev/null; then
    echo "   $1: links, no reachable panic"
  else
    echo "   $1: FAILED: a panic path is reachable from the control step (build with --features find-panics and disassemble)"
    status=1
  fi
done
exit $status
