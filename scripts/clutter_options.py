"""The shipped options among the other objects: reach (Eq. 20) and one whole pick-and-place of one object, alone
and with the other three objects in the left bin, on the same seeds (the same seed gives the same pose of the
object in both scenes: robosuite's one-object mode is the four-object layout with three objects removed).

    python scripts/clutter_options.py --episodes 50 --seed 5000000000 --json results/sort/clutter.json

Per object: reach success (Eq. 20), the object in its bin after reach-grasp-place-release, and how often another
object was pushed (moved more than 1 cm) or knocked over (tilted more than 45 degrees) in the cluttered scene.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _tilted(env, name: str) -> bool:
    b = env.robosuite.obj_body_id[env.robosuite.objects[env.object_index(name)].name]
    return bool(env.data.xmat[b].reshape(3, 3)[2, 2] < np.cos(np.radians(45)))


def one(env, options, obj: str, seed: int) -> dict:
    """Reach, grasp, place, release on `obj` from a fresh reset with `seed`."""
    from options.runner import run_option

    env.reset(seed=seed)
    base = env.unwrapped
    base.select(obj)
    others = [o for o in base.objects if o != obj]
    before = {o: base.object_pose(o)[:3].copy() for o in others}
    out = {"reach": False, "placed": False}
    for opt in options:
        r = run_option(env, opt, base.last_obs, base.last_info)
        if opt.name == "reach":
            out["reach"] = r.reason.value == "success"
        if r.reason.value != "success" or r.terminated or r.truncated:
            break
    out["placed"] = bool(base.object_placed())
    out["pushed"] = any(np.linalg.norm(base.object_pose(o)[:3] - before[o]) > 0.01 for o in others)
    out["knocked"] = any(_tilted(base, o) for o in others)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=50, help="seeds per object (default 50)")
    p.add_argument("--seed", type=int, default=5_000_000_000, help="first seed (default: the test seeds)")
    p.add_argument("--json", default=None, help="write the table as JSON here")
    args = p.parse_args(argv)

    import envs
    from hrl.atomic import write_text_atomic
    from hrl.defaults import SHIPPED, load_options

    options = load_options(SHIPPED["reach"], SHIPPED["place"], SHIPPED["reach_recovery"])
    clutter = envs.make("sort", seed=args.seed)
    table = {}
    for obj in envs.OBJECTS:
        alone = envs.make("pick_place", seed=args.seed, object=obj)
        rows = {"alone": [], "clutter": []}
        for i in range(args.episodes):
            rows["alone"].append(one(alone, options, obj, args.seed + i))
            rows["clutter"].append(one(clutter, options, obj, args.seed + i))
        alone.close()
        table[obj] = {k: {m: float(np.mean([r[m] for r in v])) for m in v[0]} for k, v in rows.items()}
        a, c = table[obj]["alone"], table[obj]["clutter"]
        print(f"{obj:<7} reach {a['reach']:.0%} alone, {c['reach']:.0%} among the others | in bin {a['placed']:.0%} "
              f"alone, {c['placed']:.0%} among the others | others pushed {c['pushed']:.0%}, knocked over "
              f"{c['knocked']:.0%}", flush=True)
    clutter.close()
    if args.json:
        write_text_atomic(args.json, json.dumps({"episodes_per_object": args.episodes, "seed": args.seed,
                                                 "objects": table}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
