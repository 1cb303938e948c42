"""SACConfig: every hyperparameter of the SAC learner in one frozen dataclass, with dict/JSON round-trips."""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Union

from hrl.dataclass_io import from_dict, read_json
from hrl.errors import UserError


#: Values of `SACConfig.update_dtype`.
UPDATE_DTYPES: tuple[str, ...] = ("float32", "bfloat16", "auto")
#: CPU flags (Linux /proc/cpuinfo) of native bfloat16 products; without one, oneDNN emulates them, slower than float32.
BF16_CPU_FLAGS: frozenset[str] = frozenset({"avx512_bf16", "amx_bf16"})


def cpu_flags() -> frozenset[str]:
    """This CPU's feature flags from /proc/cpuinfo (empty where there is none: not Linux)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return frozenset()


def resolve_update_dtype(update_dtype: str, device: str = "cpu") -> str:
    """"float32" or "bfloat16" for a `SACConfig.update_dtype`: "auto" is bfloat16 where the products run natively in
    it (a CUDA GPU that supports it; a CPU with AVX512-BF16 or AMX, `BF16_CPU_FLAGS`), else float32."""
    if update_dtype != "auto":
        return update_dtype
    if device.startswith("cuda"):
        import torch

        return "bfloat16" if torch.cuda.is_available() and torch.cuda.is_bf16_supported() else "float32"
    return "bfloat16" if cpu_flags() & BF16_CPU_FLAGS else "float32"


@dataclass(frozen=True)
class SACConfig:
    """Hyperparameters of SAC (paper Sec. 3.2 / 4.2). Defaults suit the 52-D obs / 8-D action reach task."""

    gamma: float = 0.99
    """Discount factor of Eq. 2."""
    tau: float = 0.005
    """Polyak coefficient of Eq. 19: theta_bar <- tau * theta + (1 - tau) * theta_bar."""
    actor_lr: float = 3e-4
    """Adam learning rate of the actor (Eq. 7/8)."""
    critic_lr: float = 3e-4
    """Adam learning rate of the twin critics (Eq. 4/5)."""
    alpha_lr: float = 3e-4
    """Adam learning rate of log(alpha) (temperature autotuning)."""
    batch_size: int = 256
    """Transitions per gradient update."""
    hidden: tuple[int, ...] = (256, 256)
    """Hidden layer widths shared by the actor and each critic."""
    buffer_size: int = 1_000_000
    """Replay capacity in transitions (all envs together)."""
    learning_starts: int = 2000
    """Env steps (all envs together) of uniform random actions before the first update (a fine-tune,
    `TrainConfig.init_from`, acts with the policy it starts from instead)."""
    updates_per_step: float = 1.0
    """Update-to-data ratio: gradient updates per env step; fractions (0.5) and >1 (2.0) allowed."""
    update_every: int = 1
    """Run the updates in chunks every this many env steps (updates_per_step * update_every per chunk)."""
    bc_weight: float = 0.0
    """Weight of a behaviour-cloning term on demonstration batches in the actor loss (0: plain SAC)."""
    critic_layer_norm: bool = True
    """LayerNorm on the critics' hidden layers (see `EnsembleQ`); keeps Q bounded with off-policy/demo data."""
    policy_delay: int = 1
    """Step the actor and temperature every this many critic updates (TD3-style delay; 1 = every update)."""
    target_entropy: Optional[float] = None
    """Entropy target of the temperature loss (nats); None means -act_dim."""
    init_alpha: float = 1.0
    """Initial temperature alpha of Eq. 1 (the fixed value when autotune is False)."""
    autotune: bool = True
    """Learn log(alpha) so that the policy entropy tracks target_entropy."""
    normalize_obs: bool = True
    """Normalize observations with running mean/std (kept in the agent's state_dict)."""
    obs_clip: float = 10.0
    """Normalized observations are clipped to [-obs_clip, obs_clip]."""
    reward_scale: float = 1.0
    """Rewards are multiplied by this before the target of Eq. 2."""
    seed: int = 0
    """Seed of the network initialization and of the agent's own torch generator."""
    device: str = "cpu"
    """Torch device of networks and sampled batches."""
    torch_threads: int = 2
    """torch.set_num_threads at agent construction; 0 leaves torch's setting alone."""
    n_step: int = 1
    """Steps per stored return (`hrl.sac.nstep`): the target bootstraps gamma^n ahead, cut at the episode's end
    (a time-limit truncation still bootstraps). 1 is the paper's one-step target."""
    update_dtype: str = "float32"
    """Precision of the update's matrix products: "float32", or "bfloat16" (torch autocast: the products in
    bfloat16 with float32 accumulation, the losses, LayerNorm, the optimiser and the weights in float32). On CPUs
    with AMX or AVX512-BF16 the products run 2-3x faster (`hrl bench update`). "auto": bfloat16 where they run
    natively in it, else float32 (`resolve_update_dtype`). Acting stays float32."""

    def __post_init__(self) -> None:
        # from_dict/JSON give lists; keep the field hashable and frozen.
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))
        checks = {
            "gamma must be in [0, 1)": 0.0 <= self.gamma < 1.0,
            "tau must be in (0, 1]": 0.0 < self.tau <= 1.0,
            "learning rates must be > 0": min(self.actor_lr, self.critic_lr, self.alpha_lr) > 0,
            "batch_size must be >= 1": self.batch_size >= 1,
            "hidden must be non-empty positive widths": len(self.hidden) > 0 and min(self.hidden) > 0,
            "buffer_size must be >= batch_size": self.buffer_size >= self.batch_size,
            "learning_starts must be >= 0": self.learning_starts >= 0,
            "updates_per_step must be > 0": self.updates_per_step > 0,
            "update_every must be >= 1": self.update_every >= 1,
            "policy_delay must be >= 1": self.policy_delay >= 1,
            "init_alpha must be > 0": self.init_alpha > 0,
            "obs_clip must be > 0": self.obs_clip > 0,
            "torch_threads must be >= 0": self.torch_threads >= 0,
            "n_step must be >= 1": self.n_step >= 1,
            f"update_dtype must be one of {', '.join(UPDATE_DTYPES)}": self.update_dtype in UPDATE_DTYPES,
        }
        bad = [msg for msg, ok in checks.items() if not ok]
        if bad:
            raise UserError("invalid SACConfig: " + "; ".join(bad))

    def updates_due(self, prev_steps: int, steps: int) -> int:
        """Gradient updates to run after the env-step counter went from prev_steps to steps.

        Counters count transitions of all envs together. Updates start after learning_starts and
        come in chunks of about updates_per_step * update_every every update_every steps, so that
        the total after S steps is floor(updates_per_step * update_every * floor((S - L) / update_every)).
        """

        def total(s: int) -> int:
            chunks = max(0, s - self.learning_starts) // self.update_every
            # 1e-9 guards floor() against 0.1 * 30 = 2.9999999999999996.
            return math.floor(self.updates_per_step * self.update_every * chunks + 1e-9)

        return total(steps) - total(prev_steps)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict of every field (tuples become lists)."""
        d = dataclasses.asdict(self)
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], source: str = "") -> "SACConfig":
        """Build from a (possibly partial) dict; missing keys take defaults. An unknown key or a value of the
        wrong type raises `hrl.errors.ConfigError` naming `source` (e.g. the file), the key and the type."""
        return from_dict(cls, d, source)

    @classmethod
    def load(cls, path: Union[str, Path]) -> "SACConfig":
        """Read a JSON object of fields from path (see from_dict)."""
        return cls.from_dict(read_json(path), source=str(path))

    def save(self, path: Union[str, Path]) -> None:
        """Write to_dict() as indented JSON to path (the resolved config of a run folder)."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")
