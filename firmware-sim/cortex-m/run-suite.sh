#!/usr/bin/env bash
# Runs every scenario of the suite (docs/SEMANTICS.md §13: 40 scenes, cuts and reading noise
# included) through the firmware image on QEMU's Cortex-M4F and Cortex-M0 machines, behind the
# envelope, and fails unless every image prints the host's trace hash. One line per scenario.
#   firmware-sim/cortex-m/run-suite.sh                       (the golden fixture)
#   ACC_MODEL=path/to/policy.q8.accp firmware-sim/cortex-m/run-suite.sh
# About 10 s a scenario on 2 cores; .ci/run runs four of them through run-qemu.sh instead.
set -euo pipefail
[ -z "${ACC_MODEL:-}" ] || [[ $ACC_MODEL == /* ]] || export ACC_MODEL="$PWD/$ACC_MODEL"
cd "$(dirname "$0")"
root=$(cd ../.. && pwd)
(cd "$root" && cargo build --quiet -p acc-eval)
eval="$root/target/debug/acc-eval"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
passed=0 failed=()
for name in $("$eval" scenario-lead --list); do
  "$eval" scenario-lead --scenario "$name" --out "$work/$name.csv" >/dev/null
  if ACC_LEAD="$work/$name.csv" ./run-qemu.sh >"$work/log" 2>&1; then
    passed=$((passed + 1))
    echo "   $name: $(grep -c ": MATCH;" "$work/log") of 2 images print the host's hash"
  else
    failed+=("$name")
    echo "   $name: FAILED"
    sed 's/^/      /' "$work/log" | tail -5
  fi
done
echo "-- $(realpath --relative-to="$root" "${ACC_MODEL:-$root/tests/fixtures/golden-16x16-wide.q8.accp}"): $passed of $((passed + ${#failed[@]})) scenarios match the host on M4F and M0${failed[*]:+; failed: ${failed[*]}}"
[ ${#failed[@]} -eq 0 ]
