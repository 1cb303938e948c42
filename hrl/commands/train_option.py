"""Train the reach or place option with SAC (Algorithm 1).

With no flags, each option trains the packaged recipe behind its shipped policy ("default"); --recipe
picks another, and --config FILE overrides single keys of it. Recipes and what each adds to the paper:

{recipes}

Progress shows env steps/s, the success rate of the last 20 episodes (Eq. 20 for reach, Eq. 21 for
place) and their mean return. TensorBoard scalars (charts/, losses/, perf/) and checkpoints go to
the run folder; --resume continues from its newest checkpoint (weights, optimizers, replay buffer,
counters, RNG state). A NaN loss stops the run and keeps the last good checkpoint.
"""

from __future__ import annotations

import argparse

NAME = "train-option"
HELP = "train the reach or place option with SAC; resumable, with TensorBoard and checkpoints"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("option", help="which option: reach or place")
    p.add_argument("--steps", type=int, default=None, help="total env steps (default: the recipe's)")
    p.add_argument("--seed", type=int, default=0, help="seed of the run (default 0)")
    p.add_argument("--run-dir", default=None, help="run folder (default logs/<option>/seed<S>)")
    p.add_argument("--resume", action="store_true", help="continue from the newest checkpoint in the run folder")
    p.add_argument("--recipe", default="default", metavar="NAME",
                   help="packaged recipe: default (the shipped policy's), paper (plain SAC on Eq. 12-18, nothing "
                        "added) or, for reach, recovery (fine-tunes --init-from on after-drop re-reaches); see above")
    p.add_argument("--config", default=None, metavar="FILE",
                   help='JSON with {"train": {...TrainConfig...}, "sac": {...SACConfig...}} overriding single keys of '
                        "the recipe")
    p.add_argument("--reach-checkpoint", default=None, metavar="PATH",
                   help="place: trained reach policy that produces the start states; reach with after_drop: the "
                        "first reach before the grasp and the drop (default: scripted reacher)")
    p.add_argument("--place-checkpoint", default=None, metavar="PATH",
                   help="reach with after_drop (the recovery recipe): the place policy whose carry is interrupted "
                        "(default: the scripted place)")
    p.add_argument("--without-object", action="store_true",
                   help="place: the paper's variant, train from the reached state without grasping the object")
    p.add_argument("--success-bonus", type=float, default=None,
                   help="reward added on the step that meets Eq. 20/21 (default 0: the paper's reward)")
    p.add_argument("--init-from", default=None, metavar="CKPT",
                   help="start from another run's ckpt_*.pt (its agent and demonstrations, a fresh replay buffer): "
                        "fine-tuning")
    p.add_argument("--object", default=None, help="fix the object (default: random per episode)")
    p.add_argument("--num-envs", type=int, default=None, help="envs stepped in parallel worker processes (default 1)")
    p.add_argument("--task", default=None, metavar="TASK",
                   help="train on this task's env (default: the option's own, reach or place on robosuite's "
                        "PickPlace; lift_reach: a reach on robosuite's Lift table)")
    p.add_argument("--start-pool", default=None, metavar="FILE",
                   help="start every episode from a state of this pool (`hrl record-starts`), drawn by its seed: "
                        "e.g. --task sort_reach with the sort pipeline's reaches among the other objects (fine-tune "
                        "with --init-from)")
    p.add_argument("--snapshot-every", type=int, default=None, metavar="STEPS",
                   help="also keep the policy every STEPS env steps (a multiple of the recipe's checkpoint_every, "
                        "10000) as RUN_DIR/snapshots/policy_<step>.pt, to choose among on validation episodes "
                        "(default 0: only the last, policy.pt)")
    p.add_argument("--select-from", type=int, default=None, metavar="STEP",
                   help="ship as policy.pt the best of the snapshots from STEP on, each evaluated on the same "
                        "--select-episodes validation episodes (needs --snapshot-every; 0: the last policy; default: "
                        "the recipe's)")
    p.add_argument("--select-episodes", type=int, default=None, metavar="N",
                   help="with --select-from: validation episodes per snapshot (default: the recipe's, else 300)")
    p.add_argument("--collector", choices=("serial", "async"), default=None,
                   help="default: the recipe's (async for the reach recipe, serial for the others). serial: step "
                        "and update in turn, deterministic, resumes bit for bit; async: a collector process steps "
                        "the env with the newest weights while this one updates, the same updates per env step "
                        "(about 1.25x faster on 2 cores, the same success on two training seeds; "
                        "docs/PERFORMANCE.md)")


def resolve(args: argparse.Namespace):
    """TrainConfig and SACConfig from the file, then the flags."""
    from hrl.dataclass_io import read_json
    from hrl.errors import ConfigError
    from hrl.sac import SACConfig
    from hrl.train.config import TrainConfig

    from hrl import recipes

    recipe = recipes.load(args.option, args.recipe) if args.option in ("reach", "place") else None
    train_d: dict = dict(recipe.train) if recipe else {}
    sac_d: dict = dict(recipe.sac) if recipe else {}
    if args.config:
        d = read_json(args.config)
        if not isinstance(d, dict):
            raise ConfigError(f"{args.config}: expected a JSON object {{\"train\": {{...}}, \"sac\": {{...}}}}, "
                              f"got {type(d).__name__}")
        unknown = sorted(set(d) - {"train", "sac"})
        if unknown:
            raise ConfigError(f"{args.config}: unknown top-level keys {unknown}; use 'train' and 'sac'")
        for part in ("train", "sac"):
            if not isinstance(d.get(part, {}), dict):
                raise ConfigError(f"{args.config}: {part!r} must be an object of settings, got {d[part]!r}")
        train_d.update(d.get("train", {}))
        sac_d.update(d.get("sac", {}))
    train_d["option"] = args.option
    train_d["seed"] = args.seed
    train_d["recipe"] = args.recipe
    for key, val in (("steps", args.steps), ("reach_checkpoint", args.reach_checkpoint),
                     ("success_bonus", args.success_bonus), ("object", args.object),
                     ("num_envs", args.num_envs), ("init_from", args.init_from),
                     ("place_checkpoint", args.place_checkpoint), ("collector", args.collector),
                     ("task", args.task), ("start_pool", args.start_pool),
                     ("snapshot_every", args.snapshot_every), ("select_from", args.select_from),
                     ("select_episodes", args.select_episodes)):
        if val is not None:
            train_d[key] = val
    if args.without_object:
        train_d["place_with_object"] = False
    sac_d.setdefault("seed", args.seed)
    source = args.config or "flags"
    tc = TrainConfig.from_dict(train_d, source=source)
    if tc.option == "place" and tc.reach_checkpoint is None and args.recipe == "default" and tc.start_pool is None:
        from hrl.defaults import SHIPPED

        if SHIPPED["reach"].is_file():  # Algorithm 1: place starts where the trained reach and the grasp leave
            tc = TrainConfig.from_dict(dict(tc.to_dict(), reach_checkpoint=str(SHIPPED["reach"])))
    missing = [k for k in (recipe.needs if recipe else ()) if not getattr(tc, k)]
    if missing:
        flags = ", ".join("--" + k.replace("_", "-") for k in missing)
        raise ConfigError(f"the {args.option} recipe {args.recipe!r} needs {flags} (e.g. --init-from "
                          f"logs/reach/seed0/ckpt_000270000.pt, a training checkpoint of the reach it fine-tunes)")
    # The replay buffer is preallocated at buffer_size but only the pages it fills cost memory.
    return tc, SACConfig.from_dict(sac_d, source=source)


def main(args: argparse.Namespace) -> int:
    from hrl.train.sac_trainer import train

    from hrl.recipes import beyond_paper

    tc, sc = resolve(args)
    run_dir = args.run_dir or f"logs/{tc.task or tc.option}/seed{tc.seed}"
    added = beyond_paper(tc.to_dict(), sc.to_dict())
    print(f"training {tc.option} (recipe {tc.recipe}) for {tc.steps} env steps into {run_dir} "
          f"(tensorboard --logdir {run_dir})")
    print("beyond the paper's plain SAC: " + ("; ".join(added) if added else "nothing"))
    return train(tc, sc, run_dir, resume=args.resume)
