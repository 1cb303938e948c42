"""The learned manager's validation during PPO training: a greedy evaluation every few iterations, the best
checkpoint kept as `best.pt`, an early stop, and an entropy floor (`hrl.train.manager_ppo`).

PPO over (option, object) choices can collapse: the sort manager placed all four objects in about 90% of its
training episodes at 13-16 minutes and in 30-45% by 25 (docs/SORT.md). What it ends on is then worse than what it
passed through. So every `eval_every` iterations the current policy runs `eval_episodes` greedy episodes on fixed
validation seeds, in an env copy of its own (the training envs, their RNG and the policy's are not touched);
`Eval/placed` and `Eval/best` go to TensorBoard, a new best is saved as `best.pt` with `best.json` beside it, and
after `patience` evaluations without one the run stops.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np

from hrl.atomic import write_text_atomic

#: The entropy coefficient moves by this factor per iteration while the entropy is below (above) the floor ...
ENTROPY_STEP: float = 1.5
#: ... and stays between the configured coefficient and this multiple of it.
ENTROPY_MAX_FACTOR: float = 10.0


@dataclass(frozen=True)
class EvalEpisodes:
    """A share of one validation evaluation, run in a `CopyWorkers` process: the greedy manager with the policy
    weights `weights` (a state dict) and checkpoint metadata `meta` over `seeds`, on an evaluation copy
    `make_copy(index)` built once per worker. Returns each episode's strict success, in the order of `seeds`."""

    make_copy: Callable[[int], tuple[Any, Sequence[Any]]]
    index: int
    seeds: tuple[int, ...]
    max_decisions: int
    weights: dict[str, Any]
    meta: dict[str, Any]

    def __call__(self, context: dict[str, Any]) -> list[bool]:
        from hrl.episode import run_episode
        from hrl.managers.learned import LearnedManager, build_actor

        if "validation_copy" not in context:
            context["validation_copy"] = self.make_copy(self.index)
        env, options = context["validation_copy"]
        actor = build_actor(self.meta)
        actor.load_state_dict(self.weights)
        manager = LearnedManager.from_policy(actor, self.meta)
        return [bool(run_episode(env, manager, options, seed=s, max_decisions=self.max_decisions).object_placed)
                for s in self.seeds]


class EarlyStop(Exception):
    """`patience` evaluations in a row without a new best."""


class Validation:
    """Greedy evaluations of the training policy; `best.json` keeps the best one across resumes.

    Args:
        cfg: the `TrainManagerConfig` (eval_every, eval_episodes, eval_seed, patience, env.max_decisions).
        make_copy: the copy factory of the training envs; copy `cfg.num_envs` (one past the training copies) is the
            evaluation env.
        run_dir: where best.pt and best.json go.
    """

    def __init__(self, cfg: Any, make_copy: Callable[[int], tuple[Any, Sequence[Any]]], run_dir: Path,
                 workers: Any = None) -> None:
        self.cfg, self.run_dir, self.make_copy = cfg, Path(run_dir), make_copy
        #: the training's `CopyWorkers`: the episodes run there, split over its workers; None: in this process
        self.workers = workers
        self.env, self.options = make_copy(cfg.num_envs) if workers is None else (None, None)
        path = self.run_dir / "best.json"
        self.best: Optional[dict[str, Any]] = json.loads(path.read_text()) if path.is_file() else None
        self.stopped = False

    def due(self, it: int) -> bool:
        return self.cfg.eval_every > 0 and (it + 1) % self.cfg.eval_every == 0

    def evaluate(self, runner: Any) -> float:
        """The greedy policy's success rate (the task's strict criterion) on the validation episodes."""
        from hrl.episode import run_episode
        from hrl.managers.learned import LearnedManager

        seeds = [self.cfg.eval_seed + e for e in range(self.cfg.eval_episodes)]
        if self.workers is not None:  # an episode depends on its seed alone: the same hits as in this process
            weights = {k: v.detach().clone() for k, v in runner.alg.get_policy().state_dict().items()}
            n = self.workers.num_workers
            parts = self.workers.call([EvalEpisodes(self.make_copy, self.cfg.num_envs, tuple(seeds[w::n]),
                                                    self.cfg.env.max_decisions, weights, dict(runner.meta))
                                       for w in range(n)])
            hits = [parts[e % n][e // n] for e in range(len(seeds))]
            return float(np.mean(hits))
        manager = LearnedManager.from_policy(runner.alg.get_policy(), runner.meta)  # puts the actor in eval mode
        try:
            hits = [run_episode(self.env, manager, self.options, seed=seed,
                                max_decisions=self.cfg.env.max_decisions).object_placed for seed in seeds]
        finally:
            runner.alg.train_mode()
        return float(np.mean(hits))

    def __call__(self, it: int, runner: Any) -> None:
        """After iteration `it`: evaluate when due, keep a new best, stop after `patience` without one."""
        if not self.due(it):
            return
        rate = self.evaluate(runner)
        writer = runner.logger.writer
        # a tie goes to the newer checkpoint: on a flat validation curve it has trained longer on the same rate
        new = self.best is None or rate >= self.best["placed"]
        if new:
            runner.save(str(self.run_dir / "best.pt"), infos={"eval": {"iteration": it, "placed": rate}})
            history = [] if self.best is None else self.best.get("history", [])  # every evaluation, not only since
            self.best = {"iteration": it, "placed": rate, "checkpoint": "best.pt", "since": 0,
                         "episodes": self.cfg.eval_episodes, "first_seed": self.cfg.eval_seed, "history": history}
        else:
            self.best["since"] = int(self.best.get("since", 0)) + 1
        self.best.setdefault("history", []).append([it, rate])
        write_text_atomic(self.run_dir / "best.json", json.dumps(self.best, indent=2))
        if writer is not None:
            writer.add_scalar("Eval/placed", rate, it)
            writer.add_scalar("Eval/best", self.best["placed"], it)
        if stopped_early(self.best, self.cfg.patience):
            self.stopped = True
            raise EarlyStop(f"no new best in {self.cfg.patience} evaluations (best {self.best['placed']:.1%} at "
                            f"iteration {self.best['iteration']})")


def stopped_early(best: dict[str, Any], patience: int) -> bool:
    """Whether a run whose best.json is `best` has had `patience` evaluations in a row without a new best (0: never)."""
    return bool(patience) and int(best.get("since", 0)) >= patience


def entropy_floor(runner: Any, cfg: Any, it: int) -> None:
    """Raise PPO's entropy coefficient while the policy's mean entropy is below `cfg.entropy_floor`, lower it back
    (never below `cfg.entropy_coef`) once above; logged as `Train/entropy_coef`."""
    if cfg.entropy_floor <= 0:
        return
    entropy = float(runner.logger.last_loss.get("entropy", cfg.entropy_floor))
    alg = runner.alg
    if entropy < cfg.entropy_floor:
        alg.entropy_coef = min(alg.entropy_coef * ENTROPY_STEP, cfg.entropy_coef * ENTROPY_MAX_FACTOR)
    else:
        alg.entropy_coef = max(alg.entropy_coef / ENTROPY_STEP, cfg.entropy_coef)
    if runner.logger.writer is not None:
        runner.logger.writer.add_scalar("Train/entropy_coef", alg.entropy_coef, it)
