"""Episodes as a robomimic HDF5 dataset, the layout of robosuite's and MimicGen's datasets:

    data/                         attrs: env_args (JSON: env_name, type 1 = robosuite, env_kwargs), total, hrl (JSON)
      demo_<k>/                   attrs: num_samples, model_file (robosuite's model XML), seed, object, outcome (JSON),
                                         segments (JSON: option spans, end exclusive), option_names (JSON),
                                         final_state (the state after the last action)
        states   (N, S)           robosuite's flattened MuJoCo state before each action
        actions  (N, 8)           Eq. 10-11 torques and gripper, in [-1, 1]
        rewards  (N,)  dones (N,) Eq. 12-18; 1 at the last step
        option   (N,)             index into option_names of the option that acted
        obs/<key> (N, ...)        the Eq. 9 observation, whole ("eq9") and by slot (s_ee, s_pick, ..., gripper);
                                  camera frames as <camera>_image (N, H, W, 3) uint8
        next_obs/<key>            the same, after each action
    mask/<key>                    robomimic filter keys: "placed" (the strict criterion) and "failed"

Streaming: each finished episode is written to its own file under DIR/episodes/ (temp file, then rename), and
DIR/dataset.hdf5 is rewritten (temp file, then rename) as an index of external links to them, so a killed run
leaves a readable dataset holding every finished episode. `close()` copies everything into one self-contained
DIR/dataset.hdf5 and removes DIR/episodes/. Only the main process writes; workers send their records to it.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any, Mapping, Optional

import h5py
import numpy as np

from hrl.datasets.record import EpisodeRecord
from hrl.errors import UserError

#: The dataset file in the dataset folder.
FILENAME = "dataset.hdf5"
#: Per-episode files while a run is going on.
EPISODES = "episodes"


def _write_demo(g: h5py.Group, rec: EpisodeRecord, outcome: Mapping[str, Any], layout: Mapping[str, slice]) -> None:
    n = rec.steps
    g.attrs["num_samples"] = n
    g.attrs["model_file"] = rec.model_xml
    g.attrs["seed"] = rec.seed
    g.attrs["object"] = rec.object
    g.attrs["outcome"] = json.dumps(outcome)
    g.attrs["segments"] = json.dumps(rec.segments)
    g.attrs["option_names"] = json.dumps(rec.option_names)
    g.attrs["final_state"] = rec.states[n]  # the state after the last action (robomimic keeps those before)
    g.create_dataset("states", data=rec.states[:n])
    g.create_dataset("actions", data=rec.actions)
    g.create_dataset("rewards", data=rec.rewards)
    g.create_dataset("dones", data=rec.dones)
    g.create_dataset("option", data=rec.option)
    for grp, rows in (("obs", slice(0, n)), ("next_obs", slice(1, n + 1))):
        o = g.create_group(grp)
        o.create_dataset("eq9", data=rec.obs[rows])
        for key, sl in layout.items():
            o.create_dataset(key, data=rec.obs[rows, sl])
        for cam, frames in rec.frames.items():
            o.create_dataset(f"{cam}_image", data=frames[rows], compression="gzip", compression_opts=4,
                             chunks=(1,) + frames.shape[1:])


def _atomic_h5(path: Path) -> tuple[Path, Any]:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    return tmp, h5py.File(tmp, "w")


class RobomimicWriter:
    """Writes `EpisodeRecord`s into DIR as they finish (see the module docstring).

    env_args: robomimic's env_args (how to build the robosuite env that replays the states and actions).
    meta: the run's metadata (task, manager, command, checkpoint digests, package versions, control rate), stored as
    data.attrs["hrl"]. append: add to an existing dataset in DIR (else a non-empty DIR is refused).
    """

    def __init__(self, folder: str | Path, env_args: Mapping[str, Any], meta: Mapping[str, Any],
                 append: bool = False) -> None:
        from envs.layout import OBS_LAYOUT

        self.dir = Path(folder)
        self.path = self.dir / FILENAME
        self.env_args, self.meta = dict(env_args), dict(meta)
        self.layout = {k: v for k, v in OBS_LAYOUT.items()}
        if self.dir.exists() and not self.dir.is_dir():
            raise UserError(f"--dataset {self.dir} is a file; give a folder")
        existing = self.dir.is_dir() and any(self.dir.iterdir())
        if existing and not append:
            raise UserError(f"--dataset {self.dir} is not empty; add --append to add episodes to it, or give a new "
                            "folder")
        (self.dir / EPISODES).mkdir(parents=True, exist_ok=True)
        #: (file relative to DIR, group path inside it, placed, steps) of every demo, in order
        self.demos: list[tuple[str, str, bool, int]] = []
        if existing and self.path.exists():
            self._adopt_existing()
        else:
            for f in sorted((self.dir / EPISODES).glob("ep_*.hdf5")):  # a killed run's finished episodes
                self._adopt_file(f)

    def _adopt_file(self, f: Path) -> None:
        with h5py.File(f, "r") as h:
            for name in sorted(h["data"], key=lambda s: int(s.split("_")[1])):
                g = h["data"][name]
                placed = bool(json.loads(g.attrs["outcome"]).get("placed", False))
                self.demos.append((str(f.relative_to(self.dir)), f"/data/{name}", placed, int(g.attrs["num_samples"])))

    def _adopt_existing(self) -> None:
        with h5py.File(self.path, "r") as h:
            names = list(h["data"])
            linked = bool(names) and isinstance(h["data"].get(names[0], getlink=True), h5py.ExternalLink)
            env_args = json.loads(h["data"].attrs["env_args"])
        if env_args.get("env_name") != self.env_args.get("env_name"):
            raise UserError(f"--append: {self.path} holds {env_args.get('env_name')} episodes, this run "
                            f"{self.env_args.get('env_name')}")
        if linked:  # an index from a killed run: its episode files are the data
            for f in sorted((self.dir / EPISODES).glob("ep_*.hdf5")):
                self._adopt_file(f)
        else:  # a finished dataset: it becomes the first part
            part = self.dir / EPISODES / f"part_{len(list((self.dir / EPISODES).glob('part_*.hdf5'))):03d}.hdf5"
            shutil.move(self.path, part)
            self._adopt_file(part)

    def add(self, rec: EpisodeRecord, outcome: Mapping[str, Any]) -> None:
        """Store one episode (its file, then the index), both atomically."""
        k = len(self.demos)
        path = self.dir / EPISODES / f"ep_{k:06d}.hdf5"
        tmp, h = _atomic_h5(path)
        with h:
            _write_demo(h.create_group("data").create_group(f"demo_{k}"), rec, outcome, self.layout)
        os.replace(tmp, path)
        self.demos.append((str(path.relative_to(self.dir)), f"/data/demo_{k}", bool(outcome.get("placed", False)),
                           rec.steps))
        self._write_index()

    def _attrs(self, data: h5py.Group, total: int) -> None:
        data.attrs["env_args"] = json.dumps(self.env_args)
        data.attrs["total"] = total
        data.attrs["hrl"] = json.dumps(self.meta)

    def _masks(self, h: h5py.File) -> None:
        m = h.create_group("mask")
        for key, want in (("placed", True), ("failed", False)):
            names = [f"demo_{k}" for k, d in enumerate(self.demos) if d[2] == want]
            m.create_dataset(key, data=np.array(names, dtype="S"))

    def _write_index(self) -> None:
        tmp, h = _atomic_h5(self.path)
        with h:
            data = h.create_group("data")
            for k, (f, grp, _, _) in enumerate(self.demos):
                data[f"demo_{k}"] = h5py.ExternalLink(f, grp)
            self._attrs(data, sum(d[3] for d in self.demos))
            self._masks(h)
        os.replace(tmp, self.path)

    def close(self) -> Optional[Path]:
        """Copy every episode into one self-contained DIR/dataset.hdf5 (atomically) and remove DIR/episodes/."""
        tmp, h = _atomic_h5(self.path)
        with h:
            data = h.create_group("data")
            for k, (f, grp, _, _) in enumerate(self.demos):
                with h5py.File(self.dir / f, "r") as src:
                    src.copy(src[grp], data, name=f"demo_{k}")
            self._attrs(data, sum(d[3] for d in self.demos))
            self._masks(h)
        os.replace(tmp, self.path)
        shutil.rmtree(self.dir / EPISODES, ignore_errors=True)
        return self.path
