"""The interface options and managers may use on an env: `OptionEnv`, what `envs.PickPlaceEnv` offers them.

An option's `start(env)` receives the unwrapped env; scripted options read the simulation through it, trained
ones only need the observation. Anything not listed here (attributes starting with `_`, robosuite internals
other than `robosuite`) is private to `envs/` and may change. `tests/test_sort.py` and the option modules use
only these members; a fake env for unit tests needs only the ones its options and managers touch.
"""

from __future__ import annotations

from typing import Any, Mapping, Protocol, runtime_checkable

import mujoco
import numpy as np

from envs.scripted import ArmRefs
from envs.tasks import Task


@runtime_checkable
class OptionEnv(Protocol):
    """What options and managers may read or call on the (unwrapped) env."""

    # --- the episode
    task: Task
    """The task, as data (`envs.tasks.Task`): its objects, goal, termination, horizon, option sequence."""
    horizon: int
    """Control steps (1/20 s) per episode."""
    torque_scale: float
    """Nm per unit of arm action (Eq. 10-11)."""
    last_obs: np.ndarray
    """The latest Eq. 9 observation (52,), float32, for the selected object."""
    last_info: Mapping[str, Any]
    """The latest step info: object, target_bin, object_held, object_placed (the strict criterion, `envs.placement`),
    object_placed_robosuite (robosuite's own check), fingers_on_object, object_over_target (its body origin above its
    quarter's x-y rectangle), reach_eq20, place_eq21, object_in_hand,
    home_error (rad: the largest arm joint error from home); in multi-object tasks also objects_placed, all_placed,
    any_held, object_upright."""

    # --- the simulation (read-only for options; scripted controllers compute torques from them)
    model: mujoco.MjModel
    data: mujoco.MjData
    refs: ArmRefs
    """MuJoCo ids of the grip site, the arm's joint positions and velocities."""
    robosuite: Any
    """The robosuite PickPlace env underneath (its robot's `init_qpos`, `_check_grasp`, `_check_success`)."""

    # --- the objects
    objects: tuple[str, ...]
    """The objects of this episode (the task's, or the one drawn for a single-object task)."""
    object_name: str
    """The selected object: its slots fill Eq. 9 and the goal, the grasp check and Eq. 20/21 refer to it."""
    p_place: np.ndarray
    """The selected object's release point P_place (3,), m."""

    def select(self, name: str) -> None:
        """Make `name` the selected object (refreshes `last_obs`, `last_info`)."""

    def p_pick(self) -> np.ndarray:
        """The selected object's grasp point P_pick (3,), m."""

    def carry_height(self, clearance: float) -> float:
        """Grip-site height (m) at which the selected object, held, passes `clearance` (m) above the episode's
        other objects as they lie now; -inf with no other object."""

    def object_pose(self, name: str) -> np.ndarray:
        """(7,) an object's position (m) and quaternion (x, y, z, w)."""

    def gripper_command(self) -> float:
        """robosuite's integrated gripper command: 0 where reset leaves it, +1 fully open, -1 fully closed."""

    def reset_finger_width(self) -> float:
        """The distance (m) between the two finger joints where reset leaves them."""

    def object_held(self) -> bool:
        """robosuite's grasp check on the selected object."""

    def object_placed(self) -> bool:
        """The strict criterion on the selected object (`envs.placement`: in its quarter, out of the hand, at rest)."""

    def placed_objects(self) -> dict[str, bool]:
        """The strict criterion per object, every object of the episode."""

    def all_placed(self) -> bool:
        """Every object of the task in its bin."""

    def object_state(self) -> str:
        """Where the selected object lies: placed, upright, toppled, floor or moving."""

    def object_tilt(self, name: str | None = None) -> float:
        """Degrees between an object's (default: the selected one's) z axis and the world's vertical (0 upright)."""

    def grasp_yaw(self) -> float:
        """The world yaw (rad) the fingers' closing axis should have for the grasp."""

    def directed_grasp_yaw(self) -> float:
        """The grasp yaw (rad) the shipped reach was trained towards: the directed one of it and its half turn."""

    def observe(self) -> np.ndarray:
        """The Eq. 9 observation (52,) of the current state, without stepping."""

    def check_action(self, action: Any) -> np.ndarray:
        """The action as float64 (8,) clipped to [-1, 1], or a ValueError saying what is wrong."""

    def advance(self, action: np.ndarray) -> None:
        """One control step with no episode bookkeeping (scripted set-ups outside an episode)."""

