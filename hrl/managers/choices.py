"""What a manager may choose in an env's task, and whether each choice can start: the option names, and in a
multi-object task "option@object" for the object-parameterized options (`hrl.managers.base.Choice`). Used by the
episode runner and by the managers' training env alike."""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import numpy as np

from hrl.managers.base import Choice, choice, split_choice
from options.base import Option


def is_multi_object(env: Any) -> bool:
    """Whether `env`'s task has several objects in the scene (False for fake envs without a task spec)."""
    return bool(getattr(getattr(env.unwrapped, "task", None), "multi_object", False))


def select_choice(env: Any, c: Choice, obs: np.ndarray, info: Mapping[str, Any]
                  ) -> tuple[str, Optional[str], np.ndarray, Mapping[str, Any]]:
    """(option name, object, obs, info) for choice `c`: with an object, the env selects it first and obs and info
    are the refreshed ones; else they are `obs` and `info` as given."""
    name, obj = split_choice(c)
    if obj is not None:
        base = env.unwrapped
        base.select(obj)
        obs, info = base.last_obs, base.last_info
    return name, obj, obs, info


def choices(env: Any, options: Sequence[Option]) -> list[Choice]:
    """What a manager may choose in `env`'s task: the option names, and in a multi-object task
    "option@object" for every object-parameterized option and object."""
    from options.registry import is_object_parameterized

    base = env.unwrapped
    multi = is_multi_object(env)
    out: list[Choice] = []
    for o in options:
        if multi and is_object_parameterized(o.name):
            out.extend(choice(o.name, obj) for obj in base.objects)
        else:
            out.append(o.name)
    return out


def available(env: Any, by_name: Mapping[str, Option], keys: Sequence[Choice], obs: np.ndarray,
              info: Mapping[str, Any]) -> dict[Choice, bool]:
    """choice -> whether its option's initiation set holds now (for "option@object", with that object selected).
    The env's selected object is left as it was."""
    out: dict[Choice, bool] = {}
    base = env.unwrapped
    views: dict[str, tuple[np.ndarray, Mapping[str, Any]]] = {}
    current = getattr(base, "object_name", None)
    for k in keys:
        name, obj = split_choice(k)
        if obj is None:
            out[k] = bool(by_name[name].can_start(obs, info))
            continue
        if obj not in views:
            base.select(obj)
            views[obj] = (base.last_obs, base.last_info)
        out[k] = bool(by_name[name].can_start(*views[obj]))
    if views and current is not None:
        base.select(current)
    return out
