#!/bin/bash
# Issue 23: the packaged reach recipe (async, float32) with replay of failed starts (p 0.25), two training seeds,
# against the float32 async runs of results/async_check on the same 1,000 validation episodes; snapshots every
# 30k steps, each evaluated on the same episodes.
cd "$REPO"
export PYTHONPATH="$REPO"
HRL="$VENV/bin/python -m hrl.cli"
OUT="$REPO"/logs/replay_check
mkdir -p $OUT
echo '{"train": {"replay_failed": 0.25, "snapshot_every": 30000}}' > $OUT/replay.json
for s in 0 1; do
  if [ ! -f $OUT/seed$s/policy.pt ]; then
    R=""; [ -d $OUT/seed$s ] && ls $OUT/seed$s/ckpt_*.pt >/dev/null 2>&1 && R="--resume"
    /usr/bin/time -v $HRL train-option reach --seed $s --config $OUT/replay.json --run-dir $OUT/seed$s $R > $OUT/train_seed$s.log 2>&1
  fi
  [ -f $OUT/val_seed$s.json ] || OMP_NUM_THREADS=1 $HRL eval-option reach --checkpoint $OUT/seed$s/policy.pt --episodes 1000 --seed 0 --json $OUT/val_seed$s.json > $OUT/val_seed$s.log 2>&1
done
touch $OUT/done
