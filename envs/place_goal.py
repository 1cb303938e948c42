"""P_place per object, derived from robosuite's collision geometry (the paper gives no height).

The paper puts P_place "above the target bin" and gives no height. A height shared by every object does not
work: the cereal box hangs 13.0 cm below its grasp point and the bread 2.3 cm, so a height that lets the cereal
clear the floor drops the bread 10 cm, and 0.15 m above the bin's base (the earlier constant) puts the cereal's
bottom on the floor with the hand at P_place. Here P_place is where, with the object held upright at its grasp
point (`envs.objects.GRASP`):

- the object's lowest collision point is FLOOR_CLEARANCE above the top of the bin's floor;
- the gripper's lowest collision point (fingers and pads) is HAND_CLEARANCE above the tops of the quarter's walls
  (the bin's outer walls and its two dividers), so the open hand cannot catch a wall at any yaw;
- the object's footprint (its horizontal radius about the grasp axis, any yaw) lies WALL_CLEARANCE inside the
  quarter's walls, so it goes down into the quarter without touching them;
- the point is the quarter's centre, or, where that is beyond the arm's reach (MAX_REACH_XY from the robot's
  base axis: the can's quarter), pulled toward the base as far as the footprint rule allows.

P_place's height is the higher of the first two. Everything is read from the MuJoCo model: the objects' and
gripper's collision meshes and boxes, and the bin's floor and wall boxes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import mujoco
import numpy as np

#: The held object's lowest point above the bin floor's top with the grip site at P_place (m).
FLOOR_CLEARANCE: float = 0.02
#: The gripper's lowest collision point above the tops of the quarter's walls at P_place (m).
HAND_CLEARANCE: float = 0.01
#: The held object's footprint inside the quarter's walls (m).
WALL_CLEARANCE: float = 0.01
#: Horizontal distance (m) from the robot's base axis beyond which P_place is pulled toward the robot:
#: with the gripper pointing down, the Panda reaches about 0.80 m at the release heights.
MAX_REACH_XY: float = 0.74


def geom_points(model: mujoco.MjModel, g: int) -> np.ndarray:
    """Points (N, 3) in geom `g`'s parent body frame that bound it: a mesh's vertices, a box's corners, or, for
    any other shape, the corners of its bounding box (m)."""
    t = int(model.geom_type[g])
    if t == mujoco.mjtGeom.mjGEOM_MESH:
        mid = int(model.geom_dataid[g])
        start, n = int(model.mesh_vertadr[mid]), int(model.mesh_vertnum[mid])
        local = np.asarray(model.mesh_vert[start:start + n], dtype=np.float64)
    else:
        half = np.asarray(model.geom_size[g], dtype=np.float64)
        if t != mujoco.mjtGeom.mjGEOM_BOX:
            half = np.full(3, float(model.geom_rbound[g]))
        local = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=np.float64) * half
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[g])
    return np.asarray(model.geom_pos[g], dtype=np.float64) + local @ rot.reshape(3, 3).T


def collision_geoms(model: mujoco.MjModel, body: int) -> list[int]:
    """The geoms of `body` that collide with something (contype or conaffinity set)."""
    return [g for g in range(model.ngeom)
            if model.geom_bodyid[g] == body and (model.geom_contype[g] or model.geom_conaffinity[g])]


@dataclass(frozen=True)
class HeldShape:
    """How a held object hangs below its grasp point, held upright (m).

    Attributes:
        hang: depth of its lowest collision point below the grasp point.
        radius: largest horizontal distance of a collision point from the vertical through the grasp point,
            which bounds its footprint at any yaw.
    """

    hang: float
    radius: float


def held_shape(model: mujoco.MjModel, body: int, grasp_offset: Sequence[float]) -> HeldShape:
    """The `HeldShape` of the object `body`, whose grasp point is `grasp_offset` (3,) from its origin in its frame."""
    pts = np.concatenate([geom_points(model, g) for g in collision_geoms(model, body)]) - np.asarray(grasp_offset)
    return HeldShape(hang=float(-pts[:, 2].min()), radius=float(np.hypot(pts[:, 0], pts[:, 1]).max()))


def body_top(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> float:
    """z (m) of the highest collision point of `body` as it lies now (world frame)."""
    rot = data.xmat[body].reshape(3, 3)
    return max(float((data.xpos[body] + geom_points(model, g) @ rot.T)[:, 2].max())
               for g in collision_geoms(model, body))


def gripper_depth(model: mujoco.MjModel, data: mujoco.MjData, site: int, geoms: Sequence[int]) -> float:
    """How far (m) the gripper's collision geoms `geoms` reach past the grip site `site` along its approach axis
    (the site's local z, which points down with the gripper pointing down). The fingers slide across that axis,
    so the figure holds open or closed."""
    axis = data.site_xmat[site].reshape(3, 3)[:, 2]
    depth = -np.inf
    for g in geoms:
        body = int(model.geom_bodyid[g])
        world = data.xpos[body] + geom_points(model, g) @ data.xmat[body].reshape(3, 3).T
        depth = max(depth, float(((world - data.site_xpos[site]) @ axis).max()))
    return depth


@dataclass(frozen=True)
class Quarter:
    """A quarter of the target bin, from the bin's collision boxes (m).

    Attributes:
        lo, hi: (2,) the inner faces of its walls: x and y of the lowest and highest free point.
        floor_top: z of the top of the bin's floor.
        wall_top: z of the top of its walls.
    """

    lo: np.ndarray
    hi: np.ndarray
    floor_top: float
    wall_top: float


def bin_quarter(model: mujoco.MjModel, data: mujoco.MjData, bin_body: int, centre_xy: Sequence[float]) -> Quarter:
    """The `Quarter` of the bin `bin_body` around `centre_xy` (2,): its floor is the widest box, its walls the
    others; each wall face nearest the centre on each side bounds the quarter."""
    boxes = [g for g in collision_geoms(model, bin_body) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX]
    if not boxes:
        raise ValueError(f"body {model.body(bin_body).name!r} has no collision boxes to read a bin from")
    half = np.array([data.geom_xmat[g].reshape(3, 3) @ model.geom_size[g] for g in boxes])
    half = np.abs(half)  # axis-aligned boxes: world half-extents
    centre = np.array([data.geom_xpos[g] for g in boxes])
    floor = int(np.argmax(half[:, 0] * half[:, 1]))
    c = np.asarray(centre_xy, dtype=np.float64)
    lo, hi = np.full(2, -np.inf), np.full(2, np.inf)
    walls = [i for i in range(len(boxes)) if i != floor]
    for i in walls:
        for ax in (0, 1):
            other = 1 - ax
            if abs(c[other] - centre[i, other]) > half[i, other]:
                continue  # the wall does not span the centre's line along this axis
            if centre[i, ax] < c[ax]:
                lo[ax] = max(lo[ax], centre[i, ax] + half[i, ax])
            else:
                hi[ax] = min(hi[ax], centre[i, ax] - half[i, ax])
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError(f"the point {c} is not walled in on every side by {model.body(bin_body).name!r}")
    return Quarter(lo=lo, hi=hi, floor_top=float(centre[floor, 2] + half[floor, 2]),
                   wall_top=float(max(centre[i, 2] + half[i, 2] for i in walls)))


def release_point(shape: HeldShape, quarter: Quarter, base_xy: Sequence[float], hand_depth: float) -> np.ndarray:
    """P_place (3,) in m for an object of `shape` in `quarter`, the robot's base axis at `base_xy` (2,) and the
    gripper reaching `hand_depth` below the grip site (`gripper_depth`). See the module docstring."""
    lo = quarter.lo + shape.radius + WALL_CLEARANCE
    hi = quarter.hi - shape.radius - WALL_CLEARANCE
    if np.any(lo > hi):
        raise ValueError(f"an object {2 * shape.radius:.3f} m across does not fit in the quarter "
                         f"{quarter.lo} .. {quarter.hi} with {WALL_CLEARANCE} m to spare")
    c = (quarter.lo + quarter.hi) / 2
    d = c - np.asarray(base_xy, dtype=np.float64)
    dist = float(np.linalg.norm(d))
    if dist > MAX_REACH_XY:
        u = d / dist
        # the largest pull t along -u that keeps c - t u inside [lo, hi]
        room = np.where(u > 0, c - lo, hi - c) / np.maximum(np.abs(u), 1e-9)
        c = c - u * min(dist - MAX_REACH_XY, float(room.min()))
    z = max(quarter.floor_top + shape.hang + FLOOR_CLEARANCE, quarter.wall_top + hand_depth + HAND_CLEARANCE)
    return np.array([c[0], c[1], z])
