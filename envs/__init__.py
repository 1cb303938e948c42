"""The pick-and-place environment of the paper (robosuite PickPlace, Panda, joint torques)."""

from __future__ import annotations

import inspect
from typing import Any, Optional

from envs.startup import prepare as _prepare

_prepare()  # before anything imports mujoco or robosuite: the GL backend and a quiet robosuite

from envs.layout import ACT_DIM, OBS_DIM, OBS_LAYOUT  # noqa: E402
from envs.objects import GRASP, OBJECTS
from envs.pick_place_env import PickPlaceEnv
from envs.tasks import TASKS, Task, get_task, register_scene, register_task, scene_class
from envs.scene import CONTROL_FREQ, HORIZON, TORQUE_SCALE
from envs.errors import UserError

__all__ = [
    "ACT_DIM", "CONTROL_FREQ", "GRASP", "HORIZON", "OBJECTS", "OBS_DIM", "OBS_LAYOUT",
    "PickPlaceEnv", "TASKS", "TORQUE_SCALE", "Task", "get_task", "register_scene", "register_task", "make", "make_vec",
    "validate",
]


def _register_gymnasium() -> None:
    from envs.registration import register_envs

    register_envs()


_register_gymnasium()


def make_vec(task: str, *, num_envs: int, seed: Optional[int] = None, object: Optional[str] = None,
             **overrides: Any) -> Any:
    """`num_envs` envs, the first in this process and the others in worker processes (or all in workers:
    `inline=False`); see `envs.vector.make_vec`."""
    from envs.vector import make_vec as _make_vec

    return _make_vec(task, num_envs=num_envs, seed=seed, object=object, **overrides)

_OVERRIDES = tuple(
    name
    for name, p in inspect.signature(PickPlaceEnv.__init__).parameters.items()
    if p.kind is p.KEYWORD_ONLY and name not in ("seed", "object")
)


def validate(task: str, object: Optional[str], overrides: dict[str, Any]) -> None:
    """Raise ValueError for an unknown task, object or override, naming the valid choices."""
    if task not in TASKS:
        raise UserError(f"unknown task {task!r}; choose one of {', '.join(TASKS)}")
    objects = scene_class(TASKS[task].scene).SCENE_OBJECTS
    if object is not None and object not in objects:
        raise UserError(f"unknown object {object!r} for the {task} task; choose one of {', '.join(objects)} "
                        "(or None for random)")
    bad = sorted(set(overrides) - set(_OVERRIDES))
    if bad:
        raise UserError(f"unknown override(s) {', '.join(bad)}; valid overrides: {', '.join(_OVERRIDES)}")


def make(task: str, *, seed: Optional[int] = None, object: Optional[str] = None, **overrides: Any) -> PickPlaceEnv:
    """Build the environment of task `task`, looked up in `envs.tasks.TASKS` ("pick_place", "reach", "place",
    "sort", "sort_can_bread", "sort_cereal_milk", or one added with `envs.tasks.register_task`).

    Args:
        task: which task; see `PickPlaceEnv` and `envs.tasks`.
        seed: seeds robosuite's generator (object choice, pose, robot noise).
        object: fix the object ("milk", "bread", "cereal", "can"); None draws one per episode.
        **overrides: any of `PickPlaceEnv`'s keyword options (horizon, torque_scale, start_state, ...).

    Raises:
        ValueError: an unknown task, object or override, naming the valid choices.
    """
    validate(task, object, overrides)
    return scene_class(TASKS[task].scene)(task, seed=seed, object=object, **overrides)
