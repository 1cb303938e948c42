"""Replay buffer of SAC: preallocated numpy ring arrays; terminated and truncated are stored apart."""

from __future__ import annotations

from typing import Any, NamedTuple, Union

import numpy as np
import torch

ArrayLike = Union[np.ndarray, float, bool]


class ReplayBatch(NamedTuple):
    """A sampled minibatch, all float32 torch tensors on the buffer's device (B = batch size)."""

    obs: torch.Tensor
    """(B, obs_dim) raw (unnormalized) observations s_t."""
    actions: torch.Tensor
    """(B, act_dim) actions a_t in [-1, 1]."""
    rewards: torch.Tensor
    """(B,) rewards r(s_t, a_t), unscaled."""
    next_obs: torch.Tensor
    """(B, obs_dim) the real s_{t+1}: the final observation when the episode ended, not the reset one."""
    terminated: torch.Tensor
    """(B,) 1.0 where s_{t+1} is terminal (MDP end): the only flag that stops the bootstrap of Eq. 2."""
    truncated: torch.Tensor
    """(B,) 1.0 where the episode was cut by a time limit: kept for logging; the target still bootstraps."""
    horizon: torch.Tensor | None = None
    """(B,) steps m between obs and next_obs (n-step returns, `hrl.sac.nstep`: rewards is then the discounted sum of
    m rewards); None where every transition is one step."""


class ReplayBuffer:
    """FIFO ring of capacity transitions; add_batch writes N envs' transitions at once."""

    def __init__(self, obs_dim: int, act_dim: int, capacity: int, device: Union[str, torch.device] = "cpu") -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.obs_dim, self.act_dim, self.capacity = obs_dim, act_dim, capacity
        self.device = torch.device(device)
        # np.zeros maps pages lazily: a 1M-transition buffer costs memory only as it fills (~430 MB full).
        self.obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.actions = np.zeros((capacity, act_dim), dtype=np.float32)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=bool)
        self.truncated = np.zeros(capacity, dtype=bool)
        #: steps between obs and next_obs (1 except for n-step transitions, `hrl.sac.nstep`)
        self.horizon = np.ones(capacity, dtype=np.int16)
        self.pos = 0
        """Index of the next write."""
        self.size = 0
        """Number of valid transitions, <= capacity."""

    def __len__(self) -> int:
        return self.size

    def add(
        self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray, terminated: bool, truncated: bool
    ) -> None:
        """Store one transition: obs (obs_dim,), action (act_dim,), scalars for the rest."""
        self.add_batch(obs[None], action[None], np.asarray([reward]), next_obs[None], [terminated], [truncated])

    def add_batch(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: ArrayLike,
        next_obs: np.ndarray,
        terminated: Any,
        truncated: Any,
        horizon: Any = 1,
    ) -> None:
        """Store N transitions: obs/next_obs (N, obs_dim), actions (N, act_dim), rewards/flags (N,), horizon (N,) or
        one number (steps from obs to next_obs; 1 but for n-step transitions).

        next_obs must be the real next state; with auto-resetting vector envs pass the final observation
        for the envs that ended (gymnasium's infos["final_obs"]), not the first obs of the new episode.
        """
        obs = np.asarray(obs, dtype=np.float32).reshape(-1, self.obs_dim)
        n = obs.shape[0]
        if n > self.capacity:  # only the newest capacity transitions would survive anyway
            keep = slice(n - self.capacity, n)
            return self.add_batch(
                obs[keep], np.asarray(actions)[keep], np.asarray(rewards)[keep], np.asarray(next_obs)[keep],
                np.asarray(terminated)[keep], np.asarray(truncated)[keep], np.broadcast_to(horizon, n)[keep],
            )  # fmt: skip
        idx = (self.pos + np.arange(n)) % self.capacity  # wraps around the end of the ring
        self.obs[idx] = obs
        self.next_obs[idx] = np.asarray(next_obs, dtype=np.float32).reshape(n, self.obs_dim)
        self.actions[idx] = np.asarray(actions, dtype=np.float32).reshape(n, self.act_dim)
        self.rewards[idx] = np.asarray(rewards, dtype=np.float32).reshape(n)
        self.terminated[idx] = np.asarray(terminated, dtype=bool).reshape(n)
        self.truncated[idx] = np.asarray(truncated, dtype=bool).reshape(n)
        self.horizon[idx] = np.broadcast_to(np.asarray(horizon, dtype=np.int16), (n,))
        self.pos = int((self.pos + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> ReplayBatch:
        """Draw batch_size transitions uniformly with replacement, using rng (the caller's generator)."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty ReplayBuffer; add transitions first")
        idx = rng.integers(0, self.size, size=batch_size)

        def t(x: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32)).to(self.device)

        return ReplayBatch(
            obs=t(self.obs[idx]),
            actions=t(self.actions[idx]),
            rewards=t(self.rewards[idx]),
            next_obs=t(self.next_obs[idx]),
            terminated=t(self.terminated[idx]),
            truncated=t(self.truncated[idx]),
            horizon=t(self.horizon[idx]) if self.n_step else None,
        )

    _FIELDS = ("obs", "next_obs", "actions", "rewards", "terminated", "truncated")
    n_step = False
    """Whether `sample` returns the horizons (set by the trainer with `SACConfig.n_step` > 1)."""

    def state_dict(self) -> dict[str, Any]:
        """The filled part only (rows [0, size)) as torch tensors, plus pos/size/capacity: small until the
        buffer is full, and loadable with `torch.load(weights_only=True)` (no numpy objects)."""
        n = self.size
        out: dict[str, Any] = {"capacity": self.capacity, "pos": self.pos, "size": n}
        for name in self._FIELDS:
            out[name] = torch.from_numpy(getattr(self, name)[:n].copy())
        if self.n_step:
            out["horizon"] = torch.from_numpy(self.horizon[:n].copy())
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore from state_dict() (tensors, or numpy arrays of older checkpoints); the capacity must be the
        same (ring positions depend on it) and every array must have `size` rows of this buffer's widths."""
        if int(state["capacity"]) != self.capacity:
            raise ValueError(
                f"replay state has capacity {state['capacity']}, this buffer {self.capacity}; build the "
                "buffer with the checkpoint's buffer_size"
            )
        n, pos = int(state["size"]), int(state["pos"])
        if not (0 <= n <= self.capacity and 0 <= pos < self.capacity):
            raise ValueError(f"replay state has size {n} and pos {pos}, outside a buffer of capacity {self.capacity}")
        for name in self._FIELDS:
            src = state[name]
            arr = src.numpy() if isinstance(src, torch.Tensor) else np.asarray(src)
            dst = getattr(self, name)
            if arr.shape != (n,) + dst.shape[1:]:
                raise ValueError(f"replay state {name!r} has shape {arr.shape}, expected {(n,) + dst.shape[1:]}")
            dst[:n] = arr
        self.horizon[:] = 1  # one-step transitions unless the state says otherwise (checkpoints before n-step)
        if state.get("horizon") is not None:
            h = state["horizon"]
            self.horizon[:n] = h.numpy() if isinstance(h, torch.Tensor) else np.asarray(h)
        self.size, self.pos = n, pos
