"""The episode runner: a manager drives options over the pick_place env until it stops or time runs out."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

import numpy as np

from hrl.managers.base import Manager
from options.base import Option, Reason
from options.runner import OptionResult, StepHook, run_option

#: Called when an option starts (option, step index in the episode) and ends (result, step index).
OptionHook = Callable[[str, Any, int], None]


@dataclass
class EpisodeResult:
    """Outcome of one manager-driven episode."""

    seed: Optional[int]
    object: str
    target_bin: int
    options: list[OptionResult] = field(default_factory=list)
    steps: int = 0
    ret: float = 0.0
    object_placed: bool = False  # strict success: robosuite's check, object in its bin
    reach_eq20: bool = False  # the reach option ended in success (Eq. 20)
    grasp: bool = False  # the grasp option ended in success (object held)
    place_eq21: bool = False  # the place option ended in success (Eq. 21)
    dropped: bool = False  # the object left the hand after a successful grasp, before release
    end_state: str = ""  # where the object lies at the end: envs.pick_place_env.OBJECT_STATES

    @property
    def switches(self) -> int:
        """Number of option starts after the first."""
        return max(len(self.options) - 1, 0)

    def option_sequence(self) -> list[str]:
        """The options run, in order, as `option:reason:steps` (e.g. "reach:success:42")."""
        return [f"{r.option}:{r.reason.value}:{r.steps}" for r in self.options]

    def timeline(self) -> list[tuple[str, int, int, str]]:
        """(option, first step, last step, reason) per option run."""
        out, t = [], 0
        for r in self.options:
            out.append((r.option, t + 1 if r.steps else t, t + r.steps, r.reason.value))
            t += r.steps
        return out


def run_episode(
    env: Any,
    manager: Manager,
    options: Sequence[Option],
    seed: Optional[int] = None,
    on_step: Optional[StepHook] = None,
    on_option: Optional[OptionHook] = None,
    max_decisions: int = 16,
) -> EpisodeResult:
    """Reset `env` (task pick_place) with `seed` and let `manager` run `options` until it stops."""
    obs, info = env.reset(seed=seed)
    base = env.unwrapped
    res = EpisodeResult(seed=seed, object=info["object"], target_bin=info["target_bin"])
    manager.reset()
    for _ in range(max_decisions):
        can = np.array([o.can_start(obs, info) for o in options], dtype=bool)
        k = manager.choose(obs, info, can, res.options)
        if k is None:
            break
        opt = options[k]
        if on_option is not None:
            on_option("start", opt.name, res.steps)

        r = run_option(env, opt, obs, info, on_step=None if on_step is None else _offset(on_step, res.steps))
        res.options.append(r)
        res.steps += r.steps
        res.ret += r.ret
        obs, info = r.obs, r.info
        _tally(res, r)
        if on_option is not None:
            on_option("end", r, res.steps)
        if r.terminated or r.truncated:
            break
    res.object_placed = bool(base.object_placed())
    state = getattr(base, "object_state", None)  # fake envs in unit tests may lack it
    res.end_state = state() if state is not None else ("placed" if res.object_placed else "")
    return res


def _offset(on_step: StepHook, t0: int) -> StepHook:
    """`on_step` with the option's step index turned into the episode's (t0 steps before the option)."""

    def hook(i: int, a: np.ndarray, o: np.ndarray, rew: float, inf: Any) -> None:
        on_step(t0 + i, a, o, rew, inf)

    return hook


def _tally(res: EpisodeResult, r: OptionResult) -> None:
    ok = r.reason is Reason.SUCCESS
    if r.option == "reach":
        res.reach_eq20 |= ok
    elif r.option == "grasp":
        res.grasp |= ok
    elif r.option == "place":
        res.place_eq21 |= ok
        if r.reason is Reason.FAILED and r.steps > 0:
            res.dropped = True
