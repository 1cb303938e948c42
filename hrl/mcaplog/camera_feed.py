"""Camera frames for an episode: sampled every few control steps, for the MCAP camera topic and MP4 video."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping, Optional

from hrl.camera import Camera
from hrl.mcaplog.video import H264Stream, Mp4Writer, draw_banner
from hrl.errors import UserError


def steps_per_frame(fps: float, control_freq: float) -> int:
    """Control steps between frames for `fps` frames per second of sim time (at least 1)."""
    if fps <= 0:
        raise UserError(f"frame rate must be > 0, got {fps}")
    return max(1, int(round(control_freq / fps)))


class CameraFeed:
    """The MCAP side: a `Camera`, a frame every `every` control steps, H.264 with a keyframe each second.

    `frame(data, step)` returns step's H.264 access unit, or None between frames. Each episode starts a new
    stream (`start_episode`), so every file begins with a keyframe.
    """

    def __init__(self, camera: Camera, every: int, control_freq: float) -> None:
        self.camera, self.every = camera, int(every)
        self.name = camera.name
        self.fps = control_freq / self.every
        self._stream: Optional[H264Stream] = None

    def start_episode(self) -> None:
        self._stream = H264Stream(self.camera.width, self.camera.height, self.fps, keyframe_every=max(1, round(self.fps)))

    def frame(self, data: Any, step: int) -> Optional[bytes]:
        if step % self.every or self._stream is None:
            return None
        return self._stream.encode(self.camera.render(data, key=step))[0]


class EpisodeVideo:
    """The video side: one MP4 per episode, frames every `every` steps with a banner naming the running
    option and the step; the file name ends with the outcome (`episode_0003_placed.mp4`).

    Feed it `run_episode`'s hooks (`on_step`, `on_option`) and call `close(outcome)`.
    """

    def __init__(self, directory: str | os.PathLike, index: int, env: Any, camera: Camera, every: int,
                 control_freq: float) -> None:
        self.dir, self.index = Path(directory), int(index)
        self.base = env.unwrapped if hasattr(env, "unwrapped") else env
        self.camera, self.every = camera, int(every)
        self._mp4 = Mp4Writer(self.dir / f"episode_{index:04d}.mp4", camera.width, camera.height, control_freq / every)
        self._option = ""
        self._started = False

    @property
    def frames(self) -> int:
        return self._mp4.frames

    def _shoot(self, step: int) -> None:
        rgb = self.camera.render(self.base.data, key=step)
        label = f"{self._option or 'start'}   step {step}"
        self._mp4.write(draw_banner(rgb, self._option, label))

    def on_option(self, event: str, payload: Any, step: int) -> None:
        if not self._started:  # step 0, the state after reset
            self._started = True
            self._shoot(0)
        if event == "start":
            self._option = str(payload)

    def on_step(self, step: int, action: Any, obs: Any, reward: float, info: Mapping[str, Any]) -> None:
        if step % self.every == 0:
            self._shoot(step)

    def close(self, outcome: str) -> Path:
        """Finish the file as `episode_<index>_<outcome>.mp4`."""
        safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in outcome) or "done"
        final = self.dir / f"episode_{self.index:04d}_{safe}.mp4"
        out = self._mp4.close(final)
        assert out is not None
        return out

    def abort(self) -> None:
        self._mp4.close(None)
