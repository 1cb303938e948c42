"""Option checkpoints: atomic save, newest-first discovery, and loading with clear size errors."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np
import torch

from envs.layout import ACT_DIM, OBS_DIM, OBS_LAYOUT
from hrl.atomic import write_atomic

_CKPT = re.compile(r"ckpt_(\d+)\.pt$")


def layout_record() -> dict[str, list[int]]:
    """The observation layout (name -> [start, stop]) stored in every checkpoint."""
    return {k: [s.start, s.stop] for k, s in OBS_LAYOUT.items()}


def save(path: str | Path, state: dict[str, Any]) -> Path:
    """torch.save `state` to `path` atomically (temp file, fsync, rename)."""
    return write_atomic(path, lambda f: torch.save(state, f))


def checkpoints(run_dir: str | Path) -> list[Path]:
    """The run's `ckpt_<step>.pt` files, oldest first."""
    found = [(int(m.group(1)), p) for p in Path(run_dir).glob("ckpt_*.pt") if (m := _CKPT.search(p.name))]
    return [p for _, p in sorted(found)]


def newest(run_dir: str | Path) -> Optional[Path]:
    """The newest checkpoint in `run_dir`, or None."""
    c = checkpoints(run_dir)
    return c[-1] if c else None


def prune(run_dir: str | Path, keep: int) -> None:
    """Delete all but the newest `keep` checkpoints."""
    for p in checkpoints(run_dir)[:-keep]:
        p.unlink(missing_ok=True)


def file_hash(path: str | Path) -> str:
    """sha256 of a file (first 16 hex digits), for logs that name which checkpoint ran."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def load(path: str | Path) -> dict[str, Any]:
    """Load a checkpoint, checking that its observation and action sizes match the env's."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:  # a truncated or foreign file
        raise ValueError(f"{path} is not a readable hrl checkpoint ({type(exc).__name__}: {exc})") from exc
    if not isinstance(state, dict) or "agent" not in state:
        raise ValueError(f"{path} is not an hrl option checkpoint (no 'agent' entry)")
    obs_dim, act_dim = state["agent"]["dims"]
    if (obs_dim, act_dim) != (OBS_DIM, ACT_DIM):
        raise ValueError(
            f"checkpoint {path} has observation size {obs_dim} and action size {act_dim}, "
            f"but the env has observation size {OBS_DIM} and action size {ACT_DIM}"
        )
    if state.get("obs_layout") not in (None, layout_record()):
        raise ValueError(f"checkpoint {path} was trained with another observation layout: {state['obs_layout']}")
    return state


#: Entries of the agent state that acting needs; a policy export keeps only these.
_POLICY_KEYS = ("config", "dims", "actor", "obs_rms")


def export_policy(src: str | Path, dst: str | Path) -> Path:
    """Write the acting part of a training checkpoint (actor, obs normalizer, config): ~0.3 MB."""
    state = load(src)
    small = {
        "kind": "policy",
        "agent": {k: state["agent"][k] for k in _POLICY_KEYS},
        "obs_layout": state.get("obs_layout"),
        "train_config": state.get("train_config"),
        "step": state.get("step"),
        "source": Path(src).name,
    }
    return save(dst, small)


def load_policy(path: str | Path, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
    """A policy callable obs (52,) -> action (8,) from a training checkpoint or a policy export."""
    from hrl.sac import SACAgent, SACConfig

    a = load(path)["agent"]
    cfg = SACConfig.from_dict(dict(a["config"], device="cpu", torch_threads=0))
    agent = SACAgent(*a["dims"], cfg)
    agent.actor.load_state_dict(a["actor"])
    agent.obs_rms.load_state_dict(a["obs_rms"])
    return agent.policy_fn(deterministic=deterministic)
