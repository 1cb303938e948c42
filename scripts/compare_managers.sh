#!/usr/bin/env bash
# Fixed vs retry vs learned manager over the same seeds, nominal and with drops (issue: recovery).
# MANAGERS=fixed,learned (say) runs a subset.
# Usage: scripts/compare_managers.sh MANAGER_CHECKPOINT [EPISODES] [SEED] [OUT_DIR]
# Runs the two conditions in parallel (one process each) and writes JSON + text tables to OUT_DIR.
set -euo pipefail
ckpt=${1:?manager checkpoint or run folder}
episodes=${2:-500}
seed=${3:-10000}
out=${4:-results/managers}
extra=${EXTRA_ARGS:---scripted}
mkdir -p "$out"
hrl run --manager ${MANAGERS:-fixed,retry,learned} --manager-checkpoint "$ckpt" $extra --episodes "$episodes" --seed "$seed" \
    --json "$out/nominal.json" > "$out/nominal.txt" 2> "$out/nominal.log" &
hrl run --manager ${MANAGERS:-fixed,retry,learned} --manager-checkpoint "$ckpt" $extra --episodes "$episodes" --seed "$seed" \
    --perturb drop:0.3 --json "$out/drop03.json" > "$out/drop03.txt" 2> "$out/drop03.log" &
wait
cat "$out/nominal.txt" "$out/drop03.txt"
