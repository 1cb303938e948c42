"""The dedicated reward system of Eq. 12-18, as a dict of named terms."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from envs.errors import UserError


@dataclass(frozen=True)
class RewardWeights:
    """K_x, K_y, K_z of Eq. 17 and the energy coefficient of Eq. 18."""

    k_x: float
    k_y: float
    k_z: float
    k_energy: float = -0.00003


#: Eq. 17: reach weighs x, y above z so that the gripper aligns over the object before descending.
REACH_WEIGHTS = RewardWeights(k_x=-2.0, k_y=-2.0, k_z=-0.5)
#: Eq. 17: place weighs all axes alike.
PLACE_WEIGHTS = RewardWeights(k_x=-1.0, k_y=-1.0, k_z=-1.0)


def reward_terms(p_ee: np.ndarray, p_goal: np.ndarray, forces: np.ndarray, w: RewardWeights) -> dict[str, float]:
    """Eq. 12-18 as named terms; their sum is the reward.

    Args:
        p_ee: end-effector position P_ee (3,), m (Eq. 15).
        p_goal: goal P_g (3,), m: P_pick in reach, P_place in place (Eq. 16).
        forces: the 8 actuator forces F_i of Eq. 18 (N or Nm), see `energy_forces`.
        w: the task's weights (Eq. 17).
    """
    d = np.asarray(p_ee, dtype=np.float64) - np.asarray(p_goal, dtype=np.float64)
    return {
        "r_x": float(w.k_x * d[0] ** 2),  # Eq. 14
        "r_y": float(w.k_y * d[1] ** 2),
        "r_z": float(w.k_z * d[2] ** 2),
        "r_energy": float(w.k_energy * np.sum(np.abs(forces))),  # Eq. 18
    }


#: Shapes of the grasp-alignment term: "sin2" = sin^2(e); "abs" = |e| / (pi/2), e wrapped to [-pi/2, pi/2];
#: "directed" = |e| / (pi/2) with e in [-pi, pi) from one goal per episode (`envs.objects.directed_yaw`).
YAW_SHAPES: tuple[str, ...] = ("sin2", "abs", "directed")


def check_yaw_shape(shape: str) -> str:
    """`shape` if it is one of YAW_SHAPES, else a ValueError naming the choices (configs, env kwargs)."""
    if shape not in YAW_SHAPES:
        raise UserError(f"unknown yaw_shape {shape!r}; choose one of {', '.join(YAW_SHAPES)}")
    return shape


def yaw_term(yaw_error: float, weight: float, shape: str = "sin2") -> float:
    """Grasp-alignment term r_yaw = -weight * f(e) (not in the paper; off when weight is 0).

    Eq. 12-18 reward only the position of the grip site, but a two-finger hand reaches the grasp
    point of a box (the cereal) only with its fingers across the box's narrow side: turned the other
    way they land on its top, 4-5 cm above P_pick, and Eq. 20 is never met. Both shapes are zero
    when the closing axis matches the grasp yaw, one at a quarter turn, and the same under the hand's
    half-turn symmetry. "sin2" (f = sin^2 e) is flat at both ends: near 0 a 15 degree error costs
    only 7% of the weight, and near 90 degrees turning either way gains almost nothing, which is
    where the failures of the sin2-trained reach sit (hands 70-88 degrees off). "abs"
    (f = |e| / (pi/2)) has the same slope everywhere. Both treat the nearer of the grasp yaw and its
    half turn as the goal, which flips as the hand passes a quarter turn from it: the failed hands
    had turned the wrong way past that flip and stopped. "directed" keeps one goal per episode
    (`envs.objects.directed_yaw`) and takes e over a full turn, f = |e| / (pi/2) in [0, 2]: the term
    has one minimum, and a hand that turned the wrong way is pulled back.

    Args:
        yaw_error: the closing axis's yaw minus the grasp yaw (rad), see `envs.scripted.yaw_error`.
        weight: >= 0; the term lies in [-weight, 0] per step ([-2 weight, 0] for "directed").
        shape: one of YAW_SHAPES.
    """
    if shape == "sin2":
        return float(-weight * np.sin(yaw_error) ** 2)
    if shape in ("abs", "directed"):
        half = np.pi if shape == "directed" else np.pi / 2  # e wrapped to [-half, half)
        e = (yaw_error + half) % (2 * half) - half
        return float(-weight * abs(e) / (np.pi / 2))
    raise UserError(f"unknown yaw shape {shape!r}; choose one of {', '.join(YAW_SHAPES)}")


#: `align_term` zone: within ALIGN_XY (m) of P_pick horizontally and less than ALIGN_Z (m) above it.
#: The fingertips reach 1.4 cm below the grip site, so a hand over the cereal box (top 2.0 cm above
#: its P_pick) touches it from 3.4 cm above P_pick; 6 cm leaves room to stop.
ALIGN_XY: float = 0.06
ALIGN_Z: float = 0.06
#: Yaw error (rad) below which `align_term` is zero; it grows to its full weight at twice this.
ALIGN_TOL: float = float(np.radians(20.0))


def align_term(yaw_error: float, dxy: float, dz: float, weight: float) -> float:
    """Align-before-descending term r_align (not in the paper; off when weight is 0).

    -weight * clip((|e| - ALIGN_TOL) / ALIGN_TOL, 0, 1) while the grip site is in the zone over the
    object (dxy < ALIGN_XY, dz < ALIGN_Z), else 0. A hand that comes down still turned lands its
    fingers on the cereal box's top or its side on a bin wall and stays there: 15 of the 19 failures
    in 500 episodes of a reach trained with the "directed" yaw term.

    Args:
        yaw_error: the closing axis's yaw error (rad), as the env's `grasp_yaw_error`.
        dxy: horizontal distance from the grip site to P_pick (m).
        dz: height of the grip site above P_pick (m; negative below).
        weight: >= 0.
    """
    if dxy >= ALIGN_XY or dz >= ALIGN_Z:
        return 0.0
    return float(-weight * np.clip((abs(yaw_error) - ALIGN_TOL) / ALIGN_TOL, 0.0, 1.0))


def tilt_term(up_start: np.ndarray, up_now: np.ndarray, weight: float) -> float:
    """Knock-over term r_tilt (not in the paper; off when weight is 0): a cost for tipping objects over.

    -weight * sum_o max(0, u0_o - u_o), where u_o is the world z of object o's z axis (the cosine of its tilt)
    now and u0_o where the option started. An object knocked onto its side costs about `weight` per step for the
    rest of the episode; a 20 degree tilt 6% of it; objects that were already lying at the start cost nothing
    more unless tipped further. Among the sort's four objects the trained reach, which cannot see the others
    (Eq. 9 holds the selected object only), knocks the milk over on its way to it.

    Args:
        up_start: (N,) u0 of each object counted, at the option's start.
        up_now: (N,) u now.
        weight: >= 0.
    """
    return float(-weight * np.maximum(np.asarray(up_start) - np.asarray(up_now), 0.0).sum())


def energy_forces(actuator_force: np.ndarray, arm_idx: np.ndarray, finger_idx: np.ndarray) -> np.ndarray:
    """The 8 forces F_i of Eq. 18 from MuJoCo's `data.actuator_force`.

    The Panda has 9 actuators: 7 arm motors and two finger position actuators driven by one
    gripper command. The paper counts 8 (7 joints + 1 gripper), so F_1..F_7 are the arm torques
    (Nm, gravity compensation included, since that is what the motors deliver) and F_8 is the mean
    of the two finger forces (N): one value for the one gripper action.
    """
    arm = actuator_force[arm_idx]
    fingers = np.abs(actuator_force[finger_idx]).mean(keepdims=True)
    return np.concatenate([arm, fingers])
