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


#: Control steps a dropped object is given to come to rest in `settle_outcome` (2 s).
SETTLE_STEPS: int = 40
#: Speed (m/s) under which `settle_outcome` counts the object as at rest.
SETTLED_SPEED: float = 0.01


def drop_during_place(env: "PickPlaceEnv", policy: Callable[[np.ndarray], np.ndarray], drop_at: int,
                      max_steps: int = HORIZON) -> bool:
    """Carry the held object with the place `policy`, forcing the gripper open from step `drop_at` (1-based)
    on, as `--perturb drop` does, until the object has left the hand (`DROP_DISTANCE` from the grip site).

    Returns False if it never left the hand within `max_steps`, or if Eq. 21 held first (the place
    ended before the drop, so a manager would not re-reach from there).
    """
    from envs.pick_place_env import DROP_DISTANCE
    from envs.predicates import place_done
    from envs.scripted import OPEN

    for t in range(1, max_steps + 1):
        p_ee = env.data.site_xpos[env.refs.site_id]
        if place_done(p_ee, env.p_place):
            return False
        if t > drop_at and np.linalg.norm(p_ee - env.p_pick()) >= DROP_DISTANCE:
            return True
        action = np.array(policy(env.observe()), dtype=np.float64, copy=True)
        if t >= drop_at:
            action[7] = OPEN  # Eq. 11: the gripper, - opens
        env.advance(env.check_action(action))
    return False


def settle_outcome(env: "PickPlaceEnv", steps: int = SETTLE_STEPS) -> str:
    """Where the object would come to rest if the arm froze now, without changing `env`'s state.

    Simulates a copy of the MuJoCo data for up to `steps` control steps (until the object has been at
    rest for three) with the arm's joints pinned where they are and the finger controls unchanged.
    Returns one of `OBJECT_STATES` as `object_state` classifies them ("placed": inside its target
    quarter of the right bin, by robosuite's bounds).
    """
    import mujoco

    m, d = env.model, mujoco.MjData(env.model)
    mujoco.mj_copyData(d, m, env.data)
    q, dof = env.refs.qpos_idx, env.refs.dof_idx
    q0 = d.qpos[q].copy()
    d.ctrl[env._arm_act_idx] = 0.0
    substeps, body, still = int(round(1.0 / (env.robosuite.control_freq * m.opt.timestep))), env._obj_body, 0
    for _ in range(steps):
        for _ in range(substeps):
            d.qpos[q], d.qvel[dof] = q0, 0.0
            mujoco.mj_step(m, d)
        # at rest for 3 control steps running (0.15 s): it will not move again
        still = still + 1 if np.linalg.norm(d.cvel[body][3:]) < SETTLED_SPEED else 0
        if still >= 3:
            break
    if not env.robosuite.not_in_bin(d.xpos[body], env.target_bin):
        return "placed"
    return env.object_rest_state(d)
