"""Deterministic evaluation of a trained option: Eq. 20 for reach; Eq. 21, object in bin and drops for place."""

from __future__ import annotations

import functools
import time
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np

from hrl.progress import progress
from hrl.train import checkpoint as ckpt
from hrl.train.config import TrainConfig
from hrl.train.sac_trainer import make_option_env

#: Evaluation episodes use seeds far from training's (training uses seed * 1_000_003 + e).
EVAL_SEED_OFFSET = 10**9


class Tally:
    """Outcomes of evaluation episodes, overall and per object; `result` gives the documented JSON keys."""

    def __init__(self, option: str, guarded: bool = False) -> None:
        self.option = option
        #: object, success, steps, dropped, placed, knocked, scripted (a guard handed the option to its scripted
        #: controller: `guards_of`)
        self.rows: list[tuple[str, bool, int, bool, bool, bool, bool]] = []
        #: the evaluation ran the option with a task's guards: the results count the scripted finishes
        self.guarded = guarded
        #: Episodes that failed (reach: not Eq. 20; place: not placed), with their reset seeds, so that
        #: one can be replayed alone: `--seed <seed - EVAL_SEED_OFFSET> --episodes 1 --log-mcap DIR`.
        self.failures: list[dict[str, Any]] = []

    def add(self, obj: str, success: bool, steps: int, dropped: bool = False, placed: bool = False,
            knocked: bool = False, scripted: bool = False, seed: Optional[int] = None) -> None:
        self.rows.append((str(obj), bool(success), int(steps), bool(dropped), bool(placed), bool(knocked),
                          bool(scripted)))
        if not (placed if self.option == "place" else success) and seed is not None:
            self.failures.append({"seed": int(seed), "object": str(obj), "steps": int(steps),
                                  **({"eq21": bool(success), "dropped": bool(dropped)} if self.option == "place" else {})})

    def success_rate(self) -> float:
        return float(np.mean([r[1] for r in self.rows])) if self.rows else 0.0

    def _rates(self, rows: list[tuple[str, bool, int, bool, bool, bool, bool]]) -> dict[str, Any]:
        out: dict[str, Any] = {"episodes": len(rows), "success_rate": float(np.mean([r[1] for r in rows])),
                               "mean_steps": float(np.mean([r[2] for r in rows])),
                               "knocked_over_rate": float(np.mean([r[5] for r in rows]))}
        if self.guarded:
            out["scripted_finish_rate"] = float(np.mean([r[6] for r in rows]))
        if self.option == "place":
            out["object_placed_rate"] = float(np.mean([r[4] for r in rows]))
            out["dropped_rate"] = float(np.mean([r[3] for r in rows]))
        return out

    def result(self, seed: int, wall_s: float) -> dict[str, Any]:
        out: dict[str, Any] = {"option": self.option, "seed": seed, **self._rates(self.rows),
                               "steps_per_s": sum(r[2] for r in self.rows) / wall_s}
        objects = sorted({r[0] for r in self.rows})
        out["per_object"] = {o: self._rates([r for r in self.rows if r[0] == o]) for o in objects}
        out["failures"] = sorted(self.failures, key=lambda f: f["seed"])
        return out


def eval_episode(env: Any, option: str, policy: Callable[[np.ndarray], np.ndarray], reset_seed: int,
                 log_path: Optional[Path] = None, metadata: Optional[dict[str, Any]] = None
                 ) -> tuple[str, bool, int, bool, bool, bool, bool]:
    """One deterministic episode of `policy` from `env.reset(seed=reset_seed)`: (object, success, steps, dropped,
    placed, knocked, scripted), the row `Tally.add` takes. scripted: `policy` is a guard (`guarded`) that handed the
    option to its scripted controller. Place: after Eq. 21 with the object in hand the gripper opens and the
    object falls (`release_outside_episode`), so placed is the strict outcome. knocked: an object of the scene that
    stood at the start (within TOPPLE_DEG of upright) lies toppled at the end, the held one excepted. `log_path`
    writes it as one MCAP option run."""
    import contextlib

    from hrl.mcaplog import EpisodeLogger
    from options.base import Reason
    from options.builtin import release_outside_episode
    from options.runner import OptionResult

    obs, info = env.reset(seed=reset_seed)
    stood = env.unwrapped.objects_standing()
    bind = getattr(policy, "bind", None)
    if bind is not None:  # scripted controllers read the sim of the episode they act in
        bind(env.unwrapped)
    n, terminated, truncated, lost, ret = 0, False, False, False, 0.0
    log = (EpisodeLogger(log_path, env, dict(metadata or {}, seed=reset_seed)) if log_path is not None
           else contextlib.nullcontext())
    with log:
        if log_path is not None:
            log.on_option("start", option, 0)
        while not (terminated or truncated):
            action = policy(obs)
            obs, reward, terminated, truncated, info = env.step(action)
            n += 1
            ret += reward
            lost |= option == "place" and not info["object_in_hand"]
            if log_path is not None:
                log.on_step(n, action, obs, reward, info)
        if log_path is not None:
            reason = Reason.SUCCESS if terminated else Reason.TIMEOUT
            log.on_option("end", OptionResult(option, reason, n, ret, obs, info, terminated, truncated), n)
            log.close({"success": bool(terminated), "steps": n, "return": ret})
    fell = stood & ~env.unwrapped.objects_standing()
    if info["object_held"]:
        fell[env.unwrapped.objects.index(str(info["object"]))] = False
    placed = option == "place" and terminated and not lost and release_outside_episode(env.unwrapped)
    scripted = bool(getattr(policy, "handed", False))
    return str(info["object"]), bool(terminated), n, bool(lost), bool(placed), bool(fell.any()), scripted


def _policy(option: str, checkpoint: Optional[str | Path]) -> Callable[[np.ndarray], np.ndarray]:
    """The checkpoint's deterministic policy, or the scripted controller (None)."""
    if checkpoint is None:
        from options import ScriptedPlace, ScriptedReach

        return ScriptedReach() if option == "reach" else ScriptedPlace()
    return ckpt.load_policy(checkpoint, option)


def guarded(option: str, policy: Callable[[np.ndarray], np.ndarray], task: str) -> Callable[[np.ndarray], np.ndarray]:
    """`policy` as `task`'s pipeline runs the option: behind the guards the option puts in front of it there
    (`options.builtin.ReachOption.guards`, `PlaceOption.guards`; pick_place: the scripted finish of a reach or a place
    that has stalled), or `policy` itself where the task has none. The guard's `handed` says whether it handed over."""
    from envs.tasks import get_task
    from options.builtin import PlaceOption, ReachOption

    opt = ReachOption(policy) if option == "reach" else PlaceOption(policy)
    return opt.guards(get_task(task)) or policy


class EvalSession:
    """One process's env and policy for the evaluation `cfg` (picklable: `hrl.parallel` workers build one each);
    `session(i)` runs episode i (reset seed EVAL_SEED_OFFSET + seed + i) and returns its `Tally` row."""

    def __init__(self, cfg: TrainConfig, checkpoint: Optional[str | Path], log_mcap: Optional[str | Path] = None,
                 metadata: Optional[dict[str, Any]] = None, guards_of: Optional[str] = None) -> None:
        self.cfg, self.log_mcap, self.metadata = cfg, log_mcap, metadata
        self.policy = _policy(cfg.option, checkpoint)  # before the env: a bad file fails at once
        if guards_of is not None:
            self.policy = guarded(cfg.option, self.policy, guards_of)
        self.env = make_option_env(cfg)

    def __call__(self, i: int) -> tuple[str, bool, int, bool, bool, bool, bool]:
        from hrl.mcaplog import episode_path

        log = episode_path(self.log_mcap, i) if self.log_mcap else None
        pin = getattr(self.env.unwrapped._start_state, "pin", None)
        if pin is not None:  # a start pool: episode i starts from its state i (mod its size), each once
            pin(i)
        return eval_episode(self.env, self.cfg.option, self.policy, EVAL_SEED_OFFSET + self.cfg.seed + i, log,
                            self.metadata)

    def close(self) -> None:
        self.env.close()


def evaluate_checkpoint(option: str, checkpoint: Optional[str | Path], episodes: int, seed: int,
                        reach_checkpoint: Optional[str] = None, object: Optional[str] = None,
                        log_mcap: Optional[str] = None, num_envs: int = 1, after_drop: float = 0.0,
                        place_checkpoint: Optional[str] = None, task: Optional[str] = None,
                        start_pool: Optional[str] = None, guards_of: Optional[str] = None) -> dict[str, Any]:
    """Evaluate an option checkpoint (or the scripted controller when `checkpoint` is None) on reset seeds
    EVAL_SEED_OFFSET + seed + 0, 1, ...

    `guards_of`: run the option as that task's pipeline does, behind its guards (`guarded`; pick_place: a reach or a
    place that stalls is finished by its scripted controller); the result then has `scripted_finish_rate` (overall and
    per object) and `guards_of`. None: the policy alone, as Table 1 measures it.

    reach with `after_drop` > 0: that fraction of the episodes start where a drop during place (by
    `place_checkpoint`, or the scripted place) leaves the arm and the object (`TrainConfig.after_drop`).
    `start_pool`: episode i starts from the pool's state i (`envs.start_pool`), so N episodes of an N-state pool run
    each recorded start once.

    `num_envs` > 1 runs whole episodes in that many worker processes (`hrl.parallel`), each with its own env and
    policy; every episode depends on its seed alone, so the result is the same as one process's.
    """
    from hrl.mcaplog import file_digest
    from hrl.parallel import map_jobs

    cfg = TrainConfig(option=option, seed=seed, reach_checkpoint=reach_checkpoint, object=object,
                      after_drop=after_drop, place_checkpoint=place_checkpoint, task=task, start_pool=start_pool)
    meta = {"manager": f"eval-option {option}", "checkpoints": {option: file_digest(checkpoint)}}
    if guards_of is not None:
        from envs.tasks import get_task

        get_task(guards_of)  # an unknown task fails here, naming the registered ones
    tally = Tally(option, guarded=guards_of is not None)
    n = min(num_envs, episodes)
    t0 = time.perf_counter()
    with progress(total=episodes, desc=f"eval {option}" + (f" x{n}" if n > 1 else ""), unit="ep") as bar:
        def add(i: int, row: tuple[str, bool, int, bool, bool, bool, bool]) -> None:
            tally.add(*row, seed=EVAL_SEED_OFFSET + seed + i)
            bar.update(1)
            bar.set_postfix(success=f"{tally.success_rate():.0%}")

        if n > 1:
            _policy(option, checkpoint)  # a bad file fails here, before the workers start
        map_jobs(functools.partial(EvalSession, cfg, checkpoint, log_mcap, meta, guards_of), episodes, n,
                 on_result=add)
    result = tally.result(seed, time.perf_counter() - t0)
    if n > 1:
        result["num_envs"] = n
    result["checkpoint"] = str(checkpoint) if checkpoint else "scripted"
    if task is not None:
        result["task"] = task
    if start_pool is not None:
        result["start_pool"] = str(start_pool)
    if guards_of is not None:
        result["guards_of"] = guards_of
    return result
