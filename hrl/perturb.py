"""Perturbations for robustness runs: `drop:P` opens the gripper during place, `miss:P` closes the grasp early.

Both act once per episode, with probability P, drawn from a `np.random.Generator` seeded from the episode's seed:

- `drop:P`: the first place option of the episode has its gripper action forced open (Eq. 11: the eighth action,
  - opens) from a random step in `DROP_STEPS` on, so the held object falls (place then ends `failed`: the object
  left the hand). A place that ends before that step is not perturbed.
- `miss:P`: the first reach of the episode is cut short: its termination returns `success` as soon as the grip
  site is within a random distance in `MISS_DISTANCE` of P_pick, before Eq. 20 holds, so the grasp that follows
  closes early, above or beside the grasp point.

`apply_perturbations(env, options, perturbations)` returns a wrapped env (its `reset(seed=...)` draws the episode's
perturbations) and the option list with place and reach wrapped. A manager can recover (reach and grasp again);
the fixed manager stops at the first failure.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence

import gymnasium as gym
import numpy as np

from envs.layout import P_EE, P_PICK
from envs.scripted import OPEN
from options.base import Option, Reason
from hrl.errors import UserError

KINDS: tuple[str, ...] = ("drop", "miss")
#: The valid forms, for error messages and --help.
FORMS: str = "drop:P or miss:P, with P a probability in [0, 1] (e.g. drop:0.3)"

#: Index of the gripper in the action (Eq. 10-11: seven joint torques, then the gripper; + closes, - opens).
GRIPPER_ACTION: int = 7
#: drop: the place step (1-based, inclusive range) from which the gripper is forced open. The scripted place
#: takes 50-300 steps, so a drop within its first 40 steps happens while the object is carried.
DROP_STEPS: tuple[int, int] = (5, 40)
#: miss: the reach ends once the grip site is closer than d to P_pick, d uniform in this range (m). Eq. 20 asks
#: for about 1.2 cm; from 3-5 cm the scripted grasp still caught most objects, from 6 cm on it closed on air in
#: 8 of 10 episodes (seeds 0-9, measured with the scripted reach).
MISS_DISTANCE: tuple[float, float] = (0.06, 0.12)
#: Mixed into the episode seed so the perturbation's draws do not repeat the env's own.
_SALT: int = 0x9E3779B1 & 0x7FFFFFFF


@dataclass(frozen=True)
class Perturbation:
    """One perturbation: `kind` ("drop" or "miss") with probability `p` per episode."""

    kind: str
    p: float

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise UserError(f"unknown perturbation {self.kind!r}: expected {FORMS}")
        if not (0.0 <= self.p <= 1.0) or not np.isfinite(self.p):
            raise UserError(f"perturbation probability must be in [0, 1], got {self.p}: expected {FORMS}")

    def __str__(self) -> str:
        return f"{self.kind}:{self.p:g}"


def parse_perturb(spec: str) -> Perturbation:
    """Parse `drop:P` or `miss:P`; anything else is a ValueError that names the valid forms."""
    kind, sep, prob = str(spec).strip().partition(":")
    if not sep or kind not in KINDS:
        raise UserError(f"bad --perturb value {spec!r}: expected {FORMS}")
    try:
        p = float(prob)
    except ValueError:
        raise UserError(f"bad --perturb value {spec!r}: P must be a number in [0, 1]; expected {FORMS}") from None
    if not (np.isfinite(p) and 0.0 <= p <= 1.0):
        raise UserError(f"bad --perturb value {spec!r}: P must be in [0, 1]; expected {FORMS}")
    return Perturbation(kind, p)


def parse_perturbs(specs: Optional[Sequence[str]]) -> tuple[Perturbation, ...]:
    """Parse each of `specs` (None or empty: none). A kind given twice is a ValueError."""
    out = tuple(parse_perturb(s) for s in (specs or ()))
    kinds = [p.kind for p in out]
    if len(set(kinds)) != len(kinds):
        raise UserError(f"--perturb names the same kind twice ({', '.join(map(str, out))}); give each kind once")
    return out


class EpisodeDraws:
    """This episode's perturbations, drawn at reset and used up by the wrapped options."""

    def __init__(self) -> None:
        self.drop_at: Optional[int] = None  # place step from which the gripper is forced open
        self.miss_within: Optional[float] = None  # m: the reach ends early inside this distance
        self.dropped = False  # the drop has been applied this episode
        self.missed = False  # the first reach has run (cut short or not)

    def draw(self, rng: np.random.Generator, perturbations: Sequence[Perturbation]) -> None:
        self.__init__()
        for p in perturbations:
            hit = rng.random() < p.p  # draw even when p is 0 or 1, so P does not shift the other draws
            if p.kind == "drop":
                at = int(rng.integers(DROP_STEPS[0], DROP_STEPS[1] + 1))
                self.drop_at = at if hit else None
            else:
                d = float(rng.uniform(*MISS_DISTANCE))
                self.miss_within = d if hit else None

    def as_info(self) -> dict[str, Any]:
        return {"drop_at": self.drop_at, "miss_within": self.miss_within}


class PerturbedEnv(gym.Wrapper):
    """Draws the episode's perturbations on each `reset`: from `seed` when given, else from a generator seeded once."""

    def __init__(self, env: gym.Env, perturbations: Sequence[Perturbation], draws: EpisodeDraws,
                 seed: Optional[int] = None) -> None:
        super().__init__(env)
        self.perturbations = tuple(perturbations)
        self.draws = draws
        self._rng = np.random.default_rng(None if seed is None else [seed, _SALT])

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        obs, info = self.env.reset(seed=seed, options=options)
        rng = np.random.default_rng([seed, _SALT]) if seed is not None else self._rng
        self.draws.draw(rng, self.perturbations)
        return obs, dict(info, perturbation=self.draws.as_info())


class _Wrapped(Option):
    """An option that delegates everything to `inner`."""

    def __init__(self, inner: Option, draws: EpisodeDraws) -> None:
        self.inner, self.draws = inner, draws
        self.name = inner.name
        self.budget = inner.budget
        if hasattr(inner, "budget_reason"):
            self.budget_reason = inner.budget_reason
        if hasattr(inner, "runs"):  # the policy this start runs: `options.runner.handed_over` reads its hand-over
            self.runs = inner.runs

    def can_start(self, obs: np.ndarray, info: Mapping[str, Any]) -> bool:
        return self.inner.can_start(obs, info)

    def start(self, env: Any) -> None:
        self.inner.start(env)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.inner.act(obs)

    def termination(self, obs: np.ndarray, info: Mapping[str, Any]) -> Optional[Reason]:
        return self.inner.termination(obs, info)


class DropPlace(_Wrapped):
    """Place whose gripper is forced open from step `draws.drop_at` of the episode's first perturbed run."""

    def start(self, env: Any) -> None:
        super().start(env)
        self._t = 0
        self._active = self.draws.drop_at is not None and not self.draws.dropped

    def act(self, obs: np.ndarray) -> np.ndarray:
        a = np.array(self.inner.act(obs), dtype=np.float32, copy=True)
        self._t += 1
        if self._active and self._t >= self.draws.drop_at:  # type: ignore[operator]
            a[GRIPPER_ACTION] = OPEN
            self.draws.dropped = True
        return a


class MissReach(_Wrapped):
    """Reach whose first run of the episode ends in `success` inside `draws.miss_within` of P_pick (before Eq. 20)."""

    def start(self, env: Any) -> None:
        super().start(env)
        self._active = self.draws.miss_within is not None and not self.draws.missed
        self.draws.missed = True

    def termination(self, obs: np.ndarray, info: Mapping[str, Any]) -> Optional[Reason]:
        reason = self.inner.termination(obs, info)
        if reason is None and self._active and np.linalg.norm(obs[P_EE] - obs[P_PICK]) < self.draws.miss_within:
            return Reason.SUCCESS  # cut short: the grasp that follows closes early
        return reason


def apply_perturbations(
    env: gym.Env,
    options: Sequence[Option],
    perturbations: Sequence[Perturbation],
    seed: Optional[int] = None,
) -> tuple[gym.Env, list[Option]]:
    """Wrap `env` and the place/reach options of `options` for `perturbations` (none: returned unchanged).

    `seed` seeds the draws of episodes reset without a seed; a reset with a seed draws from that seed alone.
    """
    perturbations = tuple(perturbations)
    if not perturbations:
        return env, list(options)
    names = [o.name for o in options]
    draws = EpisodeDraws()
    out: list[Option] = []
    for o in options:
        if o.name == "place" and any(p.kind == "drop" for p in perturbations):
            o = DropPlace(o, draws)
        elif o.name == "reach" and any(p.kind == "miss" for p in perturbations):
            o = MissReach(o, draws)
        out.append(o)
    for p in perturbations:
        need = "place" if p.kind == "drop" else "reach"
        if need not in names:
            raise UserError(f"--perturb {p} needs a {need!r} option; the options are {', '.join(names)}")
    return PerturbedEnv(env, perturbations, draws, seed), out
