"""rsl-rl's `VecEnv` contract over a gymnasium vector env of pick-and-place tasks (torch tensors)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict


class RslVecEnv(VecEnv):
    """Adapts `envs.make_vec(...)` (or any gymnasium vector env with SAME_STEP autoreset) to rsl-rl.

    Observations: TensorDict {"policy": (num_envs, obs_dim) float32}. Actions: (num_envs, num_actions).
    `step` returns rewards and dones (num_envs,) float32, and extras with "time_outs" (num_envs,):
    1 where the episode ended by truncation (the horizon), so PPO bootstraps there, and
    "log" with the mean success flags of the episodes that ended.
    """

    def __init__(self, vec_env: Any, max_episode_length: int, device: str = "cpu") -> None:
        self.vec = vec_env
        self.num_envs = int(vec_env.num_envs)
        self.num_actions = int(np.prod(vec_env.single_action_space.shape))
        self.max_episode_length = int(max_episode_length)
        self.device = device
        self.cfg: dict[str, Any] = {}
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long, device=device)
        obs, _ = vec_env.reset()
        self._obs = self._td(obs)

    def _td(self, obs: np.ndarray) -> TensorDict:
        t = torch.as_tensor(np.asarray(obs, dtype=np.float32), device=self.device)
        return TensorDict({"policy": t}, batch_size=[self.num_envs], device=self.device)

    def get_observations(self) -> TensorDict:
        return self._obs

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        a = actions.detach().to("cpu").numpy().reshape(self.num_envs, self.num_actions)
        obs, rew, term, trunc, info = self.vec.step(np.clip(a, -1.0, 1.0))
        self._obs = self._td(obs)
        done = np.logical_or(term, trunc)
        self.episode_length_buf += 1
        self.episode_length_buf[torch.as_tensor(done, device=self.device)] = 0
        extras: dict[str, Any] = {
            "time_outs": torch.as_tensor(np.logical_and(trunc, ~np.asarray(term)), dtype=torch.float32,
                                         device=self.device),
        }
        if done.any():
            extras["log"] = {"/episode/success": float(np.asarray(term)[done].mean())}
        to = lambda x: torch.as_tensor(np.asarray(x, dtype=np.float32), device=self.device)  # noqa: E731
        return self._obs, to(rew), to(done), extras

    def close(self) -> None:
        self.vec.close()
