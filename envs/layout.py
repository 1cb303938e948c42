"""The observation layout of the paper's Eq. 9: one name -> slice table that everything else uses."""

from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

#: (name, width) in the order of Eq. 9. Quaternions are x, y, z, w, as robosuite gives them.
_FIELDS: tuple[tuple[str, int], ...] = (
    ("s_ee", 7),  # P_ee (3) | Q_ee (4): grip-site position (m) and hand orientation
    ("s_pick", 7),  # P_pick (3) | Q_pick (4): the object's grasp point and orientation
    ("s_pick_rel", 7),  # S_ee - S_pick (7): element-wise difference, as in the paper
    ("p_place", 3),  # P_place (3): release point above the target bin (m)
    ("p_place_rel", 3),  # P_ee - P_place (3) (m)
    ("cos_q", 7),  # cos of the seven arm joint angles
    ("sin_q", 7),  # sin of the seven arm joint angles
    ("qdot", 7),  # arm joint velocities (rad/s)
    ("gripper", 4),  # two finger joint positions (m) then their velocities (m/s)
)


def _build(fields: tuple[tuple[str, int], ...]) -> dict[str, slice]:
    out: dict[str, slice] = {}
    start = 0
    for name, width in fields:
        out[name] = slice(start, start + width)
        start += width
    return out


#: name -> slice into the 52-D observation (Eq. 9). Read-only.
OBS_LAYOUT: Mapping[str, slice] = MappingProxyType(_build(_FIELDS))
#: Size of the observation of Eq. 9.
OBS_DIM: int = sum(width for _, width in _FIELDS)
#: Size of the action of Eq. 10: seven joint torques and the gripper.
ACT_DIM: int = 8

#: Sub-slices that tools use often, derived from OBS_LAYOUT.
P_EE = slice(OBS_LAYOUT["s_ee"].start, OBS_LAYOUT["s_ee"].start + 3)
Q_EE = slice(OBS_LAYOUT["s_ee"].start + 3, OBS_LAYOUT["s_ee"].stop)
P_PICK = slice(OBS_LAYOUT["s_pick"].start, OBS_LAYOUT["s_pick"].start + 3)
Q_PICK = slice(OBS_LAYOUT["s_pick"].start + 3, OBS_LAYOUT["s_pick"].stop)
QDOT = OBS_LAYOUT["qdot"]
GRIPPER_QPOS = slice(OBS_LAYOUT["gripper"].start, OBS_LAYOUT["gripper"].start + 2)

assert OBS_DIM == 52, "Eq. 9 defines a 52-D state"
