#!/usr/bin/env bash
# Runs every coverage-guided fuzz target for SECONDS (default 600) from the committed corpus and
# writes docs/results/fuzz/FUZZING.md: per target, the time, libFuzzer's execution count, the
# corpus it started from, and the result (no crash, or the crashing input's path). Needs nightly
# and cargo-fuzz:
#   rustup toolchain install nightly && cargo install cargo-fuzz --locked
#   fuzz/run.sh [SECONDS]
# The committed corpus is read, never written: new inputs go to a temporary directory (add them
# with `cargo fuzz cmin` when they are worth keeping). Execution counts differ from run to run
# and machine to machine; the result should not. Exit status 1 when a target crashed.
set -euo pipefail
cd "$(dirname "$0")"
seconds=${1:-600}
[[ "$seconds" =~ ^[0-9]+$ && "$seconds" -gt 0 ]] || { echo "usage: fuzz/run.sh [SECONDS > 0]"; exit 2; }
command -v cargo-fuzz >/dev/null || { echo "cargo-fuzz not installed (cargo install cargo-fuzz --locked)"; exit 2; }
out=../docs/results/fuzz/FUZZING.md
mkdir -p "$(dirname "$out")"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cpu=$(lscpu 2>/dev/null | sed -n 's/^Model name: *//p' | head -1)
targets=(model_f32 model_q8 profile_csv config_toml)
cargo +nightly fuzz build -O
commas() { echo "$1" | sed ':a;s/\B[0-9]\{3\}\>/,&/;ta'; }
status=0
rows=""
for t in "${targets[@]}"; do
  mkdir -p "$work/new-$t"
  files=$(find "corpus/$t" -type f | wc -l)
  extra=()
  [ "$t" = config_toml ] && extra=(-dict=config_toml.dict)
  echo "-- $t: ${seconds} s from $files corpus files"
  set +e
  cargo +nightly fuzz run -O "$t" "$work/new-$t" "corpus/$t" -- -max_total_time="$seconds" \
    -artifact_prefix="$work/" "${extra[@]}" >"$work/$t.log" 2>&1
  rc=$?
  set -e
  runs=$(sed -n 's/^Done \([0-9]*\) runs in \([0-9]*\) second.*/\1/p' "$work/$t.log" | tail -1)
  took=$(sed -n 's/^Done \([0-9]*\) runs in \([0-9]*\) second.*/\2/p' "$work/$t.log" | tail -1)
  if [ "$rc" -eq 0 ] && [ -n "$runs" ]; then
    result="no crash"
  else
    crash=$(ls "$work"/crash-* "$work"/oom-* "$work"/timeout-* 2>/dev/null | head -1 || true)
    if [ -n "$crash" ]; then
      mkdir -p "artifacts/$t" && cp "$crash" "artifacts/$t/"
      result="**crash** (exit $rc): input kept in fuzz/artifacts/$t/$(basename "$crash")"
    else
      result="**failed** (exit $rc, no input saved): see the fuzzer's log"
      tail -20 "$work/$t.log"
    fi
    status=1
  fi
  echo "   $result, ${runs:-?} runs"
  rows+="| \`$t\` | ${took:-?} s | $(commas "${runs:-?}") | $files | $result |"$'\n'
done
tmp="$out.tmp"
{
  echo "# Coverage-guided fuzzing"
  echo
  echo "Written by \`fuzz/run.sh $seconds\` (cargo-fuzz $(cargo fuzz --version 2>/dev/null | awk '{print $2}'), libFuzzer,"
  echo "\`$(rustc +nightly --version)\`) on \"${cpu:-unknown CPU}\", $(nproc) cores; each target runs alone, from the committed minimised"
  echo "corpus (\`fuzz/corpus/TARGET\`, read only), \`config_toml\` with \`fuzz/config_toml.dict\`."
  echo "What each target checks: RELIABILITY.md. Execution counts vary by run and machine."
  echo
  echo "| target | time | executions | corpus files | result |"
  echo "|---|---|---|---|---|"
  printf "%s" "$rows"
} >"$tmp"
mv "$tmp" "$out"
echo "wrote docs/results/fuzz/FUZZING.md"
exit $status
