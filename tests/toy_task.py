"""A toy task declared the way docs/EXTENDING.md says, in this one module and nothing else edited: the paper's
pick-and-place of the can with the toy `pause` option (tests/toy_option.py) before the reach."""

from __future__ import annotations

import toy_option  # noqa: F401  (registers the pause option)
from envs.tasks import Task, goal_pick_then_place, on_info, register_task, selected_placed

TASK = register_task(Task("pause_then_pick", None, "home", goal_pick_then_place, on_info("object_placed"),
                          selected_placed, 700, options=("pause", "reach", "grasp", "place", "release"),
                          description="hold still, then reach, grasp, place and release one object"), replace=True)
