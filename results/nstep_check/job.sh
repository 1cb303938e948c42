#!/bin/bash
# Issue 27 item 5: the nstep reach recipe (3-step returns) against the default, training seed S, async collector.
cd "$REPO"; . "$REPO"/.venv/bin/activate; export PYTHONPATH="$REPO"
OUT="$REPO"/logs/nstep_check; S=${S:-0}; RUN=$OUT/seed$S
mkdir -p $RUN/snap
# watcher: export a policy at every 30k steps from 120k (ckpts are pruned to the newest few)
( while [ ! -f $RUN/policy.pt ]; do
    for c in $RUN/ckpt_*.pt; do
      [ -f "$c" ] || continue; n=$(basename $c .pt); n=${n#ckpt_}; n=$((10#$n))
      if [ $((n % 30000)) -eq 0 ] && [ $n -ge 120000 ] && [ ! -f $RUN/snap/policy_$n.pt ]; then
        sleep 5; python -c "from hrl.train.checkpoint import export_policy; export_policy('$c','$RUN/snap/policy_$n.pt')" && echo "$n $(date +%s)" >> $RUN/snap/times.txt
      fi
    done; sleep 20; done ) &
R=""; ls $RUN/ckpt_*.pt >/dev/null 2>&1 && R="--resume"
date +%s > $RUN/start_time
python -m hrl.cli train-option reach --recipe nstep --seed $S --collector async --run-dir $RUN $R > $OUT/train_seed$S.log 2>&1
date +%s > $RUN/end_time
wait
touch $OUT/train_done_seed$S
