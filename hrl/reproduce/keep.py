"""Trials that carry over between machines: each finished stage's small artifacts are copied from the working
folder (OUT, `logs/reproduce`: checkpoints, replay buffers, event files) to a kept folder that is committed
(`results/reproduce`), and a new machine's OUT is filled back from it before any stage runs, so every finished
stage is skipped there.

Kept, with the same relative paths as in OUT:
- a training stage's `policy.pt` (about 340 kB), `config.json`, `curve.json`, `episodes.json` (its episodes'
  returns and successes, read from the event files, for Figures 7 and 8) and, where the recipe chooses its policy
  among snapshots, `selection.json` (`hrl.train.select`);
- each trial's manager (`manager.pt`, its best checkpoint on validation seeds), `config.json` and `best.json`;
- each table's JSON (and text table), and the folder's `stages.json`.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Iterable, Optional

from hrl.atomic import write_atomic, write_text_atomic

#: A training run's episodes ([[env step, return, success], ...]) read from its event files, kept for the figures.
EPISODES: str = "episodes.json"
#: Files of a training run folder worth keeping (the rest are checkpoints and event files).
RUN_FILES: tuple[str, ...] = ("policy.pt", "config.json", "curve.json", EPISODES, "selection.json")


def copy_atomic(src: Path, dst: Path) -> None:
    """Copy `src` to `dst` through a temp file and a rename: a reader never sees half a file."""
    write_atomic(dst, lambda f: f.write(src.read_bytes()))


def stage_files(artifact: Path) -> list[Path]:
    """The files under OUT to keep for the stage whose artifact is `artifact`."""
    folder = artifact.parent
    if artifact.name == "policy.pt":
        candidates = [folder / n for n in RUN_FILES]
    elif artifact.name.startswith("model_"):  # a manager trained before the per-trial stage
        candidates = [artifact, folder / "config.json"]
    elif artifact.name == "manager.pt":  # the trial's manager: the best on validation seeds, and how it was chosen
        candidates = [artifact, folder / "config.json", folder / "best.json"]
    else:
        candidates = [artifact, artifact.with_suffix(".txt")]
    return [p for p in candidates if p.is_file()]


def write_episodes(run_dir: Path) -> Optional[Path]:
    """`episodes.json` in `run_dir` from its event files ([[env step, return, success], ...]), or None without them."""
    from hrl.reproduce.report import episodes_from_events

    eps = episodes_from_events(run_dir)
    if not eps:
        return None
    return write_text_atomic(run_dir / EPISODES, json.dumps(eps) + "\n")


def keep_stage(out: Path, keep: Path, artifact: Path) -> list[Path]:
    """Copy the stage's files (`stage_files`) and its folder's `stages.json` from `out` to `keep`; returns the kept
    paths."""
    if artifact.name == "policy.pt":
        write_episodes(artifact.parent)
    files = stage_files(artifact)
    stages = _stage_folder(out, artifact) / "stages.json"
    if stages.is_file():
        files.append(stages)
    kept = []
    for src in files:
        dst = keep / src.relative_to(out)
        copy_atomic(src, dst)
        kept.append(dst)
    return kept


def restore(out: Path, keep: Path) -> list[Path]:
    """Copy into `out` every kept file it lacks (a new machine, or `logs/` deleted); returns what was copied.
    A file already in `out` is left alone: the working folder is never overwritten."""
    copied = []
    for src in _kept_files(keep):
        dst = out / src.relative_to(keep)
        if not dst.exists():
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst)
            copied.append(dst)
    return copied


def _kept_files(keep: Path) -> Iterable[Path]:
    if not keep.is_dir():
        return []
    return sorted(p for d in keep.iterdir() if d.is_dir() and _is_stage_folder(d.name) for p in d.rglob("*")
                  if p.is_file())


def _is_stage_folder(name: str) -> bool:
    return name == "shared" or (name.startswith("trial") and name[5:].isdigit())


def _stage_folder(out: Path, artifact: Path) -> Path:
    """OUT/trial<k> or OUT/shared: the first folder under `out` on the artifact's path."""
    return out / artifact.relative_to(out).parts[0]
