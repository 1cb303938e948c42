#!/bin/bash
# Issue 27: the async collector's two-seed check against the serial trials 0 and 1.
cd "$REPO"
. "$REPO"/.venv/bin/activate
export PYTHONPATH="$REPO"
OUT="$REPO"/logs/async_check
for s in 0 1; do
  if [ ! -f $OUT/seed$s/policy.pt ]; then
    R=""; [ -d $OUT/seed$s ] && ls $OUT/seed$s/ckpt_*.pt >/dev/null 2>&1 && R="--resume"
    /usr/bin/time -v python -m hrl.cli train-option reach --seed $s --collector async --run-dir $OUT/seed$s $R > $OUT/train_seed$s.log 2>&1
  fi
done
for s in 0 1; do
  [ -f $OUT/val_async_seed$s.json ] || OMP_NUM_THREADS=1 python -m hrl.cli eval-option reach --checkpoint $OUT/seed$s/policy.pt --episodes 1000 --seed 0 --json $OUT/val_async_seed$s.json > $OUT/val_async_seed$s.log 2>&1
  [ -f $OUT/val_serial_trial$s.json ] || OMP_NUM_THREADS=1 python -m hrl.cli eval-option reach --checkpoint "$REPO"/results/reproduce/trial$s/reach/policy.pt --episodes 1000 --seed 0 --json $OUT/val_serial_trial$s.json > $OUT/val_serial_trial$s.log 2>&1
done
touch $OUT/done
