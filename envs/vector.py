"""Vectorized pick-and-place envs in worker processes (gymnasium's AsyncVectorEnv, shared memory)."""

from __future__ import annotations

import functools
import multiprocessing as mp
from typing import Any, Optional

import gymnasium as gym
from gymnasium.vector import AutoresetMode


class WorkerDiedError(RuntimeError):
    """A worker process of a vector env exited; the vector env cannot continue."""


class PickPlaceVecEnv(gym.vector.AsyncVectorEnv):
    """N `PickPlaceEnv`s, one per worker process, observations in shared memory.

    Autoreset is SAME_STEP: when a sub-env ends, `step` returns the first observation of its next
    episode, and the real last observation is `infos["final_obs"][i]` (with `infos["_final_obs"][i]`
    True). `terminated` and `truncated` stay apart, as in the single env. A worker that dies raises
    `WorkerDiedError` naming it, instead of hanging.
    """

    def _check_workers(self, exc: BaseException) -> None:
        dead = [(i, p.pid, p.exitcode) for i, p in enumerate(self.processes) if not p.is_alive()]
        if dead:
            desc = ", ".join(f"worker {i} (pid {pid}) exit code {code}" for i, pid, code in dead)
            self.closed = True  # nothing left to close cleanly
            raise WorkerDiedError(f"vector env: {desc}; make a new vector env") from exc
        raise exc

    def step(self, actions: Any):  # type: ignore[override]
        try:
            return super().step(actions)
        except (EOFError, BrokenPipeError, ConnectionResetError, OSError) as exc:
            self._check_workers(exc)

    def reset(self, *, seed: Any = None, options: Optional[dict] = None):  # type: ignore[override]
        try:
            return super().reset(seed=seed, options=options)
        except (EOFError, BrokenPipeError, ConnectionResetError, OSError) as exc:
            self._check_workers(exc)


def make_vec(task: str, *, num_envs: int, seed: Optional[int] = None, object: Optional[str] = None,
             **overrides: Any) -> PickPlaceVecEnv:
    """`num_envs` copies of `envs.make(task, ...)` in worker processes; env i is seeded seed + i.

    Overrides must be picklable (module-level functions, not lambdas). Errors in the arguments are
    raised here, before any worker starts.
    """
    from envs import make, validate

    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    validate(task, object, overrides)
    fns = [functools.partial(make, task, seed=None if seed is None else seed + i, object=object, **overrides)
           for i in range(num_envs)]
    # forkserver: workers start clean (no copied MuJoCo or torch state) and fast after the first.
    ctx = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
    return PickPlaceVecEnv(fns, shared_memory=True, context=ctx, autoreset_mode=AutoresetMode.SAME_STEP)
