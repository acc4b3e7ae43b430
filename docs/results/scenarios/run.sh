#!/usr/bin/env bash
# The scenario suite's report (docs/results/scenarios/REPORT.md, docs/SEMANTICS.md §13): every
# controller, envelope off and on, through every scenario and in platoons of 8; and the envelope
# on the paper's lead family (ENVELOPE.md, §8); every deployed DAgger policy through the same suite
# (all-seeds/REPORT.md). Rewrites this directory byte for byte from the committed policies (about
# a minute on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/../../.."
cargo build --release -p acc-eval -p firmware-sim
out=docs/results/scenarios
deploy=docs/results/deploy
models=()
# The deployed DAgger policies (seed 0 of each size), float and as deployed (int8).
for size in 64x64 256x256; do
  run=$deploy/dagger-$size/mixed-s0
  models+=(--model "$run/policy.accp" --model "$run/policy.q8.accp")
done
# The sweep's seed-0 policies of each schedule, float and quantised (calibrated on their training
# profiles, seed 0, as `firmware-sim quantize` does by default; kept under policies/ so that the
# report's labels name the run).
for schedule in curriculum anti baseline mixed adaptive; do
  run=docs/results/sweep/$schedule-s0
  q=$out/policies/sweep/$schedule-s0/policy.q8.accp
  mkdir -p "$(dirname "$q")"
  ./target/release/firmware-sim quantize --model "$run/policy.accp" --out "$q" >/dev/null
  models+=(--model "$run/policy.accp" --model "$q")
done
./target/release/acc-eval scenarios "${models[@]}" --out $out
# Every deployed DAgger policy, seeds 0-9 of each size, float and int8, through the same suite and
# platoons (all-seeds/REPORT.md; no figures: forty controllers do not fit one chart).
deployed=()
margin5=()
for size in 64x64 256x256; do
  for seed in 0 1 2 3 4 5 6 7 8 9; do
    run=$deploy/dagger-$size/mixed-s$seed
    deployed+=(--model "$run/policy.accp" --model "$run/policy.q8.accp")
    margin5+=(--model "$deploy/dagger-margin-5-$size/mixed-s$seed/policy.accp")
  done
done
./target/release/acc-eval scenarios "${deployed[@]}" --figures off --out $out/all-seeds
# The envelope on the paper's lead family: how often its lead breaks the contract, and what the
# envelope costs the twenty deployed DAgger policies (float and int8), the twenty trained with the
# safe-zone barrier within 5 m of the zone's edges instead of 8 m (float) and the anchors on the
# held-out profile seeds (ENVELOPE.md, envelope.json).
./target/release/acc-eval envelope-cost "${deployed[@]}" "${margin5[@]}" --out $out
