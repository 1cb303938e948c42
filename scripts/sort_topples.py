"""Which part of which option knocks which object over in a multi-object task (docs/SORT.md, "Carrying over").

Runs episodes of `hrl run --task T --manager M` with the shipped options and reads every object's tilt from MuJoCo
at the start and end of each option, and of each part of a compound option (`pick_place`'s home, reach, grasp,
place, release); an object whose tilt crosses `envs.pick_place_env.TOPPLE_DEG` (45 degrees) during one is
reported with it.

    python scripts/sort_topples.py --task sort --manager learned --seed 1000 --episodes 12 --json topples.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from envs.pick_place_env import TOPPLE_DEG
from envs.tasks import get_task
from hrl.api import EpisodeSession, RunSpec, resolve_options, shipped_manager_checkpoint
from hrl.episode import run_episode

def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="sort")
    ap.add_argument("--manager", default="learned", choices=("fixed", "learned"))
    ap.add_argument("--seed", type=int, default=1000, help="first seed (default: validation seeds from 1000)")
    ap.add_argument("--episodes", type=int, default=12)
    ap.add_argument("--json", default=None, help="also write the per-episode events here")
    a = ap.parse_args()
    task = get_task(a.task)
    reach, place, rec = resolve_options(None, None, None, False, task)
    ck = shipped_manager_checkpoint(task) if a.manager == "learned" else None
    sess = EpisodeSession(RunSpec(task.name, a.manager, a.seed, None, reach, place, rec, ck))
    base = sess.env.unwrapped
    rs = base.robosuite
    body = {o: rs.obj_body_id[rs.objects[base.object_index(o)].name] for o in base.objects}

    def tilt(o: str) -> float:
        return float(np.degrees(np.arccos(np.clip(base.data.xmat[body[o]].reshape(3, 3)[2, 2], -1.0, 1.0))))

    cur: dict = {}
    events: list = []

    def start(what: str) -> None:
        cur["what"], cur["before"] = what, {o: tilt(o) for o in base.objects}

    def end(step: int) -> None:
        for o in base.objects:
            if cur["before"][o] <= TOPPLE_DEG < tilt(o):
                events.append({"option": cur["what"], "object": o, "step": step})

    def on_option(kind: str, k, step: int) -> None:  # a primitive option (the fixed manager's), or a compound's span
        if kind == "start":
            cur["option"], cur["parts"] = k, False
            start(k if "@" in str(k) else f"{k}@{base.object_name}")  # a primitive option: with its object
        elif not cur["parts"]:  # a compound's parts have reported already
            end(step)

    def on_part(kind: str, part: str, reason, step: int) -> None:  # a part of a compound option (pick_place)
        if kind == "start":
            cur["parts"] = True
            start(f"{cur['option']}/{part}")
        else:
            end(step)

    out = []
    for s in range(a.seed, a.seed + a.episodes):
        events.clear()
        res = run_episode(sess.env, sess.manager, sess.options, seed=s, max_decisions=sess.max_decisions,
                          on_part=on_part, on_option=on_option)
        out.append({"seed": s, "all_placed": bool(res.object_placed), "toppled": list(events)})
        print(s, "placed" if res.object_placed else "unplaced",
              "; ".join(f"{e['object']} by {e['option']}" for e in events), flush=True)
    sess.close()
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
