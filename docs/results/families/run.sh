#!/usr/bin/env bash
# The lead-family runs and their report (docs/results/families/README.md). DAgger with the
# `deploy` preset on the broad lead families (`--leads broad`, docs/SEMANTICS.md §14) and on those
# and the paper's profiles together (`--leads paper+broad`), 64x64, ten seeds each, on the
# portable engine, so its bytes are the same on every machine: a run already
# here is trained again into a temporary directory and must match byte for byte (VERIFY=0 skips
# that). Then every controller behind the envelope on the held-out families (FAMILIES.md) and on
# the paper's held-out profiles (paper-held-out/ENVELOPE.md), beside the paper-trained DAgger
# policies of docs/results/deploy, and all of them on the EPA cycles and stop-and-go of the
# scenario suite (cycles/REPORT.md; its figures are not committed). About 8 minutes to train, 8
# more to verify, on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../../.."
cargo build --release -p acc-train -p acc-eval
out=docs/results/families
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
models=()
for leads in broad paper+broad; do
  for s in $(seq 0 9); do
    dir=$out/dagger-${leads/+/-and-}-64x64/mixed-s$s
    args=(train --quiet --preset deploy --leads "$leads" --engine portable --seed "$s" --profile-seed "$s")
    if [ ! -f "$dir/policy.accp" ]; then
      ./target/release/acc-train "${args[@]}" --out "$dir" --force
      rm -f "$dir/policy-best.accp" # the same bytes as policy.accp (select = best)
    elif [ "${VERIFY:-1}" != 0 ]; then
      ./target/release/acc-train "${args[@]}" --out "$tmp/$leads-s$s"
      cmp "$dir/policy.accp" "$tmp/$leads-s$s/policy.accp" || { echo "$dir/policy.accp: retrained bytes differ" >&2; exit 1; }
    fi
    models+=(--model "$dir/policy.accp")
  done
done
for size in 64x64 256x256; do
  for s in $(seq 0 9); do models+=(--model "docs/results/deploy/dagger-$size/mixed-s$s/policy.accp"); done
done
./target/release/acc-eval families "${models[@]}" --out $out
./target/release/acc-eval envelope-cost "${models[@]}" --out $out/paper-held-out
./target/release/acc-eval scenarios "${models[@]}" --scenario udds --scenario hwfet --scenario stop-and-go \
  --platoon 0 --out $out/cycles
