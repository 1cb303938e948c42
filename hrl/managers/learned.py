"""The learned manager: a `Manager` that runs a policy trained by `hrl.train.manager_ppo` (PPO, rsl-rl) greedily.

A checkpoint `model_<iteration>.pt` carries the manager's metadata under `infos["manager"]` (option names,
observation size, masking, network), so `LearnedManager` needs nothing else to rebuild the policy.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np
import torch
from tensordict import TensorDict

from hrl.errors import CheckpointError
from hrl.torch_io import describe_error, safe_torch_load
from hrl.managers.base import Manager
from hrl.managers.categorical import MASK_KEY, MaskedMLPModel
from hrl.managers.multi_obs import manager_input
from hrl.managers.option_env import POLICY_KEY, manager_observation
from options.runner import OptionResult

#: rsl-rl class paths of the manager's distribution and network.
CATEGORICAL = "hrl.managers.categorical:CategoricalDistribution"
MASKED_MLP = "hrl.managers.categorical:MaskedMLPModel"
_CKPT = re.compile(r"^model_(\d+)\.pt$")


def latest_checkpoint(run_dir: str | Path) -> Optional[Path]:
    """The `model_<iteration>.pt` in `run_dir` with the highest iteration, or None."""
    d = Path(run_dir)
    if not d.is_dir():
        return None
    found = [(int(m.group(1)), p) for p in d.iterdir() if (m := _CKPT.match(p.name)) and p.is_file()]
    return max(found)[1] if found else None


def load_manager_file(path: Path) -> dict[str, Any]:
    """A manager checkpoint read with weights_only=True, checked to be a dict with the manager's metadata
    (`infos.manager`, a dict) and `actor_state_dict`; CheckpointError naming the file otherwise."""
    state = safe_torch_load(path, "manager checkpoint")
    meta = (state.get("infos") or {}).get("manager") if isinstance(state, dict) else None
    if not isinstance(meta, dict):
        raise CheckpointError(f"{path} is not a manager checkpoint (no manager metadata); train one with "
                              "`hrl train-manager`")
    missing = [k for k in _META_KEYS if k not in meta]
    if missing or not isinstance(state.get("actor_state_dict"), dict):
        what = f"its metadata lacks {missing}" if missing else "it has no 'actor_state_dict' of weights"
        raise CheckpointError(f"{path} is not a usable manager checkpoint: {what}")
    return state


#: Metadata entries every manager checkpoint carries (`infos.manager`).
_META_KEYS = ("option_names", "num_options", "obs_dim", "mask_invalid", "max_decisions", "actor")


def build_actor(meta: Mapping[str, Any]) -> MaskedMLPModel:
    """An untrained policy network shaped as `meta` (a checkpoint's `infos["manager"]`) describes."""
    obs = {POLICY_KEY: torch.zeros(1, meta["obs_dim"])}
    if meta["mask_invalid"]:
        obs[MASK_KEY] = torch.ones(1, meta["num_options"], dtype=torch.bool)
    a = meta["actor"]
    return MaskedMLPModel(
        TensorDict(obs, batch_size=[1]), {"actor": [POLICY_KEY]}, "actor", 1,
        hidden_dims=a["hidden_dims"], activation=a["activation"], obs_normalization=a["obs_normalization"],
        distribution_cfg={"class_name": CATEGORICAL, "num_options": meta["num_options"]},
    )


class LearnedManager(Manager):
    """Runs a trained manager policy greedily: the most likely option among those it may choose.

    With a checkpoint trained with `mask_invalid`, options that cannot start are never chosen. Without, the policy
    may pick one; the episode runner then fails it at once (0 steps), as in training. It never stops an episode
    itself: the runner's `max_decisions` (train with the same, `max_decisions` here) or the env's horizon does.
    """

    name = "learned"

    def __init__(self, checkpoint: str | Path, option_names: Optional[Sequence[str]] = None,
                 device: str = "cpu") -> None:
        """Args:
        checkpoint: a `model_<iteration>.pt` from `hrl train-manager`, or its run folder (the newest one there).
        option_names: the runner's option list, to check against the checkpoint's (e.g. [o.name for o in options]).
        """
        path = Path(checkpoint)
        if path.is_dir():
            found = latest_checkpoint(path)
            if found is None:
                raise FileNotFoundError(f"no manager checkpoint model_<iteration>.pt in {path}; train one with `hrl train-manager`")
            path = found
        if not path.is_file():
            raise FileNotFoundError(f"manager checkpoint {path} not found; train one with `hrl train-manager --run-dir DIR`")
        state = load_manager_file(path)  # tensors and plain data only
        meta = state["infos"]["manager"]
        try:
            actor = build_actor(meta)
            actor.load_state_dict(state["actor_state_dict"])
        except (KeyError, RuntimeError, TypeError, ValueError) as exc:
            raise CheckpointError(f"{path} is not a usable manager checkpoint: its actor does not fit its "
                                  f"metadata ({describe_error(exc)})") from None
        self.checkpoint = path
        self._setup(actor, meta, option_names, device)

    @classmethod
    def from_policy(cls, actor: MaskedMLPModel, meta: Mapping[str, Any],
                    option_names: Optional[Sequence[str]] = None, device: str = "cpu") -> "LearnedManager":
        """A manager over an in-memory policy (e.g. `runner.alg.get_policy()`, `runner.meta`)."""
        self = cls.__new__(cls)
        self.checkpoint = None
        self._setup(actor, meta, option_names, device)
        return self

    def _setup(self, actor: MaskedMLPModel, meta: Mapping[str, Any], option_names: Optional[Sequence[str]],
               device: str) -> None:
        from hrl.managers.base import normalize_choice

        trained = [normalize_choice(n) for n in meta["option_names"]]  # older checkpoints: "reach:can"
        if option_names is not None and [normalize_choice(n) for n in option_names] != trained:
            raise CheckpointError(
                f"the manager was trained over options {trained}, but was given {list(option_names)}"
            )
        self.actor = actor.to(device).eval()
        self.meta = dict(meta, option_names=trained)
        self.option_names: list[str] = trained
        self.num_options: int = int(meta["num_options"])
        self.mask_invalid: bool = bool(meta["mask_invalid"])
        self.max_decisions: int = int(meta["max_decisions"])
        self.device = device
        self.env_ref: Any = None

    def _mask(self, can_start: Mapping[str, bool]) -> np.ndarray:
        """can_start (choice -> bool) as a (K,) mask in the order the manager was trained with."""
        if not isinstance(can_start, Mapping):
            raise TypeError("can_start must map each choice (option name) to whether it can start")
        if sorted(can_start) != sorted(self.option_names):
            raise CheckpointError(f"the manager was trained over options {self.option_names}, but was given "
                                  f"{list(can_start)}")
        return np.array([bool(can_start[n]) for n in self.option_names], dtype=bool)

    def _input(self, obs: np.ndarray, info: Mapping[str, Any], can_start: Mapping[str, bool],
               history: Sequence[OptionResult]) -> TensorDict:
        mask = self._mask(can_start)
        last = history[-1] if history else None
        k = self.option_names.index(last.label) if last is not None else None
        if self.meta.get("observation", "single") == "multi":
            if self.env_ref is None:
                raise RuntimeError("a multi-object manager needs the env: call bind(env) first (run_episode does)")
            x = manager_input(self.env_ref, k, last.reason if last is not None else None, self.num_options)
        else:
            x = manager_observation(obs, info, k, last.reason if last is not None else None, self.num_options)
        if x.shape[0] != self.meta["obs_dim"]:
            raise ValueError(f"manager observation has {x.shape[0]} values; the checkpoint expects {self.meta['obs_dim']}")
        td = {POLICY_KEY: torch.as_tensor(x, device=self.device)[None]}
        if self.mask_invalid:
            td[MASK_KEY] = torch.as_tensor(mask, device=self.device)[None]
        return TensorDict(td, batch_size=[1], device=self.device)

    def probabilities(self, obs: np.ndarray, info: Mapping[str, Any], can_start: Mapping[str, bool],
                      history: Sequence[OptionResult]) -> dict[str, float]:
        """choice -> the policy's probability of it (masked ones are 0)."""
        with torch.inference_mode():
            logits = self.actor.logits(self._input(obs, info, can_start, history))
        p = torch.softmax(logits, dim=-1)[0].cpu().numpy()
        return {n: float(v) for n, v in zip(self.option_names, p)}

    def bind(self, env: Any) -> None:
        """Give the manager the env (unwrapped); needed by multi-object managers, whose observation holds
        every object's pose and whether it is placed (`hrl.managers.multi_obs`)."""
        self.env_ref = env.unwrapped

    def choose(self, obs: np.ndarray, info: Mapping[str, Any], can_start: Mapping[str, bool],
               history: Sequence[OptionResult]) -> Optional[str]:
        with torch.inference_mode():
            k = self.actor(self._input(obs, info, can_start, history))
        return self.option_names[int(k.reshape(-1)[0].item())]
