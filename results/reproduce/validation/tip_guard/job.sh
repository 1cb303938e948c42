#!/bin/bash
# The tip guard (Task.tip_guard) on validation episodes: the reach option as pick_place runs it (stall + tip guard)
# from home, reset seeds 1e9 + 0..999; then the fixed pipeline on hrl run's validation seeds 20000-20999 with the
# shipped guards, without and with the tip guard. Run from the repository root.
OUT=results/reproduce/validation/tip_guard
for k in 0 1 2 3; do
  T=results/reproduce/trial$k
  hrl eval-option reach --checkpoint $T/reach/policy.pt --guards-of pick_place --episodes 1000 --seed 0 \
    --json $OUT/reach_option_trial$k.json > /dev/null
done
for k in 0 1 2 3; do
  T=results/reproduce/trial$k
  for tip in 0 6; do
    python scripts/eval_place_guard.py --reach $T/reach/policy.pt --place $T/place/policy.pt --after 50 --window 30 \
      --progress 0.005 --tip $tip --episodes 1000 --seed 20000 --json $OUT/fixed_trial${k}_tip$tip.json
  done
done
