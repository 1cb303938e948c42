"""Evaluate a trained option with its deterministic policy.

reach: success by Eq. 20. place: success by Eq. 21, the object in its bin after release (the strict
criterion) and how often the object was dropped. Both: mean episode length and steps/s, overall and
per object, and the failed episodes by reset seed (JSON `failures`), for replaying one with
`--seed <seed - 1e9> --episodes 1 --log-mcap DIR` or breaking them down with
`scripts/diagnose_reach.py`.
"""

from __future__ import annotations

import argparse
import json

from hrl.atomic import write_text_atomic

NAME = "eval-option"
HELP = "evaluate a trained reach or place option (Eq. 20 / Eq. 21 / object in bin)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("option", help="which option: reach or place")
    p.add_argument("--checkpoint", default=None, metavar="PATH",
                   help="option checkpoint; 'scripted' evaluates the scripted controller")
    p.add_argument("--episodes", type=int, default=100, help="number of episodes (default 100)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0)")
    p.add_argument("--reach-checkpoint", default=None, metavar="PATH",
                   help="place: reach policy producing the start states; reach with --after-drop: the first reach "
                        "before the grasp and the drop, as `hrl run` makes it with the shipped reach (default: "
                        "scripted reacher)")
    p.add_argument("--after-drop", type=float, default=0.0, metavar="P",
                   help="reach: start this fraction of the episodes where a drop during place leaves the arm and "
                        "the object (the re-reach of `hrl run --perturb drop`; 1 = all; default 0: from home)")
    p.add_argument("--place-checkpoint", default=None, metavar="PATH",
                   help="reach with --after-drop: the place policy that carries the object until the drop "
                        "(default: the scripted place)")
    p.add_argument("--object", default=None, help="fix the object (default: random per episode)")
    p.add_argument("--num-envs", type=int, default=None, metavar="N",
                   help="run the episodes in N worker processes, each with its own env and policy; the same results "
                        "as 1 (default: one per core)")
    p.add_argument("--task", default=None, metavar="TASK",
                   help="evaluate on this task's env (default: the option's own, reach or place on PickPlace; "
                        "lift_reach: a reach on robosuite's Lift table)")
    p.add_argument("--start-pool", default=None, metavar="FILE",
                   help="start episode i from state i of this pool (`hrl record-starts`; --episodes N of an N-state "
                        "pool runs each once): e.g. --task sort_reach with the sort pipeline's reaches among the other "
                        "objects. knocked_over_rate counts episodes that leave a standing object toppled")
    p.add_argument("--guards-of", default=None, metavar="TASK",
                   help="run the option as TASK's pipeline runs it, behind that task's guards, and count how often "
                        "they hand over: --guards-of pick_place finishes a reach (place) that has stalled with the "
                        "scripted reach (place), as `hrl run` does (default: the trained policy alone, Table 1)")
    p.add_argument("--json", default=None, metavar="FILE", help="also write the results as JSON")
    p.add_argument("--log-mcap", default=None, metavar="DIR", help="write each episode as DIR/ep_NNNNNN.mcap")


def main(args: argparse.Namespace) -> int:
    from hrl import api
    from hrl.cli import UserError

    if args.checkpoint is None:
        raise UserError("--checkpoint is required (a ckpt_*.pt from `hrl train-option`, or 'scripted')")
    ck = None if args.checkpoint == "scripted" else args.checkpoint
    num_envs = args.num_envs
    if num_envs is None:
        from hrl.parallel import default_workers

        num_envs = default_workers()
    res = api.evaluate_option(args.option, ck, args.episodes, args.seed, reach_checkpoint=args.reach_checkpoint,
                              object=args.object, log_mcap=args.log_mcap, num_envs=num_envs,
                              after_drop=args.after_drop, place_checkpoint=args.place_checkpoint, task=args.task,
                              start_pool=args.start_pool, guards_of=args.guards_of)
    for k, v in res.items():
        if k in ("per_object", "provenance"):  # per object below; provenance in --json
            continue
        if k == "failures":  # one row per failed episode: the count here, the seeds in --json
            print(f"{k:>20}: {len(v)}" + (" (reset seeds in --json)" if v and not args.json else ""))
            continue
        print(f"{k:>20}: {v:.4f}" if isinstance(v, float) else f"{k:>20}: {v}")
    for obj, r in res["per_object"].items():
        rates = "  ".join(f"{k}={v:.3f}" for k, v in r.items() if k.endswith("_rate"))
        print(f"{obj:>20}: {r['episodes']} episodes  {rates}  mean_steps={r['mean_steps']:.1f}")
    if args.json:
        write_text_atomic(args.json, json.dumps(res, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0
