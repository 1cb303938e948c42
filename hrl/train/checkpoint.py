"""Option checkpoints: atomic save, newest-first discovery, and safe loading with one-line errors.

Every checkpoint is read with `torch.load(..., weights_only=True)`: tensors and plain data (dicts, lists,
tuples, numbers, strings) only, so a crafted file cannot run code on load. What is read is then checked
entry by entry; any problem is a `CheckpointError` that names the file and what is wrong.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np
import torch

from envs.layout import ACT_DIM, OBS_DIM, OBS_LAYOUT
from hrl.atomic import write_atomic
from hrl.errors import CheckpointError
from hrl.provenance import file_sha256
from hrl.torch_io import describe_error, safe_torch_load  # noqa: F401  (re-exported)

_CKPT = re.compile(r"ckpt_(\d+)\.pt$")


def layout_record() -> dict[str, list[int]]:
    """The observation layout (name -> [start, stop]) stored in every checkpoint."""
    return {k: [s.start, s.stop] for k, s in OBS_LAYOUT.items()}


def save(path: str | Path, state: dict[str, Any]) -> Path:
    """torch.save `state` to `path` atomically (temp file, fsync, rename). `state` must hold only tensors
    and plain data, or `load` will refuse it."""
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
    return file_sha256(path)[:16]


def _require(cond: bool, path: Path, what: str) -> None:
    if not cond:
        raise CheckpointError(f"{path} is not a usable hrl option checkpoint: {what}")


def _is_tensor_dict(d: Any) -> bool:
    return isinstance(d, dict) and len(d) > 0 and all(isinstance(k, str) and isinstance(v, torch.Tensor)
                                                      for k, v in d.items())


def load(path: str | Path, option: Optional[str] = None) -> dict[str, Any]:
    """Load an option checkpoint (a training `ckpt_*.pt` or a `policy.pt` export) and check its entries.

    Args:
        path: the file.
        option: "reach" or "place" to refuse a checkpoint of another option; None accepts either.

    Returns the checkpoint dict; its "agent" entry has at least "config" (dict), "dims" (obs, act),
    "actor" and "obs_rms" (tensor dicts).

    Raises:
        CheckpointError: the file is missing, unreadable, unsafe, malformed, for another option, or for
            another observation/action size or layout.
    """
    path = Path(path)
    state = safe_torch_load(path)
    _require(isinstance(state, dict), path, f"expected a dict, found {type(state).__name__}")
    agent = state.get("agent")
    _require(isinstance(agent, dict), path, "no 'agent' entry (a dict of the SAC agent's state)")
    for key in ("config", "dims", "actor", "obs_rms"):
        _require(key in agent, path, f"its 'agent' entry has no {key!r}")
    _require(isinstance(agent["config"], dict), path, "'agent.config' is not a dict of SAC settings")
    dims = agent["dims"]
    _require(isinstance(dims, (tuple, list)) and len(dims) == 2 and all(isinstance(x, int) for x in dims),
             path, f"'agent.dims' must be (observation size, action size), found {dims!r}")
    if tuple(dims) != (OBS_DIM, ACT_DIM):
        raise CheckpointError(
            f"checkpoint {path} has observation size {dims[0]} and action size {dims[1]}, "
            f"but the env has observation size {OBS_DIM} and action size {ACT_DIM}"
        )
    _require(_is_tensor_dict(agent["actor"]), path, "'agent.actor' is not a dict of weight tensors")
    rms = agent["obs_rms"]
    _require(_is_tensor_dict(rms) and {"mean", "var"} <= set(rms), path,
             "'agent.obs_rms' is not the observation normalizer (mean, var, count tensors)")
    for k in ("mean", "var"):
        _require(tuple(rms[k].shape) == (OBS_DIM,), path,
                 f"'agent.obs_rms.{k}' has shape {tuple(rms[k].shape)}, expected ({OBS_DIM},)")
    layout = state.get("obs_layout")
    if layout is not None and layout != layout_record():
        raise CheckpointError(f"checkpoint {path} was trained with another observation layout: {layout}")
    trained = checkpoint_option(state)
    if option is not None and trained is not None and trained != option:
        raise CheckpointError(
            f"{path} is a checkpoint of the {trained!r} option, not {option!r}; pass a {option} checkpoint"
        )
    return state


def checkpoint_option(state: dict[str, Any]) -> Optional[str]:
    """The option a loaded checkpoint was trained for ("reach", "place"), or None if it does not say."""
    tc = state.get("train_config")
    opt = tc.get("option") if isinstance(tc, dict) else None
    return opt if isinstance(opt, str) else None


#: Entries of the agent state that acting needs; a policy export keeps only these.
_POLICY_KEYS = ("config", "dims", "actor", "obs_rms")


def export_policy(src: str | Path, dst: str | Path) -> Path:
    """Write the acting part of a training checkpoint (actor, obs normalizer, config): ~0.3 MB."""
    return save_policy(load(src), dst, Path(src).name)


def save_policy(state: dict[str, Any], dst: str | Path, source: str) -> Path:
    """Write the acting part of a checkpoint state (as `Trainer.state` builds it) to `dst`; `source` names the
    checkpoint it is the policy of."""
    small = {
        "kind": "policy",
        "agent": {k: state["agent"][k] for k in _POLICY_KEYS},
        "obs_layout": state.get("obs_layout"),
        "train_config": state.get("train_config"),
        "step": state.get("step"),
        "source": source,
    }
    return save(dst, small)


def load_policy(path: str | Path, option: Optional[str] = None,
                deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
    """A policy callable obs (52,) -> action (8,) from a training checkpoint or a policy export.

    `option` ("reach"/"place") refuses a checkpoint of another option; see `load` for the other checks.
    """
    from hrl.sac import SACAgent, SACConfig

    path = Path(path)
    a = load(path, option)["agent"]
    try:
        cfg = SACConfig.from_dict(dict(a["config"], device="cpu", torch_threads=0))
    except ValueError as exc:
        raise CheckpointError(f"{path} is not a usable hrl option checkpoint: its SAC config: {exc}") from None
    agent = SACAgent(*a["dims"], cfg)
    for name, module in (("actor", agent.actor), ("obs_rms", agent.obs_rms)):
        try:
            module.load_state_dict(a[name])
        except RuntimeError as exc:  # missing/unexpected keys, wrong shapes
            raise CheckpointError(
                f"{path} is not a usable hrl option checkpoint: 'agent.{name}' does not fit the network its "
                f"config describes ({describe_error(exc)})"
            ) from None
    return agent.policy_fn(deterministic=deterministic)
