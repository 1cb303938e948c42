#!/bin/bash
# Issue 27: the reach recipe with bfloat16 update products (async), snapshots every 30k, two training seeds.
cd $REPO
export PYTHONPATH=$REPO
HRL="$VENV/bin/python -m hrl.cli"
OUT=$REPO/logs/sel_check
echo '{"sac": {"update_dtype": "bfloat16"}}' > $OUT/bf16.json
for s in 0 1; do
  if [ ! -f $OUT/seed$s/policy.pt ]; then
    R=""; [ -d $OUT/seed$s ] && ls $OUT/seed$s/ckpt_*.pt >/dev/null 2>&1 && R="--resume"
    /usr/bin/time -v $HRL train-option reach --seed $s --config $OUT/bf16.json --snapshot-every 30000 --run-dir $OUT/seed$s $R > $OUT/train_seed$s.log 2>&1
  fi
done
touch $OUT/done
