"""A reach policy on a start pool's states, each once and in order: Eq. 20 and knock-overs per object.

The pool holds the sort pipeline's own reaches among the other objects (`hrl record-starts reach --task sort`). Each
start runs the reach as the pipeline does (`options.ByStartPose`): the HOME policy where the arm starts at home, the
AWAY policy elsewhere (the shipped recovery reach by default), with the scripted parts the `sort` task puts in front of
it (`ReachOption.among_others`: the wide turns, the guarded descent); `--plain` runs the policies alone. An episode
counts as knocked when an object that stood at the start (within `TOPPLE_DEG` of upright) lies toppled at its end.

    python scripts/clutter_reach.py logs/pools/sort_reach_val.npz --home hrl/assets/reach.pt --json out.json

`hrl eval-option reach --task sort_reach --start-pool POOL --checkpoint P` runs one policy for every start; this
script adds the pipeline's split by start pose.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


class _Session:
    """One process's env and reach; `session(i)` runs the pool's start i and returns its row."""

    def __init__(self, pool_path: str, home: str, away: str, plain: bool = False) -> None:
        import envs
        from envs.start_pool import PooledStart
        from envs.tasks import get_task
        from hrl.train.checkpoint import load_policy
        from options.builtin import ReachOption
        from options.policies import ByStartPose

        self.starts = PooledStart(pool_path)
        self.env = envs.make("sort_reach", start_state=self.starts)
        self.split = ByStartPose(load_policy(home, "reach"), load_policy(away, "reach"))
        front = None if plain else ReachOption(self.split).among_others(get_task("sort"))
        self.policy = front or self.split

    def __call__(self, i: int) -> dict:
        base = self.env.unwrapped
        self.starts.pin(i)
        obs, info = self.env.reset(seed=i)
        self.policy.bind(base)
        from_home = self.split.choose(base) is self.split.home
        stood, done, n, term = base.objects_standing(), False, 0, False
        while not done:
            obs, _, term, trunc, info = self.env.step(self.policy(obs))
            n, done = n + 1, term or trunc
        fell = [o for o, s0, s1 in zip(base.objects, stood, base.objects_standing()) if s0 and not s1]
        return {"i": i, "object": info["object"], "from_home": from_home,
                "eq20": bool(term), "steps": n, "knocked": fell,
                "scripted_finish": bool(getattr(self.policy, "handed", False))}

    def close(self) -> None:
        self.env.close()


def summary(rows: list[dict]) -> dict:
    """Eq. 20 and knocked-over rates, overall and per object."""
    def rates(rs: list[dict]) -> dict:
        return {"episodes": len(rs), "eq20": float(np.mean([r["eq20"] for r in rs])),
                "knocked_over": float(np.mean([bool(r["knocked"]) for r in rs]))}
    objects = sorted({r["object"] for r in rows})
    return {**rates(rows), "per_object": {o: rates([r for r in rows if r["object"] == o]) for o in objects}}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("pool", help="the start pool (.npz, `hrl record-starts reach --task sort`)")
    p.add_argument("--home", default=None, help="reach policy from home (default: the shipped hrl/assets/reach.pt)")
    p.add_argument("--away", default=None, help="reach policy elsewhere (default: the shipped reach_recovery.pt)")
    p.add_argument("--plain", action="store_true",
                   help="the policies alone, without the sort task's scripted parts (wide turns, guarded descent)")
    p.add_argument("--workers", type=int, default=0, help="processes (default: one per core)")
    p.add_argument("--json", default=None, help="write the summary and every row here")
    args = p.parse_args(argv)

    import functools

    from envs.start_pool import StartPool
    from hrl.atomic import write_text_atomic
    from hrl.defaults import SHIPPED, shown
    from hrl.parallel import default_workers, map_jobs

    home, away = args.home or str(SHIPPED["reach"]), args.away or str(SHIPPED["reach_recovery"])
    n = len(StartPool.load(args.pool))
    rows = map_jobs(functools.partial(_Session, args.pool, home, away, args.plain), n, args.workers or default_workers())
    out = {"pool": args.pool, "home": shown(Path(home)), "away": shown(Path(away)), "plain": args.plain,
           "scripted_finish": int(sum(r["scripted_finish"] for r in rows)), **summary(rows)}
    print(f"{n} starts: Eq. 20 {out['eq20']:.1%}, knocked over {out['knocked_over']:.1%}")
    for o, r in out["per_object"].items():
        print(f"  {o:<7} {r['episodes']:>4}  Eq. 20 {r['eq20']:.1%}  knocked over {r['knocked_over']:.1%}")
    if args.json:
        write_text_atomic(args.json, json.dumps({**out, "rows": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
