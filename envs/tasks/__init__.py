"""Tasks declared as data (dm_control style): what a `PickPlaceEnv` episode is about, looked up by name.

A `Task` names its objects, where its episodes start, its goal (and with it the Eq. 16-17 reward weights),
its termination, its success, its horizon and the option sequence a fixed manager runs. `envs.make(name)`
looks the task up in `TASKS`; `register_task` adds one. The env's physics, observation (Eq. 9), action
(Eq. 10-11) and reward terms (Eq. 12-18) are the same for every task.

Task modules are discovered as option modules are: every module of this package registers its tasks when
`envs.tasks` is first imported (`pick_place` holds robosuite's PickPlace family: pick_place, reach, place and
the sorts), and so does every module an installed package names under the entry-point group "hrl.tasks"
(`[project.entry-points."hrl.tasks"] mytask = "mypkg.mytask"`). A task in a new module here, or in a package of
its own, reaches `envs.make`, `hrl run --task` and `gymnasium.make` with no other edit (docs/EXTENDING.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Mapping, Optional

import numpy as np

from envs.rewards import PLACE_WEIGHTS, REACH_WEIGHTS
from envs.scene import HORIZON
from envs.scripted import GRASP_ACTION
from envs.errors import UserError

if TYPE_CHECKING:
    from envs.pick_place_env import PickPlaceEnv

#: (env, object held) -> (goal position (3,) in m, Eq. 16-17 weights).
Goal = Callable[["PickPlaceEnv", bool], tuple[np.ndarray, Any]]
#: (env, step info) -> whether the episode terminates.
Termination = Callable[["PickPlaceEnv", Mapping[str, Any]], bool]
#: env -> whether the episode's task is done (its success criterion: the strict "placed" of `envs.placement`).
Success = Callable[["PickPlaceEnv"], bool]

#: Where a task's episodes start: at robosuite's reset ("home"), or where the reach option and the grasp
#: leave the hand holding the object ("held", Algorithm 1: a start-state producer drives the env there).
STARTS: tuple[str, ...] = ("home", "held")

#: The four objects of robosuite's PickPlace, in robosuite's order (its object_id and target bin).
ALL_OBJECTS: tuple[str, ...] = ("milk", "bread", "cereal", "can")


def goal_pick(env: "PickPlaceEnv", held: bool) -> tuple[np.ndarray, Any]:
    """Eq. 16-17 for reach: the goal is P_pick."""
    return env.p_pick(), REACH_WEIGHTS


def goal_place(env: "PickPlaceEnv", held: bool) -> tuple[np.ndarray, Any]:
    """Eq. 16-17 for place: the goal is P_place."""
    return env.p_place, PLACE_WEIGHTS


def goal_pick_then_place(env: "PickPlaceEnv", held: bool) -> tuple[np.ndarray, Any]:
    """P_pick until the (selected) object is held, then P_place."""
    return goal_place(env, held) if held else goal_pick(env, held)


def on_info(key: str) -> Termination:
    """Terminate when the step info's `key` is true (reach_eq20: Eq. 20, place_eq21: Eq. 21, ...)."""

    def term(env: "PickPlaceEnv", info: Mapping[str, Any]) -> bool:
        return bool(info[key])

    term.__name__ = f"on_{key}"
    return term


def all_placed(env: "PickPlaceEnv") -> bool:
    """Every object of the task placed: in its quarter, out of the hand, at rest (`envs.placement`)."""
    return env.all_placed()


def selected_placed(env: "PickPlaceEnv") -> bool:
    """The selected object placed: in its quarter, out of the hand, at rest (`envs.placement`)."""
    return env.object_placed()


def eq20(env: "PickPlaceEnv") -> bool:
    from envs.predicates import reach_done

    return bool(reach_done(env.data.site_xpos[env.refs.site_id], env.p_pick()))


def eq21(env: "PickPlaceEnv") -> bool:
    from envs.predicates import place_done

    return bool(place_done(env.data.site_xpos[env.refs.site_id], env.p_place))


@dataclass(frozen=True)
class DescentLimits:
    """Where a reach among several objects hands over to the scripted reach (`Task.descent_guard`,
    `options.policies.DescentGuard`): the hand has come within `height` (m) above P_pick while it is more than
    `lateral` (m) from it horizontally or more than `yaw` (rad) from its grasp yaw."""

    height: float
    lateral: float
    yaw: float


@dataclass(frozen=True)
class StallLimits:
    """When a reach (place) whose policy has stalled hands over to the scripted reach (place) (`Task.stall_guard`,
    `Task.place_stall_guard`, `options.policies.StallGuard`): after `after` control steps, the hand short of Eq. 20
    (Eq. 21) and no nearer P_pick (P_place) by `progress` (m) than `window` steps before."""

    window: int
    progress: float
    after: int


@dataclass(frozen=True)
class Task:
    """One task, as data.

    Attributes:
        name: its name in `envs.make`, `hrl run --task`, logs.
        objects: the objects in the scene, all at once (robosuite's `single_object_mode=0`); None: one object
            per episode, drawn from ALL_OBJECTS (or fixed with `envs.make(..., object=...)`).
        start: one of STARTS.
        goal: the goal and reward weights (Eq. 16-17) given whether the selected object is held.
        termination: ends the episode (not the horizon: that is truncation).
        success: the task's success criterion (for tables), checked on the env.
        horizon: control steps (1/20 s) per episode.
        options: the option sequence a fixed manager runs per object (registered option names).
        manager_options: the options a learned manager chooses among (None: `options`).
        order: the order in which a fixed manager takes the objects (None: `objects`).
        reward_terms: the named reward terms of the step info's "reward_terms" (Eq. 12-18; opt-in extras).
        description: one line for `--help` and docs.
        gripper: the gripper action (Eq. 11) of every step, whatever the policy's eighth action says; None: the
            policy's. `place` holds it at the grasp's +0.5, so that the object cannot leave the hand before Eq. 21
            (the release option opens it); the place option does the same inside the pipeline.
        scene: the robosuite scene and the env class on it (`SCENES`): "pick_place" (`envs.PickPlaceEnv`) or one
            added with `register_scene` ("lift": `envs.lift.LiftEnv`).
        success_text: what `success` means, for the tables' legend.
        carry_clearance: among several objects, the carry over the others (m; see the field).
        wide_turn: among several objects, the turn past which reach runs scripted (rad; see the field).
        descent_guard: among several objects, where reach hands over to the scripted reach (see the field).
        stall_guard: when a reach whose policy has stalled hands over to the scripted reach (see the field).
        tip_guard: with stall_guard, the tilt (degrees) past which a reach tipping its object hands over (see the
            field).
        place_stall_guard: when a place whose policy has stalled hands over to the scripted place (see the field).
        shipped: the trained option policies `hrl run --task` uses by default, as option -> file in hrl/assets (None
            for an option: its scripted controller); None: the PickPlace family's (`hrl.defaults.SHIPPED`).
    """

    name: str
    objects: Optional[tuple[str, ...]]
    start: str
    goal: Goal
    termination: Termination
    success: Success
    horizon: int
    options: tuple[str, ...] = ("reach", "grasp", "place", "release")
    manager_options: Optional[tuple[str, ...]] = None
    """The options a learned manager chooses among (None: `options`); `sort` uses (pick_place, object) pairs."""
    order: Optional[tuple[str, ...]] = None
    """The order in which a fixed manager takes the objects (None: `objects`)."""
    reward_terms: tuple[str, ...] = ("r_x", "r_y", "r_z", "r_energy")
    description: str = ""
    gripper: Optional[float] = None
    scene: str = "pick_place"
    shipped: Optional[Mapping[str, Optional[str]]] = None
    success_text: str = "in its quarter, out of the hand, at rest: the strict criterion"
    carry_clearance: Optional[float] = None
    """m: among several objects, place first carries the held object over the others with its lowest point this far
    above the highest of them (`PickPlaceEnv.carry_height`), then its policy takes over above P_place; None: the
    policy carries as it was trained (alone in the scene)."""
    wide_turn: Optional[float] = None
    """rad: among several objects, a reach whose hand must turn more than this to its grasp yaw runs the scripted reach
    instead of its policy (`options.policies.WideTurn`); None: the policy reaches whatever the turn."""
    descent_guard: Optional[DescentLimits] = None
    """Among several objects, a reach whose hand comes down near P_pick off it (`DescentLimits`) is finished by the
    scripted reach (`options.policies.DescentGuard`); None: the policy reaches to the end."""
    stall_guard: Optional[StallLimits] = None
    """A reach whose policy has stalled short of Eq. 20 (`StallLimits`) is finished by the scripted reach
    (`options.policies.StallGuard`), in any task; None: the policy reaches to the end of the option's budget."""
    tip_guard: Optional[float] = None
    """deg: with `stall_guard`, a reach that has tipped the object it reaches for by more than this since the option
    started (the hand pressing on a box and pushing it over) is finished by the scripted reach at once, before it
    topples (`options.policies.StallGuard`); None: only a stall hands over."""
    place_stall_guard: Optional[StallLimits] = None
    """A place whose policy has stalled short of Eq. 21 (`StallLimits`, distances to P_place) is finished by the
    scripted place (`options.policies.PlaceStallGuard`), in any task; None: the policy places to the end of the
    option's budget."""

    def __post_init__(self) -> None:
        if self.start not in STARTS:
            raise ValueError(f"task {self.name!r}: start must be one of {STARTS}, got {self.start!r}")
        if self.scene not in SCENES:
            raise ValueError(f"task {self.name!r}: unknown scene {self.scene!r}; register it first with "
                             f"envs.tasks.register_scene (known: {', '.join(SCENES)})")
        if self.objects is not None and self.scene == "pick_place":
            bad = [o for o in self.objects if o not in ALL_OBJECTS]
            if bad or not self.objects or len(set(self.objects)) != len(self.objects):
                raise ValueError(f"task {self.name!r}: objects must be distinct names from {ALL_OBJECTS}, "
                                 f"got {self.objects}")
        if self.tip_guard is not None and (self.stall_guard is None or not self.tip_guard > 0):
            raise ValueError(f"task {self.name!r}: tip_guard must be a positive angle (degrees) and needs a "
                             f"stall_guard, whose scripted finish it triggers; got tip_guard={self.tip_guard}, "
                             f"stall_guard={self.stall_guard}")

    @property
    def multi_object(self) -> bool:
        """Whether several objects share the scene (one is selected at a time: `PickPlaceEnv.select`)."""
        return self.objects is not None


#: The gripper action (Eq. 11) that holds a grasped object: the grasp's closing command (section 4.3).
HOLD_GRIPPER: float = float(GRASP_ACTION[7])

#: Horizon of the full single-object task: reach (300) + grasp (30) + place (300) + release (40), rounded up.
PICK_PLACE_HORIZON: int = 700
#: Control steps per object in the multi-object tasks: a pick-and-place and one retry (2 x 700, 70 s).
SORT_STEPS_PER_OBJECT: int = 1400

TASKS: dict[str, Task] = {}

#: Scenes: name -> "module:Class" of the env class on it (imported when an env is made, so that a task module
#: can name a scene whose env imports this package).
SCENES: dict[str, str] = {"pick_place": "envs.pick_place_env:PickPlaceEnv"}


def register_scene(name: str, env_class: str) -> None:
    """Add scene `name`, whose envs are `env_class` ("module:Class", a `PickPlaceEnv` subclass: `envs.lift`)."""
    if ":" not in env_class:
        raise ValueError(f"scene {name!r}: env_class must be 'module:Class', got {env_class!r}")
    SCENES[name] = env_class


def scene_class(name: str) -> type:
    """The env class of scene `name` (`SCENES`)."""
    import importlib

    module, cls = SCENES[name].split(":")
    return getattr(importlib.import_module(module), cls)



def register_task(task: Task, *, replace: bool = False) -> Task:
    """Add `task` to `TASKS` (its name must be new unless replace=True) and register its gymnasium id
    (`envs.registration.gym_id`); returns it."""
    if task.name in TASKS and not replace:
        raise ValueError(f"a task named {task.name!r} is already registered")
    TASKS[task.name] = task
    from envs.registration import register_task_id

    register_task_id(task.name)  # gymnasium.make("hrl/<Name>-v0") from now on
    return task


def get_task(name: str) -> Task:
    """The task registered as `name`; UserError naming the registered ones otherwise."""
    try:
        return TASKS[name]
    except KeyError:
        raise UserError(f"unknown task {name!r}; choose one of {', '.join(TASKS)}, or add one with "
                        "envs.register_task(Task(...)) in a module imported first (docs/EXTENDING.md)") from None


#: The entry-point group whose modules register tasks (`importlib.metadata.entry_points`).
ENTRY_POINT_GROUP: str = "hrl.tasks"


def _discover() -> None:
    """Import every module of this package (each registers its tasks), then the "hrl.tasks" entry points'."""
    import importlib
    import pkgutil
    from importlib.metadata import entry_points

    for m in sorted(pkgutil.iter_modules(__path__), key=lambda m: (m.name != "pick_place", m.name)):
        importlib.import_module(f"{__name__}.{m.name}")
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            ep.load()
        except Exception as exc:  # one broken plug-in must not take the built-in tasks with it
            import warnings

            warnings.warn(f"task module {ep.value!r} (entry point {ep.name!r} of {ENTRY_POINT_GROUP}) failed to "
                          f"import: {exc}", stacklevel=2)


_discover()
