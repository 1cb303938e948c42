"""The manager contract: pick the next option from the observation and the options that can start."""

from __future__ import annotations

import abc
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from options.runner import OptionResult


#: What a manager chooses: a registered option's name ("grasp"), or for an object-parameterized option
#: among several objects, "option@object" ("reach@can"), as the logs, datasets and failure lists write it.
#: Never a position.
Choice = str
#: Between an option and its object in a choice. Manager checkpoints trained before it was "@" store ":"
#: ("reach:can"); `split_choice` and `normalize_choice` read both.
CHOICE_SEP: str = "@"


def choice(option: str, obj: Optional[str] = None) -> Choice:
    """The choice of `option`, on object `obj` (None: the selected object, or the only one)."""
    return option if obj is None else f"{option}{CHOICE_SEP}{obj}"


def split_choice(c: Choice) -> tuple[str, Optional[str]]:
    """"reach@can" (or the older "reach:can") -> ("reach", "can"); "grasp" -> ("grasp", None)."""
    text = str(c)
    opt, _, obj = text.partition(CHOICE_SEP if CHOICE_SEP in text else ":")
    return opt, (obj or None)


def normalize_choice(c: Choice) -> Choice:
    """A choice in today's form ("reach:can" from an older checkpoint -> "reach@can")."""
    return choice(*split_choice(c))


class Manager(abc.ABC):
    """A high-level policy over options: one decision runs one option to its end (a semi-MDP step).

    The episode runner calls `reset()` at the start of an episode, then repeatedly
    `choose(obs, info, can_start, history)`:

    - obs: (52,) float32, the Eq. 9 observation (`envs.OBS_LAYOUT`) when the decision is made (for the
      selected object, in a multi-object task);
    - info: the env's last info (object_held, object_placed, ...; objects_placed in multi-object tasks);
    - can_start: choice -> bool, in the runner's order: each option's initiation set at this state. The
      choices are the option names ("reach", "grasp", ...), and in a multi-object task "option@object" for
      the object-parameterized options ("reach@can", "place@milk", ...);
    - history: the results of the options run so far in this episode.

    It returns one of those choices, or None to end the episode. If it picks one whose initiation set does
    not hold, that option ends at once with `failed` and 0 steps (it costs a decision, not simulation time).
    What happens after a failed option is the manager's call: the fixed manager ends the episode, a learned
    one may try something else.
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
        can_start: Mapping[Choice, bool],
        history: Sequence[OptionResult],
    ) -> Optional[Choice]:
        """The next choice (a key of `can_start`), or None to stop."""


#: Decisions per episode before the runner stops it, per manager: the fixed manager's four options with room to spare,
#: and the retry manager at the learned manager's training limit (a like-for-like row). A fixed order over a
#: multi-object task gets PER_OBJECT_DECISIONS per object.
DECISION_LIMITS: dict[str, int] = {"fixed": 16, "retry": 10}
PER_OBJECT_DECISIONS: int = 12
#: The learned manager's limit in training (its checkpoint keeps it): 10 option choices for one object; in a
#: multi-object task, whose choices are whole pick_place options, 3 per object.
TRAIN_DECISIONS: int = 10
TRAIN_DECISIONS_PER_OBJECT: int = 3


def decision_limit(manager: str, task: Any) -> int:
    """How many decisions `manager` ("fixed" or "retry") may make in an episode of `task` (an `envs.tasks.Task`)."""
    if getattr(task, "multi_object", False):
        return PER_OBJECT_DECISIONS * len(task.objects)
    return DECISION_LIMITS[manager]


def training_decision_limit(task: Any) -> int:
    """The learned manager's decisions per training episode of `task` (`hrl train-manager`'s default)."""
    if getattr(task, "multi_object", False):
        return TRAIN_DECISIONS_PER_OBJECT * len(task.objects)
    return TRAIN_DECISIONS
