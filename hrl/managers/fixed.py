"""The paper's fixed Reaching-Grasping-Reaching sequence (plus the release that drops the object in)."""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import numpy as np

from hrl.managers.base import Manager
from options.base import Reason
from options.runner import OptionResult


class FixedManager(Manager):
    """Runs option 0, 1, 2, ... in order; ends the episode after the last one or on any failure."""

    name = "fixed"

    def __init__(self, num_options: int) -> None:
        self.num_options = num_options

    def choose(
        self,
        obs: np.ndarray,
        info: Mapping[str, Any],
        can_start: np.ndarray,
        history: Sequence[OptionResult],
    ) -> Optional[int]:
        if history and history[-1].reason is not Reason.SUCCESS:
            return None  # a failed or timed-out option ends the fixed sequence
        nxt = len(history)
        return nxt if nxt < self.num_options else None
