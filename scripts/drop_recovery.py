"""What the learned manager makes of each drop: where the object would come to rest, and whether it
was placed in the end. Splits the `drop:P` result of `hrl run --manager learned` into the drops no
top-down grasp can recover (toppled, off the table) and the upright ones the re-reach had a chance at.

Runs `hrl run`'s learned episodes (shipped reach, recovery reach, place and manager; the same seeds
and perturbation draws, so the placed episodes are the same) and, when the place option fails on a
drop, peeks where the object comes to rest with the arm frozen (`envs.start_states.settle_outcome`,
which leaves the state alone). Per episode: that outcome, whether it was placed, where the object
lay at the end and its distance from the base axis (`PickPlaceEnv.reach_radius`). Usage (the
README's figure):

    python scripts/drop_recovery.py 500 10000 0.3 results/drop_recovery_10000.json
"""

from __future__ import annotations

import collections
import json
import sys
from typing import Any

import envs
from envs.start_states import settle_outcome
from hrl.defaults import SHIPPED, load_options, resolve_checkpoint, resolve_recovery
from hrl.episode import run_episode
from hrl.managers.learned import LearnedManager
from hrl.perturb import apply_perturbations, parse_perturbs
from hrl.progress import progress
from options.base import Reason


def main(episodes: int, seed0: int, p: float, out: str) -> None:
    env = envs.make("pick_place", seed=seed0)
    opts = load_options(resolve_checkpoint("reach", None, False), resolve_checkpoint("place", None, False),
                        resolve_recovery(None, None, False))
    env, opts = apply_perturbations(env, opts, parse_perturbs([f"drop:{p}"]), seed=seed0)
    manager = LearnedManager(str(SHIPPED["manager"]), option_names=[o.name for o in opts])
    rows: list[dict[str, Any]] = []
    with progress(total=episodes, desc="drop recovery", unit="ep") as bar:
        for i in range(episodes):
            at_drop: dict[str, str] = {}

            def on_option(kind: str, r: Any, t: int) -> None:
                if kind == "end" and not at_drop and r.option == "place" and r.reason is Reason.FAILED and r.steps:
                    at_drop["settle"] = settle_outcome(env.unwrapped)

            res = run_episode(env, manager, opts, seed=seed0 + i, on_option=on_option,
                              max_decisions=manager.max_decisions)
            rows.append({"seed": seed0 + i, "object": res.object, "settle": at_drop.get("settle"),
                         "placed": res.object_placed, "end_state": res.end_state,
                         "end_radius": round(env.unwrapped.reach_radius(), 3),
                         "options": res.option_sequence()})
            bar.update(1)
    episodes_by, placed_by = collections.Counter(), collections.Counter()  # keyed by the settle outcome
    for r in rows:
        episodes_by[r["settle"] or "no drop"] += 1
        placed_by[r["settle"] or "no drop"] += int(r["placed"])
    missed = [r for r in rows if r["settle"] == "upright" and not r["placed"]]
    summary = {"episodes": episodes, "seed": seed0, "perturb": f"drop:{p}",
               "placed": sum(r["placed"] for r in rows) / episodes,
               "by_settle": {k: {"episodes": episodes_by[k], "placed": placed_by[k]} for k in sorted(episodes_by)},
               "upright_missed_beyond_0.70m": sum(r["end_radius"] > 0.70 for r in missed),
               "upright_missed": len(missed), "rows": rows}
    print(json.dumps({k: v for k, v in summary.items() if k != "rows"}, indent=1))
    with open(out, "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=1)


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), sys.argv[4])
