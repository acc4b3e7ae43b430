#!/usr/bin/env bash
# Regenerates MEASUREMENTS.md: for the 16x16 golden fixture, the trained 64x64 policy
# (docs/results/policy-64x64), the deployable 64x64 policy of the filters+prev layout
# (docs/results/deploy/dagger-64x64/mixed-s0; also quantised with --first-layer int8) and a trained 256x256 policy
# (docs/results/sweep/baseline-s0), on
# Cortex-M4 and Cortex-M0, with the deployed kernel and with acc-core's reference kernel:
#  - the minimal image (src/bin/minimal.rs: controller and model only): flash, static RAM, the
#    stack high-water of its step, instructions per control step from integer readings;
#  - the harness image (src/main.rs: test sequence, metrics, semihosting): flash, the stack
#    high-water of the whole closed-loop run, instructions per step with the f32 sensor decode.
# Instructions: QEMU's single-step execution log (one logged block per instruction) of a build
# running N+1 steps less one running 1 step, divided by N.
#   firmware-sim/cortex-m/measure.sh            (no arguments; takes a few minutes)
set -euo pipefail
cd "$(dirname "$0")"
root=$(cd ../.. && pwd)
SIZE=$(command -v llvm-size || command -v size)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
quantize() { # float model -> q8 path [quantize flags]
  (cd "$root" && cargo run --quiet --release -p firmware-sim -- quantize --model "$1" --out "$2" "${@:3}" >/dev/null)
}
quantize "$root/docs/results/policy-64x64/policy.accp" "$work/curriculum-s0-64x64.q8.accp"
quantize "$root/docs/results/deploy/dagger-64x64/mixed-s0/policy.accp" "$work/deploy-s0-i7-64x64.q8.accp"
quantize "$root/docs/results/deploy/dagger-64x64/mixed-s0/policy.accp" "$work/deploy-s0-i7-64x64-int8.q8.accp" --first-layer int8
quantize "$root/docs/results/sweep/baseline-s0/policy.accp" "$work/baseline-s0-256x256.q8.accp"
models="$root/tests/fixtures/golden-16x16-wide.q8.accp $work/curriculum-s0-64x64.q8.accp $work/deploy-s0-i7-64x64.q8.accp $work/deploy-s0-i7-64x64-int8.q8.accp $work/baseline-s0-256x256.q8.accp"

build() { # bin target features model steps
  ACC_MODEL=$4 ACC_BENCH_STEPS=$5 cargo build --quiet --release --target "$2" --features "$3" --bin "$1"
}
qemu() { # machine cpu elf [extra qemu args]
  local m=$1 c=$2 elf=$3; shift 3
  timeout 600 qemu-system-arm -machine "$m" -cpu "$c" -nographic -monitor none \
    -semihosting-config enable=on,target=native "$@" -kernel "$elf"
}
insns() { # bin target features model machine cpu steps
  build "$1" "$2" "$3" "$4" "$7"
  qemu "$5" "$6" "target/$2/release/$1" -singlestep -d exec,nochain -D "$work/log" >/dev/null 2>&1 || true
  grep -c '^Trace' "$work/log"
}
per_step() { # bin target features model machine cpu n
  local a b
  a=$(insns "$1" "$2" "$3" "$4" "$5" "$6" 1)
  b=$(insns "$1" "$2" "$3" "$4" "$5" "$6" $(($7 + 1)))
  echo $(((b - a) / $7))
}
sizes() { # elf -> "flash | ram"
  "$SIZE" -A "$1" | awk '/^\.(text|rodata|vector_table)/ {f += $2} /^\.data/ {f += $2; r += $2} /^\.(bss|uninit)/ {r += $2} END {printf "%d | %d", f, r}'
}

render() { # rows -> the whole of MEASUREMENTS.md on stdout
  local rows=$1
  # field KERNEL N: column N of the 16x16 row of that core and kernel
  field() { printf '%s' "$rows" | awk -F' [|] ' -v k="$1" -v n="$2" '$1 ~ /^\| 16×16/ && $3 == k {print $n}'; }
  echo "# Firmware measurements"
  echo
  echo "Regenerate with \`firmware-sim/cortex-m/measure.sh\` (no arguments; QEMU $(qemu-system-arm --version | head -1 | awk '{print $4}'), opt-level \"s\", LTO)."
  echo "Models: the golden fixture (16×16), the 64×64 policy trained by \`acc-train train --actor-hidden"
  echo "64,64 --critic-hidden 64,64\` (docs/results/policy-64x64, curriculum seed 0), the deployable 64×64"
  echo "policy of the \`filters+prev\` layout (7 inputs: the reading, three lead-speed filters and the previous"
  echo "command; docs/results/deploy/dagger-64x64/mixed-s0) and the 256×256"
  echo "baseline seed-0 policy of the sweep (docs/results/sweep/baseline-s0), each quantised by \`firmware-sim quantize\`"
  echo "(the first layer's weights int16; the deployable policy also with \`--first-layer int8\`, which the images bake as int8)."
  echo
  echo "- **Minimal image** (\`src/bin/minimal.rs\`): the controller (sensor guard, quantised policy on the"
  echo "  kernel named, saturation, safety envelope) and the model in flash, reading a sensor frame from RAM"
  echo "  and writing the command back; no test data, no metrics, no formatting. Flash = vector table (16"
  echo "  exceptions + 32 interrupts) + code + read-only data (the model, the tanh table); static RAM ="
  echo "  \`.data\` + \`.bss\` (the frame and the command). Stack: the painted stack's high-water mark after"
  echo "  one step (everything the image ever used: the controller and guard state live in \`main\`'s frame)."
  echo "  Instructions: one control step from integer readings (mm/s, mm), the controller's interface."
  echo "  The image keeps the controller's parts (envelope, guard, input window) as locals of their own"
  echo "  and steps them with \`controller::step_with_layout\`, the baked policy's layout given as a"
  echo "  constant and the policy behind an opaque reference (src/bin/minimal.rs says why); held in one"
  echo "  \`Controller\` (feature \`one-controller\`), the 7-input 64×64 int8 image takes $one_controller B of"
  echo "  flash on the Cortex-M4."
  echo "- **Harness image** (\`src/main.rs\`, what \`run-qemu.sh\` runs): the same controller plus the baked"
  echo "  3,600-sample test sequence (14,400 bytes), the f32 plant, the metrics in soft float, the kernel"
  echo "  self-test and semihosting output. Its stack figure is the high-water of the whole closed-loop run;"
  echo "  its instructions per step include the f32 → mm sensor decode (\`guard::frame_of\`, soft float on M0)."
  echo
  echo "MACs per step: IN·H1 + H1·H2 + H2 (IN = 3 but for the 7-input rows)."
  echo
  echo "| policy | MACs | core, kernel | minimal: flash (B) | static RAM (B) | stack (B) | instructions / step | per MAC | harness: flash (B) | stack (B) | instructions / step with f32 decode |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|"
  printf '%s' "$rows"
  echo
  echo "## Against published anchors"
  echo
  echo "Instructions per multiply-accumulate in the inner loop, and flash / RAM of a small MLP image."
  echo "Ours from the table above; the others as published (not re-measured here, and not like for"
  echo "like: their images hold a HAL and a runtime on real boards, ours is bare metal under QEMU)."
  echo
  echo "| what | inner loop, instructions / MAC | small model | flash | RAM |"
  echo "|---|---|---|---|---|"
  echo "| ours, Cortex-M4, \`firmware-sim/kernels/src/dsp.rs\` (2 rows × 4 columns, \`SXTB16\` + \`SMLAD\`) | 1.63 (13 per 8) | 3→16→16→1, minimal image | $(field 'cortex-m4, DSP' 4) B | $(field 'cortex-m4, DSP' 5) B static + $(field 'cortex-m4, DSP' 6) B stack |"
  echo "| ours, Cortex-M0, \`firmware-sim/kernels/src/thumb1.rs\` (1 row × 4 columns, \`LDM\` + \`SXTB\` + \`MULS\`) | 4.75 (19 per 4) | 3→16→16→1, minimal image | $(field 'cortex-m0, Thumb-1' 4) B | $(field 'cortex-m0, Thumb-1' 5) B static + $(field 'cortex-m0, Thumb-1' 6) B stack |"
  echo "| ours, acc-core's portable reference loop (M4 / M0) | ≈ 6 / ≈ 7 | | | |"
  echo "| ours, the whole 256×256 control step (guard, 3 layers, requantisation, tanh, envelope), M4 / M0 | $(printf '%s' "$rows" | awk -F' [|] ' '$1 ~ /256×256/ && $3 == "cortex-m4, DSP" {print $8}') / $(printf '%s' "$rows" | awk -F' [|] ' '$1 ~ /256×256/ && $3 == "cortex-m0, Thumb-1" {print $8}') | | | |"
  echo "| CMSIS-NN \`arm_nn_vec_mat_mult_t_s8\`, DSP extension (2 rows × 4 columns, \`SXTB16\` + \`SMLAD\`) [1] | ≈ 1.6 | | | |"
  echo "| CMSIS-NN, s16-activation variant [1] | ≈ 2.0 | | | |"
  echo "| microflow-rs, nRF52840 (Cortex-M4F) [2] | | 1→16→16→1 sine model | 34.3 KB | 5.3 KB |"
  echo "| TensorFlow Lite Micro, nRF52840 [2] | | 1→16→16→1 sine model | 116.4 KB | 45.7 KB |"
  echo
  echo "[1] ARM-software/CMSIS-NN, \`Source/NNSupportFunctions/arm_nn_vec_mat_mult_t_s8.c\` (and"
  echo "\`arm_nn_vec_mat_mult_t_s16.c\`): the per-MAC figures are the instruction counts of their inner"
  echo "loops as quoted. [2] M. Carnelos, F. Pasti, N. Bellotto, \"MicroFlow: An"
  echo "Efficient Rust-Based Inference Engine for TinyML\", arXiv:2409.19432, the sine-predictor"
  echo "figures as quoted."
}

rows=""
for m in $models; do
  name=$(basename "$m" .q8.accp); name=${name%-wide}
  first=""; [ "${name%-int8}" != "$name" ] && first=", int8 first layer"; name=${name%-int8}
  h=$(echo "$name" | grep -o '[0-9]*x[0-9]*$' | cut -dx -f1)
  inputs=$(echo "$name" | sed -n 's/.*-i\([0-9]*\)-[0-9]*x[0-9]*$/\1/p'); inputs=${inputs:-3}
  label="${h}×${h}"; [ "$inputs" -ne 3 ] && label="${h}×${h}, ${inputs} inputs"; label+=$first
  macs=$((inputs * h + h * h + h))
  n=10; [ "$h" -ge 64 ] && n=4; [ "$h" -ge 256 ] && n=1
  for t in "thumbv7em-none-eabihf m4 mps2-an386 cortex-m4 DSP" "thumbv7em-none-eabihf m4,reference-kernel mps2-an386 cortex-m4 reference" \
           "thumbv6m-none-eabi m0 microbit cortex-m0 Thumb-1" "thumbv6m-none-eabi m0,reference-kernel microbit cortex-m0 reference"; do
    set -- $t
    target=$1 feat=$2 machine=$3 cpu=$4 kernel=$5
    build minimal "$target" "$feat" "$m" 0
    min_sizes=$(sizes "target/$target/release/minimal")
    build minimal "$target" "$feat,measure" "$m" 1
    min_stack=$(qemu "$machine" "$cpu" "target/$target/release/minimal" 2>/dev/null | sed -n 's/^stack 0*\([0-9]\)/\1/p')
    min_insns=$(per_step minimal "$target" "$feat,measure" "$m" "$machine" "$cpu" "$n")
    build acc-firmware "$target" "$feat" "$m" 0
    h_flash=$(sizes "target/$target/release/acc-firmware" | cut -d' ' -f1)
    h_stack=$(qemu "$machine" "$cpu" "target/$target/release/acc-firmware" 2>/dev/null | sed -n 's/.*stack high-water \([0-9]*\) bytes.*/\1/p')
    h_insns=$(per_step acc-firmware "$target" "$feat" "$m" "$machine" "$cpu" "$n")
    per_mac=$(awk -v i="$min_insns" -v m="$macs" 'BEGIN {printf "%.2f", i / m}')
    row="| $label | $macs | $cpu, $kernel | $min_sizes | $min_stack | $min_insns | $per_mac | $h_flash | $h_stack | $h_insns |"
    echo "$row" >&2
    rows+="$row"$'\n'
  done
done

# The deployable int8 policy's minimal image holding one `Controller` instead of its parts.
build minimal thumbv7em-none-eabihf m4,one-controller "$work/deploy-s0-i7-64x64-int8.q8.accp" 0
one_controller=$(sizes target/thumbv7em-none-eabihf/release/minimal | cut -d' ' -f1)

render "$rows" > MEASUREMENTS.md.new
mv MEASUREMENTS.md.new MEASUREMENTS.md
echo "wrote $(pwd)/MEASUREMENTS.md"
