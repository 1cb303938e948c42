"""The manager contract: pick the next option from the observation and the options that can start."""

from __future__ import annotations

import abc
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from options.runner import OptionResult


class Manager(abc.ABC):
    """A high-level policy over options: one decision runs one option to its end (a semi-MDP step).

    The episode runner calls `reset()` at the start of an episode, then repeatedly
    `choose(obs, info, can_start, history)`:

    - obs: (52,) float32, the Eq. 9 observation (`envs.OBS_LAYOUT`) when the decision is made;
    - info: the env's last info (object_held, object_placed, ...);
    - can_start: (num_options,) bool, each option's initiation set at this state, in the order of
      the runner's option list;
    - history: the results of the options run so far in this episode.

    It returns the index of the option to run, or None to end the episode. If it picks an option
    whose initiation set does not hold, that option ends at once with `failed` and 0 steps
    (it costs a decision, not simulation time). What happens after a failed option is the
    manager's call: the fixed manager ends the episode, a learned one may try something else.
    """

    name: str
    """Name in tables and logs ("fixed", "learned")."""

    def reset(self) -> None:
        """Start of an episode."""

    @abc.abstractmethod
    def choose(
        self,
        obs: np.ndarray,
        info: Mapping[str, Any],
        can_start: np.ndarray,
        history: Sequence[OptionResult],
    ) -> Optional[int]:
        """Index of the next option, or None to stop."""
