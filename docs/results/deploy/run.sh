#!/usr/bin/env bash
# The deployable-policy runs (docs/results/deploy/README.md): the chosen configuration at 64x64
# over ten seeds, each run on its own profile seed, then one ablation per change at five seeds.
# Every call keeps the runs already trained, so this script resumes where it stopped.
set -euo pipefail
cd "$(dirname "$0")/../../.."
cargo build --release -p acc-reproduce
reproduce() { ./target/release/acc-reproduce --profile-seed run --steps 300000 "$@"; }
net=(--actor-hidden 64,64 --critic-hidden 64,64 --validate-every 5000 --select best)
# The configuration: the last four lead speeds and the previous command, the difficult level
# only, the best validated snapshot.
reproduce --out docs/results/deploy/64x64 --seeds 0..10 --schedules baseline -- "${net[@]}" --observation lead4+prev
# Ablations, each one change at seeds 0-4 (paired with the same seeds above).
reproduce --out docs/results/deploy/ablation-paper-observation --seeds 0..5 --schedules baseline -- "${net[@]}" --observation paper
reproduce --out docs/results/deploy/ablation-curriculum --seeds 0..5 --schedules curriculum -- "${net[@]}" --observation lead4+prev
# The paper's budget, 100,000 steps, instead of 300,000.
./target/release/acc-reproduce --profile-seed run --steps 100000 --out docs/results/deploy/ablation-100k --seeds 0..5 --schedules baseline -- "${net[@]}" --observation lead4+prev
