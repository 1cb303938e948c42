"""Train the learned manager: PPO (rsl-rl) choosing among reach, grasp, place and release, one option per decision.

Each decision runs the chosen option to its end in a robosuite pick_place env (about 1 s of CPU per episode), so
keep --num-envs and --iterations small on a laptop. The run folder gets checkpoints (model_<iteration>.pt, written
atomically), TensorBoard logs (`tensorboard --logdir DIR`), rsl-rl's console log (rsl_rl.log) and config.json.
Use the result with `hrl run --manager learned --manager-checkpoint DIR/model_<iteration>.pt`.
"""

from __future__ import annotations

import argparse
import math
import sys

NAME = "train-manager"
HELP = "train the learned manager over the options with PPO (rsl-rl); checkpoints and TensorBoard in --run-dir"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--iterations", type=int, default=50, help="PPO iterations (with --resume: this many more; default 50)")
    p.add_argument("--num-envs", type=int, default=2, help="pick_place envs stepped in turn (default 2)")
    p.add_argument("--steps-per-env", type=int, default=16,
                   help="decisions per env per iteration (default 16; one decision runs one whole option)")
    p.add_argument("--seed", type=int, default=0, help="seed of the envs and the network (default 0)")
    p.add_argument("--run-dir", default="logs/train-manager", metavar="DIR",
                   help="where checkpoints, TensorBoard logs and config.json go (default logs/train-manager)")
    p.add_argument("--resume", action="store_true", help="continue from the newest checkpoint in --run-dir")
    p.add_argument("--scripted", action="store_true",
                   help="use the scripted reach and place controllers (the default while no trained option checkpoints exist)")
    p.add_argument("--object", default=None, help="fix the object: milk, bread, cereal or can (default: random)")
    p.add_argument("--max-decisions", type=int, default=10, help="decisions per episode before a time-out (default 10)")
    p.add_argument("--mask-invalid", action=argparse.BooleanOptionalAction, default=True,
                   help="mask options that cannot start out of the policy (default on); with --no-mask-invalid they "
                        "may be chosen and fail at once with a small penalty")
    p.add_argument("--perturb", action="append", default=None, metavar="KIND:P",
                   help="train under a perturbation: drop:P or miss:P (P in [0, 1]); may be given once per kind")


def main(args: argparse.Namespace) -> int:
    from hrl.cli import UserError
    from hrl.managers.learned import TrainManagerConfig, train_manager
    from hrl.managers.option_env import ManagerEnvConfig
    from hrl.perturb import parse_perturbs

    if args.iterations < 1 or args.num_envs < 1 or args.steps_per_env < 1:
        raise UserError("--iterations, --num-envs and --steps-per-env must each be at least 1")
    if args.max_decisions < 1:
        raise UserError("--max-decisions must be at least 1")
    perturb = tuple(str(p) for p in parse_perturbs(args.perturb))  # a bad value is a ValueError with the valid forms
    if not args.scripted:
        print("train-manager: no trained reach/place option checkpoints exist yet; using the scripted controllers "
              "(pass --scripted to say so and silence this note)", file=sys.stderr)

    cfg = TrainManagerConfig(
        iterations=args.iterations, num_envs=args.num_envs, num_steps_per_env=args.steps_per_env, seed=args.seed,
        run_dir=args.run_dir, resume=args.resume, object=args.object, perturb=perturb,
        env=ManagerEnvConfig(max_decisions=args.max_decisions, mask_invalid=args.mask_invalid),
        num_mini_batches=min(4, args.num_envs * args.steps_per_env),
    )
    res = train_manager(cfg)
    placed = "n/a (no episode finished)" if math.isnan(res.placed_rate) else f"{res.placed_rate:.0%}"
    print(f"trained {res.iterations} iterations in {res.run_dir} ({res.wall_s:.0f} s this call, {res.episodes} episodes)")
    print(f"training episodes placed (last 100, stochastic policy): {placed}")
    print(f"checkpoint: {res.checkpoint}")
    print(f"evaluate:   hrl run --manager learned --manager-checkpoint {res.checkpoint} --scripted")
    return 0
