"""Record where an option starts in a real pipeline, as a start pool (`envs.start_pool`): `hrl record-starts`.

The fixed manager runs the task's episodes with the given options (the shipped ones by default); each time the
chosen option starts, the state is kept: robosuite's flattened MuJoCo state, the selected object, the gripper's
integrated command and the Eq. 9 observation the option saw. A pool made from the sort pipeline's reaches holds the
reaches among the other objects, some already in their bins, some knocked over: what an option fine-tuned in
clutter must start from (`hrl train-option reach --task sort_reach --start-pool FILE`).
"""

from __future__ import annotations

import functools
import time
from typing import Any, Optional

import numpy as np

from hrl.errors import UserError


class StartSession:
    """One process's `hrl.api.EpisodeSession` (fixed manager) that records the starts of `option`; `session(i)` runs
    episode i and returns (placed, [(state, object index, gripper command, obs), ...])."""

    def __init__(self, spec: Any, option: str) -> None:
        from hrl.api import EpisodeSession

        self.session, self.option = EpisodeSession(spec), option

    def __call__(self, i: int) -> tuple[bool, list[tuple[np.ndarray, int, np.ndarray, np.ndarray]]]:
        from hrl.episode import run_episode

        s = self.session
        base = s.env.unwrapped
        rows: list[tuple[np.ndarray, int, np.ndarray, np.ndarray]] = []

        def on_option(event: str, name: Any, steps: int) -> None:
            if event == "start" and str(name).split("@")[0] == self.option:
                state, obj, grip = base.start_record()
                rows.append((state, obj, grip, np.array(base.last_obs, dtype=np.float32)))

        res = run_episode(s.env, s.manager, s.options, seed=s.spec.seed + i, on_option=on_option,
                          max_decisions=s.max_decisions)
        return bool(res.object_placed), rows

    def close(self) -> None:
        self.session.close()


def record_starts(task: str, option: str, episodes: int, seed: int, *, reach_checkpoint: Optional[str] = None,
                  place_checkpoint: Optional[str] = None, reach_recovery_checkpoint: Optional[str] = None,
                  scripted: bool = False, workers: int = 1) -> Any:
    """The starts of `option` in episodes seed, seed+1, ... of `task` under the fixed manager, as an
    `envs.start_pool.StartPool` (in seed order, whatever the split over `workers` processes)."""
    from envs.start_pool import StartPool
    from envs.tasks import get_task
    from hrl.api import RunSpec, check_run, resolve_options
    from hrl.parallel import map_jobs
    from hrl.progress import progress
    from hrl.provenance import provenance

    spec = get_task(task)
    check_run(spec, "fixed", episodes, seed, None, ())
    if option not in spec.options:
        raise UserError(f"the fixed manager of {spec.name} runs {', '.join(spec.options)}; {option!r} never starts there")
    if workers < 1:
        raise UserError(f"--workers must be at least 1, got {workers}")
    reach, place, recovery = resolve_options(reach_checkpoint, place_checkpoint, reach_recovery_checkpoint, scripted,
                                             spec)
    origin = provenance({"reach": reach, "place": place, "reach_recovery": recovery})
    rs = RunSpec(spec.name, "fixed", seed, None, reach, place, recovery, None)
    n = min(workers, episodes)
    t0 = time.perf_counter()
    with progress(total=episodes, desc=f"record-starts {option}" + (f" x{n}" if n > 1 else ""), unit="ep") as bar:
        count = [0]

        def tick(i: int, out: Any) -> None:
            count[0] += len(out[1])
            bar.set_postfix(starts=count[0])
            bar.update(1)

        results = map_jobs(functools.partial(StartSession, rs, option), episodes, n, on_result=tick)
    rows = [(seed + i, r) for i, (_, rs_) in enumerate(results) for r in rs_]
    if not rows:
        raise UserError(f"{option} never started in {episodes} episodes of {spec.name}; record more episodes")
    # robosuite's gripper command is (1,) zeros until the first gripper action makes it one entry per finger: the
    # same command either way (the next action adds a per-finger vector to it)
    g = max(len(r[2]) for _, r in rows)
    return StartPool(
        states=np.stack([r[0] for _, r in rows]), objects=np.array([r[1] for _, r in rows], dtype=np.int64),
        gripper=np.stack([np.broadcast_to(r[2], (g,)) for _, r in rows]), obs=np.stack([r[3] for _, r in rows]),
        seeds=np.array([s for s, _ in rows], dtype=np.int64),
        meta={"task": spec.name, "option": option, "manager": "fixed", "episodes": episodes, "first_seed": seed,
              "placed": float(np.mean([p for p, _ in results])), "wall_s": time.perf_counter() - t0, **origin})
