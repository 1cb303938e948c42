#!/bin/bash
# Issue 27 item 5, part 2: at 150k env steps, nstep seed 1 and (control) the default recipe seed 0; async; then
# 1,000 validation reach episodes (seed 0) each.
. "$REPO"/.venv/bin/activate
while [ ! -f "$REPO"/logs/pair-managers/done ]; do sleep 20; done
export PYTHONPATH="$REPO"; cd "$REPO"
OUT="$REPO"/logs/nstep_check
for spec in "nstep 1" "default 0"; do
  set -- $spec; RUN=$OUT/${1}150k_seed$2
  if [ ! -f $RUN/policy.pt ]; then
    R=""; ls $RUN/ckpt_*.pt >/dev/null 2>&1 && R="--resume"
    mkdir -p $RUN; date +%s > $RUN/start_time
    python -m hrl.cli train-option reach --recipe $1 --seed $2 --steps 150000 --collector async --run-dir $RUN $R > $RUN.log 2>&1
    date +%s > $RUN/end_time
  fi
done
for spec in "nstep 1" "default 0"; do
  set -- $spec; RUN=$OUT/${1}150k_seed$2
  [ -f $RUN.val.json ] || OMP_NUM_THREADS=1 python -m hrl.cli eval-option reach --checkpoint $RUN/policy.pt --episodes 1000 --seed 0 --json $RUN.val.json > $RUN.val.log 2>&1
done
touch $OUT/job2_done
