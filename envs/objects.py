"""Per-object data: the grasp point that defines P_pick, and the release point that defines P_place."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GraspSpec:
    """Where the open gripper's grip site must be to grasp an object.

    Attributes:
        offset: grasp point relative to the object's body origin, in the object's frame (m).
            The paper uses the body position itself; that works for the can and the bread. The milk
            carton's body origin lies 7.5 cm below its top, so the palm would hit the top first: its
            grasp point is raised to 3.5 cm below the top (measured with a scripted reacher).
        close_axis_yaw: if set, the fingers must close along the object's axis at this yaw (rad) in
            the object's frame. The cereal box's collision mesh spans +-7.5 cm about its body origin
            (robosuite's `top_offset` of 3 cm understates it), so its grasp point is raised like the
            milk's. The box is 10 cm wide, wider than the 7.8 cm opening; its
            narrow (3 cm) side is the body's local y axis (its mesh is turned a quarter about z).
            Objects without it fit either way, and the gripper turns to clear the bin walls.
    """

    offset: tuple[float, float, float]
    close_axis_yaw: float | None


#: The four objects of robosuite's PickPlace, in robosuite's id order (its `object_to_id`).
OBJECTS: tuple[str, ...] = ("milk", "bread", "cereal", "can")

#: The grasp table. One row per object; P_pick = body position + R_object @ offset.
GRASP: dict[str, GraspSpec] = {
    "milk": GraspSpec(offset=(0.0, 0.0, 0.04), close_axis_yaw=None),
    "bread": GraspSpec(offset=(0.0, 0.0, 0.0), close_axis_yaw=None),
    "cereal": GraspSpec(offset=(0.0, 0.0, 0.05), close_axis_yaw=np.pi / 2),
    "can": GraspSpec(offset=(0.0, 0.0, 0.0), close_axis_yaw=None),
}

#: Height of P_place above the target bin's base (m). robosuite puts bin2's base at z = 0.8 m. At
#: 0.15 m the bottom of the tallest held object (milk, 12.5 cm below its grasp point) clears the
#: bin floor, and a released object drops a few centimetres into its quarter of the bin.
RELEASE_HEIGHT: float = 0.15
#: Horizontal distance (m) from the robot's base axis beyond which P_place is pulled toward the robot.
MAX_REACH_XY: float = 0.74
#: How far inside its bin quarter's edges (m) a pulled P_place stays.
RELEASE_MARGIN: float = 0.03


def grasp_point(obj: str, body_pos: np.ndarray, body_rot: np.ndarray) -> np.ndarray:
    """P_pick for `obj` given its body position (3,) in m and rotation matrix (3, 3)."""
    return body_pos + body_rot @ np.asarray(GRASP[obj].offset)


def grasp_yaw(obj: str, object_yaw: float, obj_xy: np.ndarray, bin_xy: np.ndarray, bin_half: np.ndarray) -> float:
    """World yaw (rad) of the finger-closing axis for a grasp of `obj`.

    Objects with a `close_axis_yaw` fix it. Others fit either way, so the closing axis, which is
    also the long side of the Panda hand, is turned parallel to the nearest bin wall: the hand
    then clears the wall when the object lies close to it.
    """
    spec = GRASP[obj].close_axis_yaw
    if spec is not None:
        return float(object_yaw + spec)
    margin = bin_half - np.abs(np.asarray(obj_xy) - np.asarray(bin_xy))  # distance to x walls, y walls
    return 0.0 if margin[1] < margin[0] else float(np.pi / 2)


#: World yaw (rad) of the closing axis in robosuite's Panda home pose (the grip site's x axis points
#: along world +y), and the reference `directed_yaw` picks grasp yaws near: 10 degrees clockwise of
#: home, so that a grasp yaw a quarter turn from home (both of its half turns equally far) is
#: always reached by turning clockwise.
HOME_YAW: float = np.pi / 2
TURN_REFERENCE_YAW: float = HOME_YAW - np.radians(10.0)


def directed_yaw(yaw: float, reference: float = TURN_REFERENCE_YAW) -> float:
    """The one of `yaw` and `yaw + pi` (rad) that lies in [reference - pi/2, reference + pi/2).

    A two-finger grasp at `yaw` is the same grasp at `yaw + pi`. Sending the hand to whichever is
    nearer to it *now* makes the goal flip when the hand passes a quarter turn from it, and a hand
    that starts a quarter turn away (bread, can and milk beside a y wall) starts on that flip. This
    fixes one goal per object pose instead, chosen by the pose alone (the object does not move
    before the grasp), so the goal never changes while the hand turns.
    """
    return float((yaw - reference + np.pi / 2) % np.pi + reference - np.pi / 2)


def release_point(lo: np.ndarray, hi: np.ndarray, base_xy: np.ndarray, bin_base_z: float) -> np.ndarray:
    """P_place (3,) in m: RELEASE_HEIGHT above the target bin quarter [lo, hi] (x, y), near its centre.

    The centre is used where the Panda can reach it with the gripper pointing down. The can's
    quarter is centred 0.86 m from the robot's base axis, beyond that reach (about 0.80 m at the
    release height), so a centre further than MAX_REACH_XY from `base_xy` is pulled toward the base,
    as far as RELEASE_MARGIN inside the quarter's edges allows.
    """
    lo, hi, base_xy = (np.asarray(v, dtype=np.float64) for v in (lo, hi, base_xy))
    c = (lo + hi) / 2
    d = c - base_xy
    dist = float(np.linalg.norm(d))
    if dist > MAX_REACH_XY:
        u = d / dist
        # largest pull t along -u that keeps c - t u inside [lo + margin, hi - margin]
        room = np.where(u > 0, c - (lo + RELEASE_MARGIN), (hi - RELEASE_MARGIN) - c) / np.maximum(np.abs(u), 1e-9)
        c = c - u * min(dist - MAX_REACH_XY, float(room.min()))
    return np.array([c[0], c[1], bin_base_z + RELEASE_HEIGHT])
