"""The strict "placed" criterion: an object is placed when it lies in its quarter of the right bin, out of the
hand, and at rest.

robosuite's own `PickPlace._check_success` counts the gripper as away when the grip site is more than 4.24 cm
from the object's body origin. The cereal's grasp point is 5.5 cm above its body origin and the milk's 4 cm, so a
box still held low in its quarter passes it. This criterion reads MuJoCo's contacts and the object's velocity
instead; robosuite's check is kept beside it (`robosuite_placed`) as a reported column.

- **in its quarter**: robosuite's bin bounds (`PickPlace.not_in_bin`: the body origin inside the quarter's x-y
  rectangle and between bin2's base and 0.10 m above it);
- **out of the hand**: no geom of the gripper (hand, fingers, finger pads) in contact with any geom of the
  object, and the fingers open (gap at least OPEN_GAP) or the hand away (grip site farther than HAND_AWAY from
  the body origin: in a multi-object task the fingers close on the next object while the last one lies in its bin);
- **at rest**: linear speed below REST_SPEED and angular speed below REST_SPIN.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

#: m: the finger gap (sum of the two finger joints) above which the fingers count as open. Held objects leave
#: 3.1 cm (the cereal's narrow side) to 5.1 cm (measured over the scripted pipeline); fully open they are 8 cm,
#: which `options.builtin.ReleaseOption` reaches within its 10 opening steps.
OPEN_GAP: float = 0.07
#: m: grip site to object body origin beyond which the hand is away from the object whatever its fingers do.
HAND_AWAY: float = 0.10
#: m/s: linear speed of the object's centre of mass below which it is at rest.
REST_SPEED: float = 0.05
#: rad/s: angular speed below which it is at rest (a box rocking on an edge is not).
REST_SPIN: float = 0.5


@dataclass(frozen=True)
class Placement:
    """The strict criterion's parts for one object, and robosuite's own check beside them."""

    in_quarter: bool
    touching: bool  # some gripper geom touches the object
    fingers_open: bool
    hand_away: bool
    at_rest: bool
    robosuite_placed: bool  # robosuite's `_check_success` for this object (in its bin, grip site > 4.24 cm away)

    @property
    def out_of_hand(self) -> bool:
        return not self.touching and (self.fingers_open or self.hand_away)

    @property
    def placed(self) -> bool:
        """The strict criterion: in its quarter, out of the hand, at rest."""
        return self.in_quarter and self.out_of_hand and self.at_rest

    def why_not(self) -> list[str]:
        """What keeps it from being placed: "not_in_quarter", "fingers_on_object", "fingers_closed", "moving"."""
        out = [] if self.in_quarter else ["not_in_quarter"]
        if self.touching:
            out.append("fingers_on_object")
        elif not (self.fingers_open or self.hand_away):
            out.append("fingers_closed")
        if not self.at_rest:
            out.append("moving")
        return out


class PlacementCheck:
    """Evaluates `Placement` on a robosuite PickPlace env (`rs`) for its object `i` (robosuite's index, which is
    also its target bin)."""

    def __init__(self, rs: Any, objects: Any = None) -> None:
        """`objects`: the scene's objects in index order (default robosuite PickPlace's `rs.objects`)."""
        self.rs = rs
        model = rs.sim.model._model
        robot = rs.robots[0]
        #: geom id -> whether it is a gripper geom, and per object (robosuite's index) whether it is that object's
        self._is_gripper = self._mask(model, robot.gripper["right"].contact_geoms)
        self._is_object = [self._mask(model, o.contact_geoms) for o in (rs.objects if objects is None else objects)]
        self._finger_qpos = np.asarray(robot._ref_gripper_joint_pos_indexes["right"])
        self._site = int(robot.eef_site_id["right"])

    @staticmethod
    def _mask(model: mujoco.MjModel, names: Any) -> np.ndarray:
        m = np.zeros(model.ngeom, dtype=bool)
        m[[model.geom(n).id for n in names]] = True
        return m

    def finger_gap(self, data: mujoco.MjData) -> float:
        """m: the Panda's finger gap (the two finger joints' positions, one positive, one negative)."""
        q = data.qpos[self._finger_qpos]
        return float(q[0] - q[1])

    def touching(self, data: mujoco.MjData, i: int) -> bool:
        """Whether any gripper geom is in contact with object `i` now (MuJoCo's contact list)."""
        if data.ncon == 0:
            return False
        pairs = data.contact.geom[:data.ncon]
        g, o = self._is_gripper[pairs], self._is_object[i][pairs]  # (ncon, 2) each
        return bool(np.any((g[:, 0] & o[:, 1]) | (g[:, 1] & o[:, 0])))

    def in_quarter(self, data: mujoco.MjData, i: int) -> bool:
        """robosuite's bin bounds for object `i` (its body origin in its quarter, below the walls' top band)."""
        return not self.rs.not_in_bin(data.xpos[self._body(i)], i)

    def over_quarter(self, data: mujoco.MjData, i: int) -> bool:
        """Whether object `i`'s body origin lies above its quarter's x-y rectangle (robosuite's bin bounds without
        their height band): where a release can put it in its bin."""
        p = data.xpos[self._body(i)]
        return not self.rs.not_in_bin(np.array([p[0], p[1], self.rs.bin2_pos[2] + 0.05]), i)

    def _body(self, i: int) -> int:
        rs = self.rs
        return int(rs.obj_body_id[rs.objects[i].name])

    def robosuite_placed(self, i: int) -> bool:
        """robosuite's own check for object `i`: `_check_success` (in its bin and `1 - tanh(10 d) < 0.6`, d the grip
        site's distance to the body origin, so d > 4.24 cm), as it fills `objects_in_bins`."""
        self.rs._check_success()
        return bool(self.rs.objects_in_bins[i])

    def at_rest(self, data: mujoco.MjData, i: int) -> bool:
        v = data.cvel[self._body(i)]  # (angular, linear) about the object's centre of mass
        return bool(np.linalg.norm(v[3:]) < REST_SPEED and np.linalg.norm(v[:3]) < REST_SPIN)

    def fingers_open(self, data: mujoco.MjData) -> bool:
        return self.finger_gap(data) >= OPEN_GAP

    def hand_away(self, data: mujoco.MjData, i: int) -> bool:
        return float(np.linalg.norm(data.site_xpos[self._site] - data.xpos[self._body(i)])) > HAND_AWAY

    def placed(self, data: mujoco.MjData, i: int) -> bool:
        """The strict criterion alone, cheapest test first (most steps of an episode fail the first)."""
        return (self.in_quarter(data, i) and self.at_rest(data, i) and not self.touching(data, i)
                and (self.fingers_open(data) or self.hand_away(data, i)))

    def evaluate(self, data: mujoco.MjData, i: int) -> Placement:
        """Every part of the criterion for object `i` (for logs and failure breakdowns)."""
        return Placement(
            in_quarter=self.in_quarter(data, i),
            touching=self.touching(data, i),
            fingers_open=self.fingers_open(data),
            hand_away=self.hand_away(data, i),
            at_rest=self.at_rest(data, i),
            robosuite_placed=self.robosuite_placed(i),
        )
