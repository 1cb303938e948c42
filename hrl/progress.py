"""Progress bars for long work (tqdm): live on a terminal, a line every 30 s in a log file."""

from __future__ import annotations

import sys
from typing import Any

from tqdm.auto import tqdm


def progress(total: int, desc: str, unit: str = "it", **kw: Any) -> tqdm:
    """A tqdm bar on stderr; when stderr is not a terminal (nohup, CI) it refreshes every 30 s."""
    tty = sys.stderr.isatty()
    kw.setdefault("mininterval", 0.1 if tty else 30.0)
    return tqdm(total=total, desc=desc, unit=unit, dynamic_ncols=tty, file=sys.stderr, ascii=not tty, **kw)
