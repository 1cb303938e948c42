"""The option contract: initiation set, policy, termination and step budget (Sutton et al.'s options)."""

from __future__ import annotations

import abc
from enum import Enum
from typing import Any, Mapping, Optional

import numpy as np


class Reason(str, Enum):
    """Why an option ended."""

    SUCCESS = "success"  # its termination set was reached (Eq. 20 for reach, Eq. 21 for place, ...)
    TIMEOUT = "timeout"  # its step budget was spent
    FAILED = "failed"  # it cannot succeed any more (fingers closed on air, object dropped, ...)


class Option(abc.ABC):
    """A temporally extended action over `envs.PickPlaceEnv`.

    A manager starts an option only where `can_start` holds; it then calls `act` once per control
    step and `termination` after each step, until it returns a `Reason` or `budget` steps pass.
    """

    name: str
    """Short name, used in logs and tables ("reach", "grasp", "place", "release")."""

    budget: int
    """Step budget: the most control steps (1/20 s each) one run of the option may take."""

    def can_start(self, obs: np.ndarray, info: Mapping[str, Any]) -> bool:
        """Initiation set. obs: (52,) float32 laid out by `envs.OBS_LAYOUT`; info: the env's last info."""
        return True

    def start(self, env: Any) -> None:
        """Called once when the option starts; `env` is the unwrapped `PickPlaceEnv` (for scripted options)."""

    @abc.abstractmethod
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Policy: obs (52,) -> action (8,) in [-1, 1] (Eq. 10-11)."""

    @abc.abstractmethod
    def termination(self, obs: np.ndarray, info: Mapping[str, Any]) -> Optional[Reason]:
        """Termination set: None to continue, else the reason to stop. The budget is checked by the runner."""
