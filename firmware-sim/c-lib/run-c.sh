#!/usr/bin/env bash
# Builds the C-callable controller library (libacc_controller.a) for Cortex-M4F and Cortex-M0,
# links the C test program (c/main.c, `arm-none-eabi-gcc -std=c99 -Wall -Wextra -Werror`) against
# it, runs the whole test sequence under QEMU on both machines, and fails unless each prints the
# host's trace hash (`firmware-sim run` on the same model, envelope on). Two builds of the
# library each: the model given at run time (copied into the caller's storage), and the model
# built in (ACC_MODEL at build time: weights in flash, a few hundred bytes of storage).
#   ACC_MODEL=path/to/policy.q8.accp ACC_HIDDEN=64 firmware-sim/c-lib/run-c.sh   (default: the 16x16 golden fixture)
# A model of a richer observation layout also needs its input width: ACC_INPUTS=7 (default 3).
# ACC_LEAD=scene.csv runs a scenario's scene (`acc-eval scenario-lead`: lead, cuts, reading errors)
# instead of the test sequence.
set -euo pipefail
# Paths given relative to the caller's directory, before the script moves to its own.
for v in ACC_MODEL ACC_LEAD; do
  [ -z "${!v:-}" ] || [[ ${!v} == /* ]] || export "$v=$PWD/${!v}"
done
cd "$(dirname "$0")"
root=$(cd ../.. && pwd)
model=${ACC_MODEL:-$root/tests/fixtures/golden-16x16-wide.q8.accp}
hidden=${ACC_HIDDEN:-16}
inputs=${ACC_INPUTS:-3}
for tool in arm-none-eabi-gcc qemu-system-arm python3; do
  command -v $tool >/dev/null || { echo "$tool not installed (apt-get install -y gcc-arm-none-eabi qemu-system-arm)"; exit 2; }
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The host reference, built with the workspace's default profile (what `cargo test` builds too).
(cd "$root" && cargo build --quiet -p firmware-sim)
sim="$root/target/debug/firmware-sim"
# ACC_LEAD=scene.csv (from `acc-eval scenario-lead`): a scenario's scene (its lead, cuts and
# reading errors) instead of the test sequence; the host reference runs it as one segment.
source=() lead="$work/host/trajectory.csv"
if [ -n "${ACC_LEAD:-}" ]; then
  source=(--scene "$ACC_LEAD") lead=$ACC_LEAD
fi
host=$("$sim" run --model "$model" --out "$work/host" --envelope on "${source[@]}")
hash=$(echo "$host" | sed -n 's/^trace hash (FNV-1a 64): //p')
# Storage for the controller given its model at run time (the decoded policy and the guard):
# about 1.25 H^2 + 60 H + 200 bytes, rounded up here; with the model built in, the guard only.
# acc_controller_size() is checked against it by the program.
words_copy=$(( (hidden * hidden * 10 / 8 + 64 * hidden + 512) / 8 ))
words_builtin=64
status=0
run() { # variant target kernel-feature machine cpu gcc-flags...
  local variant=$1 target=$2 kernel=$3 machine=$4 cpu=$5; shift 5
  local words=$words_copy defs=() build_env=(-u ACC_MODEL ACC_HIDDEN="$hidden" ACC_INPUTS="$inputs")
  if [ "$variant" = builtin ]; then
    words=$words_builtin defs=(-DACC_BUILTIN_MODEL) build_env=(ACC_MODEL="$model")
  fi
  python3 c/gen_test_data.py "$model" "$lead" "$hash" 1 "$words" "$work/acc_test_data.h"
  env "${build_env[@]}" cargo build --quiet --release --target "$target" --features "$kernel"
  local lib="target/$target/release/libacc_controller.a" elf="$work/acc-c-$cpu-$variant.elf"
  arm-none-eabi-gcc -std=c99 -Wall -Wextra -Werror -O2 -ffp-contract=off -ffreestanding -nostdlib \
    -mthumb -mcpu="$cpu" "$@" "${defs[@]}" -Iinclude -Ic -I"$work" -T "c/link-${cpu#cortex-}.ld" \
    c/startup.c c/main.c "$lib" -lgcc -Wl,-z,noexecstack -o "$elf"
  echo "-- $cpu ($machine), C program + libacc_controller.a ($kernel kernel, model $variant), $(basename "$model")"
  arm-none-eabi-size "$elf" | awk 'NR == 2 {printf "   text %d, data %d, bss %d bytes\n", $1, $2, $3}'
  if timeout 600 qemu-system-arm -machine "$machine" -cpu "$cpu" -nographic -monitor none \
      -semihosting-config enable=on,target=native -kernel "$elf" | sed 's/^/   /'; then
    echo "   exit 0: the C program's trace hash is the host's ($hash)"
  else
    echo "   FAILED: trace hash differs from the host's, an error code was wrong, or the program did not finish"
    status=1
  fi
}
# No panic in the library: the panic-never build's handler calls an undefined function, and the C
# program links against it only if no code it keeps (--gc-sections) can reach a panic: the model
# decode and shape check of acc_controller_init, the f32 sensor decode, guard, policy and
# envelope of acc_controller_step.
panic_never() { # variant target kernel-feature cpu gcc-flags...
  local variant=$1 target=$2 kernel=$3 cpu=$4; shift 4
  local defs=() build_env=(-u ACC_MODEL ACC_HIDDEN="$hidden" ACC_INPUTS="$inputs")
  if [ "$variant" = builtin ]; then defs=(-DACC_BUILTIN_MODEL) build_env=(ACC_MODEL="$model"); fi
  python3 c/gen_test_data.py "$model" "$lead" "$hash" 1 "$words_copy" "$work/acc_test_data.h"
  env "${build_env[@]}" cargo build --quiet --release --target "$target" --features "$kernel,panic-never"
  if arm-none-eabi-gcc -std=c99 -Wall -Wextra -Werror -O2 -ffp-contract=off -ffreestanding -nostdlib \
      -mthumb -mcpu="$cpu" "$@" "${defs[@]}" -Iinclude -Ic -I"$work" -T "c/link-${cpu#cortex-}.ld" \
      c/startup.c c/main.c "target/$target/release/libacc_controller.a" -lgcc -Wl,-z,noexecstack \
      -Wl,--gc-sections -o "$work/panic-never.elf" 2>"$work/panic-never.log"; then
    echo "-- $cpu, model $variant: the library links with the panic-never handler, no reachable panic"
  else
    echo "-- $cpu, model $variant: FAILED: a panic path is reachable in the library"
    sed 's/^/   /' "$work/panic-never.log" | head -5
    status=1
  fi
}
rustup target add thumbv7em-none-eabihf thumbv6m-none-eabi >/dev/null 2>&1 || true
# The deploy gate of the built-in model: the sweep's collapsed anti seed 7 collides, so the build
# must refuse it, naming the profiles, and build it only when forced.
"$sim" quantize --model "$root/docs/results/sweep/anti-s7/policy.accp" \
  --out "$work/collapsed.q8.accp" >/dev/null
if ACC_MODEL="$work/collapsed.q8.accp" cargo build --quiet --release --target thumbv6m-none-eabi --features thumb1 \
    2>"$work/gate.log"; then
  echo "-- FAILED: the library built a model that collides"; status=1
elif grep -q "ACC_MODEL: the policy collides" "$work/gate.log" && ACC_DEPLOY_COLLIDING=1 \
    ACC_MODEL="$work/collapsed.q8.accp" cargo build --quiet --release --target thumbv6m-none-eabi --features thumb1; then
  echo "-- the built-in model's deploy gate refuses a colliding policy ($(sed -n 's/.*the policy collides (\(.*\)): not deployed.*/\1/p' "$work/gate.log" | head -1)), and builds it when forced"
else
  echo "-- FAILED: the deploy gate's refusal or its override did not behave"; sed 's/^/   /' "$work/gate.log" | tail -5; status=1
fi
for variant in copy builtin; do
  panic_never "$variant" thumbv7em-none-eabihf dsp cortex-m4 -mfloat-abi=hard -mfpu=fpv4-sp-d16
  panic_never "$variant" thumbv6m-none-eabi thumb1 cortex-m0 -mfloat-abi=soft
done
for variant in copy builtin; do
  run "$variant" thumbv7em-none-eabihf dsp mps2-an386 cortex-m4 -mfloat-abi=hard -mfpu=fpv4-sp-d16
  # Given at run time, the policy is copied into the caller's RAM: the micro:bit's 16 KiB hold it
  # up to 64x64; built in, it stays in flash.
  if [ "$variant" = builtin ] || (( words_copy * 8 <= 12 * 1024 )); then
    run "$variant" thumbv6m-none-eabi thumb1 microbit cortex-m0 -mfloat-abi=soft
  else
    echo "-- cortex-m0 (microbit), model copy: skipped, the ${hidden}x${hidden} controller needs $(( words_copy * 8 )) bytes of RAM, the machine has 16 KiB"
  fi
done
exit $status
