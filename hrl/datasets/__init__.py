"""Demonstrations out: `hrl run --dataset DIR` records every episode (or the placed ones) for imitation learning.

Formats (`FORMATS`): "robomimic", the HDF5 layout of robosuite's and MimicGen's datasets (`hrl.datasets.robomimic`),
replayable in robosuite by robomimic's own route (`hrl.datasets.replay`). Each episode keeps its per-step Eq. 9
observation, action, reward, done and running option, its MuJoCo states and model XML, its seed, object and outcome,
and its option segments as labelled spans (`hrl.datasets.record`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Optional

from hrl.errors import UserError

#: The dataset formats `hrl run --format` takes.
FORMATS: tuple[str, ...] = ("robomimic",)
#: What `--dataset-only` keeps.
ONLY: tuple[str, ...] = ("placed",)


def outcome_of(res: Any) -> dict[str, Any]:
    """The outcome an episode's dataset entry carries (from its `hrl.episode.EpisodeResult`)."""
    return {"placed": bool(res.object_placed), "end_state": res.end_state, "robosuite_placed": bool(res.robosuite_placed),
            "flags": {k: bool(v) for k, v in res.flags.items()}, "steps": int(res.steps), "return": float(res.ret),
            "objects_placed": dict(res.objects_placed), "end_states": dict(res.end_states),
            "unplaced_because": list(res.unplaced_because), "options": res.option_sequence()}


class OrderedWriter:
    """Feeds a format's writer in seed order (workers finish in any order), keeping only what `only` asks for."""

    def __init__(self, writer: Any, only: Optional[str], fmt: str) -> None:
        self.writer, self.only, self.format = writer, only, fmt
        self._pending: dict[int, tuple[Any, Any]] = {}
        self._next = 0
        self.seen = self.kept = 0

    def add(self, i: int, res: Any, record: Any) -> None:
        self._pending[i] = (res, record)
        while self._next in self._pending:
            r, rec = self._pending.pop(self._next)
            self._next += 1
            self.seen += 1
            if self.only == "placed" and not r.object_placed:
                continue
            self.writer.add(rec, outcome_of(r))
            self.kept += 1

    def close(self) -> None:
        self.writer.close()

    def summary(self) -> dict[str, Any]:
        path = Path(self.writer.path)
        return {"format": self.format, "path": str(path), "episodes_recorded": self.kept, "episodes_run": self.seen,
                "demos_in_file": len(self.writer.demos), "bytes": path.stat().st_size if path.exists() else 0}


def check_format(fmt: str, only: Optional[str]) -> None:
    if fmt not in FORMATS:
        raise UserError(f"unknown dataset format {fmt!r}; choose one of {', '.join(FORMATS)}")
    if only is not None and only not in ONLY:
        raise UserError(f"--dataset-only takes {', '.join(ONLY)}, got {only!r}")


def open_writer(folder: str, fmt: str, only: Optional[str], append: bool, task: Any, object: Optional[str],
                manager: str, checkpoints: Mapping[str, str], origin: Mapping[str, Any]) -> OrderedWriter:
    """The dataset writer of `hrl run --dataset`: env_args for robosuite, the run's metadata, seed-ordered adds."""
    from envs.scene import CONTROL_FREQ
    from envs.tasks import scene_class
    from hrl.datasets.robomimic import RobomimicWriter

    check_format(fmt, only)
    name, kwargs = scene_class(task.scene).robosuite_args(task, object)
    env_args = {"env_name": name, "type": 1, "env_kwargs": kwargs}
    meta = {"task": task.name, "manager": manager, "control_hz": CONTROL_FREQ, "checkpoints": dict(checkpoints),
            "provenance": dict(origin), "observation": "Eq. 9 (52,), by slot in obs/<slot>",
            "action": "Eq. 10-11 (8,): seven joint torques (x8 Nm) and the gripper, in [-1, 1]"}
    return OrderedWriter(RobomimicWriter(folder, env_args, meta, append=append), only, fmt)
