#!/bin/bash
# Issue 23: the packaged reach recipe (float32, async) with expert_labels (every visited state labelled with the
# scripted reach's action, in the behaviour-cloning term), training seeds 0 and 1, against results/async_check's runs.
cd $REPO
export PYTHONPATH=$REPO
HRL="$VENV/bin/python -m hrl.cli"
OUT=$REPO/logs/dagger
echo '{"train": {"expert_labels": true}}' > $OUT/labels.json
for s in 0 1; do
  if [ ! -f $OUT/seed$s/policy.pt ]; then
    R=""; [ -d $OUT/seed$s ] && ls $OUT/seed$s/ckpt_*.pt >/dev/null 2>&1 && R="--resume"
    /usr/bin/time -v $HRL train-option reach --seed $s --config $OUT/labels.json --snapshot-every 30000 --run-dir $OUT/seed$s $R > $OUT/train_seed$s.log 2>&1
  fi
  [ -f $OUT/val_seed$s.json ] || OMP_NUM_THREADS=1 $HRL eval-option reach --checkpoint $OUT/seed$s/policy.pt --episodes 1000 --seed 0 --json $OUT/val_seed$s.json > $OUT/val_seed$s.log 2>&1
done
touch $OUT/done
