#!/bin/bash
# Issue 27: the place recipe with the async collector and bfloat16 update products, two training seeds (trial k's
# reach for seed k, as in hrl reproduce), against trial k's serial float32 place on the same validation episodes.
cd "$REPO"
export PYTHONPATH="$REPO"
HRL="$VENV/bin/python -m hrl.cli"
OUT="$REPO"/logs/bf16_check
mkdir -p $OUT
echo '{"sac": {"update_dtype": "bfloat16"}}' > $OUT/bf16.json
while [ ! -f $OUT/done ]; do sleep 30; done   # after the reach job (one heavy job at a time)
for s in 0 1; do
  REACH=results/reproduce/trial$s/reach/policy.pt
  if [ ! -f $OUT/place_seed$s/policy.pt ]; then
    R=""; [ -d $OUT/place_seed$s ] && ls $OUT/place_seed$s/ckpt_*.pt >/dev/null 2>&1 && R="--resume"
    /usr/bin/time -v $HRL train-option place --seed $s --reach-checkpoint $REACH --collector async --config $OUT/bf16.json --run-dir $OUT/place_seed$s $R > $OUT/train_place_seed$s.log 2>&1
  fi
  [ -f $OUT/val_place_bf16_seed$s.json ] || OMP_NUM_THREADS=1 $HRL eval-option place --checkpoint $OUT/place_seed$s/policy.pt --reach-checkpoint $REACH --episodes 300 --seed 0 --json $OUT/val_place_bf16_seed$s.json > $OUT/val_place_bf16_seed$s.log 2>&1
  [ -f $OUT/val_place_serial_trial$s.json ] || OMP_NUM_THREADS=1 $HRL eval-option place --checkpoint results/reproduce/trial$s/place/policy.pt --reach-checkpoint $REACH --episodes 300 --seed 0 --json $OUT/val_place_serial_trial$s.json > $OUT/val_place_serial_trial$s.log 2>&1
done
touch $OUT/done_place
