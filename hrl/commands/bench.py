"""Benchmarks, each reported as a ratio to plain robosuite stepping measured in the same run.

  sim    robosuite env.step (reference), our fast env, the physics limit (raw mj_step), vector envs
  train  reference, our env, SAC updates/s, end-to-end SAC training steps/s for several
         update-frequency / thread / overlap variants (`hrl.bench.TRAIN_VARIANTS`)
  update the reach recipe's SAC update: ms, GFLOP (torch's counter) and the share of this machine's
         matrix-multiply rate it reaches, per torch thread count,
         in float32 and with bfloat16 products
  manager PPO iterations of the pick_place manager recipe, its envs in this process and in one worker
         per core
  eval   the fixed pipeline (`hrl run`) and the reach evaluation (`hrl eval-option`), in this process and
         in one worker per core
"""

from __future__ import annotations

import argparse
import json

from hrl.atomic import write_text_atomic

NAME = "bench"
HELP = "benchmark simulation or training speed as ratios to plain robosuite (same run)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("what", choices=("sim", "train", "update", "manager", "eval"), help="which benchmark")
    p.add_argument("--steps", type=int, default=None, help="control steps per measurement (update: SAC updates; manager: PPO iterations)")
    p.add_argument("--variants", default=None, metavar="A,B",
                   help="train only: comma-separated training variants (default all; see hrl.bench.TRAIN_VARIANTS)")
    p.add_argument("--episodes", type=int, default=40, help="eval only: episodes per measurement (default 40)")
    p.add_argument("--workers", type=int, default=0, help="eval and manager: worker processes (default 0: one per core)")
    p.add_argument("--json", default=None, metavar="FILE", help="also write the figures as JSON")


def main(args: argparse.Namespace) -> int:
    from hrl.bench import bench_eval, bench_manager, bench_sim, bench_train, bench_update

    if args.what == "update":
        res = bench_update(**({"updates": args.steps} if args.steps else {}))
    elif args.what == "manager":
        res = bench_manager(**({"iterations": args.steps} if args.steps else {}), workers=args.workers)
    elif args.what == "eval":
        res = bench_eval(args.episodes, workers=args.workers)
    elif args.what == "sim":
        res = bench_sim(**({"steps": args.steps} if args.steps else {}))
    else:
        kw: dict = {"steps": args.steps} if args.steps else {}
        if args.variants:
            kw["variants"] = tuple(v.strip() for v in args.variants.split(",") if v.strip())
        res = bench_train(**kw)
    for k, v in res.items():
        if isinstance(v, dict):
            print(f"{k:>38}: " + "  ".join(f"{n}: {_fmt(x)}" for n, x in v.items()))
        elif isinstance(v, float):
            print(f"{k:>38}: {v:.2f}")
        else:
            print(f"{k:>38}: {v}")
    if args.json:
        write_text_atomic(args.json, json.dumps(res, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


def _fmt(x: object) -> str:
    """2 decimals for numbers, `k=v` pairs for a dict (a variant's settings), str otherwise."""
    if isinstance(x, float):
        return f"{x:.2f}"
    if isinstance(x, dict):
        return "(" + ", ".join(f"{k}={_fmt(v)}" for k, v in x.items()) + ")"
    return str(x)
