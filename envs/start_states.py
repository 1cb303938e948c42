"""Start-state producers for the place task (Algorithm 1): reach the object, then grasp it."""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

import numpy as np

from envs.predicates import reach_done
from envs.scene import HORIZON
from envs.scripted import grasp_action, pd_action, waypoint

if TYPE_CHECKING:
    from envs.pick_place_env import PickPlaceEnv

#: The scripted reacher hovers this far above the grasp point until aligned in x, y (m).
HOVER: float = 0.12
#: Step budget of the scripted grasp (control steps, 1/20 s each).
GRASP_STEPS: int = 30
#: Finger opening (sum of both finger joints, m) below which the gripper counts as fully closed.
CLOSED_WIDTH: float = 0.002


def scripted_reach_action(env: "PickPlaceEnv") -> np.ndarray:
    """One action of the scripted reacher: hover above P_pick, then descend onto it."""
    p_ee = env.data.site_xpos[env.refs.site_id]
    goal = env.p_pick()
    return pd_action(env.model, env.data, env.refs, waypoint(p_ee, goal, HOVER), env.torque_scale, env.grasp_yaw(),
                     full_turn=env.full_turn_yaw)


def finger_width(env: "PickPlaceEnv") -> float:
    """Opening of the gripper (m): the two finger joint positions' difference."""
    q = env.data.qpos[env._gripper_qpos_idx]
    return float(q[0] - q[1])


def run_reach(env: "PickPlaceEnv", policy: Callable[[np.ndarray], np.ndarray] | None = None) -> bool:
    """Drive the arm to P_pick (Eq. 20) within the horizon; scripted if `policy` is None."""
    for _ in range(HORIZON):
        if reach_done(env.data.site_xpos[env.refs.site_id], env.p_pick()):
            return True
        # the scripted reacher reads the sim directly; only a policy needs the Eq. 9 observation
        action = scripted_reach_action(env) if policy is None else np.asarray(policy(env.observe()))
        env.advance(env.check_action(action))
    return reach_done(env.data.site_xpos[env.refs.site_id], env.p_pick())


def run_grasp(env: "PickPlaceEnv") -> bool:
    """Section 4.3: joints held still (braked), gripper closing at +0.5, until held or the fingers have closed."""

    def act() -> np.ndarray:
        return grasp_action(env.data.qvel[env.refs.dof_idx], env.torque_scale)

    for _ in range(GRASP_STEPS):
        env.advance(act())
        if env.object_held():
            # a few more steps so that the grip force builds up before the arm moves
            for _ in range(3):
                env.advance(act())
            return env.object_held()
        if finger_width(env) < CLOSED_WIDTH:
            return False
    return env.object_held()


def scripted_reach_grasp(env: "PickPlaceEnv") -> bool:
    """The documented fallback producer: the scripted reacher, then the scripted grasp."""
    return run_reach(env) and run_grasp(env)
