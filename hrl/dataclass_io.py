"""Building frozen config dataclasses from (partial) dicts, with errors that name unknown keys."""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping, TypeVar

T = TypeVar("T")


def from_dict(cls: type[T], d: Mapping[str, Any]) -> T:
    """`cls(**d)`; missing keys take defaults, unknown keys raise ValueError naming them and the known ones."""
    known = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(d) - known)
    if unknown:
        raise ValueError(f"unknown {cls.__name__} keys {unknown}; known keys are {sorted(known)}")
    return cls(**dict(d))
