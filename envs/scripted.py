"""Scripted Cartesian control in torque space: a fallback reacher/placer and the scripted grasp action.

A Jacobian-transpose PD law on the grip site (position, and optionally the gripper's yaw about
world z), expressed as a normalized action for the JOINT_TORQUE controller, which adds gravity
compensation. It is used to produce place-task start states before a reach policy is trained,
and as a baseline for the learned options.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

#: Section 4.3: the grasp holds every joint still and closes the gripper at +0.5. At rest that is
#: action 0 on the joints (gravity compensation holds the arm); see `grasp_action` for a moving arm.
GRASP_ACTION: np.ndarray = np.array([0, 0, 0, 0, 0, 0, 0, 0.5], dtype=np.float32)
#: Viscous brake of the grasp (Nm per rad/s). A trained reach meets Eq. 20 with the arm still moving
#: (|qdot| about 0.3 rad/s), and with action 0 the arm coasts on while the fingers close: the milk
#: carton was knocked and 8 of 30 grasps failed after the shipped reach policy; with this brake 30 of
#: 30 held (can 29 -> 30, bread and cereal unchanged at 30 and 28 of 28). The joints stop within
#: about 8 control steps, without chatter.
GRASP_DAMPING: float = 30.0


def grasp_action(qdot: np.ndarray, torque_scale: float, gripper: float = float(GRASP_ACTION[7])) -> np.ndarray:
    """Section 4.3's grasp action (8,) float32: the arm braked still, the gripper closing at +0.5.

    Args:
        qdot: the seven arm joint velocities (rad/s).
        torque_scale: Nm per unit of action (`envs.TORQUE_SCALE`).
        gripper: the gripper action (Eq. 11); `OPEN` brakes the arm with the fingers open instead.
    """
    a = GRASP_ACTION.copy()
    a[:7] = np.clip(-GRASP_DAMPING * np.asarray(qdot, dtype=np.float64) / torque_scale, -1.0, 1.0)
    a[7] = gripper
    return a
#: Gripper action that opens the fingers (Eq. 11: negative opens).
OPEN: float = -1.0


#: Damping (1/kg) added to the inverse operational-space inertia: caps it at about 1/LAMBDA_DAMPING kg.
LAMBDA_DAMPING: float = 0.02


@dataclass(frozen=True)
class PDGains:
    """Operational-space PD gains: stiffness (1/s^2) and damping ratio, as robosuite's OSC uses them."""

    kp: float = 150.0
    kp_rot: float = 150.0
    damping_ratio: float = 1.0
    kd_joint: float = 2.0  # null-space joint damping, Nm s/rad


@dataclass
class ArmRefs:
    """MuJoCo indices the controller needs; filled from a robosuite robot."""

    site_id: int
    qpos_idx: np.ndarray  # (7,) arm joint qpos addresses
    dof_idx: np.ndarray  # (7,) arm joint dof addresses


def yaw_error(site_xmat: np.ndarray, yaw_target: float, full_turn: bool = False) -> float:
    """Signed error (rad) about world z between the gripper's closing axis and `yaw_target`.

    The two-finger gripper is symmetric under a half turn, so the error is wrapped to [-pi/2, pi/2).
    With `full_turn` it is wrapped to [-pi, pi) instead: the hand is then sent to `yaw_target`
    itself, not to whichever of it and its half turn is nearer (see `envs.objects.directed_yaw`).
    The fingers close along the grip site's local x axis (measured: the finger bodies sit at
    +-2 cm along it); its projection on the horizontal plane gives the gripper's yaw.
    """
    period = 2 * np.pi if full_turn else np.pi
    return float((yaw_target - hand_yaw(site_xmat) + period / 2) % period - period / 2)


def hand_yaw(site_xmat: np.ndarray) -> float:
    """World yaw (rad, in (-pi, pi]) of the gripper's closing axis, the grip site's local x axis (see `yaw_error`)."""
    x_axis = site_xmat.reshape(3, 3)[:, 0]
    return float(np.arctan2(x_axis[1], x_axis[0]))


def pd_action(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    refs: ArmRefs,
    target: np.ndarray,
    torque_scale: float,
    yaw_target: float | None = None,
    gripper: float = OPEN,
    gains: PDGains = PDGains(),
    full_turn: bool = False,
) -> np.ndarray:
    """Action (8,) in [-1, 1] that drives the grip site to `target` (3,), m.

    Operational-space control (tau = J^T Lambda (kp e - kd v)), like robosuite's OSC but expressed
    as joint torques for the JOINT_TORQUE controller, which adds gravity compensation. The gripper
    is kept pointing down, and turned to `yaw_target` (rad) about world z if given (`full_turn`:
    as `yaw_error` measures it).
    """
    nv = model.nv
    jacp = np.zeros((3, nv))
    jacr = np.zeros((3, nv))
    mujoco.mj_jacSite(model, data, jacp, jacr, refs.site_id)
    dof = refs.dof_idx
    jac = np.vstack([jacp[:, dof], jacr[:, dof]])  # (6, 7)
    full_m = np.zeros((nv, nv))
    mujoco.mj_fullM(model, full_m, data.qM)
    m_inv = np.linalg.inv(full_m[np.ix_(dof, dof)])
    # (6, 6) operational-space inertia, damped so that it stays bounded near singular (stretched) poses
    lam = np.linalg.inv(jac @ m_inv @ jac.T + LAMBDA_DAMPING * np.eye(6))
    qdot = data.qvel[dof]
    twist = jac @ qdot
    xmat = data.site_xmat[refs.site_id].reshape(3, 3)
    rot_err = np.cross(xmat[:, 2], np.array([0.0, 0.0, -1.0]))  # z axis down
    yaw_gain = 1.0
    if yaw_target is not None:
        rot_err[2] += yaw_error(xmat, yaw_target, full_turn)
    else:
        rot_err[2] = 0.0
        yaw_gain = 0.0
    kd, kd_rot = 2 * np.sqrt(gains.kp) * gains.damping_ratio, 2 * np.sqrt(gains.kp_rot) * gains.damping_ratio
    acc = np.concatenate([
        gains.kp * (target - data.site_xpos[refs.site_id]) - kd * twist[:3],
        gains.kp_rot * rot_err - kd_rot * twist[3:] * np.array([1.0, 1.0, yaw_gain]),
    ])
    tau = jac.T @ (lam @ acc)
    # null-space damping keeps the redundant joint from drifting
    j_bar = m_inv @ jac.T @ lam
    null = np.eye(len(dof)) - jac.T @ j_bar.T
    tau += null @ (-gains.kd_joint * qdot)
    action = np.empty(8, dtype=np.float32)
    action[:7] = np.clip(tau / torque_scale, -1.0, 1.0)
    action[7] = gripper
    return action


def carrot(p_ee: np.ndarray, goal: np.ndarray, max_step: float) -> np.ndarray:
    """A target at most `max_step` m from `p_ee` towards `goal`: limits the approach speed."""
    d = goal - p_ee
    n = float(np.linalg.norm(d))
    return goal if n <= max_step else p_ee + d * (max_step / n)


def waypoint(p_ee: np.ndarray, goal: np.ndarray, hover: float, tol_xy: float = 0.01) -> np.ndarray:
    """Approach from above: `hover` m over the goal until aligned in x, y within `tol_xy`, then descend
    slowly (a 1 cm carrot, about 6 cm/s) so the arm arrives nearly at rest for the grasp."""
    if np.linalg.norm(p_ee[:2] - goal[:2]) > tol_xy and p_ee[2] > goal[2] + 0.5 * hover:
        return goal + np.array([0.0, 0.0, hover])
    if np.linalg.norm(p_ee[:2] - goal[:2]) > 2 * tol_xy:
        return goal + np.array([0.0, 0.0, hover])
    return carrot(p_ee, goal, 0.01)


class Transfer:
    """Carry over an obstacle to `goal`: rise to `safe_z`, move across at that height, then descend.

    A state machine, not a function of the hand's position alone: descending, the hand goes back up only when
    it is more than `back_off` from the goal horizontally, not at `tol_xy`. A stateless rule (rise whenever
    more than `tol_xy` off) climbed back to `safe_z` whenever the descent overshot by a few centimetres, and
    in 2 of 40 cereal places the arm then stalled at a joint limit, 16 cm from P_place. The target is a
    carrot at most `step` ahead of the hand (`carrot`), which caps the carry's speed and its overshoot.
    """

    def __init__(self, safe_z: float, tol_xy: float = 0.03, back_off: float = 0.08, step: float = 0.05) -> None:
        self.safe_z, self.tol_xy, self.back_off, self.step = safe_z, tol_xy, back_off, step
        self.phase = "lift"

    def reset(self) -> None:
        self.phase = "lift"

    def target(self, p_ee: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The next target (3,), m, for the hand at `p_ee` (3,) on its way to `goal` (3,)."""
        off_xy = float(np.linalg.norm(p_ee[:2] - goal[:2]))
        if self.phase == "lift" and p_ee[2] >= self.safe_z - 0.03:
            self.phase = "carry"
        if self.phase == "lift" and off_xy <= self.tol_xy:
            self.phase = "descend"  # already above the goal
        if self.phase == "carry" and off_xy < self.tol_xy:
            self.phase = "descend"
        if self.phase == "descend" and off_xy > self.back_off:
            self.phase = "lift"
        if self.phase == "lift":
            t = np.array([p_ee[0], p_ee[1], self.safe_z])
        elif self.phase == "carry":
            t = np.array([goal[0], goal[1], self.safe_z])
        else:
            t = np.asarray(goal, dtype=np.float64)
        return carrot(np.asarray(p_ee, dtype=np.float64), t, self.step)
