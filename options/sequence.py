"""`pick_place(object)`: one option that runs home, reach, grasp, place and release on the chosen object.

A multi-object manager that chooses among (option, object) pairs of the primitive options spends most of its
decisions learning the order of reach, grasp, place and release, which is known; and each of its decisions costs
a whole option of simulation (about 2.5 s of CPU a decision in `sort` under an untrained policy). Over this option
the pairs are (pick_place, object): the manager learns what is open, which object next and when to come back to
one, in a few decisions an episode. It is declared with `parts`, so the registry builds it from the same option
objects (and trained policies) as the rest of the option list.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import numpy as np

from options.base import Option, Reason
from options.registry import Flag, OptionSpec, register_option, succeeded
from options.runner import handed_over

#: The parts, in order. One that cannot start where its turn comes (home at home, reach where Eq. 20 already holds)
#: is skipped.
PARTS: tuple[str, ...] = ("home", "reach", "grasp", "place", "release")


class SequenceOption(Option):
    """Runs `parts` in order on the selected object; succeeds when the last one does.

    A part that fails or spends its budget ends the sequence with FAILED, after a release if the hand still holds
    something (so the next choice starts with an empty hand). Initiation: the first part that can start here
    can, and the selected object is upright and not in its bin yet. Budget: the parts' budgets together.
    """

    budget_reason = Reason.FAILED

    def __init__(self, parts: Sequence[Option], name: str = "pick_place") -> None:
        self.name = name
        self.parts = list(parts)
        self._release = next((p for p in self.parts if p.name == "release"), None)
        self.budget = sum(p.budget for p in self.parts)
        self._env: Any = None
        self._i = -1
        self._t = 0
        self._failing = False
        self.trace: list[tuple[str, str, int]] = []  # (part, reason, steps) of the last run
        self.trace_scripted: list[bool] = []  # per trace entry: its scripted part finished it (`OptionResult`)

    def can_start(self, obs: np.ndarray, info: Mapping[str, Any]) -> bool:
        # not on an object in its bin, nor on one lying on its side or off the table (the top-down grasp of the
        # trained reach cannot take it: `info["object_upright"]`, multi-object tasks)
        if info.get("object_placed", False) or not info.get("object_upright", True):
            return False
        return any(p.can_start(obs, info) for p in self.parts[:2])  # home, or else reach

    def start(self, env: Any) -> None:
        self._env, self._i, self._failing, self.trace, self.trace_scripted = env, -1, False, [], []
        self._next(env.last_obs, env.last_info)

    def _next(self, obs: np.ndarray, info: Mapping[str, Any]) -> bool:
        """Start the next part that can start; False when none is left."""
        while self._i + 1 < len(self.parts):
            self._i += 1
            p = self.parts[self._i]
            if p.can_start(obs, info):
                p.start(self._env)
                self._t = 0
                return True
        return False

    @property
    def current(self) -> Option:
        return self.parts[self._i]

    def act(self, obs: np.ndarray) -> np.ndarray:
        self._t += 1
        return self.current.act(obs)

    def termination(self, obs: np.ndarray, info: Mapping[str, Any]) -> Optional[Reason]:
        p = self.current
        why = p.termination(obs, info)
        if why is None and self._t >= p.budget:
            why = getattr(p, "budget_reason", Reason.TIMEOUT)
        if why is None:
            return None
        self.trace.append((p.name, why.value, self._t))
        self.trace_scripted.append(handed_over(p))
        if self._failing:  # the release after a failed part has ended
            return Reason.FAILED
        if why is not Reason.SUCCESS:
            held = info.get("object_held", False) or info.get("any_held", False)
            if held and self._release is not None and p is not self._release:
                self._failing, self._i, self._t = True, self.parts.index(self._release), 0
                self._release.start(self._env)
                return None
            return Reason.FAILED
        if self._next(obs, info):
            return None
        return Reason.SUCCESS if info.get("object_placed", False) else Reason.FAILED


register_option(OptionSpec(
    "pick_place", lambda parts: SequenceOption(parts), object_parameterized=True, parts=PARTS,
    flags=(Flag("pick_placed", succeeded, "p&p", "a pick_place option put its object in its bin"),),
    description="home, reach, grasp, place and release on one object, as one option"))
