#!/usr/bin/env bash
# Regenerate the manager tables of the README in two parallel streams (about 35 min on 2 cores):
#   results/managers/{nominal,drop03}.{json,txt}: fixed, retry, learned over the scripted options,
#     500 episodes, seeds 10000-10499 (nominal, and drop:0.3);
#   results/pipeline/{fixed,learned}.{json,txt}: the shipped trained options, 500 episodes, seeds 20000-20499.
set -euo pipefail
m=results/managers
p=results/pipeline
mkdir -p "$m" "$p"
(
  hrl run --manager fixed,retry,learned --scripted --episodes 500 --seed 10000 \
      --json "$m/nominal.json" > "$m/nominal.txt" 2> "$m/nominal.log"
  hrl run --manager fixed --episodes 500 --seed 20000 --json "$p/fixed.json" > "$p/fixed.txt" 2> "$p/fixed.log"
) &
(
  hrl run --manager fixed,retry,learned --scripted --episodes 500 --seed 10000 --perturb drop:0.3 \
      --json "$m/drop03.json" > "$m/drop03.txt" 2> "$m/drop03.log"
  hrl run --manager learned --episodes 500 --seed 20000 --json "$p/learned.json" > "$p/learned.txt" 2> "$p/learned.log"
) &
wait
cat "$m/nominal.txt" "$m/drop03.txt" "$p/fixed.txt" "$p/learned.txt"
