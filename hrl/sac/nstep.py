"""n-step returns for SAC's replay (`SACConfig.n_step`), time-limit aware.

For a step t of an episode and a window of m <= n steps that does not cross the episode's end, the stored
transition is

    (s_t, a_t, R = sum_{k<m} gamma^k r_{t+k}, s_{t+m}, terminated_{t+m-1}, truncated_{t+m-1}, m)

and the critic's target (`SACAgent.update`) is y = R + gamma^m (1 - terminated) V(s_{t+m}). Windows are cut at the
episode's end: a termination stops the bootstrap (terminated = 1), a time-limit truncation still bootstraps from
the true last observation (the final observation, not the reset one), as the one-step target does. m = n except in
the last n - 1 steps of an episode. The action a_{t+1..} in the window came from the behaviour policy, so the target
is biased for n > 1 (no importance correction, as in Rainbow and most SAC n-step variants); n = 1 is plain SAC.
"""

from __future__ import annotations

from collections import deque
from typing import Any, Callable

import numpy as np

#: add_batch(obs, actions, rewards, next_obs, terminated, truncated, horizon) of `hrl.sac.ReplayBuffer`.
Sink = Callable[..., None]


class NStepWindow:
    """Turns one env's stream of one-step transitions into n-step ones and hands them to `sink` as they complete."""

    def __init__(self, n: int, gamma: float, sink: Sink) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.n, self.gamma, self.sink = n, gamma, sink
        self._steps: deque[tuple[np.ndarray, np.ndarray, float]] = deque()

    def __len__(self) -> int:
        """Steps held back: their windows are not complete yet."""
        return len(self._steps)

    def add(self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray, terminated: bool,
            truncated: bool) -> None:
        """One step of the env (next_obs the true next observation); emits every window that this step completes."""
        self._steps.append((np.asarray(obs), np.asarray(action), float(reward)))
        if terminated or truncated:
            while self._steps:  # the episode ended: every window still open ends here
                self._emit(next_obs, terminated, truncated)
        elif len(self._steps) == self.n:
            self._emit(next_obs, False, False)

    def _emit(self, next_obs: np.ndarray, terminated: bool, truncated: bool) -> None:
        m = len(self._steps)
        ret = sum(self.gamma**k * r for k, (_, _, r) in enumerate(self._steps))
        obs, action, _ = self._steps.popleft()
        self.sink(obs[None], action[None], np.asarray([ret]), np.asarray(next_obs)[None], [terminated], [truncated],
                  horizon=[m])


class NStepBuffer:
    """`add_batch` of several envs' one-step transitions (row i from env i), stored as n-step ones in `buffer`."""

    def __init__(self, buffer: Any, n: int, gamma: float, num_envs: int = 1) -> None:
        self.buffer = buffer
        self.windows = [NStepWindow(n, gamma, buffer.add_batch) for _ in range(num_envs)]

    def add_batch(self, obs: np.ndarray, actions: np.ndarray, rewards: Any, next_obs: np.ndarray, terminated: Any,
                  truncated: Any) -> None:
        rewards, terminated, truncated = (np.asarray(x).reshape(-1) for x in (rewards, terminated, truncated))
        for i, w in enumerate(self.windows[:len(rewards)]):
            w.add(obs[i], actions[i], float(rewards[i]), next_obs[i], bool(terminated[i]), bool(truncated[i]))

    def add(self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray, terminated: bool,
            truncated: bool) -> None:
        self.windows[0].add(obs, action, reward, next_obs, terminated, truncated)


__all__ = ("NStepWindow", "NStepBuffer")
