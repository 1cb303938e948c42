"""EpisodeLogger: one MCAP file per episode (Foxglove schemas), fed by run_episode's step and option hooks.

Time: every message's log time (and every timestamp inside it) is *simulated* time,
`EPOCH_NS + step * control period` (50 ms at 20 Hz), step 0 being the state after `env.reset`.
The same seed therefore gives the same file, byte for byte; Foxglove's timeline reads as sim time.

Crash safety: the file is written to `<name>.part` beside its final name and renamed when
`close()` finishes it, so `*.mcap` only ever matches complete episodes. Chunks are finished at
every option end, so a `.part` left by a crash, or any file cut short, still holds every
completed option; `hrl inspect` reads such a file as far as it goes.

Speed: logging runs on the simulation's thread, whose control step takes ~2 ms. Right after a
MuJoCo step every Python and numpy call runs cache-cold (2-4x its cost in a loop), and encoding
the ~90 typed SDK objects a step needs cost ~0.3 ms. So a step only *records* its raw state
(`StepBatch`: ten array copies), and `EpisodeFile.write` turns a whole option's steps into
messages at once, at the option's end: vectorised numpy encodes /tf, /robot/joint_states and the
poses straight into the SDK's own protobuf schemas (`FrameTransforms.get_schema()` and so on,
see `Wire`), then each step's messages go out in time order. Chunks only ever finished at an
option's end, so this loses nothing in a crash. /scene, /log and the JSON topics use the SDK's
channels as they are; `typed=True` builds every message as a typed SDK object on the typed
channels instead (the tests check that both decode to the same messages).
"""

from __future__ import annotations

import enum
import functools
import importlib.metadata
import json
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Optional

import mujoco
import numpy as np

import foxglove
from foxglove.channels import (
    CompressedVideoChannel,
    FrameTransformsChannel,
    JointStatesChannel,
    LogChannel,
    PoseInFrameChannel,
    SceneUpdateChannel,
)
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove.messages import (
    CompressedVideo,
    FrameTransform,
    FrameTransforms,
    JointState,
    JointStates,
    Log,
    LogLevel,
    Pose,
    PoseInFrame,
    Quaternion,
    Vector3,
)

from hrl.provenance import file_sha256
from hrl.mcaplog.geometry import (
    WORLD_FRAME,
    SceneGeometry,
    SceneSpec,
    body_frames,
    build_scene_spec,
    moving_bodies,
    quat_wxyz_to_xyzw,
    timestamp_ns,
)
from hrl.mcaplog.wire import JointStatesEncoder, PoseEncoder, TfEncoder, timestamp
from hrl.errors import UserError

if TYPE_CHECKING:
    from hrl.mcaplog.camera_feed import CameraFeed

#: Log time of step 0: 2025-01-01T00:00:00Z, in ns. A fixed epoch keeps files deterministic.
EPOCH_NS: int = 1_735_689_600 * 1_000_000_000

#: Name of the metadata record written by `close()`, and of the one written when the episode starts
#: (same keys but no outcome: what a file cut off by a crash still tells).
METADATA_NAME: str = "episode"
START_METADATA_NAME: str = "episode_start"

#: Distributions whose versions go into the metadata (`versions.<name>`).
VERSIONED: tuple[str, ...] = ("hrl", "robosuite", "mujoco", "torch", "foxglove-sdk")

#: Topics, in one place (the inspect command and the Foxglove layout use the same names).
TOPIC_TF = "/tf"
TOPIC_SCENE = "/scene"
TOPIC_JOINTS = "/robot/joint_states"
TOPIC_EE = "/ee/pose"
TOPIC_OBJECT = "/object/pose"
TOPIC_GOAL = "/goal/pose"
TOPIC_STEP = "/hrl/step"
TOPIC_OPTION = "/hrl/option"
TOPIC_LOG = "/log"
#: Camera topics are TOPIC_CAMERA_PREFIX + the camera's name (foxglove.CompressedVideo, H.264).
TOPIC_CAMERA_PREFIX = "/camera/"

#: Poses and joint states are rounded to multiples of this: 2^-20 is ~1 micrometre and ~1 microradian,
#: far below what matters here, and the zero low bits halve the compressed size of /tf.
QUANTUM: float = 2.0**-20

#: Sim seconds between re-sends of the scene (it is also sent at step 0). Foxglove backfills the
#: latest /scene on a seek, so this is for players that do not; each re-send costs ~1-2 ms.
SCENE_PERIOD_S: float = 2.0

#: Steps recorded before they are encoded and written, if no option event comes first.
BATCH_STEPS: int = 256

#: Uncompressed chunk size (bytes). Chunks also end at every option end, so in practice one chunk
#: holds one option: a crash loses at most the option in flight, and the scene re-sends inside a
#: chunk share its zstd window, so only a chunk's first copy of the scene (~90 kB) costs space.
#: (1 MiB chunks split long options and pay for the scene again in each piece: ~1.5x the file.)
CHUNK_SIZE: int = 4 << 20

_NUM = {"type": "number"}
_NUM_OR_NULL = {"type": ["number", "null"]}  # JSON has no NaN: a non-finite value is written as null
_BOOL = {"type": "boolean"}
STEP_SCHEMA: dict[str, Any] = {
    "title": "hrl.Step",
    "description": "One control step (1/20 s) of an hrl episode, after the action.",
    "type": "object",
    "properties": {
        "step": {"type": "integer", "description": "control steps since reset (1 = after the first action)"},
        "time": {**_NUM, "description": "simulated time since reset, s"},
        "option": {"type": "string", "description": "the option running (reach, grasp, place, release)"},
        "option_id": {"type": "integer", "description": "0-based index of this option run in the episode"},
        "action": {"type": "array", "items": _NUM, "description": "Eq. 10-11: 7 arm torques (x TORQUE_SCALE Nm) and the gripper"},
        "reward": _NUM_OR_NULL,
        "reward_terms": {"type": "object", "additionalProperties": _NUM_OR_NULL, "description": "Eq. 13-18: r_x, r_y, r_z, r_energy"},
        "return": {**_NUM, "description": "sum of rewards so far in the episode"},
        "dist_to_goal": {"type": ["number", "null"], "description": "|P_ee - goal| (m), goal P_pick or P_place"},
        "reach_eq20": _BOOL,
        "place_eq21": _BOOL,
        "object_held": _BOOL,
        "object_placed": {**_BOOL, "description": "the strict criterion: in its quarter, out of the hand, at rest"},
        "object_placed_robosuite": {**_BOOL, "description": "robosuite's own check (grip site > 4.24 cm from the body origin)"},
    },
}
OPTION_SCHEMA: dict[str, Any] = {
    "title": "hrl.OptionEvent",
    "description": "An option starting or ending.",
    "type": "object",
    "properties": {
        "event": {"type": "string", "enum": ["start", "end"]},
        "option": {"type": "string"},
        "option_id": {"type": "integer", "description": "0-based index of this option run in the episode"},
        "step": {"type": "integer", "description": "episode step count when the event happened"},
        "reason": {"type": ["string", "null"], "description": "end only: success, timeout or failed"},
        "steps": {"type": ["integer", "null"], "description": "end only: control steps the option ran"},
        "return": {"type": ["number", "null"], "description": "end only: sum of rewards over the option"},
        "terminated": {"type": ["boolean", "null"]},
        "truncated": {"type": ["boolean", "null"]},
    },
}


def episode_path(directory: str | os.PathLike, index: int) -> Path:
    """`directory/ep_000042.mcap` for episode `index` 42."""
    return Path(directory) / f"ep_{int(index):06d}.mcap"


def part_path(path: str | os.PathLike) -> Path:
    """Where the episode is written until `close()` renames it: `ep_000042.mcap.part`."""
    p = Path(path)
    return p.with_name(p.name + ".part")


@functools.lru_cache(maxsize=1)
def _versions() -> tuple[tuple[str, str], ...]:
    out = []
    for dist in VERSIONED:
        try:
            out.append((dist, importlib.metadata.version(dist)))
        except importlib.metadata.PackageNotFoundError:
            out.append((dist, "unknown"))
    return tuple(out)


def versions() -> dict[str, str]:
    """Installed versions of the packages that decide what an episode does (`unknown` if absent);
    looked up once per process (each lookup scans site-packages: ~2 ms)."""
    return dict(_versions())


def flatten_metadata(d: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """MCAP metadata is str -> str: nested mappings become dotted keys, strings stay as they are,
    everything else (numbers, booleans, None, lists) is written as JSON."""
    out: dict[str, str] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten_metadata(v, key + "."))
        elif isinstance(v, str):
            out[key] = v
        else:
            out[key] = json.dumps(_plain(v))
    return out


def file_digest(path: Optional[str | os.PathLike]) -> str:
    """`sha256:<hex>` of a checkpoint file, for the `checkpoints` metadata; `scripted` for None."""
    if path is None:
        return "scripted"
    return "sha256:" + file_sha256(path)


def episode_outcome(result: Any) -> dict[str, Any]:
    """The outcome of an `hrl.episode.EpisodeResult` as a plain dict for `EpisodeLogger.close`."""
    from hrl.metrics import flags_shown

    return {
        "steps": int(result.steps),
        "return": float(result.ret),
        "object_placed": bool(result.object_placed),  # the strict criterion (envs.placement)
        "robosuite_placed": bool(getattr(result, "robosuite_placed", result.object_placed)),
        # the final contact state: a gripper geom on the object at the end, and what the strict criterion missed
        "fingers_on_object": bool(getattr(result, "fingers_on_object", False)),
        "unplaced_because": list(getattr(result, "unplaced_because", [])),
        # every flag the registered options report (options.registry): reach_eq20, grasp, place_eq21, dropped, ...
        **{f.name: bool(getattr(result, f.name)) for f in flags_shown([result])},
        "timeline": [list(t) for t in result.timeline()],
        **({"part_timeline": [list(t) for t in result.part_timeline()]}
           if hasattr(result, "part_timeline") and result.part_timeline() else {}),
        **({"objects_placed": dict(result.objects_placed)} if getattr(result, "objects_placed", None) else {}),
    }


def _plain(v: Any) -> Any:
    """numpy scalars/arrays and enums -> JSON-ready Python values."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, enum.Enum):
        return v.value
    return v


def _index(idx: Any) -> Any:
    """`idx` as a slice when it is a contiguous run (a view, no copy), else as an int array."""
    idx = np.asarray(idx, dtype=int)
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


def _num(v: Any) -> Optional[float]:
    """A finite float, or None (JSON has no NaN)."""
    if v is None:
        return None
    f = float(v)
    return f if math.isfinite(f) else None



_SCENES: dict[int, tuple[Any, SceneSpec]] = {}


def scene_spec_for(model: Any) -> SceneSpec:
    """`build_scene_spec(model)`, cached per model object (decimating the meshes takes ~0.3 s)."""
    hit = _SCENES.get(id(model))
    if hit is not None and hit[0] is model:
        return hit[1]
    if len(_SCENES) >= 4:
        _SCENES.pop(next(iter(_SCENES)))
    spec = build_scene_spec(model)
    _SCENES[id(model)] = (model, spec)  # holding the model keeps id() from being reused
    return spec


# ---------------------------------------------------------------------------- recording steps
#: StepBatch.flags bits: the scene goes out at this step (and /tf carries every body), and which
#: of the ee, object and goal poses the env provided.
SCENE, HAS_EE, HAS_OBJECT, HAS_GOAL = 1, 2, 4, 8


@dataclass(frozen=True)
class Layout:
    """The model's side of a file: frames, which bodies move, which joints are logged."""

    frames: tuple[str, ...]
    """Foxglove frame id per MuJoCo body (body 0 is the world)."""
    moving: tuple[int, ...]
    """Bodies whose pose can change (under a joint or a mocap): sent on /tf every step."""
    joints: tuple[str, ...]
    """Hinge and slide joints, in recording order."""

    @property
    def nbody(self) -> int:
        return len(self.frames)


class StepBatch:
    """Raw per-step state, recorded on the simulation's thread and encoded later in bulk.

    Rows 0..n-1 are filled; MuJoCo conventions (quaternions w, x, y, z; rotation matrices).
    """

    def __init__(self, layout: Layout, capacity: int) -> None:
        nb, nj, c = layout.nbody, len(layout.joints), capacity
        self.capacity, self.n = capacity, 0
        self.t = np.zeros(c, dtype=np.int64)
        self.flags = np.zeros(c, dtype=np.int64)
        self.xpos, self.xquat = np.zeros((c, nb, 3)), np.zeros((c, nb, 4))
        self.qpos, self.qvel, self.qfrc = np.zeros((c, nj)), np.zeros((c, nj)), np.zeros((c, nj))
        self.ee_pos, self.ee_mat = np.zeros((c, 3)), np.zeros((c, 9))
        self.obj = np.zeros(c, dtype=np.int64)
        self.goal = np.zeros((c, 3))
        self.msgs: list[Optional[dict]] = []
        self.frames: list[Optional[bytes]] = []
        """Per step: its camera frame as one H.264 access unit, or None (no frame at this step)."""


def _quantize(x: np.ndarray) -> np.ndarray:
    """`x` rounded to multiples of `QUANTUM`; -0.0 becomes 0.0 (adding 0.0 does that), which the
    SDK's encoder would leave out as a default value while ours writes it."""
    y = np.rint(x * (1.0 / QUANTUM))
    y *= QUANTUM
    y += 0.0
    return y


# ---------------------------------------------------------------------------- the file
class EpisodeFile:
    """One episode's MCAP file: a `foxglove.Context`, its `open_mcap` writer, the channels, and
    the encoding of recorded steps into messages. `typed=True` builds every message as a typed
    SDK object on the SDK's typed channels (the slow reference the tests compare against)."""

    def __init__(self, part: str, layout: Layout, scene: SceneGeometry, compression: str, chunk_size: int,
                 typed: bool = False, camera: Optional[str] = None) -> None:
        self.layout, self.scene, self.typed = layout, scene, typed
        comp = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, "none": None}[compression]
        self._ctx = c = foxglove.Context()
        self._writer = foxglove.open_mcap(
            part,
            allow_overwrite=True,  # a stale .part from a crashed run is the same episode's debris
            context=c,
            # compression_threads=0: compress inline; zstd worker threads fight the simulation
            # (and OpenBLAS) for cores
            writer_options=MCAPWriteOptions(compression=comp, chunk_size=chunk_size, profile="", compression_threads=0),
        )

        def proto(topic: str, typed_channel: Any, schema: Any) -> Any:
            if typed:
                return typed_channel(topic, context=c)
            return foxglove.Channel(topic, schema=schema, message_encoding="protobuf", context=c)

        self._ch_tf = proto(TOPIC_TF, FrameTransformsChannel, TfEncoder.schema)
        self._ch_joints = proto(TOPIC_JOINTS, JointStatesChannel, JointStatesEncoder.schema)
        self._ch_poses = [proto(topic, PoseInFrameChannel, PoseEncoder.schema) for topic in (TOPIC_EE, TOPIC_OBJECT, TOPIC_GOAL)]
        self._ch_scene = SceneUpdateChannel(TOPIC_SCENE, context=c)
        self._ch_step = foxglove.Channel(TOPIC_STEP, schema=STEP_SCHEMA, context=c)
        self._ch_option = foxglove.Channel(TOPIC_OPTION, schema=OPTION_SCHEMA, context=c)
        self._ch_log = LogChannel(TOPIC_LOG, context=c)
        self.camera = camera
        self._ch_camera = CompressedVideoChannel(TOPIC_CAMERA_PREFIX + camera, context=c) if camera else None
        self._tf_moving = TfEncoder(layout.frames, layout.moving)
        self._tf_all = TfEncoder(layout.frames, range(1, layout.nbody))
        self._joints = JointStatesEncoder(layout.joints)
        self._pose = PoseEncoder()

    def metadata(self, name: str, flat: dict[str, str]) -> None:
        self._writer.write_metadata(name, flat)

    def write(self, b: StepBatch) -> None:
        """Every recorded step of `b`, in time order: its scene (flag SCENE), /tf, joint states,
        poses and /hrl/step message. Empties `b`."""
        n = b.n
        if n == 0:
            return
        t = b.t[:n].tolist()
        flags = b.flags[:n]
        pos = _quantize(b.xpos[:n])
        quat = _quantize(quat_wxyz_to_xyzw(b.xquat[:n]))
        q, qd, f = _quantize(b.qpos[:n]), _quantize(b.qvel[:n]), _quantize(b.qfrc[:n])
        ee_q = np.empty((n, 4))
        for k in range(n):
            mujoco.mju_mat2Quat(ee_q[k], b.ee_mat[k])
        rows, obj = np.arange(n), np.maximum(b.obj[:n], 0)
        identity = np.broadcast_to([0.0, 0.0, 0.0, 1.0], (n, 4))
        poses = [  # (position, quaternion x, y, z, w, flag) for /ee/pose, /object/pose, /goal/pose
            (_quantize(b.ee_pos[:n]), _quantize(quat_wxyz_to_xyzw(ee_q)), HAS_EE),
            (pos[rows, obj], quat[rows, obj], HAS_OBJECT),
            (_quantize(b.goal[:n]), identity, HAS_GOAL),
        ]
        scene = (flags & SCENE).astype(bool)
        if self.typed:
            self._write_typed(b, t, scene, pos, quat, q, qd, f, poses, flags)
        else:
            stamps = [timestamp(x) for x in t]
            tf: list[bytes] = [b""] * n
            for enc, sel in ((self._tf_moving, np.flatnonzero(~scene)), (self._tf_all, np.flatnonzero(scene))):
                if len(sel):
                    msgs = enc.encode([stamps[i] for i in sel], pos[sel][:, enc.bodies], quat[sel][:, enc.bodies])
                    for i, m in zip(sel.tolist(), msgs):
                        tf[i] = m
            joints = self._joints.encode(stamps, q, qd, f)
            pose_msgs = [self._pose.encode(stamps, p, r) for p, r, _ in poses]
            has = [(flags & flag).astype(bool).tolist() for _, _, flag in poses]
            for k in range(n):
                tk = t[k]
                if scene[k]:
                    self._ch_scene.log(self.scene.update(timestamp_ns(tk)), log_time=tk)
                self._ch_tf.log(tf[k], log_time=tk)
                self._ch_joints.log(joints[k], log_time=tk)
                for ch, msgs, ok in zip(self._ch_poses, pose_msgs, has):
                    if ok[k]:
                        ch.log(msgs[k], log_time=tk)
                if b.msgs[k] is not None:
                    self._ch_step.log(json.dumps(b.msgs[k], separators=(",", ":")).encode(), log_time=tk)
                self._frame(b, k, tk)
        b.n = 0
        b.msgs.clear()
        b.frames.clear()

    def _frame(self, b: StepBatch, k: int, tk: int) -> None:
        """Step k's camera frame, if it has one, on /camera/<name>."""
        data = b.frames[k] if k < len(b.frames) else None
        if data is not None and self._ch_camera is not None:
            self._ch_camera.log(CompressedVideo(timestamp=timestamp_ns(tk), frame_id=self.camera, data=data,
                                                format="h264"), log_time=tk)

    def option(self, t: int, msg: dict, text: str, level: str, flush: bool) -> None:
        """An /hrl/option event and its /log line; `flush` finishes the chunk (at an option's end)."""
        self._ch_option.log(msg, log_time=t)
        self.text(t, text, level)
        if flush:
            self._writer.flush()

    def text(self, t: int, message: str, level: str = "Info") -> None:
        """A /log line; `level` names a foxglove LogLevel (Info, Warning, Error)."""
        log = Log(timestamp=timestamp_ns(t), level=getattr(LogLevel, level), message=message, name="hrl")
        self._ch_log.log(log, log_time=t)

    def close(self, flat: Optional[dict[str, str]] = None) -> None:
        """Write the `episode` metadata (if given) and finish the file."""
        try:
            if flat:
                self._writer.write_metadata(METADATA_NAME, flat)
        finally:
            self._writer.close()
            for ch in [self._ch_tf, self._ch_scene, self._ch_joints, *self._ch_poses, self._ch_step, self._ch_option,
                       self._ch_log, *([self._ch_camera] if self._ch_camera is not None else [])]:
                ch.close()

    def _write_typed(self, b: StepBatch, t: list[int], scene: np.ndarray, pos: np.ndarray, quat: np.ndarray,
                     q: np.ndarray, qd: np.ndarray, f: np.ndarray, poses: list, flags: np.ndarray) -> None:
        frames, joints = self.layout.frames, self.layout.joints
        moving, every = self._tf_moving.bodies.tolist(), self._tf_all.bodies.tolist()
        P, Q, QP, QV, QF = pos.tolist(), quat.tolist(), q.tolist(), qd.tolist(), f.tolist()
        pose_lists = [(p.tolist(), r.tolist(), flag) for p, r, flag in poses]
        for k, tk in enumerate(t):
            stamp = timestamp_ns(tk)
            if scene[k]:
                self._ch_scene.log(self.scene.update(stamp), log_time=tk)
            tfs = [
                FrameTransform(timestamp=stamp, parent_frame_id=WORLD_FRAME, child_frame_id=frames[i],
                               translation=Vector3(x=P[k][i][0], y=P[k][i][1], z=P[k][i][2]),
                               rotation=Quaternion(x=Q[k][i][0], y=Q[k][i][1], z=Q[k][i][2], w=Q[k][i][3]))
                for i in (every if scene[k] else moving)
            ]
            self._ch_tf.log(FrameTransforms(transforms=tfs), log_time=tk)
            js = [JointState(name=nm, position=QP[k][j], velocity=QV[k][j], effort=QF[k][j]) for j, nm in enumerate(joints)]
            self._ch_joints.log(JointStates(timestamp=stamp, joints=js), log_time=tk)
            for ch, (p, r, flag) in zip(self._ch_poses, pose_lists):
                if flags[k] & flag:
                    (x, y, z), (a, bb, c, w) = p[k], r[k]
                    pose = Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=a, y=bb, z=c, w=w))
                    ch.log(PoseInFrame(timestamp=stamp, frame_id=WORLD_FRAME, pose=pose), log_time=tk)
            if b.msgs[k] is not None:
                self._ch_step.log(json.dumps(b.msgs[k], separators=(",", ":")).encode(), log_time=tk)
            self._frame(b, k, tk)


_SCENE_OBJECTS: dict[int, tuple[SceneSpec, SceneGeometry]] = {}


def _scene_geometry(spec: SceneSpec) -> SceneGeometry:
    """The Foxglove primitives of `spec`, built once per spec (~12k Point3 objects take ~20 ms)."""
    hit = _SCENE_OBJECTS.get(id(spec))
    if hit is None or hit[0] is not spec:
        if len(_SCENE_OBJECTS) >= 4:
            _SCENE_OBJECTS.pop(next(iter(_SCENE_OBJECTS)))
        hit = _SCENE_OBJECTS[id(spec)] = (spec, SceneGeometry(spec))
    return hit[1]


# ---------------------------------------------------------------------------- the logger
class EpisodeLogger:
    """Writes one episode of `env` (a `PickPlaceEnv`, wrapped or not) to the MCAP file `path`.

    Use as a context manager around `run_episode`, passing the two hooks straight in::

        with EpisodeLogger(episode_path(out, i), env, {"seed": s, "manager": "fixed"}) as log:
            res = run_episode(env, manager, options, seed=s, on_step=log.on_step, on_option=log.on_option)
            log.close(episode_outcome(res))

    Topics (Foxglove schemas):

    - /tf (FrameTransforms): world -> body, for the bodies that can move every step, for all
      bodies at step 0 and with every scene;
    - /scene (SceneUpdate): every visual geom, frame-locked to its body; at step 0 and every
      `scene_period_s` of sim time (for players that seek without backfilling);
    - /robot/joint_states (JointStates): hinge and slide joints, position, velocity, actuator force;
    - /ee/pose (grip site), /object/pose (object body), /goal/pose (P_pick, then P_place once the
      object is held): PoseInFrame in `world`;
    - /hrl/step and /hrl/option: JSON, schemas `hrl.Step` and `hrl.OptionEvent` (`STEP_SCHEMA`,
      `OPTION_SCHEMA`);
    - /log (Log): one human-readable line per episode start, option start and end, episode end;
    - /camera/<name> (CompressedVideo, H.264), with `camera` (a `CameraFeed`): what robosuite's camera
      <name> sees, every `camera.every` control steps from step 0.

    Steps are written when their option ends (or every `batch` steps, or at close). `metadata`
    (seed, manager, checkpoint hashes, ...; nested dicts allowed) goes into the file's `episode`
    metadata record with the object, target bin, outcome and package versions. Leaving the
    `with` block on an exception finishes the file with outcome `aborted` but leaves it under
    its `.part` name.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        env: Any,
        metadata: Optional[Mapping[str, Any]] = None,
        *,
        scene_period_s: float = SCENE_PERIOD_S,
        compression: str = "zstd",
        chunk_size: int = CHUNK_SIZE,
        batch: int = BATCH_STEPS,
        typed: bool = False,
        camera: Optional["CameraFeed"] = None,
    ) -> None:
        if compression not in ("zstd", "lz4", "none"):
            raise UserError(f"compression must be zstd, lz4 or none, got {compression!r}")
        self.path = Path(path)
        self.part = part_path(self.path)
        self.base = env.unwrapped if hasattr(env, "unwrapped") else env
        self.metadata = dict(metadata or {})
        m = self.base.model
        self._data = self.base.data
        freq = getattr(getattr(self.base, "robosuite", None), "control_freq", None) or 20
        self.step_ns = int(round(1e9 / float(freq)))
        """Simulated time of one control step, ns."""
        self._scene_every = max(1, int(round(scene_period_s * 1e9 / self.step_ns)))
        names, self._qs, self._ds = _joint_table(m)
        self.layout = Layout(body_frames(m), tuple(moving_bodies(m).tolist()), tuple(names))
        self._batch = StepBatch(self.layout, max(1, int(batch)))
        self.part.parent.mkdir(parents=True, exist_ok=True)
        scene = _scene_geometry(scene_spec_for(m))
        self._camera = camera
        if camera is not None:
            camera.start_episode()
        self._file = EpisodeFile(str(self.part), self.layout, scene, compression, chunk_size, typed,
                                 camera=None if camera is None else camera.name)

        self._started = False
        self._closed = False
        self._last_step = 0
        self._last_scene_step = 0
        self._ret = 0.0
        self._option = ""
        self._option_id = -1
        self._option_start = 0
        self._part: Optional[str] = None  # the running part of a compound option (pick_place's reach, grasp, ...)
        self.steps = 0
        """Control steps logged so far."""

    # ------------------------------------------------------------------ run_episode hooks
    def on_step(self, step: int, action: Any, obs: Any, reward: float, info: Mapping[str, Any]) -> None:
        """After each control step: `step` counts from 1 (the state after the first action)."""
        if not self._started:
            self._start()
        self._ret += float(reward)
        scene = step - self._last_scene_step >= self._scene_every
        if scene:
            self._last_scene_step = step
        terms = info.get("reward_terms", {})
        msg = {
            "step": int(step),
            "time": step * self.step_ns / 1e9,
            "option": self._option,
            "option_id": self._option_id,
            "part": self._part,
            "action": np.asarray(action, dtype=np.float64).tolist(),
            "reward": _num(reward),
            "reward_terms": {str(k): _num(v) for k, v in terms.items()},
            "return": self._ret,
            "dist_to_goal": _num(info.get("dist_to_goal")),
            "reach_eq20": bool(info.get("reach_eq20", False)),
            "place_eq21": bool(info.get("place_eq21", False)),
            "object_held": bool(info.get("object_held", False)),
            "object_placed": bool(info.get("object_placed", False)),
            "object_placed_robosuite": bool(info.get("object_placed_robosuite", False)),
        }
        self._record(step, info, scene, msg)
        self._last_step = step
        self.steps = max(self.steps, int(step))

    def on_option(self, event: str, payload: Any, step: int) -> None:
        """An option starts (`payload` its name) or ends (`payload` its `OptionResult`) at episode step `step`."""
        if not self._started:
            self._start()
        self._file.write(self._batch)  # the steps before the event, so the file stays in time order
        t = self._t(step)
        if event == "start":
            self._option_id += 1
            self._option = str(payload)
            self._option_start = int(step)
            msg = {"event": "start", "option": self._option, "option_id": self._option_id, "step": int(step),
                   "reason": None, "steps": None, "return": None, "terminated": None, "truncated": None}
            self._file.option(t, msg, f"option {self._option} #{self._option_id} starts at step {step}", "Info", False)
        elif event == "end":
            name = str(getattr(payload, "option", self._option))
            reason = _plain(getattr(payload, "reason", None))
            n = int(getattr(payload, "steps", step - self._option_start))
            ret = _num(getattr(payload, "ret", None))
            msg = {"event": "end", "option": name, "option_id": self._option_id, "step": int(step),
                   "reason": None if reason is None else str(reason), "steps": n, "return": ret,
                   "terminated": bool(getattr(payload, "terminated", False)),
                   "truncated": bool(getattr(payload, "truncated", False))}
            level = "Info" if reason == "success" else "Warning"
            shown = "n/a" if ret is None else f"{ret:.3f}"
            text = f"option {name} #{self._option_id} ends at step {step}: {reason} ({n} steps, return {shown})"
            self._file.option(t, msg, text, level, True)  # flush: a crash later keeps every completed option
        else:
            raise ValueError(f"on_option event must be 'start' or 'end', got {event!r}")

    def on_part(self, event: str, part: str, reason: Optional[str], step: int) -> None:
        """A part of the running compound option starts or ends at episode step `step` (`hrl.episode.PartHook`).

        Written to /hrl/option as events "part_start" / "part_end" whose `option` is "<option>/<part>" (e.g.
        "pick_place@cereal/reach"), so Foxglove's State Transitions panel on /hrl/option.option shows the parts."""
        if event not in ("start", "end"):
            raise ValueError(f"on_part event must be 'start' or 'end', got {event!r}")
        if not self._started:
            self._start()
        self._file.write(self._batch)
        label = f"{self._option}/{part}"
        msg = {"event": f"part_{event}", "option": label, "part": str(part), "parent": self._option,
               "option_id": self._option_id, "step": int(step), "reason": reason}
        self._part = str(part) if event == "start" else None
        text = f"part {label} {'starts' if event == 'start' else 'ends'} at step {step}" + (
            f": {reason}" if reason else "")
        self._file.option(self._t(step), msg, text, "Info" if reason in (None, "success") else "Warning",
                          event == "end")

    # ------------------------------------------------------------------ closing
    def close(self, outcome: Optional[Mapping[str, Any]] = None) -> Path:
        """Write the `episode` metadata (with `outcome`), finish the file and rename it to `path`."""
        if self._closed:
            return self.path
        self._finish(dict(outcome or {}), "episode ends", "Info")
        os.replace(self.part, self.path)
        return self.path

    def abort(self, why: str) -> Path:
        """Finish the file with outcome `{"aborted": why}` but leave it under its `.part` name."""
        if not self._closed:
            self._finish({"aborted": why}, f"episode aborted: {why}", "Error")
        return self.part

    def __enter__(self) -> "EpisodeLogger":
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
            return
        try:
            self.abort(f"{exc_type.__name__}: {exc}")
        except Exception as err:  # noqa: BLE001 - keep the original exception; say why the file may be short
            print(f"hrl.mcaplog: could not finish {self.part}: {err}", file=sys.stderr)

    # ------------------------------------------------------------------ internals
    def _t(self, step: int) -> int:
        return EPOCH_NS + int(step) * self.step_ns

    def _start(self) -> None:
        """Step 0: the state after reset (run_episode calls the first hook right after it)."""
        self._started = True
        meta = self._episode_fields()
        # Metadata first: writing it ends the current chunk, which must not part the scene from the steps.
        self._file.metadata(START_METADATA_NAME, flatten_metadata(meta))
        self._record(0, getattr(self.base, "last_info", None) or {}, True, None)
        self._file.write(self._batch)
        text = f"episode starts: {meta.get('object', '?')} -> bin {meta.get('target_bin', '?')}, seed {meta.get('seed', '?')}"
        self._file.text(self._t(0), text, "Info")

    def _finish(self, outcome: dict[str, Any], line: str, level: str) -> None:
        self._closed = True
        meta = self._episode_fields()
        meta["outcome"] = outcome
        meta["logged_steps"] = self.steps
        try:
            self._file.write(self._batch)
            if self._started:
                self._file.text(self._t(self._last_step), line, level)
        finally:
            # No fsync before the rename (it cost ~4 ms an episode): the rename is atomic against a
            # crash of this process, which is what a .part file guards against; a power cut can
            # still leave the last episodes short, and `hrl inspect` reads those as truncated.
            self._file.close(flatten_metadata(meta))

    def _episode_fields(self) -> dict[str, Any]:
        b = self.base
        meta: dict[str, Any] = {}
        if hasattr(b, "object_name"):
            meta["object"] = b.object_name
        if hasattr(b, "target_bin"):
            meta["target_bin"] = int(b.target_bin)
        meta.update(self.metadata)  # the caller's fields win
        meta["versions"] = versions()
        meta["time"] = {"clock": "sim", "epoch_ns": EPOCH_NS, "step_s": self.step_ns / 1e9}
        return meta

    def _record(self, step: int, info: Mapping[str, Any], scene: bool, msg: Optional[dict]) -> None:
        """Copy this step's raw state into the batch (a few whole-array copies: this runs right
        after a MuJoCo step, where every call is slow)."""
        d, b, B = self._data, self.base, self._batch
        k = B.n
        flags = SCENE if scene else 0
        B.t[k] = self._t(step)
        B.xpos[k] = d.xpos
        B.xquat[k] = d.xquat
        B.qpos[k] = d.qpos[self._qs]
        B.qvel[k] = d.qvel[self._ds]
        B.qfrc[k] = d.qfrc_actuator[self._ds]
        sid = getattr(getattr(b, "refs", None), "site_id", None)
        if sid is not None:
            B.ee_pos[k] = d.site_xpos[sid]
            B.ee_mat[k] = d.site_xmat[sid]
            flags |= HAS_EE
        obj = getattr(b, "_obj_body", None)
        if obj is not None:
            B.obj[k] = obj
            flags |= HAS_OBJECT
        goal = self._goal(info)
        if goal is not None:
            B.goal[k] = goal
            flags |= HAS_GOAL
        B.flags[k] = flags
        B.msgs.append(msg)
        B.frames.append(self._camera.frame(self._data, step) if self._camera is not None else None)
        B.n = k + 1
        if B.n == B.capacity:
            self._file.write(B)

    def _goal(self, info: Mapping[str, Any]) -> Optional[np.ndarray]:
        """The env's current goal: P_pick until the object is held, then P_place (pick_place task)."""
        b = self.base
        if hasattr(b, "goal"):
            return b.goal(bool(info.get("object_held", False)))[0]
        return getattr(b, "p_place", None)


def _joint_table(m: Any) -> tuple[list[str], Any, Any]:
    """Hinge and slide joints: names, qpos index, dof index (slices where contiguous)."""
    keep = [j for j in range(m.njnt) if m.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)]
    names = [m.joint(j).name or f"joint{j}" for j in keep]
    return names, _index(m.jnt_qposadr[keep]), _index(m.jnt_dofadr[keep])
