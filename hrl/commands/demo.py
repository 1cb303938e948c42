"""Run scripted pick-and-place episodes (no training needed) and print what each option did."""

from __future__ import annotations

import argparse

NAME = "demo"
HELP = "run scripted reach-grasp-place-release episodes and print each option's outcome"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--episodes", type=int, default=3, help="number of episodes (default 3)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode; episode i uses seed+i")
    p.add_argument("--object", default=None, help="fix the object: milk, bread, cereal or can (default: random)")


def main(args: argparse.Namespace) -> int:
    import envs
    from hrl.episode import run_episode
    from hrl.managers import FixedManager
    from hrl.stack import build_options

    env = envs.make("pick_place", seed=args.seed, object=args.object)
    options = build_options()
    placed = 0
    for i in range(args.episodes):
        res = run_episode(env, FixedManager(), options, seed=args.seed + i)
        placed += res.object_placed
        print(f"episode {i} (seed {args.seed + i}): {res.object} -> bin {res.target_bin}")
        for name, first, last, reason in res.timeline():
            print(f"  {name:<8} steps {first:>4}-{last:<4} {reason}")
        print(f"  placed (in its quarter, out of the hand, at rest): {'yes' if res.object_placed else 'no'}  "
              f"({res.steps} steps, return {res.ret:.2f})")
    print(f"{placed}/{args.episodes} episodes placed the object in its bin")
    return 0
