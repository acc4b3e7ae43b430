#!/usr/bin/env bash
# The lead-family runs and their report (docs/results/families/README.md): DAgger on the broad
# lead families (`--leads broad`, docs/SEMANTICS.md §14) and on those and the paper's profiles
# together (`--leads paper+broad`), the linear anchor searched on the same episodes, their
# ablations; ten seeds each (SAC five), every DAgger and linear run on the portable engine, so its
# bytes are the same on every machine: a run already here is trained again into a temporary
# directory and must match byte for byte (VERIFY=0 skips that). Then the quantised checks
# (QUANTISED.md), the paper's share on the development seeds (DEVELOPMENT.md), and every
# controller behind the envelope on the held-out families (FAMILIES.md), on the paper's held-out
# profiles (paper-held-out/ENVELOPE.md) and on the EPA cycles and stop-and-go of the scenario
# suite (cycles/REPORT.md), beside the paper-trained DAgger policies of docs/results/deploy, and
# the paired comparisons of every choice (PAIRED.md).
# On 2 cores: about 5 hours to train from nothing (a 64x64 DAgger run 25-30 s at 36,000 steps, a
# 256x256 one 5.5-7.5 minutes, twice that at 72,000 steps; a linear search 1 s, a SAC run 7.5
# minutes), as long again to verify but for the SAC runs (about 4 hours), then 8 minutes of checks
# and reports.
set -euo pipefail
cd "$(dirname "$0")/../../.."
cargo build --release -p acc-train -p acc-eval -p firmware-sim
out=docs/results/families
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
models=()
# train DIR SEEDS FLAG...: `acc-train train FLAG...` on the portable engine with validation behind
# the deployed envelope, seeds 0 to SEEDS − 1, each on its own profile seed, into DIR/SCHEDULE-sSEED
# (the schedule a `--schedule` flag names, else the preset's `mixed`); a run already there is
# retrained into $tmp and must give the same bytes. Appends each policy to $models.
train() {
  local run=$1 seeds=$2 schedule=mixed previous=
  shift 2
  for a in "$@"; do
    [ "$previous" != --schedule ] || schedule=$a
    previous=$a
  done
  for s in $(seq 0 $((seeds - 1))); do
    local dir=$out/$run/$schedule-s$s
    local args=(train --quiet --engine portable --validate-envelope true --seed "$s" --profile-seed "$s" "$@")
    if [ ! -f "$dir/policy.accp" ]; then
      ./target/release/acc-train "${args[@]}" --out "$dir" --force
      rm -rf "$dir/policy-best.accp" "$dir/checkpoints" # policy.accp holds the best (select = best)
    elif [ "${VERIFY:-1}" != 0 ]; then
      ./target/release/acc-train "${args[@]}" --out "$tmp/$run-s$s"
      cmp "$dir/policy.accp" "$tmp/$run-s$s/policy.accp" || { echo "$dir/policy.accp: retrained bytes differ" >&2; exit 1; }
    fi
    models+=(--model "$dir/policy.accp")
  done
}
# The chosen configuration: the deploy preset on the paper's profiles and the broad families
# together, the paper's profiles drawn for three episodes in four, the change of command not
# weighted in the fit, twice the preset's budget (72,000 steps); at 64x64 and 256x256. The budget
# and the share were chosen on the development seeds (README.md, "Choosing the budget and the
# paper's share"). At the preset's 36,000 steps the same rule chose four episodes in five; the
# even share, one in two, is the base of the schedule ablations below.
# Every DAgger run here is the deploy preset with its safe-zone barrier within 5 m of the zone's
# edges: the preset's 8 m is what the paper-trained runs of docs/results/deploy need behind the
# envelope; these keep every development step inside at 5 m (DEVELOPMENT.md).
deploy=(--preset deploy --dagger-barrier-margin 5)
even=("${deploy[@]}" --leads paper+broad --dagger-jerk-weight 0)
train dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-64x64 10 "${even[@]}" --paper-share 0.75 --steps 72000
train dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-256x256 10 "${even[@]}" --actor-hidden 256,256 \
  --critic-hidden 256,256 --paper-share 0.75 --steps 72000
train dagger-paper-and-broad-no-jerk-weight-paper-share-80-64x64 10 "${even[@]}" --paper-share 0.80
train dagger-paper-and-broad-no-jerk-weight-paper-share-80-256x256 10 "${even[@]}" --actor-hidden 256,256 \
  --critic-hidden 256,256 --paper-share 0.80
train dagger-paper-and-broad-no-jerk-weight-64x64 10 "${even[@]}"
train dagger-paper-and-broad-no-jerk-weight-256x256 10 "${even[@]}" --actor-hidden 256,256 --critic-hidden 256,256
# The deploy preset itself (the change of command weighted 1) on each distribution.
train dagger-broad-64x64 10 "${deploy[@]}" --leads broad
train dagger-paper-and-broad-64x64 10 "${deploy[@]}" --leads paper+broad
# The linear anchor: the best linear law over the same inputs, searched on the same episodes.
linear=(--learner linear --schedule mixed --observation filters+prev --normalise-inputs true --relative-inputs true
  --actor-hidden 64,64 --critic-hidden 64,64 --steps 4000000 --validate-every 400000 --select best)
train linear-broad 10 "${linear[@]}" --leads broad
train linear-paper-and-broad 10 "${linear[@]}" --leads paper+broad
main=("${models[@]}")
# The ablations, one change each against a run family above, the same seeds.
models=()
train ablations/dagger-broad-no-jerk-weight-64x64 10 "${deploy[@]}" --leads broad --dagger-jerk-weight 0
train ablations/dagger-broad-relative-64x64 10 "${deploy[@]}" --leads broad --relative-inputs true
train ablations/dagger-paper-and-broad-relative-64x64 10 "${deploy[@]}" --leads paper+broad --relative-inputs true
train ablations/dagger-broad-no-filters-64x64 10 "${deploy[@]}" --leads broad --observation prev
# The oracle retuned on the broad families (acc-eval/examples/tune_oracle.rs): a nearly constant
# spacing, 15 m + 0.1 s · v, behind the envelope.
train ablations/dagger-broad-tuned-oracle-64x64 10 "${deploy[@]}" --leads broad --dagger-oracle-gap-gain 0.1 \
  --dagger-oracle-standstill-gap 15 --dagger-oracle-time-headway 0.1
# The paper's question over the lead families: the even-share configuration under each schedule,
# the levels' families ordered sines → drive → stop-and-go (the paper's easy → difficult beside
# them, `paper+broad`): curriculum, anti-curriculum, the difficult level only, the adaptive teacher.
for schedule in curriculum anti baseline adaptive; do
  train ablations/dagger-paper-and-broad-no-jerk-weight-$schedule-64x64 10 "${even[@]}" --schedule $schedule
done
# The paper's profiles drawn for three in four, 17 in 20 and nine in ten of the episodes (`--paper-share`).
for share in 75 85 90; do
  train ablations/dagger-paper-and-broad-no-jerk-weight-paper-share-$share-64x64 10 "${even[@]}" --paper-share 0.$share
done
train ablations/dagger-paper-and-broad-no-jerk-weight-paper-share-90-256x256 10 "${even[@]}" --actor-hidden 256,256 \
  --critic-hidden 256,256 --paper-share 0.90
# The budget: the even share and four in five at 72,000 steps (the share's choice there), and
# three in four at 144,000 (four times the preset's).
train ablations/dagger-paper-and-broad-no-jerk-weight-72k-64x64 10 "${even[@]}" --steps 72000
train ablations/dagger-paper-and-broad-no-jerk-weight-paper-share-80-72k-64x64 10 "${even[@]}" --paper-share 0.80 --steps 72000
train ablations/dagger-paper-and-broad-no-jerk-weight-paper-share-75-144k-64x64 10 "${even[@]}" --paper-share 0.75 --steps 144000
# SAC given the same distribution and inputs, five seeds: 300,000 steps on the fused engine (7.5
# minutes a run here, two at once), whose bytes depend on the CPU's vector width, so these runs
# are not verified.
VERIFY=0 train ablations/sac-paper-and-broad-64x64 5 --learner sac --leads paper+broad --schedule mixed \
  --observation filters+prev --normalise-inputs true --actor-hidden 64,64 --critic-hidden 64,64 --steps 300000 \
  --validate-every 25000 --select best --engine fused
ablations=("${models[@]}")
# The chosen runs, the even-share and paper-share 0.9 runs and the linear anchor quantised (calibrated on
# their lead families too, each row's weights rounded with error feedback; docs/SEMANTICS.md,
# "Quantised policy"), each checked against its float twin by `firmware-sim check` (behind the
# envelope, its default tolerances) on four suites: the paper's test sequence; each held-out
# family's 3,600-step episode at profile seed 1001 cut in three (one episode, so no jump of speed
# between segments); the EPA UDDS, HWFET and stop-and-go one after another. QUANTISED.md counts
# the passes; the quantised policies also run beside their twins on every suite below.
suites=(paper)
for fam in fast-sines highway long-stops; do
  mkdir -p "$tmp/$fam"
  ./target/release/acc-eval family-lead --family $fam --seed 1001 --steps 3600 --out "$tmp/$fam/episode.csv" > /dev/null
  i=0
  for level in easy medium difficult; do
    { head -1 "$tmp/$fam/episode.csv"; tail -n +2 "$tmp/$fam/episode.csv" | sed -n "$((i * 1200 + 1)),$((i * 1200 + 1200))p"; } \
      > "$tmp/$fam/profile_$level.csv"
    i=$((i + 1))
  done
  suites+=($fam)
done
mkdir -p "$tmp/cycles"
./target/release/acc-eval scenario-lead --scenario udds --out "$tmp/cycles/profile_easy.csv" > /dev/null
./target/release/acc-eval scenario-lead --scenario hwfet --out "$tmp/cycles/profile_medium.csv" > /dev/null
./target/release/acc-eval scenario-lead --scenario stop-and-go --out "$tmp/cycles/profile_difficult.csv" > /dev/null
suites+=(cycles)
quantised=()
{
  echo "# The quantised policies against their float twins"
  echo
  echo "Written by \`docs/results/families/run.sh\`: \`firmware-sim check\` (behind the envelope; tolerances: safe zone"
  echo "0.5 points, MAE 0.05 m/s and new collisions per segment, 0.1 m/s² per step on the float trajectory) of each"
  echo "policy quantised by \`firmware-sim quantize --rounding feedback\` (each row's weights rounded with error"
  echo "feedback) on: \`paper\`, the paper's test sequence of the run's profile seed;"
  echo "\`fast-sines\`, \`highway\`, \`long-stops\`, each held-out family's 3,600-step episode at profile seed 1001"
  echo "cut in three segments; \`cycles\`, EPA UDDS ‖ HWFET ‖ stop-and-go. Beside them, for the calibration's"
  echo "range: the paper-trained \`deploy/dagger-64x64\` policies, quantised by docs/results/deploy/run.sh on the"
  echo "paper's profiles alone (each weight rounded to nearest)."
  echo
  echo "| run | suite | passes | largest action difference (m/s²) | failing seeds (what exceeds its tolerance) |"
  echo "|---|---|---|---|---|"
} > "$tmp/QUANTISED.md"
for run in dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-64x64 \
  dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-256x256 \
  dagger-paper-and-broad-no-jerk-weight-paper-share-80-64x64 \
  dagger-paper-and-broad-no-jerk-weight-paper-share-80-256x256 linear-paper-and-broad \
  dagger-paper-and-broad-no-jerk-weight-64x64 dagger-paper-and-broad-no-jerk-weight-256x256 \
  ablations/dagger-paper-and-broad-no-jerk-weight-paper-share-90-64x64 \
  ablations/dagger-paper-and-broad-no-jerk-weight-paper-share-90-256x256 ../deploy/dagger-64x64; do
  for suite in "${suites[@]}"; do
    passes=0 largest=0 failures=()
    for s in $(seq 0 9); do
      dir=$out/$run/mixed-s$s
      [ "$suite" != paper ] || [[ $run == ../* ]] ||
        ./target/release/firmware-sim quantize --model "$dir/policy.accp" --out "$dir/policy.q8.accp" \
          --rounding feedback > /dev/null
      profiles=()
      [ "$suite" = paper ] || profiles=(--profiles "$tmp/$suite")
      if ./target/release/firmware-sim check --float "$dir/policy.accp" --quant "$dir/policy.q8.accp" "${profiles[@]}" \
        > "$tmp/check.txt" 2> "$tmp/check.err"; then
        passes=$((passes + 1))
      else
        failures+=("s$s ($(sed -n 's/^FAIL: .*action difference.*/action/p; s/^FAIL: .*safe zone.*/safe zone/p; s/^FAIL: .*collisions.*/collisions/p; s/^FAIL: .*MAE.*/MAE/p' "$tmp/check.err" | sort -u | paste -sd, -))")
      fi
      diff=$(sed -n 's/^largest per-step action difference on the float trajectory: \([0-9.]*\) .*/\1/p' "$tmp/check.txt")
      largest=$(echo "$diff $largest" | awk '{print ($1 > $2) ? $1 : $2}')
    done
    echo "| ${run#../} | $suite | $passes of 10 | $largest | ${failures[*]:-–} |" >> "$tmp/QUANTISED.md"
  done
  [[ $run == ../* ]] || for s in $(seq 0 9); do quantised+=(--model "$out/$run/mixed-s$s/policy.q8.accp"); done
done
mv "$tmp/QUANTISED.md" $out/QUANTISED.md
models=("${main[@]}" "${quantised[@]}" "${ablations[@]}")
for size in 64x64 256x256; do
  for s in $(seq 0 9); do models+=(--model "docs/results/deploy/dagger-$size/mixed-s$s/policy.accp"); done
done
# The budget and the paper's share of the episodes, chosen on the development seeds (3001–3050,
# which no run trains, validates or is tested on): every share's and budget's runs and the
# paper-trained ones behind the envelope against tuned CTH on the paper's profiles at those seeds,
# then the budgets and the linear anchor on the broad training families' episodes at them (never a
# held-out family).
cargo build --release -p acc-reproduce --example development
budgets=($out/ablations/dagger-paper-and-broad-no-jerk-weight-72k-64x64
  $out/dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-64x64
  $out/ablations/dagger-paper-and-broad-no-jerk-weight-paper-share-80-72k-64x64
  $out/ablations/dagger-paper-and-broad-no-jerk-weight-paper-share-75-144k-64x64)
{
  echo "# The budget and the paper's share, on the development seeds"
  echo
  echo "Written by \`docs/results/families/run.sh\`: \`cargo run --release -p acc-reproduce --example development -- --envelope [--families] DIR...\`."
  echo "The paper's profiles drawn for one episode in two (\`dagger-paper-and-broad-no-jerk-weight-SIZE\`), three in"
  echo "four, four in five, 17 in 20 and nine in ten (\`…-paper-share-NN-SIZE\`) at the deploy preset's 36,000 steps,"
  echo "and one in two, three in four and four in five at 72,000 (\`…-72k-SIZE\`) and three in four at 144,000"
  echo "(\`…-144k-SIZE\`), beside the paper-trained runs of docs/results/deploy: the deploy preset's (\`dagger-SIZE\`,"
  echo "the barrier within 8 m of the zone's edges) and those with the barrier within 5 m (\`dagger-margin-5-SIZE\`),"
  echo "whose margin over CTH sets the bar (README.md, \"Choosing the budget and the paper's share\")."
  echo
  echo "## The paper's profiles"
  echo
  ./target/release/examples/development --envelope docs/results/deploy/dagger-64x64 docs/results/deploy/dagger-256x256 \
    docs/results/deploy/dagger-margin-5-64x64 docs/results/deploy/dagger-margin-5-256x256 \
    $out/dagger-paper-and-broad-no-jerk-weight-64x64 $out/ablations/dagger-paper-and-broad-no-jerk-weight-paper-share-75-64x64 \
    $out/dagger-paper-and-broad-no-jerk-weight-paper-share-80-64x64 \
    $out/ablations/dagger-paper-and-broad-no-jerk-weight-paper-share-85-64x64 \
    $out/ablations/dagger-paper-and-broad-no-jerk-weight-paper-share-90-64x64 $out/dagger-paper-and-broad-no-jerk-weight-256x256 \
    $out/dagger-paper-and-broad-no-jerk-weight-paper-share-80-256x256 \
    $out/ablations/dagger-paper-and-broad-no-jerk-weight-paper-share-90-256x256 \
    "${budgets[@]}" \
    $out/dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-256x256
  echo
  ./target/release/examples/development --envelope --families \
    $out/dagger-paper-and-broad-no-jerk-weight-paper-share-80-64x64 \
    $out/ablations/dagger-paper-and-broad-no-jerk-weight-paper-share-75-64x64 \
    "${budgets[@]}" \
    $out/dagger-paper-and-broad-no-jerk-weight-paper-share-80-256x256 \
    $out/dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-256x256 \
    $out/linear-paper-and-broad $out/linear-broad
} > "$tmp/DEVELOPMENT.md"
mv "$tmp/DEVELOPMENT.md" $out/DEVELOPMENT.md
./target/release/acc-eval families "${models[@]}" --out $out
./target/release/acc-eval envelope-cost "${models[@]}" --out $out/paper-held-out
./target/release/acc-eval scenarios "${models[@]}" --scenario udds --scenario hwfet --scenario stop-and-go \
  --platoon 0 --figures off --out $out/cycles
# Each choice against the run family it changes, seed by seed, on every suite above.
./target/release/acc-eval paired --report $out/families.json --report $out/paper-held-out/envelope.json \
  --report $out/cycles/scenarios.json \
  --pair linear-paper-and-broad=dagger-paper-and-broad-no-jerk-weight-64x64 \
  --pair linear-paper-and-broad=dagger-paper-and-broad-no-jerk-weight-256x256 \
  --pair dagger-paper-and-broad-no-jerk-weight-64x64=dagger-paper-and-broad-no-jerk-weight-256x256 \
  --pair dagger-paper-and-broad-no-jerk-weight-paper-share-80-64x64=dagger-paper-and-broad-no-jerk-weight-paper-share-80-256x256 \
  --pair dagger-paper-and-broad-64x64=dagger-paper-and-broad-no-jerk-weight-64x64 \
  --pair linear-broad=dagger-broad-no-jerk-weight-64x64 \
  --pair dagger-broad-64x64=dagger-broad-no-jerk-weight-64x64 \
  --pair dagger-broad-64x64=dagger-paper-and-broad-64x64 \
  --pair dagger-broad-64x64=dagger-broad-relative-64x64 \
  --pair dagger-paper-and-broad-64x64=dagger-paper-and-broad-relative-64x64 \
  --pair dagger-broad-64x64=dagger-broad-no-filters-64x64 \
  --pair dagger-broad-64x64=dagger-broad-tuned-oracle-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-64x64=sac-paper-and-broad-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-baseline-64x64=dagger-paper-and-broad-no-jerk-weight-curriculum-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-baseline-64x64=dagger-paper-and-broad-no-jerk-weight-anti-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-curriculum-64x64=dagger-paper-and-broad-no-jerk-weight-anti-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-64x64=dagger-paper-and-broad-no-jerk-weight-curriculum-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-64x64=dagger-paper-and-broad-no-jerk-weight-anti-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-64x64=dagger-paper-and-broad-no-jerk-weight-baseline-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-64x64=dagger-paper-and-broad-no-jerk-weight-adaptive-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-64x64=dagger-paper-and-broad-no-jerk-weight-paper-share-75-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-64x64=dagger-paper-and-broad-no-jerk-weight-paper-share-80-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-64x64=dagger-paper-and-broad-no-jerk-weight-paper-share-85-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-64x64=dagger-paper-and-broad-no-jerk-weight-paper-share-90-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-256x256=dagger-paper-and-broad-no-jerk-weight-paper-share-80-256x256 \
  --pair dagger-paper-and-broad-no-jerk-weight-256x256=dagger-paper-and-broad-no-jerk-weight-paper-share-90-256x256 \
  --pair linear-paper-and-broad=dagger-paper-and-broad-no-jerk-weight-paper-share-80-64x64 \
  --pair linear-paper-and-broad=dagger-paper-and-broad-no-jerk-weight-paper-share-80-256x256 \
  --pair linear-paper-and-broad=dagger-paper-and-broad-no-jerk-weight-paper-share-90-64x64 \
  --pair linear-paper-and-broad=dagger-paper-and-broad-no-jerk-weight-paper-share-90-256x256 \
  --pair linear-paper-and-broad=dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-64x64 \
  --pair linear-paper-and-broad=dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-256x256 \
  --pair dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-64x64=dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-256x256 \
  --pair dagger-paper-and-broad-no-jerk-weight-paper-share-75-64x64=dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-paper-share-80-64x64=dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-64x64 \
  --pair dagger-paper-and-broad-no-jerk-weight-paper-share-80-256x256=dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-256x256 \
  --pair dagger-paper-and-broad-no-jerk-weight-paper-share-75-72k-64x64=dagger-paper-and-broad-no-jerk-weight-paper-share-75-144k-64x64 \
  --out $out
