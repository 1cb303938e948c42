#!/usr/bin/env bash
# Regenerate the manager tables of the README, two runs at a time (one per core; about 75 min on 2 cores):
#   results/managers/{nominal,drop03}.{json,txt}: fixed, retry, learned over the scripted options,
#     500 episodes, seeds 10000-10499 (nominal, and drop:0.3);
#   results/pipeline/{fixed,learned}.{json,txt}: the shipped trained options (reach, recovery reach, place),
#     500 episodes, seeds 20000-20499;
#   results/pipeline/drop03_{fixed,learned}.{json,txt}: the shipped trained options under drop:0.3,
#     500 episodes, seeds 10000-10499.
set -euo pipefail
m=results/managers
p=results/pipeline
mkdir -p "$m" "$p"
run() {  # run OUT_STEM ARGS...: one `hrl run`, its table to OUT_STEM.txt, JSON to .json, progress to .log
  local out=$1
  shift
  hrl run "$@" --json "$out.json" > "$out.txt" 2> "$out.log"
}
(
  run "$m/nominal" --manager fixed,retry,learned --scripted --episodes 500 --seed 10000
  run "$p/fixed" --manager fixed --episodes 500 --seed 20000
  run "$p/drop03_fixed" --manager fixed --episodes 500 --seed 10000 --perturb drop:0.3
) &
(
  run "$m/drop03" --manager fixed,retry,learned --scripted --episodes 500 --seed 10000 --perturb drop:0.3
  run "$p/learned" --manager learned --episodes 500 --seed 20000
  run "$p/drop03_learned" --manager learned --episodes 500 --seed 10000 --perturb drop:0.3
) &
wait
cat "$m/nominal.txt" "$m/drop03.txt" "$p/fixed.txt" "$p/learned.txt" "$p/drop03_fixed.txt" "$p/drop03_learned.txt"
