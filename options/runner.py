"""Runs one option on an environment until its termination, its budget or the episode's end."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Optional

import numpy as np

from options.base import Option, Reason


@dataclass
class OptionResult:
    """What one run of an option did."""

    option: str
    reason: Reason
    steps: int
    ret: float  # sum of the env's rewards over the option's steps
    obs: np.ndarray  # (52,) the observation after the option's last step
    info: Mapping[str, Any] = field(repr=False)
    terminated: bool = False  # the env episode terminated during the option
    truncated: bool = False  # the env episode hit its horizon during the option
    object: Optional[str] = None  # the object it acted on, where a multi-object task's manager chose one
    scripted_finish: bool = False
    """The scripted part of the option's policy finished it (an `options.policies.ScriptedFinish`, StallGuard or
    DescentGuard, handed over)."""
    parts: tuple["OptionResult", ...] = ()
    """A compound option's parts as they ran (`options.sequence.SequenceOption.trace`): name, reason and steps each;
    their obs and info are the compound's last."""

    @property
    def label(self) -> str:
        """"reach" or, with an object chosen, "reach@can" (the manager's choice, `hrl.managers.base.choice`)."""
        return self.option if self.object is None else f"{self.option}@{self.object}"


#: Called after every step: (step index within the option, action, obs, reward, info).
StepHook = Callable[[int, np.ndarray, np.ndarray, float, Mapping[str, Any]], None]


def handed_over(option: Any) -> bool:
    """Whether the scripted part of `option`'s policy took over in its last run (an `options.policies.ScriptedFinish`
    handed over)."""
    runs = getattr(option, "runs", None)
    return bool(getattr(runs(), "handed", False)) if runs is not None else False


def run_option(
    env: Any,
    option: Option,
    obs: Optional[np.ndarray] = None,
    info: Optional[Mapping[str, Any]] = None,
    on_step: Optional[StepHook] = None,
) -> OptionResult:
    """Run `option` on `env` (a gymnasium env over `PickPlaceEnv`) from its current state.

    `obs` and `info` default to the env's last observation and info. Returns `Reason.FAILED`
    with no step taken if the option's initiation set does not hold.
    """
    base = env.unwrapped
    obs = base.last_obs if obs is None else obs
    info = base.last_info if info is None else info
    if not option.can_start(obs, info):
        return OptionResult(option.name, Reason.FAILED, 0, 0.0, obs, info)
    option.start(base)
    ret, steps = 0.0, 0
    terminated = truncated = False
    reason: Optional[Reason] = None
    while reason is None:
        action = option.act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        ret += reward
        steps += 1
        if on_step is not None:
            on_step(steps, action, obs, reward, info)
        reason = option.termination(obs, info)
        if reason is None and steps >= option.budget:
            reason = getattr(option, "budget_reason", Reason.TIMEOUT)
        if reason is None and (terminated or truncated):
            reason = Reason.TIMEOUT  # the env's episode ended under the option (see `terminated`, `truncated`)
    trace = getattr(option, "trace", ())
    scripted_parts = list(getattr(option, "trace_scripted", ())) + [False] * len(trace)
    parts = tuple(OptionResult(name, Reason(why), n, 0.0, obs, info, scripted_finish=s)
                  for (name, why, n), s in zip(trace, scripted_parts))
    scripted = handed_over(option)
    return OptionResult(option.name, reason, steps, ret, obs, info, terminated, truncated, scripted_finish=scripted,
                        parts=parts)
