"""robomimic's route back into the simulator: replay a stored demo's states, or its actions, in robosuite.

`replay_states` loads each stored MuJoCo state into this project's env and recomputes the Eq. 9 observation (it
must equal the stored one: the states are the whole story). `replay_actions` builds the robosuite env from the
dataset's env_args alone (`robosuite.make(env_name, **env_kwargs)`), loads the demo's model XML and first state as
robomimic's `EnvRobosuite.reset_to` does, steps the stored actions through robosuite's own `env.step`, and reports
where the object ends: the strict "placed" criterion (`envs.placement`) and the distance from the stored final pose.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import h5py
import numpy as np


def _demo(f: h5py.File, demo: str) -> h5py.Group:
    return f["data"][demo]


def replay_states(path: str | Path, demo: str, task: str = "pick_place") -> float:
    """The largest absolute difference between the stored observations of `demo` and those recomputed from its
    stored states (0.0: exact)."""
    import envs

    with h5py.File(path, "r") as f:
        g = _demo(f, demo)
        states, obs, obj = g["states"][()], g["obs/eq9"][()], str(g.attrs["object"])
    env = envs.make(task, seed=0)
    try:
        env.reset(seed=0)
        multi = env.task.multi_object
        worst = 0.0
        for i, (s, o) in enumerate(zip(states, obs)):
            # the object is selected at the first state: a goal that depends on where the episode started (Lift's,
            # `envs.lift`) is set from it, and the later states keep it
            got = env.load_flat_state(s, None if multi or i > 0 else obj)
            worst = max(worst, float(np.abs(got - o).max()))
        return worst
    finally:
        env.close()


def replay_actions(path: str | Path, demo: str) -> dict[str, Any]:
    """Replay `demo`'s actions from its first state in a robosuite env built from env_args; returns placed (the
    strict criterion at the end), the stored outcome's placed, and the distance (m) of the object's final position
    from the recorded one (the demo's `final_state`: robomimic keeps the states before each action only), and the
    largest difference of the final state from it (`state_error`; 0.0: the replay is exact)."""
    from envs.objects import OBJECTS
    from envs.placement import PlacementCheck
    from envs.scene import _quiet_robosuite

    with h5py.File(path, "r") as f:
        env_args = json.loads(f["data"].attrs["env_args"])
        g = _demo(f, demo)
        states, actions, xml = g["states"][()], g["actions"][()], str(g.attrs["model_file"])
        obj, final = str(g.attrs["object"]), np.asarray(g.attrs["final_state"])
        outcome = json.loads(g.attrs["outcome"])
    _quiet_robosuite()
    import robosuite as suite

    env = suite.make(env_args["env_name"], **env_args["env_kwargs"])
    try:
        env.reset()  # robomimic's reset_to: reset, load the model, then the state
        env.reset_from_xml_string(env.edit_model_xml(xml))
        env.sim.reset()
        env.sim.set_state_from_flattened(states[0])
        env.sim.forward()
        if env_args["env_name"] == "Lift":  # robosuite's Lift (`envs.lift`): one cube, success is lifted
            from envs.lift import LiftCheck

            idx, check, body = 0, LiftCheck(env), int(env.cube_body_id)
        else:
            if obj not in OBJECTS:
                raise ValueError(f"{demo}: action replay is for single-object episodes; its object is {obj!r}")
            idx = OBJECTS.index(obj)
            env.object_id = idx
            check, body = PlacementCheck(env), env.obj_body_id[env.objects[idx].name]
        for a in actions:
            env.step(a)
        data = env.sim.data._data
        placed = bool(check.placed(data, idx))
        env.sim.forward()  # the kinematics of the final state itself (after a step they lag it by one substep)
        end = np.array(data.xpos[body])
        state_error = float(np.abs(np.asarray(env.sim.get_state().flatten()) - final).max())
        env.sim.set_state_from_flattened(final)  # the recorded state after the last action
        env.sim.forward()
        return {"placed": placed, "stored_placed": bool(outcome.get("placed", False)),
                "object_error_m": float(np.linalg.norm(end - data.xpos[body])), "state_error": state_error,
                "steps": int(len(actions))}
    finally:
        env.close()

