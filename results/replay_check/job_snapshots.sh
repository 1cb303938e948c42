#!/bin/bash
# Each 30k-step snapshot of the two runs of job.sh from 150k on, on the same 1,000 validation episodes.
cd "$REPO"
export PYTHONPATH="$REPO"
HRL="$VENV/bin/python -m hrl.cli"
OUT="$REPO"/logs/replay_check
while [ ! -f $OUT/done ]; do sleep 30; done
for s in 0 1; do
  for p in $OUT/seed$s/snapshots/policy_*.pt; do
    step=$(basename $p .pt | sed 's/policy_0*//')
    [ "$step" -lt 150000 ] && continue
    J=$OUT/val_seed${s}_${step}.json
    [ -f $J ] || OMP_NUM_THREADS=1 $HRL eval-option reach --checkpoint $p --episodes 1000 --seed 0 --json $J > /dev/null 2>&1
  done
done
touch $OUT/done_snapshots
