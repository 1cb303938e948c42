"""A lean replacement for robosuite's `env.step` under this project's configuration.

robosuite 1.5.2's `step` (lite_physics, the default) runs, per substep of `model_timestep` (0.002 s),
for `control_timestep / model_timestep` (25) substeps:

    mj_step1 -> robot.control(action) -> mj_step2 -> _update_observables()

and after the substeps `cur_time += control_timestep`, `_post_action` (reward, done) and
`_get_observations()`. With the JOINT_TORQUE arm controller and the Panda's GRIP controller,
`robot.control` writes

    ctrl[arm]  = clip(clip(scale(a[:7]), torque_limits) + qfrc_bias[arm dofs], ctrlrange)   (Nm)
    ctrl[grip] = clip(bias + weight * scale(g), ctrlrange)                                   (m)

where `g = gripper.format_action(a[7:])` is *integrated*: once per control step it moves by
+-0.2 * sign(a[7]) per finger and saturates at +-1 (robosuite keeps it in `gripper.current_action`,
which `reset()` zeroes). `qfrc_bias` (gravity + Coriolis, from mj_step1) changes every substep,
so it is re-read every substep here too. Everything else robosuite does per step
(controller Jacobians and mass matrix via `mj_fullM`, observables, reward, proprioceptive
history buffers) does not affect the physics and is skipped. `FastStepper.step` does exactly the
same floating-point operations on the MuJoCo state, so trajectories are bit-identical.

robosuite bookkeeping kept: `timestep`, `cur_time`, `done`, `gripper.current_action`. Not kept
(stale until robosuite's own `step`/`reset` refreshes them): `_observables` values, `robot.recent_*`
buffers, controller goal/Jacobian caches, `objects_in_bins` (refreshed by `_check_success()`).
Mixing is safe: a later `rs_env.step` sets fresh controller goals; `rs_env.reset()` works as usual.

`fast_reset(rs_env)` is robosuite's soft reset (`hard_reset=False`) without the work that only
re-derives constants or builds robosuite's own observations (median 3.2-4.0 ms -> 0.65-0.75 ms here).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np


def _as_slice(idx: Any) -> slice:
    """A contiguous index list as a slice (views, no fancy-indexing copies); ValueError otherwise."""
    idx = [int(i) for i in np.asarray(idx).ravel()]
    if idx != list(range(idx[0], idx[0] + len(idx))):
        raise ValueError(f"indices are not contiguous: {idx}")
    return slice(idx[0], idx[0] + len(idx))


def _scale_params(ctrl: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(input_min, input_max, input_offset, scale, output_offset) exactly as `Controller.scale_action`."""
    scale = abs(ctrl.output_max - ctrl.output_min) / abs(ctrl.input_max - ctrl.input_min)
    out_tf = (ctrl.output_max + ctrl.output_min) / 2.0
    in_tf = (ctrl.input_max + ctrl.input_min) / 2.0
    return (np.asarray(ctrl.input_min, float), np.asarray(ctrl.input_max, float),
            np.asarray(in_tf, float), np.asarray(scale, float), np.asarray(out_tf, float))


def _noop() -> None:
    return None


def fast_reset(rs_env: Any) -> None:
    """`rs_env.reset()` for a soft-reset env, skipping what does not change the simulation state.

    Skipped: `_setup_references` (name -> id tables of an unchanged model; its only state,
    `objects_in_bins`, is zeroed here), the robot's `_load_controller` (rebuilds controller objects,
    with two `mj_forward` and `mj_fullM`; the kept ones get `reset_goal()` as usual) and
    `_get_observations` (robosuite's observation dict; `reset()` returns it, we do not).
    Kept, in robosuite's order: `sim.reset`, `_reset_internal` (robot pose noise, object placement,
    object choice: the same draws from `rs_env.rng`), `sim.forward`, `visualize`, `update_state`.
    """
    from robosuite.environments.manipulation.lift import Lift
    from robosuite.environments.manipulation.pick_place import PickPlace

    if rs_env.hard_reset or not isinstance(rs_env, (PickPlace, Lift)):
        raise ValueError("fast_reset is for a soft-reset (hard_reset=False) PickPlace or Lift env (their "
                         "_setup_references only look up ids); call rs_env.reset()")
    robots = list(rs_env.robots)
    rs_env._setup_references = _noop  # instance attributes shadow the methods for this call only
    for robot in robots:
        robot._load_controller = _noop
    try:
        rs_env.sim.reset()
        rs_env._reset_internal()
    finally:
        del rs_env._setup_references
        for robot in robots:
            del robot._load_controller
    if isinstance(rs_env, PickPlace):
        rs_env.objects_in_bins[:] = 0
    rs_env.sim.forward()
    rs_env._obs_cache = {}
    rs_env.visualize(vis_settings={vis: False for vis in rs_env._visualizations})
    rs_env.update_state()


class FastStepper:
    """Steps a PickPlace env from `envs.scene.make_pick_place` bit-identically to `rs_env.step`.

    Measured here: 3.5-4.5x robosuite's step, 80-90% of raw `mj_step` (the physics limit).

    Args:
        rs_env: the robosuite environment (one Panda, JOINT_TORQUE arm, GRIP gripper, lite_physics,
            no interpolators). Anything else raises ValueError rather than stepping differently.
    """

    def __init__(self, rs_env: Any) -> None:
        self.env = rs_env
        self.bind()

    def bind(self) -> None:
        """Read indices, limits and array views from the env; `step` calls it again after a hard reset."""
        env = self.env
        if len(env.robots) != 1 or not env.lite_physics:
            raise ValueError("FastStepper supports one robot and lite_physics=True")
        robot = env.robots[0]
        if len(robot.arms) != 1:
            raise ValueError("FastStepper supports a single-arm robot")
        arm_name = robot.arms[0]
        grip_name = f"{arm_name}_gripper"
        arm, grip = robot.part_controllers[arm_name], robot.part_controllers[grip_name]
        if (arm.name != "JOINT_TORQUE" or arm.interpolator is not None or not arm.use_torque_compensation
                or not arm.lite_physics):
            raise ValueError("arm controller must be JOINT_TORQUE with gravity compensation, no interpolator")
        if grip.interpolator is not None or not grip.use_action_scaling:
            raise ValueError("gripper controller must be GRIP with action scaling, no interpolator")
        if not all(robot._enabled_parts.get(p, False) for p in (arm_name, grip_name)):
            raise ValueError("arm and gripper parts must be enabled")
        if set(robot.part_controllers) != {arm_name, grip_name}:
            raise ValueError(f"unexpected controller parts: {list(robot.part_controllers)}")

        self._model: mujoco.MjModel = env.sim.model._model
        self._data: mujoco.MjData = env.sim.data._data
        self._nsub = int(env.control_timestep / env.model_timestep)
        self._gripper = robot.gripper[arm_name]
        self._ndof = int(arm.control_dim)
        self._ngrip = int(self._gripper.dof)

        acts = robot._ref_actuators_indexes_dict
        arm_act, grip_act = _as_slice(acts[arm_name]), _as_slice(acts[grip_name])
        dofs = _as_slice(arm.qvel_index)
        crange = self._model.actuator_ctrlrange
        #: Arm: input clip, affine scale (action -> Nm), torque limits (Nm), ctrl range (Nm).
        self._a_in_lo, self._a_in_hi, self._a_in_tf, self._a_scale, self._a_out_tf = _scale_params(arm)
        self._tau_lo = np.asarray(arm.torque_limits[0], float)
        self._tau_hi = np.asarray(arm.torque_limits[1], float)
        self._arm_lo, self._arm_hi = crange[arm_act, 0].copy(), crange[arm_act, 1].copy()
        #: Gripper: scale of the integrated command, then position-actuator ctrl (m) = bias + weight * g.
        self._g_in_lo, self._g_in_hi, self._g_in_tf, self._g_scale, self._g_out_tf = _scale_params(grip)
        lo, hi = np.asarray(grip.actuator_min, float), np.asarray(grip.actuator_max, float)
        self._g_bias, self._g_weight = 0.5 * (hi + lo), 0.5 * (hi - lo)
        self._grip_lo, self._grip_hi = crange[grip_act, 0].copy(), crange[grip_act, 1].copy()

        # Preallocated buffers and persistent views into MjData (valid while MjData is not replaced).
        self._goal = np.empty(self._ndof)  # arm goal torque before compensation (Nm)
        self._gbuf = np.empty(len(self._grip_lo))
        self._ctrl_arm = self._data.ctrl[arm_act]
        self._ctrl_grip = self._data.ctrl[grip_act]
        self._bias_arm = self._data.qfrc_bias[dofs]

    def reset(self) -> None:
        """`fast_reset` of the wrapped env (soft reset, about 1 ms)."""
        fast_reset(self.env)

    def step(self, action: np.ndarray) -> None:
        """Advance one control step (`control_timestep`, 0.05 s = 25 x 0.002 s), as `rs_env.step(action)`.

        Args:
            action: (8,) array: 7 normalized arm torques in [-1, 1], then the gripper sign (+ closes).
        Returns nothing: read the state from MuJoCo data (derived quantities are those of the last
        substep's mj_step1, exactly as after robosuite's step).
        """
        env = self.env
        if env.done:
            raise ValueError("executing action in terminated episode")
        if env.sim.data._data is not self._data:  # hard reset rebuilt the sim
            self.bind()
        n = self._ndof
        if len(action) != n + self._ngrip:
            raise ValueError(f"action must have {n + self._ngrip} entries, got {len(action)}")
        env.timestep += 1

        # Arm goal (JointTorqueController.set_goal): clip to input range, scale, clip to torque limits.
        g = self._goal
        np.maximum(action[:n], self._a_in_lo, out=g)
        np.minimum(g, self._a_in_hi, out=g)
        np.subtract(g, self._a_in_tf, out=g)
        np.multiply(g, self._a_scale, out=g)
        np.add(g, self._a_out_tf, out=g)
        np.maximum(g, self._tau_lo, out=g)
        np.minimum(g, self._tau_hi, out=g)

        # Gripper (PandaGripper.format_action, integrated; SimpleGripController; robot.control clip).
        gb = self._gbuf
        cmd = self._gripper.format_action(action[n:])
        np.maximum(cmd, self._g_in_lo, out=gb)
        np.minimum(gb, self._g_in_hi, out=gb)
        np.subtract(gb, self._g_in_tf, out=gb)
        np.multiply(gb, self._g_scale, out=gb)
        np.add(gb, self._g_out_tf, out=gb)
        np.multiply(self._g_weight, gb, out=gb)
        np.add(self._g_bias, gb, out=gb)
        np.maximum(gb, self._grip_lo, out=gb)
        np.minimum(gb, self._grip_hi, out=self._ctrl_grip)  # constant over the substeps

        m, d = self._model, self._data
        ctrl, bias, lo, hi = self._ctrl_arm, self._bias_arm, self._arm_lo, self._arm_hi
        step1, step2, add, mx, mn = mujoco.mj_step1, mujoco.mj_step2, np.add, np.maximum, np.minimum
        for _ in range(self._nsub):
            step1(m, d)  # positions, velocities, qfrc_bias at the current state
            add(g, bias, out=ctrl)  # + gravity/Coriolis compensation (Nm)
            mx(ctrl, lo, out=ctrl)
            mn(ctrl, hi, out=ctrl)
            step2(m, d)  # actuation, constraints, integration

        env.cur_time += env.control_timestep
        env.done = (env.timestep >= env.horizon) and not env.ignore_done
