#!/bin/bash
# After job.sh: choose each run's policy among its snapshots from 150k (300 validation episodes, seeds 70000..),
# then evaluate the chosen, the final (270k) and the float32 async baselines on the same 1,000 validation episodes.
cd $REPO
export PYTHONPATH=$REPO
HRL="$VENV/bin/python -m hrl.cli"
OUT=$REPO/logs/sel_check
while [ ! -f $OUT/done ]; do sleep 10; done
for s in 0 1; do
  [ -f $OUT/seed$s/selection_done ] || { /usr/bin/time -f "select wall %e s" $HRL train-option reach --seed $s --config $OUT/bf16.json --snapshot-every 30000 --select-from 150000 --select-episodes 300 --run-dir $OUT/seed$s --resume > $OUT/select_seed$s.log 2>&1 && touch $OUT/seed$s/selection_done; }
done
ev() { [ -f $OUT/$2.json ] || OMP_NUM_THREADS=1 $HRL eval-option reach --checkpoint $1 --episodes 1000 --seed 0 --json $OUT/$2.json > $OUT/$2.log 2>&1; }
for s in 0 1; do
  ev $OUT/seed$s/policy.pt val_chosen_seed$s
  ev $OUT/seed$s/snapshots/policy_000270000.pt val_final_seed$s
  ev $REPO/results/async_check/policy_async_seed$s.pt val_f32_seed$s
done
touch $OUT/done2
