"""The place option on a start pool's states, each once and in order: Eq. 21, in its bin after release, drops and
knock-overs per object.

The pool holds the sort pipeline's own places among the other objects (`hrl record-starts place --task sort`). Each
start runs the shipped place as the sorts run it: the scripted carry over the others in front
(`PlaceOption.among_others`, the `sort` task's `carry_clearance`), the gripper held closed, and after Eq. 21 the
gripper opened (`release_outside_episode`); placed is the strict criterion (in its quarter, out of the hand, at rest),
as in `hrl eval-option place`. `--plain` runs the policy alone, without the carry.

    python scripts/clutter_place.py logs/pools/sort_place_test.npz --json out.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


class _Session:
    """One process's env and place; `session(i)` runs the pool's start i and returns its row."""

    def __init__(self, pool_path: str, checkpoint: str, plain: bool = False) -> None:
        import envs
        from envs.start_pool import PooledStart
        from envs.tasks import get_task
        from hrl.train.checkpoint import load_policy
        from options.builtin import PlaceOption

        self.starts = PooledStart(pool_path)
        self.env = envs.make("sort_place", start_state=self.starts)
        policy = load_policy(checkpoint, "place")
        front = None if plain else PlaceOption(policy).among_others(get_task("sort"))
        self.policy = front or policy

    def __call__(self, i: int) -> dict:
        from hrl.train.evaluate import eval_episode

        self.starts.pin(i)
        obj, eq21, steps, dropped, placed, knocked, _ = eval_episode(self.env, "place", self.policy, i)
        return {"i": i, "object": obj, "eq21": eq21, "steps": steps, "dropped": dropped, "placed": placed,
                "knocked": knocked}

    def close(self) -> None:
        self.env.close()


def summary(rows: list[dict]) -> dict:
    """Eq. 21, placed, dropped and knocked-over rates, overall and per object."""
    def rates(rs: list[dict]) -> dict:
        return {"episodes": len(rs), **{k: float(np.mean([bool(r[k]) for r in rs]))
                                        for k in ("eq21", "placed", "dropped", "knocked")}}
    objects = sorted({r["object"] for r in rows})
    return {**rates(rows), "per_object": {o: rates([r for r in rows if r["object"] == o]) for o in objects}}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("pool", help="the start pool (.npz, `hrl record-starts place --task sort`)")
    p.add_argument("--checkpoint", default=None, help="place policy (default: the shipped hrl/assets/place.pt)")
    p.add_argument("--plain", action="store_true", help="the policy alone, without the scripted carry over the others")
    p.add_argument("--workers", type=int, default=0, help="processes (default: one per core)")
    p.add_argument("--json", default=None, help="write the summary and every row here")
    args = p.parse_args(argv)

    import functools

    from envs.start_pool import StartPool
    from hrl.atomic import write_text_atomic
    from hrl.defaults import SHIPPED, shown
    from hrl.parallel import default_workers, map_jobs

    ck = args.checkpoint or str(SHIPPED["place"])
    n = len(StartPool.load(args.pool))
    rows = map_jobs(functools.partial(_Session, args.pool, ck, args.plain), n, args.workers or default_workers())
    out = {"pool": args.pool, "place": shown(Path(ck)), "plain": args.plain, **summary(rows)}
    print(f"{n} starts: Eq. 21 {out['eq21']:.1%}, placed {out['placed']:.1%}, dropped {out['dropped']:.1%}, "
          f"knocked over {out['knocked']:.1%}")
    for o, r in out["per_object"].items():
        print(f"  {o:<7} {r['episodes']:>4}  Eq. 21 {r['eq21']:.1%}  placed {r['placed']:.1%}  dropped {r['dropped']:.1%}"
              f"  knocked over {r['knocked']:.1%}")
    if args.json:
        write_text_atomic(args.json, json.dumps({**out, "rows": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
