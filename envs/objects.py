"""Per-object data: the grasp point that defines P_pick, and the grasp yaw (P_place: `envs.place_goal`)."""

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
            milk's, to 2.0 cm below the flat top: the hand housing starts 3.1 cm above the grip site,
            and at 2.5 cm below the top a hand 0.6 cm low (inside Eq. 20's 1.4 cm) rested its palm on
            the top beside P_pick (5 of the 12 reach failures in 1,000 episodes). The box is 10 cm
            wide, wider than the 7.8 cm opening; its narrow (3 cm) side is the body's local y axis
            (its mesh is turned a quarter about z).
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
    "cereal": GraspSpec(offset=(0.0, 0.0, 0.055), close_axis_yaw=np.pi / 2),
    "can": GraspSpec(offset=(0.0, 0.0, 0.0), close_axis_yaw=None),
}

def grasp_point(obj: str, body_pos: np.ndarray, body_rot: np.ndarray) -> np.ndarray:
    """P_pick for `obj` given its body position (3,) in m and rotation matrix (3, 3)."""
    return body_pos + body_rot @ np.asarray(GRASP[obj].offset)


#: The Panda hand's collision housing, in the grip site's frame, as a rectangle: half its length along
#: the finger-closing axis and half its width (m). Measured from `gripper0_right_hand_collision`'s
#: mesh, the part within 7 cm above the grip site (the housing starts 3.1 cm above it; the bin walls
#: rise 5.5 cm above the bread's grasp point): half-extents along the closing axis and across it of
#: 10.0 and 2.1 cm, and 8.3 and 8.3 cm along x and y when turned 45 degrees, which the rectangle
#: matches to 2 mm (erring on the large side).
HAND_HALF_LENGTH: float = 0.100
HAND_HALF_WIDTH: float = 0.020
#: Wall clearance (m) below which `grasp_yaw` gives up the nearest-wall rule for the yaw with the most.
MIN_WALL_CLEARANCE: float = 0.02


def hand_extents(yaw: float | np.ndarray) -> np.ndarray:
    """Half-extents (..., 2) along world x and y (m) of the hand rectangle with its closing axis at `yaw` (rad)."""
    c, s = np.abs(np.cos(yaw)), np.abs(np.sin(yaw))
    return np.stack([HAND_HALF_LENGTH * c + HAND_HALF_WIDTH * s, HAND_HALF_LENGTH * s + HAND_HALF_WIDTH * c], -1)


def wall_clearance(yaw: float | np.ndarray, margin: np.ndarray) -> np.ndarray:
    """The smaller gap (m) between the hand at `yaw` and the bin walls, the grasp point being
    `margin` (2,) = (to the x walls, to the y walls) from them. Negative: the hand overlaps a wall."""
    return (np.asarray(margin) - hand_extents(yaw)).min(-1)


#: Candidate yaws for the most-clearance search: the hand rectangle repeats every half turn and is
#: mirror-symmetric, so [0, pi/2] covers all of them (1 degree apart).
_YAW_GRID = np.radians(np.arange(0.0, 90.5, 1.0))


def grasp_yaw(obj: str, object_yaw: float, obj_xy: np.ndarray, bin_xy: np.ndarray, bin_half: np.ndarray) -> float:
    """World yaw (rad) of the finger-closing axis for a grasp of `obj`.

    Objects with a `close_axis_yaw` fix it. Others fit either way, so the closing axis, which is
    also the long side of the Panda hand, is turned parallel to the nearest bin wall: the hand
    then clears the wall when the object lies close to it. Near a corner that leaves less than
    MIN_WALL_CLEARANCE to the other wall; there the yaw is the one with the most clearance
    (diagonal in a square corner, where the 20 cm hand fits 8.3 cm from both walls).
    """
    spec = GRASP[obj].close_axis_yaw
    if spec is not None:
        return float(object_yaw + spec)
    margin = bin_half - np.abs(np.asarray(obj_xy) - np.asarray(bin_xy))  # distance to x walls, y walls
    yaw = 0.0 if margin[1] < margin[0] else float(np.pi / 2)
    if wall_clearance(yaw, margin) >= MIN_WALL_CLEARANCE:
        return yaw
    # the clearance of yaw and -yaw is the same (walls are planes; the hand is symmetric)
    return float(_YAW_GRID[np.argmax(wall_clearance(_YAW_GRID, margin))])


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


#: A hand that starts further than this from its home yaw (rad) is not at home (a re-reach after a
#: drop): its turn reference is then 10 degrees clockwise of where it starts, not of home.
START_YAW_TOLERANCE: float = np.radians(20.0)
#: The Panda's wrist (joint 7) range is +-WRIST_LIMIT rad; a grasp yaw whose turn would take it
#: more than WRIST_SLACK past either end (the hand would stop over 15 degrees short, more than
#: the grasp tolerates) is swapped for its half turn.
WRIST_LIMIT: float = 2.8973
WRIST_SLACK: float = np.radians(15.0)


def turn_reference(start_yaw: float) -> float:
    """The reference of `directed_yaw` (rad) for a hand whose closing axis starts at `start_yaw`:
    TURN_REFERENCE_YAW for a start from home (within START_YAW_TOLERANCE of HOME_YAW: every
    episode's first reach), else 10 degrees clockwise of the start, so that the goal is the grasp
    yaw's half turn nearer to where the hand is."""
    off = (start_yaw - HOME_YAW + np.pi) % (2 * np.pi) - np.pi
    if abs(off) < START_YAW_TOLERANCE:
        return TURN_REFERENCE_YAW
    return float(start_yaw - (HOME_YAW - TURN_REFERENCE_YAW))


def wrist_feasible_yaw(yaw: float, start_yaw: float, start_q7: float) -> float:
    """`yaw`, or its half turn where turning the hand there from `start_yaw` would take the wrist
    (joint 7, at `start_q7` rad) more than WRIST_SLACK past its range. The hand's yaw falls as q7
    rises (1 rad per rad, measured with the gripper pointing down), so the turn ends near
    q7 = start_q7 - turn. From home (q7 = 0.78) every turn `directed_yaw` asks for (at most
    100 degrees clockwise, 80 counter-clockwise) is in range."""
    turn = (yaw - start_yaw + np.pi) % (2 * np.pi) - np.pi
    if abs(start_q7 - turn) > WRIST_LIMIT + WRIST_SLACK:
        return float(yaw + np.pi)
    return float(yaw)
