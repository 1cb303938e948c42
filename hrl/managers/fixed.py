"""The paper's fixed Reaching-Grasping-Reaching sequence (plus the release that drops the object in)."""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import numpy as np

from hrl.managers.base import Choice, Manager, choice
from options.base import Reason
from options.runner import OptionResult

#: The sequence of the pick-and-place tasks (`envs.tasks.Task.options`).
PICK_PLACE_SEQUENCE: tuple[str, ...] = ("reach", "grasp", "place", "release")


class FixedManager(Manager):
    """Runs the options of `sequence` (names) in order; ends the episode after the last one or on any failure."""

    name = "fixed"

    def __init__(self, sequence: Sequence[str] = PICK_PLACE_SEQUENCE) -> None:
        if isinstance(sequence, (int, np.integer)) or not sequence:
            raise TypeError("FixedManager takes the option names to run in order, e.g. ('reach', 'grasp', ...)")
        self.sequence = tuple(sequence)

    def choose(
        self,
        obs: np.ndarray,
        info: Mapping[str, Any],
        can_start: Mapping[Choice, bool],
        history: Sequence[OptionResult],
    ) -> Optional[Choice]:
        if history and history[-1].reason is not Reason.SUCCESS:
            return None  # a failed or timed-out option ends the fixed sequence
        nxt = len(history)
        return self.sequence[nxt] if nxt < len(self.sequence) else None


class FixedOrderManager(Manager):
    """A multi-object task's fixed manager: the objects in a fixed order, each with the task's option sequence
    (home, reach, grasp, place, release for `sort`; an option that cannot start is skipped, e.g. home at home); a
    failed or timed-out option moves on to the next object (releasing first if something is still in the hand).
    After the last object, `passes - 1` more rounds over the objects not yet in their bins. An `optional` option
    (home) that fails or times out does not end the object's turn.
    """

    name = "fixed"

    def __init__(self, objects: Sequence[str], sequence: Sequence[str] = PICK_PLACE_SEQUENCE, passes: int = 2,
                 optional: Sequence[str] = ("home",)) -> None:
        from options.registry import is_object_parameterized

        self.optional = tuple(optional)
        if passes < 1:
            raise ValueError(f"passes must be at least 1, got {passes}")
        self.objects, self.sequence, self.passes = tuple(objects), tuple(sequence), passes
        self._param = {n: is_object_parameterized(n) for n in self.sequence}
        self.reset()

    def reset(self) -> None:
        self._queue: list[str] = list(self.objects)
        self._pass = 1
        self._k = 0  # position in the sequence for the current object
        self._seen = 0  # results of the episode already acted on
        self._releasing = False  # the last choice was a release after a failure

    def _key(self, obj: str) -> Choice:
        name = self.sequence[self._k]
        return choice(name, obj if self._param[name] else None)

    def choose(
        self,
        obs: np.ndarray,
        info: Mapping[str, Any],
        can_start: Mapping[Choice, bool],
        history: Sequence[OptionResult],
    ) -> Optional[Choice]:
        placed = dict(info.get("objects_placed", {}))
        if len(history) > self._seen:
            self._seen = len(history)
            last = history[-1]
            if self._releasing:
                self._releasing = False  # the release after a failure: the next object starts now
            elif last.reason is Reason.SUCCESS:
                self._k += 1
            elif last.option in self.optional:
                self._k += 1  # a helper option (home) that fell short: the object's sequence goes on
            else:  # failed or timed out: on to the next object, releasing first if the hand holds one
                self._k = len(self.sequence)
                if info.get("any_held", info.get("object_held", False)) and can_start.get("release", False):
                    self._advance()
                    self._releasing = True
                    return "release"
            if self._k >= len(self.sequence):
                self._advance()
        while True:
            while self._queue:
                obj = self._queue[0]
                if placed.get(obj, False) and self._k == 0:
                    self._queue.pop(0)
                    continue
                while self._k < len(self.sequence):  # an option that cannot start here is skipped
                    key = self._key(obj)
                    if can_start.get(key, True):
                        return key
                    self._k += 1
                self._advance()
            if self._pass >= self.passes:
                return None
            self._pass += 1
            self._queue = [o for o in self.objects if not placed.get(o, False)]
            self._k = 0

    def _advance(self) -> None:
        if self._queue:
            self._queue.pop(0)
        self._k = 0
