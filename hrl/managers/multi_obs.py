"""The manager's observation in a multi-object task: the hand, every object's pose and state, the last choice.

Layout (float32), for M objects (the task's, in its order) and K choices:

    P_ee (3, m) | finger joint positions (2, m)
    per object: position (3, m) | world z of its z axis (1: 1 upright, 0 on its side) | placed (1) | held (1)
    selected object one-hot (M)
    last choice one-hot (K + 1, the last slot "none" at the episode start) | why it ended (4: success,
    timeout, failed, none)

5 + 7M + K + 1 + 4 values: 42 for `sort` (M = 4 objects, K = 4 choices: `pick_place` per object).
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from options.base import Reason


def multi_object_observation(env: Any, last_choice: Optional[int], last_reason: Optional[Reason],
                             num_choices: int) -> np.ndarray:
    """The manager's input in a multi-object task (see the module docstring); `env` is the unwrapped env."""
    from hrl.managers.option_env import last_choice_one_hots

    d = env.data
    objects = env.objects
    placed = env.placed_objects()
    held = env.held_objects()
    parts = [d.site_xpos[env.refs.site_id], d.qpos[env._gripper_qpos_idx]]
    for o in objects:
        pose = env.object_pose(o)
        b = env.robosuite.obj_body_id[env.robosuite.objects[env.object_index(o)].name]
        up = d.xmat[b].reshape(3, 3)[2, 2]
        parts.append(np.concatenate([pose[:3], [up, float(placed[o]), float(held[o])]]))
    sel = np.zeros(len(objects))
    sel[objects.index(env.object_name)] = 1.0
    return np.concatenate([*parts, sel, last_choice_one_hots(last_choice, last_reason, num_choices)]).astype(np.float32)


def manager_input(env: Any, last_choice: Optional[int], last_reason: Optional[Reason], num_choices: int) -> np.ndarray:
    """The multi-object manager's input for `env` (unwrapped): `multi_object_observation`, or the env's own
    `manager_observation(last_choice, last_reason, num_choices)` where it has one (a test double of the env)."""
    own = getattr(env, "manager_observation", None)
    if own is not None:
        return own(last_choice, last_reason, num_choices)
    return multi_object_observation(env, last_choice, last_reason, num_choices)
