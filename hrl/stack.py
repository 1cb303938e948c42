"""Builds the option list that a manager runs: reach, grasp, place, release, from checkpoints or scripts."""

from __future__ import annotations

from typing import Optional

from options import GraspOption, Option, PlaceOption, ReachOption, ReleaseOption, ScriptedPlace, ScriptedReach


def build_options(reach_policy: Optional[object] = None, place_policy: Optional[object] = None) -> list[Option]:
    """The option list in the fixed order reach, grasp, place, release.

    A policy of None uses the scripted fallback controller for that option.
    """
    return [
        ReachOption(reach_policy if reach_policy is not None else ScriptedReach()),
        GraspOption(),
        PlaceOption(place_policy if place_policy is not None else ScriptedPlace()),
        ReleaseOption(),
    ]
