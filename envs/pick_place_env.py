"""The gymnasium environment of the paper: robosuite PickPlace, Eq. 9 states, Eq. 10-11 actions, Eq. 12-18 rewards."""

from __future__ import annotations

from typing import Any, Callable, Optional

import gymnasium as gym
import mujoco
import numpy as np

from envs import objects as objs
from envs import place_goal
from envs.placement import REST_SPEED, Placement, PlacementCheck
from envs.predicates import place_done, reach_done
from envs.layout import ACT_DIM, OBS_DIM, OBS_LAYOUT, P_EE, P_PICK
from envs.rewards import (REACH_WEIGHTS, align_term, check_yaw_shape, energy_forces, reward_terms,
                          tilt_term, yaw_term)
from envs.fast import FastStepper, fast_reset
from envs.scene import TORQUE_SCALE, make_pick_place, reseed
from envs.scripted import ArmRefs, hand_yaw, yaw_error
from envs.tasks import PICK_PLACE_HORIZON, TASKS, Task, get_task  # noqa: F401  (re-exported)
from envs.errors import UserError

#: The object counts as out of the hand once its grasp point is this far from the grip site (m).
DROP_DISTANCE: float = 0.05

#: A start-state producer: drives `env` from a fresh reset to the state an episode starts in and
#: returns whether that state is usable (else the env resets and calls it again). For place: the
#: state that the reach option and the grasp reach (Algorithm 1), usable when the object is held.
#: For reach (optional): e.g. the state a drop during place leaves (`hrl.train.producers.AfterDrop`).
StartState = Callable[["PickPlaceEnv"], bool]


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.array([wxyz[1], wxyz[2], wxyz[3], wxyz[0]])


#: Outcomes of `PickPlaceEnv.object_state`, and its thresholds.
OBJECT_STATES: tuple[str, ...] = ("placed", "upright", "toppled", "floor", "moving")
MOVING_SPEED: float = REST_SPEED
"""m/s: an object faster than this is still falling or sliding (an episode that ended mid-drop); the strict
criterion's rest speed (`envs.placement.REST_SPEED`, 0.05)."""
FLOOR_DROP: float = 0.1
"""m below the bins' base: the object has left the table."""
TOPPLE_DEG: float = 45.0
"""Tilt of the object's z axis from vertical (degrees) above which it counts as toppled."""


class PickPlaceEnv(gym.Env):
    """robosuite PickPlace with the Panda under joint-torque control; one object, or several (`select`).

    Observation: float32 (52,), laid out by `envs.OBS_LAYOUT` (Eq. 9).
    Action: float32 (8,) in [-1, 1] (Eq. 10-11): seven arm torques in units of `TORQUE_SCALE` Nm,
    then the gripper (+ closes, - opens).
    Reward: sum of `info["reward_terms"]` (Eq. 12-18), measured after the step.

    Tasks (`envs.tasks`, looked up by name): `reach` (goal P_pick, terminates on Eq. 20), `place`
    (starts where reach and grasp left off, goal P_place, terminates on Eq. 21), `pick_place` (goal
    P_pick until the object is held, then P_place; terminates when the object is placed: `envs.placement`),
    `sort` and its two-object variants (every object of the task in the left bin at once; the
    observation shows the selected object's slots, `select`; terminates when all are in their bins).
    The horizon is truncation.

    The interface options and managers use is `envs.protocol.OptionEnv`.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        task: "str | Task",
        *,
        seed: Optional[int] = None,
        object: Optional[str] = None,
        horizon: Optional[int] = None,
        torque_scale: float = TORQUE_SCALE,
        start_state: Optional[StartState] = None,
        require_held: bool = True,
        max_start_tries: int = 20,
        fast: bool = True,
        yaw_weight: float = 0.0,
        yaw_shape: str = "sin2",
        align_weight: float = 0.0,
        tilt_weight: float = 0.0,
    ) -> None:
        #: The task, as data (`envs.tasks.Task`).
        self.task: Task = task if isinstance(task, Task) else get_task(task)
        if self.task.multi_object and object is not None:
            raise UserError(f"the {self.task.name} task has all its objects in the scene "
                            f"({', '.join(self.task.objects)}); `object` fixes the object of a single-object task")
        self.fixed_object = object
        #: Episode length in control steps: 300 for reach and place (section 6); pick_place chains
        #: reach, grasp, place and release, so it gets PICK_PLACE_HORIZON (`envs.tasks`).
        self.horizon = horizon if horizon is not None else self.task.horizon
        self.torque_scale = torque_scale
        self.require_held = require_held
        if yaw_weight < 0:
            raise UserError(f"yaw_weight must be >= 0 (the term is -yaw_weight * f(yaw error)), got {yaw_weight}")
        #: Weight of the grasp-alignment term `envs.rewards.yaw_term` while the goal is P_pick;
        #: 0 (the default) is the paper's reward, Eq. 12-18 only.
        self.yaw_weight = float(yaw_weight)
        self.yaw_shape = check_yaw_shape(yaw_shape)
        if align_weight < 0:
            raise UserError(f"align_weight must be >= 0 (the term is -align_weight * g(yaw error)), got {align_weight}")
        #: Weight of `envs.rewards.align_term` (turned while low over the object) while the goal is
        #: P_pick; 0 (the default) is the paper's reward.
        self.align_weight = float(align_weight)
        if tilt_weight < 0:
            raise UserError(f"tilt_weight must be >= 0 (the term is -tilt_weight * the objects' lost uprightness), "
                            f"got {tilt_weight}")
        #: Weight of `envs.rewards.tilt_term` (objects tipped over since the start, the held one excepted);
        #: 0 (the default) is the paper's reward.
        self.tilt_weight = float(tilt_weight)
        self.max_start_tries = max_start_tries
        self._start_state = start_state
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(ACT_DIM,), dtype=np.float32)
        #: The robosuite environment underneath; its `.sim` has the MuJoCo state.
        self.robosuite = self._make_robosuite(object, seed, torque_scale)
        #: The fast stepping path (`envs.fast`): the same trajectory as robosuite's step and soft
        #: reset, bit for bit, at about 3.7x the speed. fast=False steps through robosuite itself.
        self.fast = fast
        self._fast = FastStepper(self.robosuite) if fast else None
        self.model: mujoco.MjModel = self.robosuite.sim.model._model
        self.data: mujoco.MjData = self.robosuite.sim.data._data
        self._t = 0
        self._needs_reset = True
        self._object_rng = np.random.default_rng(None if seed is None else [seed, 7])
        self._setup_refs()
        #: robosuite object index (its object_id and target bin) of each object of a multi-object task.
        self._task_ids: tuple[int, ...] = tuple(self.object_index(o) for o in (self.task.objects or ()))
        #: robosuite's index of the selected object: the episode's own in a single-object task, the one `select`
        #: chose in a multi-object task.
        self._active: int = self._task_ids[0] if self._task_ids else 0
        #: robosuite's home pose of the arm (rad), for info["home_error"] (the largest joint error from it)
        self._q_home = np.asarray(self.robosuite.robots[0].init_qpos, dtype=np.float64)

    # ------------------------------------------------------------------ references
    def _setup_refs(self) -> None:
        rs = self.robosuite
        robot = rs.robots[0]
        self.refs = ArmRefs(
            site_id=int(robot.eef_site_id["right"]),
            qpos_idx=np.asarray(robot._ref_joint_pos_indexes),
            dof_idx=np.asarray(robot._ref_joint_vel_indexes),
        )
        self._hand_body = self.model.body(robot.robot_model.eef_name["right"]).id
        self._gripper_qpos_idx = np.asarray(robot._ref_gripper_joint_pos_indexes["right"])
        self._gripper_qvel_idx = np.asarray(robot._ref_gripper_joint_vel_indexes["right"])
        self._arm_act_idx = np.asarray(robot._ref_arm_joint_actuator_indexes)
        self._finger_act_idx = np.asarray(robot._ref_joint_gripper_actuator_indexes["right"])
        self._base_xy = np.array(self.data.xpos[self.model.body(robot.robot_model.root_body).id][:2])
        self._setup_scene()

    # ------------------------------------------------------------------ the scene (robosuite PickPlace)
    #: The objects robosuite's scene can hold, in its index order (its object_id and target bin).
    SCENE_OBJECTS: tuple[str, ...] = objs.OBJECTS

    def _make_robosuite(self, object: Optional[str], seed: Optional[int], torque_scale: float) -> Any:
        """The robosuite environment underneath (`envs.scene.make_pick_place`)."""
        return make_pick_place(object, seed, torque_scale, all_objects=self.task.multi_object)

    @staticmethod
    def robosuite_args(task: Task, object: Optional[str], torque_scale: float = TORQUE_SCALE) -> tuple[str, dict]:
        """(robosuite env name, keyword arguments without the seed) that rebuild this scene with robosuite alone:
        what a dataset's env_args records (`hrl.datasets`)."""
        from envs.scene import pick_place_kwargs

        kwargs = pick_place_kwargs(object, None, torque_scale, all_objects=task.multi_object)
        kwargs.pop("seed")
        return "PickPlace", kwargs

    def _setup_scene(self) -> None:
        """The bins, the strict criterion and the release points of robosuite's PickPlace."""
        rs = self.robosuite
        #: z (m) of the surface the objects start on: below it by FLOOR_DROP, an object is on the floor.
        self._bin_base_z = float(rs.bin2_pos[2])
        #: Centres (x, y) of the left (pick) and right (place) bins and the inner half-extents of a bin (m).
        self.bin1_xy = np.asarray(rs.bin1_pos[:2], dtype=np.float64)
        self.bin2_xy = np.asarray(rs.bin2_pos[:2], dtype=np.float64)
        self.bin_half = np.asarray(rs.bin_size[:2], dtype=np.float64) / 2
        #: The strict "placed" criterion (`envs.placement`): in its quarter, out of the hand, at rest.
        self._placement = PlacementCheck(rs)
        #: How each object (robosuite's index) hangs below its grasp point when held (`envs.place_goal.HeldShape`).
        self._held_shapes = tuple(place_goal.held_shape(self.model, rs.obj_body_id[o.name],
                                                        objs.GRASP[objs.OBJECTS[i]].offset)
                                  for i, o in enumerate(rs.objects))
        #: P_place per object (robosuite's index), from the objects', gripper's and bin's collision geometry
        #: (`envs.place_goal`).
        self.p_places: tuple[np.ndarray, ...] = self._release_points()

    def _object_model(self, i: int) -> Any:
        """robosuite's object `i` (a MujocoObject: its contact geoms, root body)."""
        return self.robosuite.objects[i]

    def _object_body(self, i: int) -> int:
        """MuJoCo body id of object `i`."""
        rs = self.robosuite
        return int(rs.obj_body_id[rs.objects[i].name])

    def _episode_object(self) -> int:
        """The index of the object a single-object episode is about (robosuite's object_id)."""
        return int(self.robosuite.object_id)

    def _draw_object(self) -> None:
        """Before a reset of a single-object task without a fixed object: draw the episode's object."""
        self.robosuite.object_id = int(self._object_rng.integers(len(self.SCENE_OBJECTS)))

    def _object_grasp_yaw(self) -> float:
        """World yaw (rad) of the fingers' closing axis for the selected object, before `grasp_yaw`'s
        directed choice (`envs.objects.grasp_yaw`: beside the walls of `grasp_bin_xy`)."""
        return objs.grasp_yaw(self.object_name, self.object_yaw(), self.p_pick()[:2], self.grasp_bin_xy(),
                              self.bin_half)

    def _release_points(self) -> tuple[np.ndarray, ...]:
        rs, m = self.robosuite, self.model
        gripper = [m.geom(n).id for n in rs.robots[0].gripper["right"].contact_geoms]
        depth = place_goal.gripper_depth(m, self.data, self.refs.site_id, gripper)
        bin2 = m.body("bin2").id
        out = []
        for i, shape in enumerate(self._held_shapes):
            quarter = place_goal.bin_quarter(m, self.data, bin2, rs.target_bin_placements[i][:2])
            out.append(place_goal.release_point(shape, quarter, self._base_xy, depth))
        return tuple(out)

    def _setup_object(self) -> None:
        """The selected object's name, bin, body, model and P_place, from `_active`."""
        i = self._active
        self.object_name: str = self.SCENE_OBJECTS[i]
        self.target_bin: int = i
        self._obj_body = self._object_body(i)
        self._obj_model = self._object_model(i)
        #: P_place (3,), m: the selected object's release point (`envs.place_goal`).
        self.p_place = self.p_places[i]

    # ------------------------------------------------------------------ objects
    @property
    def objects(self) -> tuple[str, ...]:
        """The objects of this episode: the task's, or the one drawn for a single-object task."""
        return self.task.objects or (self.object_name,)

    def select(self, name: str) -> None:
        """Make `name` the selected object: its grasp point, pose and release point fill the Eq. 9 slots
        (s_pick, s_pick_rel, p_place, p_place_rel), and the goal, the grasp check and Eq. 20/21 refer to it.
        The observation and info of the current state are refreshed (`last_obs`, `last_info`)."""
        if name not in self.objects:
            raise UserError(f"object {name!r} is not in the {self.task.name} task; its objects: {', '.join(self.objects)}")
        self._active = self.object_index(name)  # a single-object task's one object: unchanged
        self._setup_object()
        if not self._needs_reset:
            obs = self.observe()
            self.last_obs, self.last_info = obs, self._info(obs)

    def carry_height(self, clearance: float) -> float:
        """Grip-site height (m) at which the selected object, held upright at its grasp point, passes `clearance`
        above the highest collision point of the episode's other objects as they lie now (`envs.place_goal`);
        -inf with no other object."""
        tops = [place_goal.body_top(self.model, self.data, self._object_body(self.object_index(o)))
                for o in self.objects if o != self.object_name]
        return max(tops) + self._held_shapes[self.target_bin].hang + clearance if tops else -np.inf

    def object_index(self, name: str) -> int:
        """robosuite's index of object `name` (its object_id and target bin)."""
        return self.SCENE_OBJECTS.index(name)

    def placed_objects(self) -> dict[str, bool]:
        """The strict criterion (`envs.placement`) for each object of this episode: in its quarter of the right
        bin, out of the hand (no gripper contact, fingers open or hand away) and at rest."""
        return {o: self._placement.placed(self.data, self.object_index(o)) for o in self.objects}

    def all_placed(self) -> bool:
        """Every object of the task placed (the strict criterion)."""
        return all(self.placed_objects().values())

    def robosuite_placed_objects(self) -> dict[str, bool]:
        """robosuite's own per-object check (`_check_success` fills `objects_in_bins`): each object of this episode
        in its bin, with the grip site more than 4.24 cm from its body origin. Reported beside the strict criterion;
        it passes a milk or cereal box still held low in its quarter."""
        return {o: self._placement.robosuite_placed(self.object_index(o)) for o in self.objects}

    def robosuite_success(self) -> bool:
        """robosuite's own success check: `_check_success()` itself for the four-object task, its per-object check
        over the episode's objects otherwise (the others are out of the scene)."""
        if self.task.multi_object and len(self.objects) == len(self.SCENE_OBJECTS):
            return bool(self.robosuite._check_success())
        return all(self.robosuite_placed_objects().values())

    def placement(self, name: Optional[str] = None) -> Placement:
        """Every part of the strict criterion for object `name` (default: the selected one), with robosuite's check."""
        return self._placement.evaluate(self.data, self.object_index(name or self.object_name))

    def fingers_on(self, name: Optional[str] = None) -> bool:
        """Whether any gripper geom (hand, fingers, pads) touches object `name` (default: the selected one) now."""
        return self._placement.touching(self.data, self.object_index(name or self.object_name))

    def held_objects(self) -> dict[str, bool]:
        """robosuite's grasp check for each object of this episode."""
        rs = self.robosuite
        g = rs.robots[0].gripper["right"]
        return {o: bool(rs._check_grasp(gripper=g, object_geoms=self._object_model(self.object_index(o))))
                for o in self.objects}

    def _object_up(self, name: str) -> float:
        """The world z of object `name`'s z axis: the cosine of its tilt (1 upright)."""
        return float(self.data.xmat[self._object_body(self.object_index(name))][8])

    def object_ups(self) -> np.ndarray:
        """(N,) the world z of each object's z axis (the cosine of its tilt; 1 upright), in `self.objects` order."""
        return np.array([self._object_up(o) for o in self.objects])

    def object_tilt(self, name: Optional[str] = None) -> float:
        """Degrees between object `name`'s (default: the selected one's) z axis and the world's vertical (0 upright)."""
        return float(np.degrees(np.arccos(np.clip(self._object_up(name or self.object_name), -1.0, 1.0))))

    def objects_standing(self) -> np.ndarray:
        """(N,) bool, in `self.objects` order: each object within TOPPLE_DEG of upright (not "toppled", `object_state`)."""
        return self.object_ups() >= np.cos(np.radians(TOPPLE_DEG))

    def object_pose(self, name: str) -> np.ndarray:
        """(7,) object `name`'s body position (m) and orientation quaternion (x, y, z, w)."""
        b = self._object_body(self.object_index(name))
        return np.concatenate([self.data.xpos[b], _xyzw(self.data.xquat[b])])

    # ------------------------------------------------------------------ state
    def p_pick(self) -> np.ndarray:
        """The grasp point P_pick (3,), m, from the current MuJoCo state."""
        rot = self.data.xmat[self._obj_body].reshape(3, 3)
        return objs.grasp_point(self.object_name, self.data.xpos[self._obj_body], rot)

    def reach_radius(self) -> float:
        """Horizontal distance (m) of P_pick from the robot base's vertical axis. Beyond about 0.70 m
        (a bin's far walls) the Panda, gripper pointing down, is near full stretch at the bin floor."""
        return float(np.linalg.norm(self.p_pick()[:2] - self._base_xy))

    def object_yaw(self) -> float:
        """The object's rotation about world z (rad): its local x axis on the horizontal plane."""
        x = self.data.xmat[self._obj_body].reshape(3, 3)[:, 0]
        return float(np.arctan2(x[1], x[0]))

    @property
    def full_turn_yaw(self) -> bool:
        """Whether the grasp yaw is one goal per episode, reached over a full turn (yaw_shape "directed")."""
        return self.yaw_shape == "directed"

    def grasp_bin_xy(self) -> np.ndarray:
        """Centre (x, y) of the bin whose walls the grasp must clear: the one nearer the object (m).

        Always the left bin at the start of an episode; after a drop the object can lie in the right
        bin, or on the table between the bins (then the nearer bin's wall is the one beside it)."""
        xy = self.data.xpos[self._obj_body][:2]
        near1 = np.linalg.norm(xy - self.bin1_xy) <= np.linalg.norm(xy - self.bin2_xy)
        return self.bin1_xy if near1 else self.bin2_xy

    def grasp_yaw(self) -> float:
        """World yaw (rad) the fingers' closing axis should have for the grasp (`envs.objects.grasp_yaw`,
        beside the walls of `grasp_bin_xy`; with `full_turn_yaw`, the one of it and its half turn that
        `envs.objects.directed_yaw` picks, with `turn_reference` and `wrist_feasible_yaw` for the
        hand's pose at the episode's start: from home that is the home reference)."""
        return self.directed_grasp_yaw() if self.full_turn_yaw else self._object_grasp_yaw()

    def directed_grasp_yaw(self) -> float:
        """The grasp yaw (rad) of `grasp_yaw` with `full_turn_yaw`, whatever this env's yaw shape: the one of
        `envs.objects.grasp_yaw` and its half turn that `envs.objects.directed_yaw` picks for the hand's pose at the
        reach's start (`turn_reference`, `wrist_feasible_yaw`). The shipped reach was trained towards it."""
        yaw = objs.directed_yaw(self._object_grasp_yaw(), objs.turn_reference(self._start_yaw))
        return objs.wrist_feasible_yaw(yaw, self._start_yaw, self._start_q7)

    def grasp_yaw_error(self) -> float:
        """Signed yaw error (rad) of the fingers' closing axis from `grasp_yaw`: in [-pi/2, pi/2), or
        in [-pi, pi) with `full_turn_yaw`."""
        return yaw_error(self.data.site_xmat[self.refs.site_id], self.grasp_yaw(), self.full_turn_yaw)

    def observe(self) -> np.ndarray:
        """The Eq. 9 observation (52,), float32, from the current MuJoCo state."""
        d = self.data
        obs = np.empty(OBS_DIM, dtype=np.float64)
        L = OBS_LAYOUT
        s_ee = np.concatenate([d.site_xpos[self.refs.site_id], _xyzw(d.xquat[self._hand_body])])
        s_pick = np.concatenate([self.p_pick(), _xyzw(d.xquat[self._obj_body])])
        q = d.qpos[self.refs.qpos_idx]
        obs[L["s_ee"]] = s_ee
        obs[L["s_pick"]] = s_pick
        obs[L["s_pick_rel"]] = s_ee - s_pick
        obs[L["p_place"]] = self.p_place
        obs[L["p_place_rel"]] = s_ee[:3] - self.p_place
        obs[L["cos_q"]] = np.cos(q)
        obs[L["sin_q"]] = np.sin(q)
        obs[L["qdot"]] = d.qvel[self.refs.dof_idx]
        obs[L["gripper"]] = np.concatenate([d.qpos[self._gripper_qpos_idx], d.qvel[self._gripper_qvel_idx]])
        return obs.astype(np.float32)

    def object_held(self) -> bool:
        """robosuite's grasp check: both finger pads touch the object."""
        rs = self.robosuite
        return bool(rs._check_grasp(gripper=rs.robots[0].gripper["right"], object_geoms=self._obj_model))

    def object_placed(self) -> bool:
        """The strict criterion (`envs.placement`) for the selected object: in its quarter, out of the hand, at rest."""
        return self._placement.placed(self.data, self.target_bin)

    def object_state(self) -> str:
        """Where the object lies now, one of OBJECT_STATES (for failure breakdowns).

        "placed": the strict criterion (`envs.placement`); "floor": its centre more than FLOOR_DROP below the bins'
        base (off the table, out of the arm's reach); "toppled": its local z axis more than
        TOPPLE_DEG from vertical (a lying cereal box is wider than the open gripper); "moving":
        faster than MOVING_SPEED (still falling: not yet any of those); else "upright".
        """
        return "placed" if self.object_placed() else self.object_rest_state(self.data)

    def object_rest_state(self, data: mujoco.MjData) -> str:
        """"moving", "floor", "toppled" or "upright" (see `object_state`) for the object in `data`, this
        env's MuJoCo data or a copy of it (`envs.start_states.settle_outcome`)."""
        body = self._obj_body
        if np.linalg.norm(data.cvel[body][3:]) > MOVING_SPEED:
            return "moving"
        if data.xpos[body][2] < self._bin_base_z - FLOOR_DROP:
            return "floor"
        up = data.xmat[body].reshape(3, 3)[2, 2]  # world z of the object's z axis
        return "toppled" if up < np.cos(np.radians(TOPPLE_DEG)) else "upright"

    def goal(self, held: bool) -> tuple[np.ndarray, Any]:
        """Eq. 16-17: the goal position and weights for this task (pick_place switches once held)."""
        return self.task.goal(self, held)

    # ------------------------------------------------------------------ stepping
    def check_action(self, action: Any) -> np.ndarray:
        """The action as float64 (8,), or a ValueError saying what is wrong with it."""
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (ACT_DIM,):
            raise ValueError(f"action must have shape ({ACT_DIM},) (Eq. 10: 7 joint torques + gripper), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action contains NaN or inf: {a}")
        return np.clip(a, -1.0, 1.0)

    def advance(self, action: np.ndarray) -> None:
        """One control step (1/20 s) of the simulation, with no episode bookkeeping."""
        if self._fast is not None:
            self._fast.step(action)
        else:
            self.robosuite.step(action)

    def snapshot(self) -> tuple[mujoco.MjData, np.ndarray, int, float]:
        """The simulation state, for `restore`: a copy of the MuJoCo data and robosuite's step bookkeeping
        (the integrated gripper command, step counter and clock: see `envs.fast`)."""
        rs = self.robosuite
        d = mujoco.MjData(self.model)
        mujoco.mj_copyData(d, self.model, self.data)
        grip = np.array(rs.robots[0].gripper["right"].current_action, copy=True)
        return d, grip, int(rs.timestep), float(rs.cur_time)

    def restore(self, snap: tuple[mujoco.MjData, np.ndarray, int, float]) -> None:
        """Return the simulation to a `snapshot` of this episode (same object, same goal): stepping on
        from it is bit-identical to stepping on from when it was taken."""
        rs = self.robosuite
        d, grip, rs.timestep, rs.cur_time = snap
        mujoco.mj_copyData(self.data, self.model, d)
        rs.robots[0].gripper["right"].current_action = grip.copy()

    def load_flat_state(self, state: np.ndarray, object: Optional[str] = None) -> np.ndarray:
        """Load robosuite's flattened MuJoCo state (time, qpos, qvel, as `sim.get_state().flatten()` gives it and
        datasets store it) with `object` selected (a single-object task: the episode's object; default: as is), and
        return the Eq. 9 observation (52,) of that state."""
        if object is not None:
            if self.task.multi_object:
                self.select(object)
            else:  # the episode's object, robosuite's own included (its checks read it)
                self.robosuite.object_id = self._active = self.object_index(object)
                self._setup_object()
        sim = self.robosuite.sim
        sim.set_state_from_flattened(np.asarray(state, dtype=np.float64))
        sim.forward()
        return self.observe()

    def load_start(self, state: np.ndarray, object: str, gripper: np.ndarray) -> np.ndarray:
        """Restore a recorded option start (`envs.start_pool`): robosuite's flattened state with `object` selected and
        the gripper's integrated command (robosuite's `current_action`, which the next steps' gripper action adds to);
        returns the Eq. 9 observation (52,) there."""
        obs = self.load_flat_state(state, object)
        self.robosuite.robots[0].gripper["right"].current_action = np.array(gripper, dtype=np.float64, copy=True)
        return obs

    def gripper_command(self) -> float:
        """robosuite's integrated gripper command (`current_action`, first finger): 0 where `reset` leaves it (the
        fingers half open), +1 fully open, -1 fully closed; each step's gripper action moves it 0.2 by its sign."""
        return float(np.ravel(self.robosuite.robots[0].gripper["right"].current_action)[0])

    def reset_finger_width(self) -> float:
        """The distance (m) between the two finger joints where `reset` leaves them (robosuite's gripper init_qpos)."""
        q = self.robosuite.robots[0].gripper["right"].init_qpos
        return float(q[0] - q[1])

    def start_record(self) -> tuple[np.ndarray, int, np.ndarray]:
        """What `load_start` restores, from now: (robosuite's flattened state, the selected object's index, the
        gripper's integrated command)."""
        return (np.asarray(self.robosuite.sim.get_state().flatten(), dtype=np.float64), int(self._active),
                np.array(self.robosuite.robots[0].gripper["right"].current_action, dtype=np.float64, copy=True))

    def _info(self, obs: np.ndarray) -> dict[str, Any]:
        """The step info for observation `obs` of the current state; `object_held` is robosuite's grasp check
        on the selected object (among several objects, from the one check of every object)."""
        p_ee, p_pick = obs[P_EE], obs[P_PICK]
        multi = self.task.multi_object
        hs, placed = self.held_objects(), self.placed_objects()  # one object's in a single-object task
        info = {
            "object": self.object_name,
            "target_bin": self.target_bin,
            "object_held": hs[self.object_name],
            "object_placed": placed[self.object_name],
            "object_placed_robosuite": self._placement.robosuite_placed(self.target_bin),
            "fingers_on_object": self.fingers_on(),
            "object_over_target": self._placement.over_quarter(self.data, self.target_bin),
            "reach_eq20": reach_done(p_ee, p_pick),
            "place_eq21": place_done(p_ee, self.p_place),
            "object_in_hand": bool(np.linalg.norm(p_ee - p_pick) < DROP_DISTANCE),
            "multi_object": multi,  # several objects in the scene: the keys below are there too
            "home_error": float(np.abs(self.data.qpos[self.refs.qpos_idx] - self._q_home).max()),
        }
        if multi:
            info.update({
                "objects_placed": placed,
                "all_placed": all(placed.values()),
                "any_held": any(hs.values()),
                "object_upright": self.object_rest_state(self.data) in ("upright", "moving"),
            })
        return info

    def step(self, action: Any):
        if self._needs_reset:
            raise RuntimeError("call reset() before step(): the episode has ended or never started")
        a = self.check_action(action)
        if self.task.gripper is not None:
            a[7] = self.task.gripper
        self.advance(a)
        self._t += 1
        obs = self.observe()
        info = self._info(obs)
        held = info["object_held"]
        p_goal, weights = self.goal(held)
        forces = energy_forces(self.data.actuator_force, self._arm_act_idx, self._finger_act_idx)
        terms = reward_terms(obs[P_EE], p_goal, forces, weights)
        d = obs[P_EE] - p_goal
        if (self.yaw_weight > 0 or self.align_weight > 0) and weights is REACH_WEIGHTS:
            e = self.grasp_yaw_error()
            if self.yaw_weight > 0:
                terms["r_yaw"] = yaw_term(e, self.yaw_weight, self.yaw_shape)
            if self.align_weight > 0:
                terms["r_align"] = align_term(e, float(np.hypot(d[0], d[1])), float(d[2]), self.align_weight)
        if self.tilt_weight > 0:
            ups = self.object_ups()
            if held:  # the object in the hand turns with it: not a knock-over
                k = self.objects.index(self.object_name)
                ups[k] = self._up_start[k]
            terms["r_tilt"] = tilt_term(self._up_start, ups, self.tilt_weight)
        info["reward_terms"] = terms
        info["dist_to_goal"] = float(np.linalg.norm(d))
        terminated = self.task.termination(self, info)
        truncated = (not terminated) and self._t >= self.horizon
        self._needs_reset = terminated or truncated
        self.last_obs, self.last_info = obs, info
        #: Whether the latest step cut the episode at the horizon without meeting the termination set
        #: (`envs.replay_starts` keeps such episodes' starts).
        self.last_truncated = bool(truncated)
        return obs, float(sum(terms.values())), bool(terminated), bool(truncated), info

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if seed is not None:
            reseed(self.robosuite, seed)
            self._object_rng = np.random.default_rng([seed, 7])
        held_start = self.task.start == "held"
        produced = held_start or self._start_state is not None
        tries = self.max_start_tries if produced and (not held_start or self.require_held) else 1
        for _ in range(tries):
            if self.fixed_object is None and not self.task.multi_object:
                self._draw_object()
            if self._fast is not None:
                fast_reset(self.robosuite)
            else:
                self.robosuite.reset()
            if self.task.multi_object:
                self._clear_other_objects()
            self._active = self._task_ids[0] if self._task_ids else self._episode_object()
            self._setup_object()
            self._mark_start()  # the home pose, for the producer's own reach
            if not produced:
                break
            usable = self._produce_start_state()
            if usable or (held_start and not self.require_held):
                break
        else:
            if not held_start:
                raise RuntimeError(f"{self.task.name} task: the start-state producer gave no usable start state in "
                                   f"{tries} tries; check its settings (see `hrl.train.producers`)")
            raise RuntimeError(
                f"{self.task.name} task: the start-state producer failed to grasp the object in {tries} tries; "
                "check the reach policy (or pass require_held=False to start without the object)"
            )
        self._t = 0
        self._needs_reset = False
        self.last_truncated = False
        self._mark_start()  # where the start-state producer left the hand
        #: P_pick (3,), m, where the episode starts (after the start-state producer): a fixed reference for a
        #: goal that must not move with the object, such as a lift's (docs/EXTENDING.md).
        self.start_pick: np.ndarray = self.p_pick().copy()
        #: (N,) each object's uprightness (`object_ups`) where the episode starts, for `envs.rewards.tilt_term`.
        self._up_start: np.ndarray = self.object_ups()
        obs = self.observe()
        info = self._info(obs)
        if hasattr(self._start_state, "replayed"):  # a producer that restarts earlier episodes says when it did
            info["replayed_start"] = bool(self._start_state.replayed)
        #: The latest observation and info, for option runners that start mid-episode.
        self.last_obs, self.last_info = obs, info
        return obs, info

    def _clear_other_objects(self) -> None:
        """Move the objects that are not in the task out of the scene, as robosuite's single-object modes do."""
        rs = self.robosuite
        others = [rs.objects[i].name for i in range(len(self.SCENE_OBJECTS)) if i not in self._task_ids]
        if others:
            rs.clear_objects(others)
            rs.sim.forward()

    def _mark_start(self) -> None:
        """Record the hand's closing-axis yaw (rad) and wrist angle (rad) where the reach starts, for `grasp_yaw`."""
        self._start_yaw = hand_yaw(self.data.site_xmat[self.refs.site_id])
        self._start_q7 = float(self.data.qpos[self.refs.qpos_idx[6]])

    def _produce_start_state(self) -> bool:
        if self._start_state is None:
            from envs.start_states import scripted_reach_grasp

            self._start_state = scripted_reach_grasp
        return bool(self._start_state(self))

    def close(self) -> None:
        self.robosuite.close()
