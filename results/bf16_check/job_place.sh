#!/bin/bash
# Issue 27: the place recipe with the async collector and bfloat16 update products, two training seeds (trial k's
# reach for seed k, as in hrl reproduce), against trial k's serial float32 place on the same validation episodes;
# (a UTD 0.25 variant, bf16_utd025.json, was written but not run: the session had no time for it).
cd "$REPO"
export PYTHONPATH="$REPO"
HRL="$VENV/bin/python -m hrl.cli"
OUT="$REPO"/logs/bf16_check
mkdir -p $OUT
echo '{"sac": {"update_dtype": "bfloat16"}}' > $OUT/bf16.json
echo '{"sac": {"update_dtype": "bfloat16", "updates_per_step": 0.25, "update_every": 4}}' > $OUT/bf16_utd025.json
while [ ! -f $OUT/done ]; do sleep 30; done   # after the reach job (one heavy job at a time)
for variant in bf16; do
  for s in 0 1; do
    REACH=results/reproduce/trial$s/reach/policy.pt
    RUN=$OUT/place_${variant}_seed$s
    if [ ! -f $RUN/policy.pt ]; then
      R=""; [ -d $RUN ] && ls $RUN/ckpt_*.pt >/dev/null 2>&1 && R="--resume"
      /usr/bin/time -v $HRL train-option place --seed $s --reach-checkpoint $REACH --collector async --config $OUT/$variant.json --run-dir $RUN $R > $OUT/train_place_${variant}_seed$s.log 2>&1
    fi
    [ -f $OUT/val_place_${variant}_seed$s.json ] || OMP_NUM_THREADS=1 $HRL eval-option place --checkpoint $RUN/policy.pt --reach-checkpoint $REACH --episodes 300 --seed 0 --json $OUT/val_place_${variant}_seed$s.json > $OUT/val_place_${variant}_seed$s.log 2>&1
    [ -f $OUT/val_place_serial_trial$s.json ] || OMP_NUM_THREADS=1 $HRL eval-option place --checkpoint results/reproduce/trial$s/place/policy.pt --reach-checkpoint $REACH --episodes 300 --seed 0 --json $OUT/val_place_serial_trial$s.json > $OUT/val_place_serial_trial$s.log 2>&1
  done
done
touch $OUT/done_place
