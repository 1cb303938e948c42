"""MuJoCo model geometry as Foxglove scene primitives: one frame-locked entity per body, meshes decimated."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional, Sequence

import mujoco
import numpy as np
from foxglove.messages import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    TriangleListPrimitive,
    Vector3,
)

#: The root frame of every transform: MuJoCo's world body.
WORLD_FRAME: str = "world"

#: Geom groups drawn in the scene. robosuite puts visual geoms in group 1 and collision geoms in
#: group 0 (group 2 holds the invisible end-effector target markers).
VISUAL_GROUPS: tuple[int, ...] = (1,)

#: Triangle budget of the whole scene. The Panda's visual meshes alone carry ~170k faces
#: (~10 MB as a Foxglove triangle list); 12k keep the silhouettes and let the scene be re-sent
#: every few seconds inside the ~1 MB-per-episode file budget.
MAX_TRIANGLES: int = 12_000

#: A mesh keeps at least this many faces of its budget share (small parts stay recognisable).
MIN_MESH_FACES: int = 24

#: Vertices are rounded to multiples of this (m): 2^-12 m is 0.24 mm, far below what the viewer
#: shows, and a double with few mantissa bits compresses several times better in zstd.
VERTEX_QUANTUM: float = 2.0**-12

#: Half-extent (m) drawn for an infinite MuJoCo plane (size 0), and the thickness of any plane.
PLANE_HALF_EXTENT: float = 5.0
PLANE_THICKNESS: float = 0.002


# ---------------------------------------------------------------------------- quaternions
def quat_wxyz_to_xyzw(q_wxyz: Any) -> np.ndarray:
    """MuJoCo's quaternion order (w, x, y, z) -> Foxglove's (x, y, z, w), as float64 (..., 4).

    The only place in hrl.mcaplog that reorders quaternions; everything else calls it. Works on
    one quaternion (4,) or a stack (N, 4), e.g. `data.xquat` of several bodies.
    """
    q = np.asarray(q_wxyz, dtype=np.float64)
    return q[..., [1, 2, 3, 0]]


def fox_quaternion(q_wxyz: Sequence[float]) -> Quaternion:
    """A MuJoCo (w, x, y, z) quaternion as a foxglove.Quaternion."""
    x, y, z, w = quat_wxyz_to_xyzw(q_wxyz).tolist()
    return Quaternion(x=x, y=y, z=z, w=w)


def fox_pose(pos: Sequence[float], q_wxyz: Sequence[float]) -> Pose:
    """A position (3,) and MuJoCo quaternion (w, x, y, z) as a foxglove.Pose."""
    x, y, z = (float(v) for v in pos)
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=fox_quaternion(q_wxyz))


def timestamp_ns(ns: int) -> Timestamp:
    """Nanoseconds since the epoch as a foxglove Timestamp."""
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


# ---------------------------------------------------------------------------- bodies
def body_frames(model: mujoco.MjModel) -> tuple[str, ...]:
    """One Foxglove frame id per MuJoCo body: its name ("world" for body 0, "body<i>" if unnamed)."""
    names = []
    for b in range(model.nbody):
        name = model.body(b).name
        names.append(WORLD_FRAME if b == 0 else (name or f"body{b}"))
    return tuple(names)


def moving_bodies(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the bodies whose world pose can change: those with a joint or a mocap on the path to world."""
    moving = np.zeros(model.nbody, dtype=bool)
    for b in range(1, model.nbody):  # MuJoCo orders bodies so that a parent comes before its children
        own = model.body_jntnum[b] > 0 or model.body_mocapid[b] >= 0
        moving[b] = own or moving[model.body_parentid[b]]
    return np.flatnonzero(moving)


# ---------------------------------------------------------------------------- colours
def _texture_mean(model: mujoco.MjModel, tex: int) -> np.ndarray:
    n = int(model.tex_width[tex] * model.tex_height[tex] * model.tex_nchannel[tex])
    data = model.tex_data[model.tex_adr[tex] : model.tex_adr[tex] + n]
    px = data.reshape(-1, int(model.tex_nchannel[tex]))[::7, :3]  # every 7th texel is plenty for a mean
    out = np.ones(3)
    out[: px.shape[1]] = px.mean(axis=0) / 255.0
    return out


def geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    """The colour of geom `g` (4,): its material's rgba if it has one (tinted by the mean colour of
    the material's texture, which is what a textured surface looks like from afar), else geom_rgba."""
    mat = int(model.geom_matid[g])
    if mat < 0:
        return np.array(model.geom_rgba[g], dtype=np.float64)
    rgba = np.array(model.mat_rgba[mat], dtype=np.float64)
    tex_ids = np.atleast_1d(model.mat_texid[mat])
    tex = next((int(t) for t in tex_ids if t >= 0), -1)
    if tex >= 0:
        rgba[:3] *= _texture_mean(model, tex)
    return rgba


def _color(rgba: np.ndarray) -> Color:
    r, g, b, a = (float(v) for v in rgba)
    return Color(r=r, g=g, b=b, a=a)


# ---------------------------------------------------------------------------- meshes
def decimate_mesh(verts: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering: merge the vertices in each `cell`-sized grid cube into their mean,
    drop the faces that collapse and the duplicates. Returns (verts (V, 3), faces (F, 3)) with
    every vertex used; F can be 0 when the whole mesh fits in a cell."""
    key = np.floor(verts / cell).astype(np.int64)
    key -= key.min(axis=0)
    span = key.max(axis=0) + 1
    flat = (key[:, 0] * span[1] + key[:, 1]) * span[2] + key[:, 2]
    _, inv, cnt = np.unique(flat, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    merged = np.zeros((cnt.size, 3))
    np.add.at(merged, inv, verts)
    merged /= cnt[:, None]
    f = inv[faces]
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    if len(f):
        s = np.sort(f, axis=1)
        n = merged.shape[0]
        _, first = np.unique((s[:, 0] * n + s[:, 1]) * n + s[:, 2], return_index=True)
        f = f[np.sort(first)]
    used, f = np.unique(f, return_inverse=True)
    return merged[used], f.reshape(-1, 3)


def mesh_arrays(model: mujoco.MjModel, mesh: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) float64 in the geom frame and faces (F, 3) int64 of MuJoCo mesh `mesh`."""
    va, vn = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
    fa, fn = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
    return model.mesh_vert[va : va + vn].astype(np.float64), model.mesh_face[fa : fa + fn].astype(np.int64)


def simplify(verts: np.ndarray, faces: np.ndarray, max_faces: int) -> tuple[np.ndarray, np.ndarray]:
    """The mesh with at most `max_faces` faces (vertex clustering with a growing cell), quantised."""
    if len(faces) > max_faces:
        extent = float(np.ptp(verts, axis=0).max()) or 1e-3
        cell = extent / np.sqrt(max_faces)  # a surface of k cells across has ~k^2 faces
        v, f = decimate_mesh(verts, faces, cell)
        for _ in range(12):
            if len(f) <= max_faces:
                break
            cell *= max(1.15, np.sqrt(len(f) / max_faces))
            v, f = decimate_mesh(verts, faces, cell)
        verts, faces = v, f
    return np.round(verts / VERTEX_QUANTUM) * VERTEX_QUANTUM, faces


def allocate(budget: int, weight: dict[int, float], need: dict[int, int]) -> dict[int, int]:
    """Split `budget` in proportion to `weight`, never giving a key more than it `need`s; what a
    key cannot use goes to the others (water filling)."""
    out: dict[int, int] = {}
    left, open_ = float(budget), dict(weight)
    while open_:
        total = sum(open_.values()) or 1.0
        full = {k for k, w in open_.items() if need[k] <= left * w / total}
        if not full:
            out.update({k: int(left * w / total) for k, w in open_.items()})
            break
        for k in full:
            out[k] = need[k]
            left -= need[k]
            del open_[k]
    return out


def _mesh_area(verts: np.ndarray, faces: np.ndarray) -> float:
    if len(faces) == 0:
        return 0.0
    a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    return float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())


# ---------------------------------------------------------------------------- the scene
#: One primitive of a scene spec: (kind, pos (3,), quat w,x,y,z (4,), size (3,), rgba (4,), mesh).
#: kind is "cube", "sphere", "cylinder" or "triangles"; mesh is (points (V, 3), indices (3F,)) for
#: triangles, else None. Poses are in the body frame; sizes are Foxglove's (full extents).
Primitive = tuple


@dataclass
class SceneSpec:
    """The visual geometry of a model as plain arrays (picklable), grouped by body frame."""

    bodies: list[tuple[str, list[Primitive]]]
    """(frame, primitives) per body that has visual geoms; the entity id is the frame."""
    n_geoms: int
    """Visual geoms drawn."""
    n_triangles: int
    """Mesh triangles after decimation (the source meshes' count is `n_source_triangles`)."""
    n_source_triangles: int
    skipped: tuple[str, ...]
    """Visual geoms left out: height fields, SDFs, fully transparent ones, meshes that collapse."""


class SceneGeometry:
    """A `SceneSpec` as Foxglove primitives, built once; `update()` wraps them in a SceneUpdate."""

    def __init__(self, spec: SceneSpec) -> None:
        self.spec = spec
        meshes: dict[int, tuple[list, list]] = {}  # a mesh shared by several geoms is converted once
        self._bodies = []
        for frame, prims in spec.bodies:
            parts: dict[str, list] = {"cubes": [], "spheres": [], "cylinders": [], "triangles": []}
            for kind, pos, quat, size, rgba, mesh in prims:
                pose, color = fox_pose(pos, quat), _color(rgba)
                if kind == "cube":
                    parts["cubes"].append(CubePrimitive(pose=pose, size=_vec(size), color=color))
                elif kind == "sphere":
                    parts["spheres"].append(SpherePrimitive(pose=pose, size=_vec(size), color=color))
                elif kind == "cylinder":
                    parts["cylinders"].append(
                        CylinderPrimitive(pose=pose, size=_vec(size), bottom_scale=1.0, top_scale=1.0, color=color)
                    )
                else:
                    key = id(mesh[0])
                    if key not in meshes:
                        meshes[key] = ([Point3(x=x, y=y, z=z) for x, y, z in mesh[0].tolist()], mesh[1].tolist())
                    points, indices = meshes[key]
                    parts["triangles"].append(TriangleListPrimitive(pose=pose, points=points, color=color, indices=indices))
            self._bodies.append((frame, parts))

    def update(self, stamp: Optional[Timestamp] = None) -> SceneUpdate:
        """A SceneUpdate that (re)defines every entity, frame-locked to its body frame, no expiry."""
        ents = [SceneEntity(timestamp=stamp, frame_id=frame, id=frame, frame_locked=True, **parts) for frame, parts in self._bodies]
        return SceneUpdate(entities=ents)


def decimated_meshes(model: mujoco.MjModel, geoms: Sequence[int], max_triangles: int) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """mesh id -> (verts, faces) simplified, for the mesh geoms among `geoms`.

    The triangle budget goes in equal shares to the bodies, and a body's share is split between
    its meshes by surface area (area alone would hand 70% of it to robosuite's pedestal, whose
    mesh has many inner faces, and leave the arm's links blobby).
    """
    src: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    body_meshes: dict[int, set[int]] = {}
    for g in geoms:
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            m = int(model.geom_dataid[g])
            if m not in src:
                src[m] = mesh_arrays(model, m)
            body_meshes.setdefault(int(model.geom_bodyid[g]), set()).add(m)
    weight: dict[int, float] = {}
    for ms in body_meshes.values():
        areas = {m: _mesh_area(*src[m]) for m in ms}
        total = sum(areas.values()) or 1.0
        for m in ms:
            weight[m] = weight.get(m, 0.0) + areas[m] / total / len(body_meshes)
    share = allocate(max_triangles, weight, {m: len(vf[1]) for m, vf in src.items()})
    return {m: simplify(v, f, max(MIN_MESH_FACES, share[m])) for m, (v, f) in src.items()}


def _offset(pos: np.ndarray, quat: np.ndarray, local: Sequence[float]) -> np.ndarray:
    """pos + R(quat) @ local: a point given in the geom frame, expressed in the body frame."""
    out = np.empty(3)
    mujoco.mju_rotVecQuat(out, np.asarray(local, dtype=np.float64), quat)
    return pos + out


def build_scene(model: mujoco.MjModel, **kw: Any) -> SceneGeometry:
    """`SceneGeometry(build_scene_spec(model, **kw))`: the model's visual geoms as Foxglove primitives."""
    return SceneGeometry(build_scene_spec(model, **kw))


def build_scene_spec(
    model: mujoco.MjModel,
    *,
    groups: Sequence[int] = VISUAL_GROUPS,
    max_triangles: int = MAX_TRIANGLES,
) -> SceneSpec:
    """Every visual geom (group in `groups`) of `model` as a primitive on its body's frame.

    box -> cube, sphere/ellipsoid -> sphere, cylinder -> cylinder, capsule -> cylinder + two
    spheres, plane -> thin cube (top face on the plane), mesh -> triangle list from
    `mesh_vert`/`mesh_face` on the geom's offset pose, decimated so the scene holds about
    `max_triangles` (see `decimated_meshes`). Colours: `geom_rgba`, or the material's rgba
    (tinted by its texture's mean colour) where the geom has a material.
    """
    frames = body_frames(model)
    T = mujoco.mjtGeom
    geoms = [g for g in range(model.ngeom) if int(model.geom_group[g]) in groups]
    meshes = {m: (v, f.reshape(-1)) for m, (v, f) in decimated_meshes(model, geoms, max_triangles).items()}
    skipped: list[str] = []
    per_body: dict[int, list[Primitive]] = {}
    n_geoms = n_tri = n_src = 0
    for g in geoms:
        name = model.geom(g).name or f"geom{g}"
        rgba = geom_rgba(model, g)
        if rgba[3] <= 0.0:
            skipped.append(f"{name} (transparent)")
            continue
        prims = per_body.setdefault(int(model.geom_bodyid[g]), [])
        pos = np.array(model.geom_pos[g], dtype=np.float64)
        quat = np.array(model.geom_quat[g], dtype=np.float64)
        size = np.array(model.geom_size[g], dtype=np.float64)
        t = model.geom_type[g]
        if t == T.mjGEOM_BOX:
            prims.append(("cube", pos, quat, 2 * size, rgba, None))
        elif t in (T.mjGEOM_SPHERE, T.mjGEOM_ELLIPSOID):
            d = 2 * size if t == T.mjGEOM_ELLIPSOID else np.full(3, 2 * size[0])
            prims.append(("sphere", pos, quat, d, rgba, None))
        elif t in (T.mjGEOM_CYLINDER, T.mjGEOM_CAPSULE):
            r, h = size[0], size[1]  # MuJoCo: radius and half-length along the geom's z
            prims.append(("cylinder", pos, quat, np.array([2 * r, 2 * r, 2 * h]), rgba, None))
            if t == T.mjGEOM_CAPSULE:
                for sign in (-1.0, 1.0):
                    prims.append(("sphere", _offset(pos, quat, [0.0, 0.0, sign * h]), quat, np.full(3, 2 * r), rgba, None))
        elif t == T.mjGEOM_PLANE:
            hx = size[0] if size[0] > 0 else PLANE_HALF_EXTENT
            hy = size[1] if size[1] > 0 else PLANE_HALF_EXTENT
            centre = _offset(pos, quat, [0.0, 0.0, -PLANE_THICKNESS / 2])
            prims.append(("cube", centre, quat, np.array([2 * hx, 2 * hy, PLANE_THICKNESS]), rgba, None))
        elif t == T.mjGEOM_MESH:
            m = int(model.geom_dataid[g])
            n_src += int(model.mesh_facenum[m])
            if len(meshes[m][1]) == 0:
                skipped.append(f"{name} (smaller than a decimation cell)")
                continue
            n_tri += len(meshes[m][1]) // 3
            prims.append(("triangles", pos, quat, None, rgba, meshes[m]))
        else:
            skipped.append(f"{name} (geom type {int(t)} not drawn)")
            continue
        n_geoms += 1
    bodies = [(frames[b], prims) for b, prims in sorted(per_body.items()) if prims]
    return SceneSpec(bodies, n_geoms, n_tri, n_src, tuple(skipped))


def _vec(v: Sequence[float]) -> Vector3:
    """A (3,) sequence as a foxglove Vector3."""
    x, y, z = (float(a) for a in v)
    return Vector3(x=x, y=y, z=z)
