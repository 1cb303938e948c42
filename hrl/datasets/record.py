"""What a dataset keeps of an episode: every step's Eq. 9 observation, action, reward and running option, the
MuJoCo state before each action, optional camera frames, and the option segments as labelled spans.

`EpisodeRecorder` is a sink of `hrl.episode.run_episode`'s step and option hooks (as the MCAP logger is); it is
built in the process that runs the episode and hands back a picklable `EpisodeRecord`, which the writer in the main
process stores (`hrl.datasets.robomimic`). Conventions are robomimic's: `states[t]`, `obs[t]` are before
`actions[t]`; `next_obs[t]` after it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Optional

import numpy as np


@dataclass
class EpisodeRecord:
    """One episode, N control steps (1/20 s each).

    obs: (N + 1, 52) float32, the Eq. 9 observation before each action and after the last.
    actions: (N, 8) float32 in [-1, 1] (Eq. 10-11). rewards: (N,) float64 (Eq. 12-18). dones: (N,) uint8, 1 at the
    last step. states: (N + 1, S) float64, robosuite's flattened MuJoCo state (time, qpos, qvel) before each action
    and after the last. option: (N,) int16, index into `option_names` of the option that chose the action.
    segments: one dict per option run: option (`option@object` in a multi-object task), object (the one it acted
    on), start and end step (end exclusive), reason.
    frames: camera name -> (N + 1, H, W, 3) uint8, where a camera was given.
    """

    seed: int
    object: str
    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    states: np.ndarray
    option: np.ndarray
    option_names: list[str]
    segments: list[dict[str, Any]]
    model_xml: str
    frames: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def steps(self) -> int:
        return int(len(self.actions))


class EpisodeRecorder:
    """Collects an `EpisodeRecord` from the episode runner's hooks; `camera` (an `hrl.camera.Camera`) adds a frame
    per control step. `begin(env, seed)` before the episode, `finish(res)` after it."""

    def __init__(self, env: Any, camera: Optional[Any] = None) -> None:
        self.env, self.base, self.camera = env, env.unwrapped, camera
        # robosuite's own scene XML (its world model), at full precision: loaded back (robomimic's route) it rebuilds
        # this very model, so the stored actions replay exactly. (`sim.model.get_xml()`, what robosuite's data
        # collection stores, is MuJoCo's *last loaded* model, printed with rounded numbers: a replay from it drifts
        # by about 1e-7 a step, and another env built in the process in between would even give its model.)
        self._xml: str = self.base.robosuite.model.get_xml()

    def begin(self, seed: int) -> None:
        self.seed = seed
        self._obs: list[np.ndarray] = []
        self._states: list[np.ndarray] = []
        self._actions: list[np.ndarray] = []
        self._rewards: list[float] = []
        self._option: list[int] = []
        self._names: list[str] = []
        self._segments: list[dict[str, Any]] = []
        self._frames: list[np.ndarray] = []
        self._current = -1
        self._started = False

    def _snap(self, obs: np.ndarray) -> None:
        self._obs.append(np.asarray(obs, dtype=np.float32).copy())
        self._states.append(np.asarray(self.base.robosuite.sim.get_state().flatten(), dtype=np.float64))
        if self.camera is not None:
            self._frames.append(self.camera.render(self.base.data))

    def on_option(self, event: str, payload: Any, step: int) -> None:
        if event == "start":
            if not self._started:  # the state the episode starts in (after the reset)
                self._started = True
                self._snap(self.base.last_obs)
            name = str(payload)
            if name not in self._names:
                self._names.append(name)
            self._current = self._names.index(name)
            # the object it acts on: the one it was chosen for, else the selected one (grasp, release in a sort)
            self._segments.append({"option": name, "start": int(step), "object": getattr(self.base, "object_name", None)})
        else:
            seg = self._segments[-1]
            obj = payload.object or seg["object"]
            multi = len(getattr(self.base, "objects", ())) > 1
            seg.update(end=int(step), reason=payload.reason.value, object=obj,
                       option=f"{payload.option}@{obj}" if multi and obj else payload.option)

    def on_step(self, step: int, action: Any, obs: Any, reward: float, info: Mapping[str, Any]) -> None:
        self._actions.append(np.asarray(action, dtype=np.float32).copy())
        self._rewards.append(float(reward))
        self._option.append(self._current)
        self._snap(obs)

    def finish(self, res: Any) -> EpisodeRecord:
        """The record of the episode just run (`res`: its `hrl.episode.EpisodeResult`)."""
        if not self._started:  # no option ever started: the reset state alone
            self._snap(self.base.last_obs)
        n = len(self._actions)
        dones = np.zeros(n, dtype=np.uint8)
        if n:
            dones[-1] = 1
        frames = {}
        if self.camera is not None:
            frames[self.camera.name] = np.stack(self._frames)
        return EpisodeRecord(
            seed=int(self.seed), object=res.object, obs=np.stack(self._obs),
            actions=np.stack(self._actions) if n else np.zeros((0, 8), np.float32),
            rewards=np.asarray(self._rewards, dtype=np.float64), dones=dones, states=np.stack(self._states),
            option=np.asarray(self._option, dtype=np.int16), option_names=list(self._names),
            segments=list(self._segments), model_xml=self._xml, frames=frames)
