"""Start states recorded once and restored per episode: where an option starts in a real pipeline.

A `StartPool` holds the MuJoCo states at which an option started in recorded episodes (the sort pipeline's reaches
among the other objects, say: `hrl record-starts`), with the object selected there and the gripper's integrated
command. `PooledStart` is a start-state producer (`PickPlaceEnv(start_state=...)`): each reset restores one of them,
drawn with the env's own generator, so a reset seed fixes the start. Restoring reads robosuite's flattened state
(time, qpos, qvel), the same state that datasets store (`PickPlaceEnv.load_flat_state`), so the first observation
is the one the pipeline's option saw to float precision (tested); the solver's warm start is not restored, so the
steps after it agree to float precision, not bit for bit.

File: one `.npz` (written atomically) with
    states   (N, S) float64   robosuite's flattened MuJoCo state at the option's start
    objects  (N,)   int64     robosuite's index of the selected object (its object_id and target bin)
    gripper  (N, G) float64   the gripper's integrated command (robosuite's `current_action`)
    obs      (N, 52) float32  the Eq. 9 observation the option started from (a check, and the pool's statistics)
    seeds    (N,)   int64     the episode seed each state came from
    meta     ()     str       JSON: task, option, manager, the recording's provenance
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from envs.errors import UserError
from envs.layout import OBS_DIM

#: The arrays a pool file holds, besides `meta`.
ARRAYS: tuple[str, ...] = ("states", "objects", "gripper", "obs", "seeds")


@dataclass
class StartPool:
    """Recorded option starts (see the module docstring for the shapes)."""

    states: np.ndarray
    objects: np.ndarray
    gripper: np.ndarray
    obs: np.ndarray
    seeds: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.states)
        if n == 0:
            raise UserError("a start pool needs at least one state; record more episodes")
        if any(len(a) != n for a in (self.objects, self.gripper, self.obs, self.seeds)):
            raise UserError("a start pool's arrays must have one row per state: "
                            + ", ".join(f"{k} {len(getattr(self, k))}" for k in ARRAYS))
        if self.obs.shape[1:] != (OBS_DIM,):
            raise UserError(f"a start pool's obs must be (N, {OBS_DIM}) Eq. 9 observations, got {self.obs.shape}")

    def __len__(self) -> int:
        return len(self.states)

    @property
    def task(self) -> str:
        return str(self.meta.get("task", "?"))

    def save(self, path: str | Path) -> Path:
        """Write the pool to `path` (.npz) through a temporary file and a rename."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as f:
            np.savez(f, **{k: getattr(self, k) for k in ARRAYS}, meta=np.array(json.dumps(self.meta)))
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "StartPool":
        """The pool in `path`; a UserError that says what is wrong with a missing or damaged file."""
        path = Path(path)
        if not path.is_file():
            raise UserError(f"start pool {path} not found; record one with `hrl record-starts`")
        try:
            with np.load(path, allow_pickle=False) as z:
                missing = [k for k in (*ARRAYS, "meta") if k not in z.files]
                if missing:
                    raise UserError(f"{path} is not a start pool: it lacks {', '.join(missing)}")
                arrays = {k: z[k] for k in ARRAYS}
                meta = json.loads(str(z["meta"]))
        except (OSError, ValueError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
            raise UserError(f"{path} is not a readable start pool ({type(exc).__name__}: {exc}); record it again "
                            "with `hrl record-starts`") from None
        return cls(**arrays, meta=meta)

    def statistics(self) -> dict[str, Any]:
        """Per object: how many starts, and the mean and sd of the hand's and the object's height and of their
        horizontal distance (m), from the stored observations: what a pool's distribution is compared by."""
        from envs.layout import P_EE, P_PICK

        out: dict[str, Any] = {}
        for i in np.unique(self.objects):
            o = self.obs[self.objects == i]
            xy = np.linalg.norm(o[:, P_EE][:, :2] - o[:, P_PICK][:, :2], axis=1)
            out[int(i)] = {"n": int(len(o)),
                           "hand_z": [float(o[:, P_EE][:, 2].mean()), float(o[:, P_EE][:, 2].std())],
                           "pick_z": [float(o[:, P_PICK][:, 2].mean()), float(o[:, P_PICK][:, 2].std())],
                           "hand_to_pick_xy": [float(xy.mean()), float(xy.std())]}
        return out


class PooledStart:
    """Start-state producer: restore a state drawn from the pool in `path` (loaded once, on first use, so the
    producer is cheap to send to vector-env workers). Returns True: a recorded start is always usable."""

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        self._pool: Optional[StartPool] = None
        self._pinned: Optional[int] = None

    def pin(self, index: int) -> None:
        """Make the next reset restore state `index` (mod the pool's size) instead of a drawn one: an evaluation
        goes through the pool in order, each start once (`hrl eval-option --start-pool`)."""
        self._pinned = int(index)

    @property
    def pool(self) -> StartPool:
        if self._pool is None:
            self._pool = StartPool.load(self.path)
        return self._pool

    def __call__(self, env: Any) -> bool:
        pool = self.pool
        size = 1 + env.model.nq + env.model.nv  # robosuite's flattened state: time, qpos, qvel
        if pool.states.shape[1] != size:
            raise UserError(f"start pool {self.path} holds states of {pool.states.shape[1]} numbers, but this scene's "
                            f"have {size}: it was recorded on another scene (task {pool.task}); record one here")
        i = int(env.np_random.integers(len(pool)))  # drawn either way: a pinned reset leaves the generator as a drawn one
        if self._pinned is not None:
            i, self._pinned = self._pinned % len(pool), None
        env.load_start(pool.states[i], env.SCENE_OBJECTS[int(pool.objects[i])], pool.gripper[i])
        return True
