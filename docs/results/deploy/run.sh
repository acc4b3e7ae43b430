#!/usr/bin/env bash
# The deployable-policy runs (docs/results/deploy/README.md). Every run trains on its own profile
# seed (= its seed). Every call keeps the runs already trained, so this script resumes where it
# stopped.
set -euo pipefail
cd "$(dirname "$0")/../../.."
cargo build --release -p acc-reproduce
out=docs/results/deploy

# The answer: the `deploy` preset (acc-train/presets/deploy.toml: DAgger on the oracle,
# docs/SEMANTICS.md §7b, over the `filters+prev` inputs, scaled, the change of command weighted 1
# in the fit, collection episodes started at gaps of 17.5 ± 15 m, a safe-zone barrier of
# 0.5 m/s² per m in the targets within 8 m of either edge, all three levels drawn uniformly,
# 36,000 steps in 10 rounds, the best round validated behind the envelope deployed, the portable
# engine); ten seeds at 64x64 (the preset's) and at 256x256.
dagger() { ./target/release/acc-reproduce --profile-seed run --steps 36000 "$@"; }
# Every DAgger run trains on the portable engine, whose arithmetic is the same on every IEEE-754
# machine: each one already here (its policy.accp written) is trained again from its own
# config.toml into a temporary directory and must give the same policy bytes (VERIFY=0 skips that;
# about 40 minutes on 2 cores). A run stopped before its policy was written is left to resume.
if [ "${VERIFY:-1}" != 0 ]; then
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
  verify() { # run directory
    local again=$tmp/${1//\//_}
    ./target/release/acc-train train --quiet --config "$1/config.toml" --out "$again" > "$again.log" 2>&1 ||
      { cat "$again.log" >&2; return 1; }
    cmp "$1/policy.accp" "$again/policy.accp" || { echo "$1/policy.accp: retrained bytes differ" >&2; return 1; }
    rm -rf "$again" "$again.log"
  }
  export -f verify
  export tmp
  find $out -mindepth 3 -maxdepth 3 -path "$out/dagger-*/*-s[0-9]*/policy.accp" -printf '%h\n' | sort |
    xargs -P "$(nproc)" -I{} bash -c 'verify {}'
fi
dagger --out $out/dagger-64x64 --seeds 0..10 --schedules mixed -- --preset deploy
dagger --out $out/dagger-256x256 --seeds 0..10 --schedules mixed -- --preset deploy \
  --actor-hidden 256,256 --critic-hidden 256,256
# The same with the barrier within 5 m of the zone's edges, ten seeds at each size: the margin's
# ablation, and the runs whose margin over CTH on the development seeds sets the bar of the
# lead-family runs (docs/results/families/README.md, "Choosing the paper's share").
dagger --out $out/dagger-margin-5-64x64 --seeds 0..10 --schedules mixed -- --preset deploy --dagger-barrier-margin 5
dagger --out $out/dagger-margin-5-256x256 --seeds 0..10 --schedules mixed -- --preset deploy \
  --dagger-barrier-margin 5 --actor-hidden 256,256 --critic-hidden 256,256
# Its ablations at 64x64, seeds 0-4 (paired with the same seeds above): one change each, a flag
# over the preset.
ablate() { dagger --out $out/dagger-ablation-$1 --seeds 0..5 --schedules "$2" -- --preset deploy "${@:3}"; }
ablate no-jerk-weight mixed --dagger-jerk-weight 0
ablate half-jerk-weight mixed --dagger-jerk-weight 0.5
ablate no-gap-spread mixed --dagger-gap-spread 0
ablate no-barrier mixed --dagger-barrier-gain 0
ablate lead4-prev mixed --observation lead4+prev
ablate paper-observation mixed --observation paper
ablate no-normalisation mixed --normalise-inputs false
ablate difficult-only baseline
ablate one-round mixed --dagger-rounds 1

# SAC's best configuration: the last four lead speeds and the previous
# command, the difficult level only, 300,000 steps, the best validated snapshot; 64x64, ten seeds.
reproduce() { ./target/release/acc-reproduce --profile-seed run --steps 300000 "$@"; }
net=(--actor-hidden 64,64 --critic-hidden 64,64 --validate-every 5000 --select best)
reproduce --out $out/64x64 --seeds 0..10 --schedules baseline -- "${net[@]}" --observation lead4+prev
# Its ablations, each one change at seeds 0-4.
reproduce --out $out/ablation-paper-observation --seeds 0..5 --schedules baseline -- "${net[@]}" --observation paper
reproduce --out $out/ablation-curriculum --seeds 0..5 --schedules curriculum -- "${net[@]}" --observation lead4+prev
# The paper's budget, 100,000 steps, instead of 300,000.
./target/release/acc-reproduce --profile-seed run --steps 100000 --out $out/ablation-100k --seeds 0..5 --schedules baseline -- "${net[@]}" --observation lead4+prev
