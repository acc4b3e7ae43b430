#!/usr/bin/env bash
# Regenerates MEASUREMENTS.md: flash and static RAM of each firmware image, and instructions
# per control step (sensor decode + guard + quantised forward + saturation) on each target,
# counted by QEMU's single-step execution log (one logged translation block per instruction).
#   firmware-sim/cortex-m/measure.sh [SMALL.q8.accp] [LARGE.q8.accp]
set -euo pipefail
cd "$(dirname "$0")"
small=${1:-../../tests/fixtures/golden-16x16.q8.accp}
large=${2:-}
SIZE=$(command -v llvm-size || command -v size)
log=$(mktemp)
trap 'rm -f "$log"' EXIT
insns() { # model target feature machine cpu steps
  ACC_MODEL=$1 ACC_BENCH_STEPS=$6 cargo build --quiet --release --features "$3" --target "$2" --bin acc-firmware
  timeout 600 qemu-system-arm -machine "$4" -cpu "$5" -nographic -monitor none -semihosting-config enable=on,target=native \
    -singlestep -d exec,nochain -D "$log" -kernel "target/$2/release/acc-firmware" >/dev/null 2>&1
  grep -c '^Trace' "$log"
}
stack() { # model target feature machine cpu: the full image's painted-stack high-water mark
  ACC_MODEL=$1 cargo build --quiet --release --features "$3" --target "$2" --bin acc-firmware
  timeout 600 qemu-system-arm -machine "$4" -cpu "$5" -nographic -monitor none -semihosting-config enable=on,target=native \
    -kernel "target/$2/release/acc-firmware" 2>/dev/null | sed -n 's/.*stack high-water \([0-9]*\) bytes.*/\1/p'
}
sizes() { # model target feature
  ACC_MODEL=$1 cargo build --quiet --release --features "$3" --target "$2" --bin acc-firmware
  "$SIZE" -A "target/$2/release/acc-firmware" | awk '/^\.(text|rodata|vector_table)/ {f += $2} /^\.data/ {f += $2; r += $2} /^\.(bss|uninit)/ {r += $2} END {printf "%d | %d", f, r}'
}
{
  echo "# Firmware measurements"
  echo
  echo "Regenerate with \`firmware-sim/cortex-m/measure.sh [SMALL.q8.accp] [LARGE.q8.accp]\` (QEMU $(qemu-system-arm --version | head -1 | awk '{print $4}'))."
  echo "Flash includes the 3600-sample test sequence baked into the image (14,400 bytes) and the"
  echo "trace-hash loop; static RAM excludes the stack. Instructions per control step: QEMU"
  echo "single-step log, (N+1 steps) − (1 step), averaged, for sensor decode (f32 → mm), guard,"
  echo "quantised forward pass and saturation. Multiply-accumulates per step: 3·H1 + H1·H2 + H2"
  echo "(320 for 16×16, 66,560 for 256×256), the physical floor of one MAC per weight."
  echo
  echo "Stack: the high-water mark of the painted stack over the whole closed-loop run (which also"
  echo "keeps the segment metrics and prints through semihosting), an upper bound for the control step."
  echo
  echo "Kernels: on Cortex-M4 the layers' products run on the DSP kernel (\`src/dsp.rs\`: two rows per"
  echo "pass, four columns per iteration, \`SXTB16\` + \`SMLAD\`, 13 instructions per 8 multiply-accumulates"
  echo "in its inner loop, i.e. 1.63 per MAC); the image checks it against acc-core's portable"
  echo "reference kernel on 3,000 seeded random layers (extreme weights and activations included) before"
  echo "it runs the test sequence, and the trace hash must be the host's. The \`reference kernel\` rows"
  echo "are the same image built with \`--features reference-kernel\`. The M0 runs the reference kernel"
  echo "(a two-rows-per-pass kernel in safe Rust measured 615,602 instructions per 256×256 step against"
  echo "the reference's 606,746 there: no gain without hand-written Thumb-1 code, so it was not kept)."
  echo "At 256×256 the whole control step takes 2.19 instructions per MAC on the DSP kernel (the rest:"
  echo "≈ 60 instructions per output for the bias and requantisation, the 3-input first layer and the"
  echo "1-output last layer on the scalar loop, the guard), against 6.5 on the reference."
  echo
  echo "| model | target | flash (bytes) | static RAM (bytes) | stack high-water (bytes) | instructions / control step |"
  echo "|---|---|---|---|---|---|"
  for m in "$small" $large; do
    name=$(basename "$m")
    for t in "thumbv7em-none-eabihf m4 mps2-an386 cortex-m4 DSP" "thumbv7em-none-eabihf m4,reference-kernel mps2-an386 cortex-m4 reference" "thumbv6m-none-eabi m0 microbit cortex-m0 reference"; do
      set -- $t
      n=10; case "$name" in *256*) n=1;; esac
      a=$(insns "$m" "$1" "$2" "$3" "$4" 1); b=$(insns "$m" "$1" "$2" "$3" "$4" $((n + 1)))
      echo "| $name | $4 ($3), $5 kernel | $(sizes "$m" "$1" "$2") | $(stack "$m" "$1" "$2" "$3" "$4") | $(( (b - a) / n )) |"
    done
  done
} > MEASUREMENTS.md
cat MEASUREMENTS.md
