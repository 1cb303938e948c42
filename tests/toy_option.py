"""A toy option added the way docs/EXTENDING.md says: this one module and its registration, nothing else edited.

`pause` holds the arm still (zero torques: robosuite's gravity compensation keeps it in place) for 3 steps and
reports the per-episode flag `paused`.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional

import numpy as np

from options.base import Option, Reason
from options.registry import Flag, OptionSpec, register_option, succeeded


class PauseOption(Option):
    name = "pause"
    budget = 10

    def start(self, env: Any) -> None:
        self._t = 0

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros(8, dtype=np.float32)

    def termination(self, obs: np.ndarray, info: Mapping[str, Any]) -> Optional[Reason]:
        self._t += 1
        return Reason.SUCCESS if self._t >= 3 else None


SPEC = register_option(OptionSpec("pause", lambda policy: PauseOption(),
                                  flags=(Flag("paused", succeeded, "paused", "the pause option ran to its end"),),
                                  description="hold still for 3 steps"), replace=True)
