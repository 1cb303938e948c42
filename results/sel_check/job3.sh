#!/bin/bash
# The packaged float32 reach recipe (async), training seed 0 again, with snapshots: how far two runs of one recipe and
# seed land apart (the async collector is not bit-for-bit), against results/async_check's seed-0 run (98.7%).
cd $REPO
export PYTHONPATH=$REPO
HRL="$VENV/bin/python -m hrl.cli"
OUT=$REPO/logs/sel_check
s=0
if [ ! -f $OUT/f32_seed$s/policy.pt ]; then
  R=""; [ -d $OUT/f32_seed$s ] && ls $OUT/f32_seed$s/ckpt_*.pt >/dev/null 2>&1 && R="--resume"
  /usr/bin/time -v $HRL train-option reach --seed $s --snapshot-every 30000 --run-dir $OUT/f32_seed$s $R > $OUT/train_f32_seed$s.log 2>&1
fi
[ -f $OUT/val_f32rerun_seed$s.json ] || OMP_NUM_THREADS=1 $HRL eval-option reach --checkpoint $OUT/f32_seed$s/policy.pt --episodes 1000 --seed 0 --json $OUT/val_f32rerun_seed$s.json > $OUT/val_f32rerun_seed$s.log 2>&1
touch $OUT/done3
