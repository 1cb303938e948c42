"""Replay of failed starts: training episodes that start again where an earlier episode failed.

The reach's last failures are rare starts (a cereal box turned far from the hand's yaw, a bread in a corner):
a few percent of the episodes, so a few hundred of a training run's ~4,000. `ReplayFailedStarts` is a
start-state producer (`PickPlaceEnv(start_state=...)`) that keeps the start of every episode that ended without
meeting the task's termination set (truncated at the horizon) and, with probability `p` per reset, restores one
of them instead of a fresh start: a start is kept while its latest attempt fails and leaves the list when it is
replayed (a replay that fails puts it back). This is prioritised level replay (Jiang et al., 2021) with a
binary score.

Each reset draws from the env's own generator (`env.np_random`, fixed by the reset seed), so a run stays
deterministic; the list lives in the env, so a run resumed from a checkpoint starts with it empty.
"""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING, Any, Callable, Optional

if TYPE_CHECKING:
    from envs.pick_place_env import PickPlaceEnv


class ReplayFailedStarts:
    """Start-state producer: restore a failed episode's start with probability `p`, else the inner producer's
    start (None: robosuite's reset as it is). Keeps at most `capacity` failed starts (the oldest go first)."""

    def __init__(self, p: float, capacity: int = 500,
                 inner: Optional[Callable[["PickPlaceEnv"], bool]] = None) -> None:
        if not 0.0 <= p < 1.0:
            raise ValueError(f"the replay probability must be in [0, 1), got {p}")
        if capacity < 1:
            raise ValueError(f"the replay capacity must be >= 1, got {capacity}")
        self.p, self.inner = float(p), inner
        #: (robosuite's flattened state, object name, gripper command) per failed start, oldest first
        self.failed: deque[tuple[Any, str, Any]] = deque(maxlen=int(capacity))
        self._current: Optional[tuple[Any, str, Any]] = None
        #: Whether the latest reset restored a failed start (the env's reset info `replayed_start`), and how many did.
        self.replayed = False
        self.replays = 0

    def _previous_failed(self, env: "PickPlaceEnv") -> bool:
        """Whether the episode that just ended was cut at the horizon (not terminated)."""
        return bool(getattr(env, "last_truncated", False))

    def __call__(self, env: "PickPlaceEnv") -> bool:
        if self._current is not None and self._previous_failed(env):
            self.failed.append(self._current)
        self._current = None
        replay = self.replayed = bool(self.failed) and float(env.np_random.random()) < self.p
        if replay:
            i = int(env.np_random.integers(len(self.failed)))
            start = self.failed[i]
            del self.failed[i]
            state, name, grip = start
            env.load_start(state, name, grip)
            self.replays += 1
        else:
            if self.inner is not None and not self.inner(env):
                return False
            state, index, grip = env.start_record()
            start = (state, env.SCENE_OBJECTS[index], grip)
        self._current = start
        return True
