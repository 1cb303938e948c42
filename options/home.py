"""A scripted `home` option: lift the empty hand clear, then drive the arm back to its home pose.

It is what a multi-object task needs between objects: the trained reach starts from home in training (Table 1:
98% from there), while a reach that starts where the last place left the arm, above the right bin, runs the
recovery policy and often misses among the other objects. It is also this project's worked example of adding
an option: this one module and its `register_option` call (`docs/EXTENDING.md`); nothing else names it.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional

import numpy as np

from envs.layout import GRIPPER_QPOS, OBS_LAYOUT, QDOT
from envs.scripted import OPEN, pd_action
from options.base import Option, Reason
from options.registry import Flag, OptionSpec, register_option, succeeded

#: Joint-space PD gains on the angle error (rad) and velocity (rad/s), in Nm, before the torque scale.
KP: float = 60.0
KD: float = 10.0
#: Home is reached when every arm joint is within this of its home angle (rad) and slower than 0.2 rad/s.
TOLERANCE: float = 0.1
#: The hand rises to this grip-site height (m) before it crosses, so it clears the bins' walls and the objects.
CLEAR_Z: float = 1.05
#: First of all the hand rises this far (m) straight up (operational-space PD, at most RISE_STEPS steps): a
#: release ends as soon as the object is in its bin, with the fingers still beside it.
RISE: float = 0.1
RISE_STEPS: int = 30
#: Home ends with the fingers within this (m) of the width `reset` leaves them at.
WIDTH_TOLERANCE: float = 0.004


def gripper_to_reset(env: Any) -> float:
    """The gripper action (Eq. 11) that brings robosuite's integrated gripper command back to where `reset` leaves it
    (`PickPlaceEnv.gripper_command`, 0: the fingers half open), one 0.2 step at a time, then holds it.

    The trained reach starts from that gripper in training. From a fully open one (where a release leaves it) its first
    steps differ, and in the sorts it knocked the milk over on the way to it: 5.5% of the milk's reaches on validation
    starts, 0.9% with the gripper put back (docs/SORT.md)."""
    c = env.gripper_command()
    return float(np.sign(c)) if abs(c) > 0.1 else 0.0


def _joint_error(obs: np.ndarray, q_home: np.ndarray) -> np.ndarray:
    """(7,) rad: each arm joint's angle minus its home angle, from the cos/sin slots of the Eq. 9 observation,
    wrapped to (-pi, pi]. The observation holds angles modulo 2 pi only; the joints' own angles (what `act` and
    `termination` read, from MuJoCo) are exact."""
    q = np.arctan2(obs[OBS_LAYOUT["sin_q"]], obs[OBS_LAYOUT["cos_q"]])
    return np.angle(np.exp(1j * (q - q_home)))


class HomeOption(Option):
    """Back to robosuite's home pose (`robot.init_qpos`) and its reset gripper: the hand rises RISE straight up,
    gripper open, then three
    joint-space PD phases: the hand rises (shoulder and elbow turn up until the grip site is at CLEAR_Z), the base turns alone to its home angle
    (the hand swings round at that height), then every joint goes to its home angle. Driving all joints at once
    from above the right bin swept the hand through the left bin's tall objects (the cereal, the milk).

    After the rise the gripper goes back to where `reset` leaves it (`gripper_to_reset`). Initiation: the hand is
    empty and some joint is more than TOLERANCE from home. Termination: every joint within TOLERANCE and slower than
    0.2 rad/s, and the fingers within WIDTH_TOLERANCE of their reset width with the command back (success). Budget: 200 steps (10 s; from above the right bin it
    takes 120-150).
    """

    name = "home"

    def __init__(self, budget: int = 200) -> None:
        self.budget = budget
        self._env: Any = None
        self._q_home: Optional[np.ndarray] = None

    def can_start(self, obs: np.ndarray, info: Mapping[str, Any]) -> bool:
        if info.get("object_held", False) or info.get("any_held", False):
            return False
        if "home_error" in info:  # multi-object tasks: the largest joint error from home (rad)
            return bool(info["home_error"] > TOLERANCE)
        return self._q_home is None or bool(np.abs(_joint_error(obs, self._q_home)).max() > TOLERANCE)

    def start(self, env: Any) -> None:
        self._env = env
        self._q_home = np.asarray(env.robosuite.robots[0].init_qpos, dtype=np.float64)
        p = env.data.site_xpos[env.refs.site_id]
        self._up = p + np.array([0.0, 0.0, RISE])
        self._rising, self._t = True, 0
        self._lifting = bool(p[2] < CLEAR_Z)
        self._turning = True

    def _q(self) -> np.ndarray:
        """(7,) rad: the arm's joint angles, read from MuJoCo. Not from the observation's cos/sin: joint 6 homes at
        2.94 rad (range -0.02..3.75); when its PD swings it past pi, arctan2 reads it 2 pi lower, and the PD drove
        it into its upper limit. Home timed out so 54 times in 46 of 50 validation sorts, each time with joint 6
        past pi."""
        return self._env.data.qpos[self._env.refs.qpos_idx]

    def act(self, obs: np.ndarray) -> np.ndarray:
        e = self._env
        q = self._q()
        target = self._q_home.copy()
        p = e.data.site_xpos[e.refs.site_id]
        if self._rising:  # straight up off the object just released, before any joint swings the hand sideways
            if p[2] >= self._up[2] - 0.02 or self._t >= RISE_STEPS:
                self._rising = False
            else:
                self._t += 1
                return pd_action(e.model, e.data, e.refs, self._up, e.torque_scale, None, gripper=OPEN)
        if self._lifting:
            if p[2] >= CLEAR_Z:
                self._lifting = False
            else:  # lift first: shoulder and elbow only, the other joints held where they are
                target = q.copy()
                target[1] = q[1] - 0.3
                target[3] = q[3] - 0.3
        if not self._lifting and self._turning:
            if abs(q[0] - self._q_home[0]) < TOLERANCE:
                self._turning = False
            else:  # then the base alone: the hand swings round at the height it rose to
                target = q.copy()
                target[0] = self._q_home[0]
        tau = KP * (target - q) - KD * obs[QDOT]
        a = np.empty(8, dtype=np.float32)
        a[:7] = np.clip(tau / e.torque_scale, -1.0, 1.0)
        a[7] = gripper_to_reset(e)  # clear of the objects now: the gripper as `reset` leaves it, for the reach
        return a

    def termination(self, obs: np.ndarray, info: Mapping[str, Any]) -> Optional[Reason]:
        q = self._q()
        home = np.abs(q - self._q_home).max() < TOLERANCE and np.abs(obs[QDOT]).max() < 0.2
        width = obs[GRIPPER_QPOS][0] - obs[GRIPPER_QPOS][1]
        gripper = abs(width - self._env.reset_finger_width()) < WIDTH_TOLERANCE and gripper_to_reset(self._env) == 0.0
        return Reason.SUCCESS if home and gripper else None


register_option(OptionSpec(
    "home", lambda p: HomeOption(),
    flags=(Flag("home", succeeded, "home", "the arm went back to its home pose"),),
    description="drive the empty arm back to its home pose (scripted joint PD) and the gripper to its reset width"))
