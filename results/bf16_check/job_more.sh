#!/bin/bash
# Issue 23/27: after job.sh, the same two bfloat16 reach runs trained on to 400k env steps (--resume), evaluated on
# the same 1,000 validation episodes; then job_place.sh's place check. One heavy job at a time.
cd "$REPO"
export PYTHONPATH="$REPO"
HRL="$VENV/bin/python -m hrl.cli"
OUT="$REPO"/logs/bf16_check
while [ ! -f $OUT/done ]; do sleep 30; done
for s in 0 1; do
  [ -f $OUT/seed$s/policy_270k.pt ] || cp $OUT/seed$s/policy.pt $OUT/seed$s/policy_270k.pt
  if [ ! -f $OUT/seed$s/policy_400k.pt ]; then
    /usr/bin/time -v $HRL train-option reach --seed $s --config $OUT/bf16.json --run-dir $OUT/seed$s --steps 400000 --resume > $OUT/train400_seed$s.log 2>&1 && cp $OUT/seed$s/policy.pt $OUT/seed$s/policy_400k.pt
  fi
  [ -f $OUT/val_bf16_400k_seed$s.json ] || OMP_NUM_THREADS=1 $HRL eval-option reach --checkpoint $OUT/seed$s/policy_400k.pt --episodes 1000 --seed 0 --json $OUT/val_bf16_400k_seed$s.json > $OUT/val_bf16_400k_seed$s.log 2>&1
done
touch $OUT/done_more
sed 's#while \[ ! -f $OUT/done \]#while [ ! -f $OUT/done_more ]#' results/bf16_check/job_place.sh > $OUT/job_place_run.sh
bash $OUT/job_place_run.sh
