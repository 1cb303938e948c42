"""robosuite's Lift family as tasks (a cube on a table; the scene: `envs.lift`): `lift` (reach the cube, grasp it,
then "lift" as the place option: carry it to a goal 10 cm above where it started) and `lift_reach`, the reach
option's task on that scene (for `hrl train-option reach --task lift_reach`). Success is robosuite's own
`Lift._check_success`: the cube's centre more than 4 cm above the table."""

from __future__ import annotations

from typing import Any, Mapping

from envs.tasks import (HORIZON, PICK_PLACE_HORIZON, Task, eq20, goal_pick, goal_pick_then_place,
                        on_info, register_scene, register_task, selected_placed)

register_scene("lift", "envs.lift:LiftEnv")


def lifted_at_goal(env: Any, info: Mapping[str, Any]) -> bool:
    """The lift is over: the hand at the lift goal (Eq. 21) with the cube in it."""
    return bool(info["place_eq21"] and info["object_held"])


#: The trained options `hrl run --task lift` uses: the reach trained on this scene where shipped, else scripted.
LIFT_SHIPPED: dict[str, str | None] = {"reach": "lift_reach.pt", "place": None}

register_task(Task("lift", None, "home", goal_pick_then_place, lifted_at_goal, selected_placed, PICK_PLACE_HORIZON,
                   options=("reach", "grasp", "place"), scene="lift", shipped=LIFT_SHIPPED,
                   success_text="lifted: the cube's centre 4 cm above the table, robosuite's Lift._check_success",
                   description="robosuite's Lift: reach the cube, grasp it and lift it 10 cm; success is robosuite's "
                               "check (cube 4 cm above the table)"))
register_task(Task("lift_reach", None, "home", goal_pick, on_info("reach_eq20"), eq20, HORIZON, options=("reach",),
                   scene="lift", shipped=LIFT_SHIPPED,
                   description="reach the cube's centre on robosuite's Lift table from home; terminates on Eq. 20"))

__all__ = ("lifted_at_goal", "LIFT_SHIPPED")
