"""A hand-written recovery baseline: the fixed sequence, but a failed option sends it back to reach."""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import numpy as np

from hrl.managers.base import Choice, Manager
from options.base import Reason
from options.runner import OptionResult

REACH, GRASP, PLACE, RELEASE = "reach", "grasp", "place", "release"


class RetryManager(Manager):
    """reach, grasp, place, release; after any failure or time-out, reach again (until the decision limit).

    If the object already lies in its bin (a lucky drop), it releases (moves the gripper away) and stops.
    It is the rule a person would write for recovery; a learned manager should match or beat it. With
    the same options, the gap between it and `fixed` is what recovery can gain at most by
    re-trying, so a learned manager far below it has not learned, and one near it is limited by the
    options (what reach and grasp can do from where a dropped object lies), not by the manager.
    """

    name = "retry"

    def choose(
        self,
        obs: np.ndarray,
        info: Mapping[str, Any],
        can_start: Mapping[Choice, bool],
        history: Sequence[OptionResult],
    ) -> Optional[Choice]:
        last = history[-1] if history else None
        if info.get("object_placed"):
            return None if last is not None and last.option == "release" else RELEASE
        if last is None or last.reason is not Reason.SUCCESS:
            return self._again(can_start)
        nxt = {"reach": GRASP, "grasp": PLACE, "place": RELEASE}.get(last.option)
        return self._again(can_start) if nxt is None else nxt  # after a release that left the object outside its bin

    @staticmethod
    def _again(can_start: Mapping[Choice, bool]) -> Optional[Choice]:
        """Start over: reach, or the grasp where the hand is already at P_pick (Eq. 20 holds, so reach
        cannot start); None (stop) when neither can (fingers closed at P_pick)."""
        if can_start.get(REACH, False):
            return REACH
        return GRASP if can_start.get(GRASP, False) else None
