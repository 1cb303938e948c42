"""Protobuf encoding in bulk for the fixed-shape Foxglove messages (/tf, joint states, poses).

Each message of those topics has a fixed shape: constant bytes (tags, lengths, frame and joint
names), blocks of doubles that change every step, and a timestamp whose length varies with the
nanoseconds. numpy writes a whole option's messages at once; the bytes are those of the SDK's
schemas (tested against the SDK's own typed encoder).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from foxglove.messages import FrameTransforms, JointStates, PoseInFrame

from hrl.mcaplog.geometry import WORLD_FRAME

# ---------------------------------------------------------------------------- protobuf, in bulk
# The SDK's schemas for /tf, /robot/joint_states and the poses are protobuf. Each of those
# messages has a fixed shape: constant bytes (tags, lengths, frame and joint names), blocks of
# doubles behind their tags that change every step, and a timestamp field whose length varies
# with the nanoseconds. `Wire` lays such a message out once as a byte template and fills it for
# many steps with two numpy fancy assignments. Protobuf lets fields come in any order and a zero
# double be written out, so the bytes differ from the SDK's encoder but decode to the same message.
def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        low, n = n & 0x7F, n >> 7
        if not n:
            out.append(low)
            return bytes(out)
        out.append(low | 0x80)


def _field(number: int, data: bytes) -> bytes:
    """A length-delimited protobuf field (a string or a sub-message)."""
    return _varint(number << 3 | 2) + _varint(len(data)) + data


def timestamp(t_ns: int) -> bytes:
    """Field 1 holding a google.protobuf.Timestamp (seconds = 1, nanos = 2; zeros left out, as
    proto3 does). Field 1 is the timestamp in FrameTransform, JointStates and PoseInFrame alike."""
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return _field(1, (b"\x08" + _varint(sec) if sec else b"") + (b"\x10" + _varint(nsec) if nsec else b""))


#: A Vector3 (x, y, z = fields 1-3) then a Quaternion (x, y, z, w = fields 1-4), each behind its
#: field tag (tp, tq: set per message type) and length, every double behind its tag: 67 bytes.
_POSE = np.dtype(
    [("tp", "u1"), ("lp", "u1"), ("k1", "u1"), ("x", "<f8"), ("k2", "u1"), ("y", "<f8"), ("k3", "u1"), ("z", "<f8"),
     ("tq", "u1"), ("lq", "u1"), ("j1", "u1"), ("qx", "<f8"), ("j2", "u1"), ("qy", "<f8"), ("j3", "u1"), ("qz", "<f8"),
     ("j4", "u1"), ("qw", "<f8")]
)
_POSE_TAGS = dict(lp=27, k1=0x09, k2=0x11, k3=0x19, lq=36, j1=0x09, j2=0x11, j3=0x19, j4=0x21)
#: JointState position (2), velocity (3) and effort (5) as tagged doubles: 27 bytes.
_JOINT = np.dtype([("k2", "u1"), ("p", "<f8"), ("k3", "u1"), ("v", "<f8"), ("k5", "u1"), ("e", "<f8")])


def _pose_blocks(shape: tuple[int, ...], pos: np.ndarray, quat_xyzw: np.ndarray, fields: tuple[int, int]) -> np.ndarray:
    """Tagged pose doubles (uint8, shape + (67,)); `fields`: field numbers of position and orientation."""
    blk = np.empty(shape, dtype=_POSE)
    for name, tag in _POSE_TAGS.items():
        blk[name] = tag
    blk["tp"], blk["tq"] = fields[0] << 3 | 2, fields[1] << 3 | 2
    blk["x"], blk["y"], blk["z"] = pos[..., 0], pos[..., 1], pos[..., 2]
    blk["qx"], blk["qy"], blk["qz"], blk["qw"] = quat_xyzw[..., 0], quat_xyzw[..., 1], quat_xyzw[..., 2], quat_xyzw[..., 3]
    return blk.view(np.uint8).reshape(shape + (_POSE.itemsize,))


class Wire:
    """Messages of one fixed shape, encoded for many steps at once.

    `parts(L)` lists the message, for a timestamp field of L bytes, as constant `bytes`, `int` k
    (the k-th block of `width` changing bytes) and `None` (the timestamp field).
    """

    def __init__(self, parts: Any, width: int) -> None:
        self._parts, self._width = parts, width
        self._layouts: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def _layout(self, L: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        hit = self._layouts.get(L)
        if hit is None:
            tmpl, blocks, stamps = bytearray(), {}, []
            for p in self._parts(L):
                if isinstance(p, bytes):
                    tmpl += p
                elif p is None:
                    stamps.extend(range(len(tmpl), len(tmpl) + L))
                    tmpl += bytes(L)
                else:
                    blocks[p] = range(len(tmpl), len(tmpl) + self._width)
                    tmpl += bytes(self._width)
            block_pos = [i for k in sorted(blocks) for i in blocks[k]]
            hit = self._layouts[L] = (np.frombuffer(bytes(tmpl), np.uint8), np.array(block_pos, int), np.array(stamps, int))
        return hit

    def encode(self, stamps: list[bytes], blocks: np.ndarray) -> list[bytes]:
        """One message per step: `stamps[i]` its timestamp field, `blocks[i]` its changing bytes
        (uint8, shape (steps, k blocks, width) or (steps, k * width))."""
        out: list[bytes] = [b""] * len(stamps)
        blocks = blocks.reshape(len(stamps), -1)
        groups: dict[int, list[int]] = {}
        for i, s in enumerate(stamps):
            groups.setdefault(len(s), []).append(i)
        for L, idx in groups.items():
            tmpl, block_pos, stamp_pos = self._layout(L)
            arr = np.tile(tmpl, (len(idx), 1))
            arr[:, block_pos] = blocks[idx]
            if L:
                ts = np.frombuffer(b"".join(stamps[i] for i in idx), np.uint8).reshape(len(idx), L)
                arr[:, stamp_pos] = np.tile(ts, (1, len(stamp_pos) // L))
            for row, i in zip(arr, idx):
                out[i] = row.tobytes()
        return out


class TfEncoder:
    """world -> body transforms of fixed bodies as `foxglove.FrameTransforms`: one `transforms`
    entry (field 1) per body with parent_frame_id (2), child_frame_id (3), translation (4),
    rotation (5) and timestamp (1)."""

    schema = FrameTransforms.get_schema()

    def __init__(self, frames: Sequence[str], bodies: Sequence[int]) -> None:
        self.bodies = np.asarray(bodies, dtype=int)
        names = [_field(2, WORLD_FRAME.encode()) + _field(3, frames[b].encode()) for b in bodies]

        def parts(L: int) -> list:
            out: list = []
            for k, n in enumerate(names):
                out += [b"\x0a" + _varint(len(n) + _POSE.itemsize + L) + n, k, None]
            return out

        self._wire = Wire(parts, _POSE.itemsize)

    def encode(self, stamps: list[bytes], pos: np.ndarray, quat_xyzw: np.ndarray) -> list[bytes]:
        """pos (steps, bodies, 3), quat_xyzw (steps, bodies, 4) of this encoder's bodies."""
        return self._wire.encode(stamps, _pose_blocks(pos.shape[:2], pos, quat_xyzw, (4, 5)))


class JointStatesEncoder:
    """`foxglove.JointStates`: timestamp (1) and one `joints` entry (2) per joint with name (1),
    position (2), velocity (3) and effort (5)."""

    schema = JointStates.get_schema()

    def __init__(self, names: Sequence[str]) -> None:
        heads = []
        for name in names:
            nf = _field(1, name.encode())
            heads.append(b"\x12" + _varint(len(nf) + _JOINT.itemsize) + nf)
        self._wire = Wire(lambda L: [None] + [x for k, h in enumerate(heads) for x in (h, k)], _JOINT.itemsize)
        self._n = len(names)

    def encode(self, stamps: list[bytes], position: np.ndarray, velocity: np.ndarray, effort: np.ndarray) -> list[bytes]:
        """position, velocity, effort: (steps, joints)."""
        blk = np.empty(position.shape, dtype=_JOINT)
        blk["k2"], blk["k3"], blk["k5"] = 0x11, 0x19, 0x29
        blk["p"], blk["v"], blk["e"] = position, velocity, effort
        return self._wire.encode(stamps, blk.view(np.uint8))


class PoseEncoder:
    """`foxglove.PoseInFrame` in the world frame: timestamp (1), frame_id (2), pose (3: position 1,
    orientation 2)."""

    schema = PoseInFrame.get_schema()

    def __init__(self) -> None:
        head = _field(2, WORLD_FRAME.encode()) + b"\x1a" + _varint(_POSE.itemsize)
        self._wire = Wire(lambda L: [None, head, 0], _POSE.itemsize)

    def encode(self, stamps: list[bytes], pos: np.ndarray, quat_xyzw: np.ndarray) -> list[bytes]:
        """pos (steps, 3), quat_xyzw (steps, 4)."""
        return self._wire.encode(stamps, _pose_blocks(pos.shape[:1], pos, quat_xyzw, (1, 2)))
