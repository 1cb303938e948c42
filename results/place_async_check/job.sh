#!/bin/bash
# Issue 27: the packaged place recipe with the async collector (instead of serial; float32, batch 256 as the recipe),
# training seeds 0 and 1, each from trial k's reach as `hrl reproduce` trains it; then each policy, and trial k's
# serial place for comparison, on the same 1,000 validation episodes (hrl eval-option place --seed 0).
cd $REPO
export PYTHONPATH=$REPO
HRL="$VENV/bin/python -m hrl.cli"
OUT=$REPO/logs/place_async_check
mkdir -p $OUT
echo '{"train": {"collector": "async"}}' > $OUT/place_async.json
for s in 0 1; do
  R=$REPO/results/reproduce/trial$s/reach/policy.pt
  if [ ! -f $OUT/seed$s/policy.pt ]; then
    X=""; [ -d $OUT/seed$s ] && ls $OUT/seed$s/ckpt_*.pt >/dev/null 2>&1 && X="--resume"
    /usr/bin/time -v $HRL train-option place --seed $s --reach-checkpoint $R --config $OUT/place_async.json --run-dir $OUT/seed$s $X > $OUT/train_seed$s.log 2>&1
  fi
  [ -f $OUT/val_async_seed$s.json ] || $HRL eval-option place --checkpoint $OUT/seed$s/policy.pt --reach-checkpoint $R --episodes 1000 --seed 0 --json $OUT/val_async_seed$s.json > $OUT/val_async_seed$s.log 2>&1
  [ -f $OUT/val_serial_trial$s.json ] || $HRL eval-option place --checkpoint $REPO/results/reproduce/trial$s/place/policy.pt --reach-checkpoint $R --episodes 1000 --seed 0 --json $OUT/val_serial_trial$s.json > $OUT/val_serial_trial$s.log 2>&1
done
touch $OUT/done
