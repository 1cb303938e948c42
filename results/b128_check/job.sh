#!/bin/bash
# Issue 27: the packaged reach recipe (async, float32) with SAC batch 128 instead of 256, two training seeds,
# then each policy on the same 1,000 validation episodes as results/async_check (hrl eval-option --seed 0).
cd $REPO
export PYTHONPATH=$REPO
HRL="$VENV/bin/python -m hrl.cli"
OUT=$REPO/logs/b128_check
echo '{"sac": {"batch_size": 128}}' > $OUT/b128.json
for s in 0 1; do
  if [ ! -f $OUT/seed$s/policy.pt ]; then
    R=""; [ -d $OUT/seed$s ] && ls $OUT/seed$s/ckpt_*.pt >/dev/null 2>&1 && R="--resume"
    /usr/bin/time -v $HRL train-option reach --seed $s --config $OUT/b128.json --snapshot-every 30000 --run-dir $OUT/seed$s $R > $OUT/train_seed$s.log 2>&1
  fi
  [ -f $OUT/val_seed$s.json ] || $HRL eval-option reach --checkpoint $OUT/seed$s/policy.pt --episodes 1000 --seed 0 --json $OUT/val_seed$s.json > $OUT/val_seed$s.log 2>&1
done
touch $OUT/done
