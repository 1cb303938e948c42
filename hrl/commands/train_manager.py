"""Train the learned manager: PPO (rsl-rl) choosing among reach, grasp, place and release, one option per decision.

Each decision runs the chosen option to its end in a robosuite pick_place env (about 1 s of CPU per episode), so
keep --num-envs and --iterations small on a laptop. The run folder gets checkpoints (model_<iteration>.pt, written
atomically), TensorBoard logs (`tensorboard --logdir DIR`), rsl-rl's console log (rsl_rl.log) and config.json.
Use the result with `hrl run --manager learned --manager-checkpoint DIR/best.pt` (the best of its greedy
evaluations on validation seeds; DIR/model_<iteration>.pt is where training ended).

With no flags, a task trains with its manager recipe (hrl/recipes/manager*.json): what trained the manager that
ships with it. Each flag overrides one setting of the recipe.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Optional

NAME = "train-manager"
HELP = "train the learned manager over the options with PPO (rsl-rl); checkpoints and TensorBoard in --run-dir"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--task", default="pick_place",
                   help="the task (envs.tasks): pick_place (default), or sort (all four objects), sort_can_bread, "
                        "sort_cereal_milk: the manager then chooses (option, object) pairs, e.g. reach@can")
    p.add_argument("--iterations", type=int, default=None,
                   help="PPO iterations at most (with --resume: this many more; default: the task's recipe, 40 for "
                        "pick_place, 90 for sort)")
    p.add_argument("--num-envs", type=int, default=None, help="envs stepped in turn (default: the task's recipe, 4)")
    p.add_argument("--steps-per-env", type=int, default=None,
                   help="decisions per env per iteration (one decision runs one whole option; default: the task's "
                        "recipe, 16 for pick_place, 4 for sort)")
    p.add_argument("--seed", type=int, default=0, help="seed of the envs and the network (default 0)")
    p.add_argument("--run-dir", default="logs/train-manager", metavar="DIR",
                   help="where checkpoints, TensorBoard logs and config.json go (default logs/train-manager)")
    p.add_argument("--resume", action="store_true", help="continue from the newest checkpoint in --run-dir")
    p.add_argument("--scripted", action="store_true",
                   help="use the scripted reach and place controllers (also the fallback, with a note, for an option "
                        "with no checkpoint given and none shipped in hrl/assets)")
    p.add_argument("--reach-checkpoint", default=None, metavar="PATH",
                   help="reach policy (default: the shipped hrl/assets/reach.pt, else scripted)")
    p.add_argument("--reach-recovery-checkpoint", default=None, metavar="PATH",
                   help="reach policy for a reach that starts away from home, as `hrl run` uses it (default: the "
                        "shipped hrl/assets/reach_recovery.pt unless --reach-checkpoint or --scripted is given; "
                        "'none': the reach policy for every reach)")
    p.add_argument("--place-checkpoint", default=None, metavar="PATH",
                   help="place policy (default: the shipped hrl/assets/place.pt, else scripted)")
    p.add_argument("--object", default=None, help="fix the object: milk, bread, cereal or can (default: random)")
    p.add_argument("--max-decisions", type=int, default=None,
                   help="decisions per episode before a time-out (default 10; 3 per object in a multi-object task, where each "
                        "decision is a whole pick_place)")
    p.add_argument("--step-cost", type=float, default=None,
                   help="reward cost per low-level control step (default 0.001; 0.0002 in a multi-object task, whose "
                        "episodes run about 1,400 steps)")
    p.add_argument("--mask-invalid", action=argparse.BooleanOptionalAction, default=True,
                   help="mask options that cannot start out of the policy (default on); with --no-mask-invalid they "
                        "may be chosen and fail at once with a small penalty")
    p.add_argument("--perturb", action="append", default=None, metavar="KIND:P",
                   help="train under a perturbation: drop:P or miss:P (P in [0, 1]); may be given once per kind "
                        "(default: the task's recipe, drop:0.3 for pick_place; none: no perturbation)")
    p.add_argument("--eval-every", type=int, default=None, metavar="N",
                   help="greedy validation evaluation every N iterations, kept as best.pt when it is the best so far "
                        "(Eval/placed in TensorBoard; 0: none; default: the task's recipe, 5 for pick_place, 10 for sort)")
    p.add_argument("--eval-episodes", type=int, default=None,
                   help="episodes per evaluation (validation seeds; default: the task's recipe, 50)")
    p.add_argument("--patience", type=int, default=None,
                   help="stop after this many evaluations without a new best (0: never; default: the task's recipe, "
                        "6 for pick_place, 3 for sort)")
    p.add_argument("--workers", type=int, default=0, metavar="N",
                   help="processes that step the --num-envs envs at once (default 0: one per core; 1: in this "
                        "process); the same episodes and the same manager for any N")
    p.add_argument("--entropy-floor", type=float, default=None, metavar="NATS",
                   help="raise the entropy coefficient while the policy's mean entropy is below this (0: off; "
                        "default: the task's recipe, off for pick_place, 0.3 for sort)")


def main(args: argparse.Namespace) -> int:
    from hrl import api
    from hrl.defaults import resolve_recovery

    reach_ck = _option_checkpoint("reach", args.reach_checkpoint, args.scripted)
    place_ck = _option_checkpoint("place", args.place_checkpoint, args.scripted)
    # a reach that fell back to the scripted reacher (none shipped) counts as scripted here
    recovery_ck = resolve_recovery(args.reach_recovery_checkpoint, args.reach_checkpoint, reach_ck is None)
    print(f"options: reach={reach_ck or 'scripted'}"
          + (f" (away from home: {recovery_ck})" if recovery_ck is not None else "")
          + f", place={place_ck or 'scripted'}")
    res = api.train_manager(args.task, run_dir=args.run_dir, iterations=args.iterations, num_envs=args.num_envs,
                            steps_per_env=args.steps_per_env, seed=args.seed, resume=args.resume, object=args.object,
                            perturb=args.perturb, reach_checkpoint=reach_ck, place_checkpoint=place_ck,
                            reach_recovery_checkpoint=recovery_ck, max_decisions=args.max_decisions,
                            step_cost=args.step_cost, mask_invalid=args.mask_invalid, eval_every=args.eval_every,
                            eval_episodes=args.eval_episodes, patience=args.patience, entropy_floor=args.entropy_floor,
                            workers=args.workers)
    placed = "n/a (no episode finished)" if math.isnan(res.placed_rate) else f"{res.placed_rate:.0%}"
    print(f"trained {res.iterations} iterations in {res.run_dir} ({res.wall_s:.0f} s this call, {res.episodes} episodes)")
    print(f"training episodes placed (last 100, stochastic policy): {placed}")
    print(f"checkpoint: {res.checkpoint}" + (" (stopped early: no new best)" if res.stopped_early else ""))
    if res.best is not None:
        print(f"best:       {res.run_dir / 'best.pt'} (validation placed {res.best['placed']:.0%} of "
              f"{res.best['episodes']} greedy episodes, iteration {res.best['iteration'] + 1})")
    same = " ".join(
        [f"--reach-checkpoint {reach_ck}" if reach_ck else "",
         f"--reach-recovery-checkpoint {args.reach_recovery_checkpoint}" if args.reach_recovery_checkpoint else "",
         f"--place-checkpoint {place_ck}" if place_ck else "",
         "--scripted" if reach_ck is None and place_ck is None else ""]
    ).strip()
    task_flag = f" --task {args.task}" if args.task != "pick_place" else ""
    chosen = res.run_dir / "best.pt" if res.best is not None else res.checkpoint
    print(f"evaluate:   hrl run{task_flag} --manager learned --manager-checkpoint {chosen} {same}".rstrip())
    return 0


def _option_checkpoint(option: str, given: Optional[str], scripted: bool) -> Optional[Path]:
    """The given or shipped checkpoint of `option`; None (scripted) with a note when there is neither."""
    from hrl.defaults import resolve_checkpoint

    if given is None and not scripted:
        try:
            return resolve_checkpoint(option, None, False)
        except FileNotFoundError:
            print(f"train-manager: no trained {option} checkpoint given and none shipped in hrl/assets; using the "
                  f"scripted {option} controller (pass --scripted to say so, or --{option}-checkpoint PATH)",
                  file=sys.stderr)
            return None
    return resolve_checkpoint(option, given, scripted)  # a given path that does not exist is an error
