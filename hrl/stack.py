"""Builds the option list that a manager runs, by name from the option registry (`options.registry`)."""

from __future__ import annotations

from typing import Optional, Sequence

from options import Option
from options.registry import build_options as _build

#: The option sequence of the pick-and-place tasks: the paper's reach, grasp, place, and the release.
PICK_PLACE_OPTIONS: tuple[str, ...] = ("reach", "grasp", "place", "release")


def build_options(reach_policy: Optional[object] = None, place_policy: Optional[object] = None,
                  names: Sequence[str] = PICK_PLACE_OPTIONS) -> list[Option]:
    """The options `names` (default reach, grasp, place, release) with these trained policies.

    A policy of None uses the scripted fallback controller for that option.
    """
    policies = {k: v for k, v in (("reach", reach_policy), ("place", place_policy)) if v is not None and k in names}
    return _build(names, policies)
