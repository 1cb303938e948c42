"""robosuite's PickPlace family as tasks: `pick_place` (the paper's whole task, one object per episode), its two
trained options' tasks `reach` and `place`, and the sorts (every object of the task in the left bin at once)."""

from __future__ import annotations

import math
from typing import Optional

from envs.tasks import (ALL_OBJECTS, HOLD_GRIPPER, PICK_PLACE_HORIZON, SORT_STEPS_PER_OBJECT, HORIZON, DescentLimits,
                        StallLimits, Task, all_placed, eq20, eq21, goal_pick, goal_pick_then_place, goal_place, on_info,
                        register_task, selected_placed)

#: The fixed manager's order in `sort`: the cereal first (the tallest box, the one most often knocked over by the
#: hand reaching for a neighbour or carrying past it), then the milk; chosen on validation seeds 1000-1059
#: (docs/EXPERIMENTS.md), over robosuite's order milk, bread, cereal, can.
SORT_ORDER: tuple[str, ...] = ("cereal", "milk", "can", "bread")


#: m: in the sorts, place carries the held object over the others with this much room (`Task.carry_clearance`);
#: chosen on validation seeds 1000-1039 (docs/SORT.md).
SORT_CARRY_CLEARANCE: float = 0.03
#: rad: in the sorts, a reach that must turn the hand more than this to its grasp yaw runs scripted
#: (`Task.wide_turn`); chosen on validation seeds 1000-1099 (docs/SORT.md, "Wide turns").
SORT_WIDE_TURN: float = math.radians(60.0)
#: In the sorts, a reach whose hand comes within 6 cm above P_pick while 1.5 cm or more off it horizontally, or 20
#: degrees off its grasp yaw, is finished by the scripted reach (`Task.descent_guard`); Eq. 20 allows 1.22 cm. Chosen
#: on validation starts (sort, seeds 3,100,000,000..) and episodes (seeds 1000-1199): docs/SORT.md, "A guarded descent".
SORT_DESCENT_GUARD: DescentLimits = DescentLimits(height=0.06, lateral=0.015, yaw=math.radians(20.0))


#: In pick_place, a reach that after 100 steps is short of Eq. 20 and no nearer P_pick by 5 mm than 30 steps before is
#: finished by the scripted reach (`Task.stall_guard`); chosen on validation episodes (reset seeds 1e9 + 0..999):
#: docs/EXPERIMENTS.md, "A scripted finish for a stalled reach".
PICK_PLACE_STALL_GUARD: StallLimits = StallLimits(window=30, progress=0.005, after=100)
#: In pick_place, a reach that has tipped its object by more than 6 degrees is finished by the scripted reach at once
#: (`Task.tip_guard`); chosen on the same validation episodes: docs/EXPERIMENTS.md, "A scripted finish for a reach
#: that tips the box".
PICK_PLACE_TIP_GUARD: float = 6.0
#: In pick_place, a place that after 50 steps is short of Eq. 21 and no nearer P_place by 5 mm than 30 steps before is
#: finished by the scripted place (`Task.place_stall_guard`); chosen on validation episodes (`hrl run` seeds
#: 20000-20999 of each trial's options): docs/EXPERIMENTS.md, "A scripted finish for a stalled place".
PICK_PLACE_PLACE_STALL_GUARD: StallLimits = StallLimits(window=30, progress=0.005, after=50)


def sort_task(objects: tuple[str, ...] = ALL_OBJECTS) -> Task:
    """robosuite's PickPlace with `objects` in the left bin at once; success: every one in its own bin."""
    return Task(
        name="sort" if objects == ALL_OBJECTS else "sort_" + "_".join(objects),
        objects=tuple(objects), start="home", goal=goal_pick_then_place,
        termination=lambda env, info: bool(info["all_placed"]), success=all_placed,
        horizon=SORT_STEPS_PER_OBJECT * len(objects), options=("home", "reach", "grasp", "place", "release"),
        manager_options=("pick_place",), order=tuple(o for o in SORT_ORDER if o in objects),
        carry_clearance=SORT_CARRY_CLEARANCE, wide_turn=SORT_WIDE_TURN, descent_guard=SORT_DESCENT_GUARD,
        description=f"sort {', '.join(objects)} from the left bin each into its quarter of the right bin")


register_task(Task("pick_place", None, "home", goal_pick_then_place, on_info("object_placed"), selected_placed,
                   PICK_PLACE_HORIZON, stall_guard=PICK_PLACE_STALL_GUARD, tip_guard=PICK_PLACE_TIP_GUARD,
                   place_stall_guard=PICK_PLACE_PLACE_STALL_GUARD,
                   description="reach, grasp, place and release one object; terminates when it is placed (in its "
                               "quarter, out of the hand, at rest); a reach or a place that stalls, or a reach that "
                               "tips its object, is finished by its scripted controller"))
register_task(Task("pick_place_sac", None, "home", goal_pick_then_place, on_info("object_placed"), selected_placed,
                   PICK_PLACE_HORIZON,
                   description="pick_place with the trained reach and place to the end of every run, as the paper "
                               "runs them: no scripted finish when they stall"))
def reach_task(name: str, objects: Optional[tuple[str, ...]], description: str) -> Task:
    """A trained reach's task: goal P_pick, terminates on Eq. 20, 300 steps from home."""
    return Task(name, objects, "home", goal_pick, on_info("reach_eq20"), eq20, HORIZON, options=("reach",),
                description=description)


def place_task(name: str, objects: Optional[tuple[str, ...]], description: str) -> Task:
    """A trained place's task: the object held, goal P_place with the gripper held closed, terminates on Eq. 21."""
    return Task(name, objects, "held", goal_place, on_info("place_eq21"), eq21, HORIZON, options=("place",),
                gripper=HOLD_GRIPPER, description=description)


register_task(reach_task("reach", None, "reach the object's grasp point from home; terminates on Eq. 20"))
register_task(place_task("place", None, "carry the held object to its release point, gripper held closed; terminates "
                                        "on Eq. 21"))
register_task(sort_task())
register_task(sort_task(("can", "bread")))
register_task(sort_task(("cereal", "milk")))
# The trained options among the other objects (issue 24, "options in clutter"): reach and place with all four
# objects in the scene, started from a pool of the sort pipeline's own starts (`envs.start_pool`, `hrl record-starts`:
# `hrl train-option reach --task sort_reach --start-pool FILE`). Without a pool they start at home (reach) or after
# the scripted reach and grasp (place) with the first object of robosuite's order selected.
register_task(reach_task("sort_reach", ALL_OBJECTS, "reach the selected object's grasp point among all four objects; "
                                                    "terminates on Eq. 20"))
register_task(place_task("sort_place", ALL_OBJECTS, "carry the held object to its release point among the other "
                                                    "objects, gripper held closed; terminates on Eq. 21"))
