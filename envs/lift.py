"""What robosuite's Lift scene needs beyond the tasks that use it (`envs.tasks.lift`): the env on it.

robosuite's Lift is one cube (half-sizes 2.0-2.2 cm, drawn at model load; here always MODEL_SEED's) on a table, at a random x-y offset of up
to 3 cm and a random rotation about z, with the Panda at the table's edge. `LiftEnv` is `PickPlaceEnv` on that
scene: the same Eq. 9 observation, Eq. 10-11 action, Eq. 12-18 reward terms, torque controller and fast stepping
(`envs.fast`; its soft reset is bit-identical to robosuite's here too). What differs is the scene's part:

- **P_pick** is the cube's centre; the fingers close across two opposite faces, so the grasp yaw is the cube's
  yaw modulo a quarter turn, the one nearest the turn reference (`envs.objects.TURN_REFERENCE_YAW`).
- **P_place** is the lift goal: LIFT_HEIGHT straight above where the cube's centre starts. Eq. 21 (the paper's
  radius) around it ends the lift.
- **Success** ("placed" in tables, `object_placed`) is robosuite's own `Lift._check_success`: the cube's centre
  more than 4 cm above the table top. robosuite's check is the same test (`robosuite_success`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import mujoco
import numpy as np

from envs import objects as objs
from envs.pick_place_env import PickPlaceEnv
from envs.placement import PlacementCheck
from envs.scene import TORQUE_SCALE

#: m: the lift goal P_place lies this far above the cube's centre at the episode's start (robosuite's success needs
#: 4 cm above the table; 10 cm leaves Eq. 21's 2.9 cm radius well clear of it).
LIFT_HEIGHT: float = 0.10
#: m: robosuite's success margin (`Lift._check_success`): the cube's centre above the table top by more than this.
SUCCESS_MARGIN: float = 0.04


def lift_kwargs(seed: Optional[int], torque_scale: float) -> dict[str, Any]:
    """The keyword arguments of `robosuite.make("Lift", ...)`: the PickPlace scene's controller and bookkeeping
    (`envs.scene.pick_place_kwargs`), without its object settings."""
    from envs.scene import pick_place_kwargs

    kw = pick_place_kwargs(None, seed, torque_scale)
    kw.pop("single_object_mode")
    kw.pop("object_type")
    return kw


#: robosuite's Lift draws the cube's half-sizes (2.0-2.2 cm each) from the env's seed when it builds the model, so
#: every seed would be another cube. The scene is built with this seed, one cube for every env (half-sizes 2.127,
#: 2.054 and 2.008 cm), and then reseeded with the env's own seed for the episodes (placement, rotation, robot noise).
#: With a cube per seed, a reach trained on one env met Eq. 20 in 2 and 1 of 6 episodes on envs built with seeds
#: 50000 and 7 (6 of 6 on its own): the cube's height is constant in each env, so its observation normaliser has
#: next to no variance there, and another cube's height is out of its range (docs/EXPERIMENTS.md, Lift).
MODEL_SEED: int = 0


def make_lift(seed: Optional[int], torque_scale: float) -> Any:
    """robosuite Lift with the Panda under joint-torque control, no rendering, soft resets; the cube of MODEL_SEED,
    the episodes of `seed`."""
    from envs.scene import _quiet_robosuite, reseed

    _quiet_robosuite()
    import robosuite as suite

    env = suite.make("Lift", **lift_kwargs(MODEL_SEED, torque_scale))
    _quiet_robosuite()
    if seed is not None:
        reseed(env, seed)
    return env


@dataclass(frozen=True)
class Lifted:
    """The lift criterion for the cube (`LiftCheck.evaluate`), shaped as `envs.placement.Placement` for reports."""

    lifted: bool
    touching: bool
    robosuite_placed: bool

    @property
    def placed(self) -> bool:
        return self.lifted

    def why_not(self) -> list[str]:
        return [] if self.lifted else ["not_lifted"]


class LiftCheck(PlacementCheck):
    """`envs.placement.PlacementCheck`'s interface on robosuite's Lift: "placed" is lifted (robosuite's criterion,
    read from a MuJoCo data so that it also works on a copy); contacts as for PickPlace."""

    def __init__(self, rs: Any) -> None:
        super().__init__(rs, objects=[rs.cube])
        self._table_z = float(rs.model.mujoco_arena.table_offset[2])

    def _body(self, i: int) -> int:
        return int(self.rs.cube_body_id)

    def placed(self, data: mujoco.MjData, i: int) -> bool:
        return bool(data.xpos[self._body(i)][2] > self._table_z + SUCCESS_MARGIN)

    def robosuite_placed(self, i: int) -> bool:
        return bool(self.rs._check_success())

    def over_quarter(self, data: mujoco.MjData, i: int) -> bool:
        """No bin to put the cube in: a release may start wherever it is held."""
        return True

    def evaluate(self, data: mujoco.MjData, i: int) -> Lifted:  # type: ignore[override]
        return Lifted(self.placed(data, i), self.touching(data, i), self.robosuite_placed(i))


class LiftEnv(PickPlaceEnv):
    """`PickPlaceEnv` on robosuite's Lift (see the module docstring); tasks: `envs.tasks.lift`."""

    SCENE_OBJECTS: tuple[str, ...] = ("cube",)

    def _make_robosuite(self, object: Optional[str], seed: Optional[int], torque_scale: float) -> Any:
        return make_lift(seed, torque_scale)

    @staticmethod
    def robosuite_args(task: Any, object: Optional[str], torque_scale: float = TORQUE_SCALE) -> tuple[str, dict]:
        kwargs = lift_kwargs(None, torque_scale)
        kwargs.pop("seed")
        return "Lift", kwargs

    def _setup_scene(self) -> None:
        rs = self.robosuite
        self._bin_base_z = float(rs.model.mujoco_arena.table_offset[2])  # the table top
        self._placement = LiftCheck(rs)
        self.p_places = (np.zeros(3),)  # set per episode from the cube's start (`_setup_object`)

    def _object_model(self, i: int) -> Any:
        return self.robosuite.cube

    def _object_body(self, i: int) -> int:
        return int(self.robosuite.cube_body_id)

    def _episode_object(self) -> int:
        return 0

    def _draw_object(self) -> None:
        pass  # one object

    def _setup_object(self) -> None:
        """The cube, and the lift goal above where it is now (a reset calls this once the cube is placed)."""
        super()._setup_object()
        self.p_place = self.p_pick() + np.array([0.0, 0.0, LIFT_HEIGHT])
        self.p_places = (self.p_place,)

    def p_pick(self) -> np.ndarray:
        """The cube's centre (3,), m: a two-finger grasp across two faces."""
        return np.array(self.data.xpos[self._obj_body], dtype=np.float64)

    def _object_grasp_yaw(self) -> float:
        """The cube's yaw modulo a quarter turn: of its four face-normal yaws, the one within an eighth turn of the
        turn reference (`envs.objects.TURN_REFERENCE_YAW`), the least turn from home."""
        ref = objs.TURN_REFERENCE_YAW
        q = np.pi / 2
        return float((self.object_yaw() - ref + q / 2) % q + ref - q / 2)

    def grasp_bin_xy(self) -> np.ndarray:
        raise AttributeError("the Lift scene has no bins")

    def load_flat_state(self, state: np.ndarray, object: Optional[str] = None) -> np.ndarray:
        """`PickPlaceEnv.load_flat_state`; with `object` given (the first state of a stored episode) the lift goal is
        set from where the cube is in that state, as a reset sets it, and later states keep it."""
        obs = super().load_flat_state(state, object)
        if object is None:
            return obs
        self._setup_object()  # now that the state is loaded
        return self.observe()
