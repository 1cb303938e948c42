"""The episode runner: a manager drives options over a task's env until it stops or time runs out."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

import numpy as np

from hrl.managers.base import Manager, split_choice
from hrl.managers.choices import available, choices, is_multi_object, select_choice  # noqa: F401  (re-exported)
from options.base import Option
from options.runner import OptionResult, StepHook, run_option

#: Called when an option starts (option, step index in the episode) and ends (result, step index).
OptionHook = Callable[[str, Any, int], None]
#: Called when a part of a compound option (`options.sequence.SequenceOption`: pick_place's home, reach, grasp, ...)
#: starts ("start", part, None, step index) and ends ("end", part, reason, step index), as it runs.
PartHook = Callable[[str, str, Optional[str], int], None]


@dataclass
class EpisodeResult:
    """Outcome of one manager-driven episode.

    `flags` holds the per-episode flags the options report (`options.registry.Flag`: reach_eq20, grasp,
    place_eq21, dropped for the built-in ones), each readable as an attribute too (`result.reach_eq20`).
    """

    seed: Optional[int]
    object: str  # the object (single-object tasks), or the task's objects joined by "+"
    target_bin: int
    options: list[OptionResult] = field(default_factory=list)
    steps: int = 0
    ret: float = 0.0
    object_placed: bool = False  # the strict criterion (envs.placement): in its quarter, out of the hand, at rest
    end_state: str = ""  # where the object lies at the end: envs.pick_place_env.OBJECT_STATES
    flags: dict[str, bool] = field(default_factory=dict)
    objects_placed: dict[str, bool] = field(default_factory=dict)  # multi-object tasks: the strict criterion per object
    end_states: dict[str, str] = field(default_factory=dict)  # multi-object tasks: where each object lies at the end
    robosuite_placed: bool = False  # robosuite's own check at the end (grip site > 4.24 cm from the body origin)
    fingers_on_object: bool = False  # a gripper geom touched the object (any object, multi-object) at the end
    unplaced_because: list[str] = field(default_factory=list)  # envs.placement.Placement.why_not at the end

    def __getattr__(self, name: str) -> bool:
        # only called for names that are not fields: a registered option's flag reads as False until it held
        if name.startswith("_"):
            raise AttributeError(name)
        from options.registry import all_flags

        if name in self.__dict__.get("flags", {}) or any(f.name == name for f in all_flags()):
            return bool(self.__dict__.get("flags", {}).get(name, False))
        raise AttributeError(f"EpisodeResult has no field or option flag {name!r}")

    @property
    def switches(self) -> int:
        """Number of option starts after the first."""
        return max(len(self.options) - 1, 0)

    def option_sequence(self) -> list[str]:
        """The options run, in order, as `option:reason:steps` (e.g. "reach:success:42"; "reach@can:..."
        where a multi-object manager chose the object; a compound option's parts follow in brackets)."""
        return [f"{r.label}:{r.reason.value}:{r.steps}"
                + (" [" + " ".join(f"{p.option}:{p.reason.value}:{p.steps}" for p in r.parts) + "]" if r.parts else "")
                for r in self.options]

    def part_timeline(self) -> list[tuple[str, int, int, str]]:
        """(option/part, first step, last step, reason) per part of each compound option, from its trace (the parts
        that could not start are not there): "pick_place@cereal/reach", ..."""
        out, t = [], 0
        for r in self.options:
            u = t
            for p in r.parts:
                out.append((f"{r.label}/{p.option}", u + 1, u + p.steps, p.reason.value))
                u += p.steps
            t += r.steps
        return out

    def timeline(self) -> list[tuple[str, int, int, str]]:
        """(option, first step, last step, reason) per option run."""
        out, t = [], 0
        for r in self.options:
            out.append((r.label, t + 1 if r.steps else t, t + r.steps, r.reason.value))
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
    on_part: Optional[PartHook] = None,
) -> EpisodeResult:
    """Reset `env` (a pick_place or multi-object task) with `seed` and let `manager` run `options` until it stops."""
    obs, info = env.reset(seed=seed)
    base = env.unwrapped
    objects = tuple(getattr(base, "objects", (info["object"],)))
    multi = len(objects) > 1 or is_multi_object(env)
    res = EpisodeResult(seed=seed, object="+".join(objects) if multi else info["object"],
                        target_bin=-1 if multi else info["target_bin"])
    by_name = {o.name: o for o in options}
    keys = choices(env, options)
    bind = getattr(manager, "bind", None)
    if bind is not None:
        bind(env)
    manager.reset()
    for _ in range(max_decisions):
        can = available(env, by_name, keys, obs, info)
        if multi and not any(can.values()):
            break  # nothing can start any more (multi-object tasks)
        k = manager.choose(obs, info, can, res.options)
        if k is None:
            break
        if split_choice(k)[0] not in by_name:
            raise ValueError(f"the manager chose {k!r}, but the options are {list(by_name)}")
        name, obj, obs, info = select_choice(env, k, obs, info)
        opt = by_name[name]
        if on_option is not None:
            on_option("start", k if obj is None else f"{name}@{obj}", res.steps)

        hook = None if on_step is None else _offset(on_step, res.steps)
        parts = _PartWatch(opt, on_part, res.steps, hook) if on_part is not None and hasattr(opt, "parts") else None
        r = run_option(env, opt, obs, info, on_step=hook if parts is None else parts)
        if parts is not None:
            parts.finish(r)
        r.object = obj
        res.options.append(r)
        res.steps += r.steps
        res.ret += r.ret
        obs, info = r.obs, r.info
        _tally(res, r)
        if on_option is not None:
            on_option("end", r, res.steps)
        if r.terminated or r.truncated:
            break
    _finish(res, base, objects, multi)
    return res


def _finish(res: EpisodeResult, base: Any, objects: tuple[str, ...], multi: bool) -> None:
    """Fill the episode's outcome from the env's end state: the strict criterion, robosuite's check beside it, the
    final contact state and where each object lies (fake envs in unit tests may lack the placement methods)."""
    # the task's own success criterion (`envs.tasks.Task.success`); a test double's spec may have none
    success = getattr(getattr(base, "task", None), "success", None) or (
        lambda env: env.all_placed() if multi else env.object_placed())
    if multi:
        res.objects_placed = dict(base.placed_objects())
        res.object_placed = bool(success(base))
        current = base.object_name
        for o in objects:
            base.select(o)
            res.end_states[o] = base.object_state()
        base.select(current)
        res.end_state = "placed" if res.object_placed else "unplaced"
    else:
        res.object_placed = bool(success(base))
        state = getattr(base, "object_state", None)
        res.end_state = state() if state is not None else ("placed" if res.object_placed else "")
    placement = getattr(base, "placement", None)
    if placement is None:
        res.robosuite_placed = res.object_placed
        return
    parts = {o: placement(o) for o in objects}
    res.robosuite_placed = bool(base.robosuite_success())
    res.fingers_on_object = any(p.touching for p in parts.values())
    if multi:
        res.unplaced_because = sorted({f"{o}:{w}" for o, p in parts.items() if not p.placed for w in p.why_not()})
    else:
        res.unplaced_because = parts[objects[0]].why_not()


class _PartWatch:
    """A step hook that reports a compound option's parts to `on_part` as they take over (its `current` part acted
    on each step), then calls `inner`; `finish` ends the last part with the reason its trace gives."""

    def __init__(self, opt: Any, on_part: PartHook, t0: int, inner: Optional[StepHook]) -> None:
        self.opt, self.on_part, self.t0, self.inner = opt, on_part, t0, inner
        self.part: Optional[str] = None
        self.ended = 0  # trace entries already reported

    def _end(self, step: int, fallback: Optional[str]) -> None:
        trace = self.opt.trace
        reason = trace[self.ended][1] if len(trace) > self.ended else fallback
        self.ended = min(self.ended + 1, len(trace))
        self.on_part("end", self.part, reason, step)

    def __call__(self, i: int, a: np.ndarray, o: np.ndarray, rew: float, inf: Any) -> None:
        name = self.opt.current.name
        if name != self.part:  # the part before it has ended (its trace entry says how)
            if self.part is not None:
                self._end(self.t0 + i - 1, None)
            self.part = name
            self.on_part("start", name, None, self.t0 + i - 1)
        if self.inner is not None:
            self.inner(i, a, o, rew, inf)

    def finish(self, r: OptionResult) -> None:
        if self.part is not None:
            self._end(self.t0 + r.steps, r.reason.value)


def _offset(on_step: StepHook, t0: int) -> StepHook:
    """`on_step` with the option's step index turned into the episode's (t0 steps before the option)."""

    def hook(i: int, a: np.ndarray, o: np.ndarray, rew: float, inf: Any) -> None:
        on_step(t0 + i, a, o, rew, inf)

    return hook


def _tally(res: EpisodeResult, r: OptionResult) -> None:
    """OR each flag the option reports (`options.registry`) into the episode's flags."""
    from options.registry import flags_of

    for run in (r, *r.parts):  # a compound option's parts report their own flags (reach_eq20, place_eq21, ...)
        for f in flags_of(run.option):
            res.flags[f.name] = res.flags.get(f.name, False) or bool(f.rule(run))
