"""Options over the pick-and-place env: the contract, Eq. 20/21, reach, grasp, place, release."""

from options.base import Option, Reason
from options.builtin import GraspOption, NoPolicyError, PlaceOption, ReachOption, ReleaseOption
from options.policies import (SAFE_Z, ByStartPose, PlaceStallGuard, ScriptedPlace, ScriptedReach, ScriptedRetreat,
                              StallGuard)
from options.predicates import place_done, reach_done
from options.runner import OptionResult, run_option

__all__ = [
    "ByStartPose", "GraspOption", "NoPolicyError", "Option", "OptionResult", "PlaceOption", "PlaceStallGuard",
    "ReachOption", "Reason",
    "ReleaseOption", "SAFE_Z", "ScriptedPlace", "ScriptedReach", "ScriptedRetreat", "StallGuard", "place_done",
    "reach_done", "run_option",
]
