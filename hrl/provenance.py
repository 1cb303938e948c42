"""Where a result came from, recorded in every result JSON: the command, the code's git commit, the package versions
and the sha256 of each checkpoint used."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Mapping, Optional

#: Distributions whose versions decide the numbers.
PACKAGES: tuple[str, ...] = ("hrl", "robosuite", "mujoco", "torch", "rsl-rl-lib", "gymnasium", "numpy")


def git_commit(where: Path = Path(__file__).resolve().parent) -> Optional[str]:
    """The commit of the checkout `where` lies in, with "+dirty" if tracked files changed; None outside git."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=where,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return head.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def versions() -> dict[str, Optional[str]]:
    out: dict[str, Optional[str]] = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def file_sha256(path: str | Path) -> str:
    """The file's sha256 (hex), read in 1 MiB blocks: the one checkpoint digest of hrl (MCAP metadata, logs and
    result JSONs all derive theirs from it)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def command_line() -> list[str]:
    """sys.argv with the program's file name only (its folder is this machine's, not the run's)."""
    argv = list(sys.argv)
    if argv:
        argv[0] = os.path.basename(argv[0]) or argv[0]
    return argv


def provenance(checkpoints: Mapping[str, Optional[str | Path]]) -> dict:
    """{"argv", "commit", "versions", "checkpoints": {name: sha256, or None for no file (a scripted controller)}}
    for a result JSON."""
    return {"argv": command_line(), "commit": git_commit(), "versions": versions(),
            "checkpoints": {k: None if v is None or not Path(v).is_file() else file_sha256(v)
                            for k, v in checkpoints.items()}}
