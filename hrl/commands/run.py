"""Run pick-and-place episodes with a manager over the options and print success rates.

Reach success is Eq. 20, place success is Eq. 21, and `placed` is the strict criterion: robosuite's
own check that the object lies in its target bin with the gripper away from it.
"""

from __future__ import annotations

import argparse
import json
import time

from hrl.atomic import write_text_atomic

NAME = "run"
HELP = "run episodes with a manager (fixed or learned) over the options; print and save success rates"
MANAGERS = ("fixed",)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--manager", default="fixed", help=f"which manager chooses the options: {', '.join(MANAGERS)}")
    p.add_argument("--episodes", type=int, default=20, help="number of episodes (default 20)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode; episode i uses seed+i (default 0)")
    p.add_argument("--object", default=None, help="fix the object: milk, bread, cereal or can (default: random)")
    p.add_argument("--scripted", action="store_true",
                   help="use the scripted reach and place controllers instead of trained policies")
    p.add_argument("--reach-checkpoint", default=None, metavar="PATH",
                   help="reach policy (default: the shipped hrl/assets/reach.pt)")
    p.add_argument("--place-checkpoint", default=None, metavar="PATH",
                   help="place policy (default: the shipped hrl/assets/place.pt)")
    p.add_argument("--json", default=None, metavar="FILE", help="also write the results as JSON to FILE")


def main(args: argparse.Namespace) -> int:
    from hrl.cli import UserError

    if args.manager not in MANAGERS:
        raise UserError(f"unknown manager {args.manager!r}; choose one of {', '.join(MANAGERS)}")
    if args.episodes < 1:
        raise UserError("--episodes must be at least 1")
    from hrl.defaults import load_options, resolve_checkpoint

    reach_ck = resolve_checkpoint("reach", args.reach_checkpoint, args.scripted)
    place_ck = resolve_checkpoint("place", args.place_checkpoint, args.scripted)
    import envs
    from hrl.episode import run_episode
    from hrl.managers import FixedManager
    from hrl.metrics import format_table, summarize
    from hrl.progress import progress

    env = envs.make("pick_place", seed=args.seed, object=args.object)
    options = load_options(reach_ck, place_ck)
    print(f"options: reach={reach_ck or 'scripted'}, place={place_ck or 'scripted'}")
    manager = FixedManager(len(options))
    results = []
    t0 = time.perf_counter()
    with progress(total=args.episodes, desc=f"run --manager {args.manager}", unit="ep") as bar:
        for i in range(args.episodes):
            results.append(run_episode(env, manager, options, seed=args.seed + i))
            placed = sum(r.object_placed for r in results) / len(results)
            bar.set_postfix(placed=f"{placed:.0%}")
            bar.update(1)
    summary = summarize(args.manager, args.seed, results, time.perf_counter() - t0)
    print(format_table([summary]))
    if args.json:
        write_text_atomic(args.json, json.dumps(summary, indent=2))
        print(f"wrote {args.json}")
    return 0
