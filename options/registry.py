"""The option registry: every option is declared once, here by name, and everything else looks it up.

An `OptionSpec` says what an option is: its name, how to build it (its initiation set, termination set
and budget live on the `Option` class it builds), whether it runs a trained policy (and the scripted
fallback used without one), whether it acts on a chosen object, and which per-episode flags it reports.
Managers, metrics, the MCAP option timeline, `hrl run` and manager checkpoints refer to options by these
names, never by position.

Adding an option is one module with one `register_option(OptionSpec(...))` call at import time
(`docs/EXTENDING.md` has a worked example; `tests/test_registry.py` adds a toy option that way). The
built-in options register in `options.builtin`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping, Optional, Sequence

from envs.errors import UserError
from options.base import Option, Reason
from options.runner import OptionResult

#: Builds an option from its policy (a callable obs (52,) -> action (8,)), or None for its scripted fallback.
OptionFactory = Callable[[Optional[Callable]], Option]


@dataclass(frozen=True)
class Flag:
    """A per-episode yes/no that an option reports: true once `rule` held for one of its runs in the episode.

    Its `name` is the key in `EpisodeResult.flags`, in `hrl run`'s JSON rates and in the MCAP episode outcome;
    `column` is its header in the printed table.
    """

    name: str
    rule: Callable[[OptionResult], bool]
    column: str = ""
    description: str = ""


def succeeded(r: OptionResult) -> bool:
    """The option reached its termination set."""
    return r.reason is Reason.SUCCESS


def failed_after_starting(r: OptionResult) -> bool:
    """The option failed after taking at least one step (not: it could not start)."""
    return r.reason is Reason.FAILED and r.steps > 0


@dataclass(frozen=True)
class OptionSpec:
    """One option, declared once.

    Attributes:
        name: its name in managers, tables, logs and checkpoints.
        build: option factory; receives the trained policy, or None (`trained` options then use their
            scripted fallback, the others ignore it).
        trained: whether it runs a policy trained with `hrl train-option NAME`.
        object_parameterized: whether it acts on a chosen object (reach(object), place(object)); the env
            shows that object's slots in the Eq. 9 observation while it runs.
        flags: the per-episode flags it reports (`Flag`).
        description: one line for `--help` and docs.
    """

    name: str
    build: OptionFactory
    trained: bool = False
    object_parameterized: bool = False
    flags: tuple[Flag, ...] = field(default_factory=tuple)
    description: str = ""
    parts: tuple[str, ...] = ()
    """For an option made of other options (`options.sequence`): their names; `build` then receives the built
    parts (a list of `Option`) instead of a policy."""


_REGISTRY: dict[str, OptionSpec] = {}


def register_option(spec: OptionSpec, *, replace: bool = False) -> OptionSpec:
    """Add `spec` to the registry (at import time of the module that declares it); returns it.

    Raises:
        ValueError: the name is taken (pass replace=True to redefine it) or a flag name is used by another option.
    """
    if spec.name in _REGISTRY and not replace:
        raise ValueError(f"an option named {spec.name!r} is already registered; choose another name or pass "
                         "replace=True")
    taken = {f.name: s.name for s in _REGISTRY.values() if s.name != spec.name for f in s.flags}
    clash = [f.name for f in spec.flags if f.name in taken]
    if clash:
        raise ValueError(f"option {spec.name!r}: flag(s) {clash} are reported by option(s) "
                         f"{sorted({taken[c] for c in clash})} already")
    _REGISTRY[spec.name] = spec
    return spec


def unregister_option(name: str) -> None:
    """Remove an option (for tests that register toy options)."""
    _REGISTRY.pop(name, None)


_discovered = False


def _load_builtins() -> None:
    """Import every module of the `options` package once, so each registers its options (the built-ins in
    `options.builtin`, `home` in `options.home`, and any module added beside them)."""
    global _discovered
    if _discovered:
        return
    _discovered = True
    import importlib
    import pkgutil

    import options

    import options.builtin  # noqa: F401  (reach, grasp, place, release first)

    for m in pkgutil.iter_modules(options.__path__):
        importlib.import_module(f"options.{m.name}")


def registered() -> list[str]:
    """Names of every registered option, in registration order (the built-ins first)."""
    _load_builtins()
    return list(_REGISTRY)


def option_spec(name: str) -> OptionSpec:
    """The spec registered as `name`; UserError naming the registered ones otherwise."""
    _load_builtins()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise UserError(f"no option named {name!r}; registered options: {', '.join(_REGISTRY)}") from None


def build_options(names: Sequence[str], policies: Optional[Mapping[str, Optional[Callable]]] = None,
                  built: Sequence[Option] = ()) -> list[Option]:
    """The options `names`, built in that order; `policies[name]` is handed to trained options (None or
    missing: their scripted fallback). A policy for an option that takes none is a UserError. An option made of
    parts gets them from `built` (options already built, e.g. with trained policies) where there, else built here."""
    policies = dict(policies or {})
    have = {o.name: o for o in built}
    out = []
    for name in names:
        spec = option_spec(name)
        if spec.parts:
            missing = [p for p in spec.parts if p not in have]
            have.update({o.name: o for o in build_options(missing, {k: policies.get(k) for k in missing if policies.get(k)})})
            out.append(spec.build([have[p] for p in spec.parts]))
            continue
        policy = policies.pop(name, None)
        if policy is not None and not spec.trained:
            raise UserError(f"option {name!r} runs no trained policy, but one was given for it")
        out.append(spec.build(policy))
    used = {p for n in names for p in option_spec(n).parts}
    extra = set(policies) - used
    if extra:
        raise UserError(f"policies given for option(s) {sorted(extra)} that are not in {list(names)}")
    return out


def episode_flags(names: Sequence[str]) -> list[Flag]:
    """The flags the options `names` report, in that order."""
    return [f for n in names for f in option_spec(n).flags]


def all_flags() -> list[Flag]:
    """The flags of every registered option, in registration order."""
    return episode_flags(registered())


def flags_of(name: str) -> tuple[Flag, ...]:
    """The flags option `name` reports; () for a name not registered (a test's ad-hoc option)."""
    _load_builtins()
    spec = _REGISTRY.get(name)
    return spec.flags if spec is not None else ()


def is_object_parameterized(name: str) -> bool:
    """Whether option `name` acts on a chosen object (False for a name not registered)."""
    _load_builtins()
    spec = _REGISTRY.get(name)
    return bool(spec is not None and spec.object_parameterized)
