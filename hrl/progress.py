"""Progress bars for long work (tqdm), quiet when not on a terminal unless asked."""

from __future__ import annotations

import sys
from typing import Any

from tqdm.auto import tqdm


def progress(total: int, desc: str, unit: str = "it", **kw: Any) -> tqdm:
    """A tqdm bar on stderr; disabled when stderr is not a terminal (CI logs stay readable)."""
    return tqdm(total=total, desc=desc, unit=unit, dynamic_ncols=True, file=sys.stderr,
                disable=kw.pop("disable", not sys.stderr.isatty()), **kw)
