"""Loading torch files safely (tensors and plain data only), with one-line errors: used by every layer of hrl that
reads a checkpoint (option policies, managers, reports)."""

from __future__ import annotations

import pickle
import re
from pathlib import Path
from typing import Any

import torch

from hrl.errors import CheckpointError


def describe_error(exc: BaseException, limit: int = 200) -> str:
    """The exception's message on one line (its lines joined), at most `limit` characters."""
    if isinstance(exc, KeyError):
        return f"missing entry {exc.args[0]!r}" if exc.args else "missing entry"
    line = " ".join(part.strip() for part in str(exc).splitlines() if part.strip()) or type(exc).__name__
    return line if len(line) <= limit else line[: limit - 3] + "..."


def safe_torch_load(path: str | Path, what: str = "checkpoint") -> Any:
    """`torch.load(path, weights_only=True)` on the CPU, every failure a one-line CheckpointError.

    A file that holds other Python objects than tensors and plain data (a pickled class, a function call)
    is refused without running anything of it.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{what} {path} does not exist")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        found = re.search(r"GLOBAL ([\w.]+)", str(exc))
        if found is None:  # not a pickle of anything (random bytes): unreadable, not unsafe
            raise CheckpointError(f"{path} is not a readable {what} (not a torch checkpoint file)") from None
        raise CheckpointError(
            f"{path}: refused to load: it holds Python objects ({found.group(1)}) besides tensors and plain data, "
            "which hrl never writes; nothing in it was run. Use a checkpoint written by hrl"
        ) from None
    except Exception as exc:  # truncated zip, random bytes, another format
        raise CheckpointError(
            f"{path} is not a readable {what} (truncated or not a torch file: {type(exc).__name__}: {describe_error(exc)})"
        ) from None
