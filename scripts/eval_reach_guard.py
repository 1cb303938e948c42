"""Evaluate a reach policy from home with the scripted finishes that tasks put around it, on validation episodes.

The deterministic policy alone, behind `options.policies.StallGuard` (a task's `stall_guard`: the scripted reach
finishes a reach that has stalled) or behind the sorts' `DescentGuard`; reset seeds 1e9 + first .. first + n - 1
(`hrl eval-option`'s episodes for `--seed first`). Prints Eq. 20's rate, how many episodes were handed over and the
failed seeds; `--json` writes one row per episode (seed index, object, success, steps, handed, handed at step).

    python scripts/eval_reach_guard.py CHECKPOINT --guard stall --window 30 --progress 0.005 --after 100 \\
        --first 0 --episodes 500 --json OUT
"""

from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import envs  # noqa: E402
from envs.tasks import StallLimits  # noqa: E402
from envs.tasks.pick_place import SORT_DESCENT_GUARD  # noqa: E402
from hrl.atomic import write_text_atomic  # noqa: E402
from hrl.train import checkpoint as ckpt  # noqa: E402
from hrl.train.evaluate import EVAL_SEED_OFFSET, eval_episode  # noqa: E402
from options.policies import DescentGuard, StallGuard  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint")
    ap.add_argument("--guard", choices=("none", "stall", "descent"), default="stall")
    ap.add_argument("--window", type=int, default=30, help="stall: steps over which progress is measured")
    ap.add_argument("--progress", type=float, default=0.005, help="stall: least progress (m) over the window")
    ap.add_argument("--after", type=int, default=100, help="stall: steps before a reach may be handed over")
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=500)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    policy = ckpt.load_policy(a.checkpoint, "reach")
    if a.guard == "stall":
        policy = StallGuard(policy, StallLimits(a.window, a.progress, a.after))
    elif a.guard == "descent":
        policy = DescentGuard(policy, SORT_DESCENT_GUARD)
    env = envs.make("reach", seed=0)
    rows = []
    for i in range(a.first, a.first + a.episodes):
        obj, ok, steps, *_ = eval_episode(env, "reach", policy, EVAL_SEED_OFFSET + i)
        handed = bool(getattr(policy, "handed", False))
        rows.append({"i": i, "object": obj, "success": ok, "steps": steps, "handed": handed,
                     "handed_at": int(getattr(policy, "handed_at", 0) or 0)})
    if a.json:
        write_text_atomic(a.json, json.dumps(rows) + "\n")
    ok = sum(r["success"] for r in rows)
    print(f"{a.guard}: Eq. 20 {ok}/{len(rows)} = {ok / len(rows):.3f}, handed over {sum(r['handed'] for r in rows)}, "
          f"failed: {[r['i'] for r in rows if not r['success']]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
