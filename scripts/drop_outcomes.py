"""Where dropped objects come to rest when nothing is done after the drop: the part of `--perturb drop`
that no manager can recover.

Each episode runs the shipped reach, grasp and place with `drop:1` (the gripper forced open from a step
drawn like `hrl run --perturb drop`'s), then brakes the arm with the gripper open for 60 control steps
(3 s) and records `PickPlaceEnv.object_state()`. Usage (the README's figure):

    python scripts/drop_outcomes.py 150 10000 results/drop_outcomes_10000.json
"""

from __future__ import annotations

import collections
import json
import sys

import envs
from envs.scripted import OPEN, grasp_action
from hrl.defaults import load_options, resolve_checkpoint
from hrl.perturb import apply_perturbations, parse_perturbs
from options.base import Reason
from options.runner import run_option


def main(episodes: int, seed0: int, out: str) -> None:
    env = envs.make("pick_place", seed=seed0)
    opts = load_options(resolve_checkpoint("reach", None, False), resolve_checkpoint("place", None, False))
    env, opts = apply_perturbations(env, opts, parse_perturbs(["drop:1.0"]), seed=seed0)
    counts: collections.Counter = collections.Counter()
    rows = []
    for i in range(episodes):
        env.reset(seed=seed0 + i)
        base = env.unwrapped
        results = []
        for option in opts[:3]:  # reach, grasp, place
            results.append(run_option(env, option))
            if results[-1].reason is not Reason.SUCCESS:
                break
        if len(results) < 3:
            counts["failed before place"] += 1
            continue
        if results[-1].reason is Reason.SUCCESS:
            counts["placed before the drop"] += 1
            continue
        for _ in range(60):  # the arm braked, the gripper open: nothing done after the drop
            base.advance(grasp_action(base.data.qvel[base.refs.dof_idx], base.torque_scale, gripper=OPEN))
        state = base.object_state()
        counts[state] += 1
        rows.append({"seed": seed0 + i, "object": base.object_name, "state": state})
    dropped = sum(counts[s] for s in envs.pick_place_env.OBJECT_STATES)
    summary = {"episodes": episodes, "seed": seed0, "dropped": dropped, "counts": dict(counts),
               "rates_of_dropped": {s: counts[s] / max(dropped, 1) for s in envs.pick_place_env.OBJECT_STATES},
               "rows": rows}
    print(json.dumps({k: v for k, v in summary.items() if k != "rows"}, indent=1))
    with open(out, "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=1)


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]), sys.argv[3])
