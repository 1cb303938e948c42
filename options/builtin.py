"""The options of the paper (reach, grasp, place) and a scripted release that ends the episode."""

from __future__ import annotations

from typing import Any, Mapping, Optional

import numpy as np

from envs.layout import GRIPPER_QPOS, OBS_LAYOUT, P_EE, P_PICK, QDOT
from envs.scripted import grasp_action
from envs.start_states import CLOSED_WIDTH, GRASP_STEPS
from envs.tasks import HOLD_GRIPPER
from options.base import Option, Reason
from options.policies import CarryOver, DescentGuard, PlaceStallGuard, Policy, ScriptedRetreat, StallGuard, WideTurn
from options.predicates import place_done, reach_done

_P_PLACE = OBS_LAYOUT["p_place"]


class NoPolicyError(RuntimeError):
    """An option was asked to run without a policy."""


class _PolicyOption(Option):
    """An option that runs a policy: a trained network (obs -> action) or a scripted controller. Among several
    objects (a multi-object task) a subclass may put a scripted part in front of it (`among_others`)."""

    _front: Optional[Policy] = None

    def __init__(self, policy: Optional[Policy] = None, budget: int = 300) -> None:
        self.policy = policy
        self.budget = budget

    def among_others(self, task: Any) -> Optional[Policy]:
        """The policy to run in front of `self.policy` in a multi-object `task`, or None to run it alone."""
        return None

    def guards(self, task: Any) -> Optional[Policy]:
        """The policy to run in front of `self.policy` in `task`: `among_others` among several objects, else None."""
        return self.among_others(task) if getattr(task, "multi_object", False) else None

    def start(self, env: Any) -> None:
        if self.policy is None:
            raise NoPolicyError(
                f"the {self.name} option has no policy: train one with `hrl train-option {self.name}` and "
                f"pass its checkpoint, or pass policy=Scripted{self.name.capitalize()}() for the scripted fallback"
            )
        task = getattr(env, "task", None)
        self._front = self.guards(task)
        for part in (self.policy, self._front):  # the front part may hand over to the policy: both bound
            bind = getattr(part, "bind", None)
            if bind is not None:
                bind(env)

    def runs(self) -> Policy:
        """The policy this start runs: the front part where there is one, else `self.policy`."""
        return self._front or self.policy

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(self.runs()(obs), dtype=np.float32)


class ReachOption(_PolicyOption):
    """Reach: goal P_pick; terminates on Eq. 20. It cannot start where Eq. 20 already holds: its
    termination set is outside its initiation set (it would end at once, having done nothing), so a
    manager that masks what cannot start is sent on to the grasp."""

    name = "reach"

    def can_start(self, obs: np.ndarray, info: Mapping[str, Any]) -> bool:
        # Among several objects (info from a multi-object task): not towards an object already in its
        # bin, nor with another object in the hand.
        if info.get("multi_object", False) and info.get("object_placed", False):
            return False
        return not info.get("any_held", False) and not reach_done(obs[P_EE], obs[P_PICK])

    def among_others(self, task: Any) -> Optional[Policy]:
        """In a task with `wide_turn`: the scripted reach for wide turns in front (`options.policies.WideTurn`); with
        `descent_guard`: the scripted reach finishing a descent that comes down off P_pick
        (`options.policies.DescentGuard`), around the policy or the wide-turn choice."""
        front: Optional[Policy] = None
        turn = getattr(task, "wide_turn", None)
        if turn is not None:
            front = WideTurn(self.policy, turn)
        limits = getattr(task, "descent_guard", None)
        if limits is not None:
            front = DescentGuard(front or self.policy, limits)
        return front

    def guards(self, task: Any) -> Optional[Policy]:
        """In a task with `stall_guard`, alone or among others: the scripted reach finishing a reach that has stalled,
        or with `tip_guard` one that tips its object (`options.policies.StallGuard`), around what `among_others` puts
        in front."""
        front = super().guards(task)
        stall = getattr(task, "stall_guard", None)
        return front if stall is None else StallGuard(front or self.policy, stall, tip=getattr(task, "tip_guard", None))

    def termination(self, obs: np.ndarray, info: Mapping[str, Any]) -> Optional[Reason]:
        return Reason.SUCCESS if reach_done(obs[P_EE], obs[P_PICK]) else None  # Eq. 20


class PlaceOption(_PolicyOption):
    """Place: goal P_place; can start only while the object is held and Eq. 21 does not hold yet (its
    termination set is outside its initiation set, as reach's: started there it would end at once, having
    done nothing); Eq. 21, or fails on a drop."""

    name = "place"

    def can_start(self, obs: np.ndarray, info: Mapping[str, Any]) -> bool:
        return bool(info.get("object_held", False)) and not place_done(obs[P_EE], obs[_P_PLACE])

    def among_others(self, task: Any) -> Optional[Policy]:
        """In a task with `carry_clearance`: the scripted carry over the others in front (`options.policies.CarryOver`)."""
        clearance = getattr(task, "carry_clearance", None)
        return None if clearance is None else CarryOver(self.policy, clearance)

    def guards(self, task: Any) -> Optional[Policy]:
        """In a task with `place_stall_guard`: the scripted place finishing a place that has stalled
        (`options.policies.PlaceStallGuard`), around what `among_others` puts in front."""
        front = super().guards(task)
        stall = getattr(task, "place_stall_guard", None)
        return front if stall is None else PlaceStallGuard(front or self.policy, stall)

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The policy's action with the gripper held closed (`envs.tasks.HOLD_GRIPPER`, as the place task trains
        it): the object leaves the hand only when release opens it."""
        a = np.array(self.runs()(obs), dtype=np.float32)
        a[7] = HOLD_GRIPPER
        return a

    def termination(self, obs: np.ndarray, info: Mapping[str, Any]) -> Optional[Reason]:
        if not info.get("object_in_hand", True):
            return Reason.FAILED  # the object has left the hand
        return Reason.SUCCESS if place_done(obs[P_EE], obs[_P_PLACE]) else None  # Eq. 21


#: rad: with every arm joint within this of its home angle (info["home_error"]; `options.home.TOLERANCE`, "home
#: reached") the grasp cannot start. robosuite's start noise is 0.02 rad.
GRASP_HOME_TOLERANCE: float = 0.1


class GraspOption(Option):
    """Section 4.3: joints held still (braked, `envs.scripted.grasp_action`), gripper closing at +0.5. It can start
    with the hand empty and open, away from the home pose.

    Succeeds once robosuite's grasp check has held for `hold_steps` steps (the grip force builds);
    fails when the fingers have closed without the object, or when the budget is spent.
    """

    name = "grasp"
    budget_reason = Reason.FAILED

    def __init__(self, budget: int = GRASP_STEPS, hold_steps: int = 3) -> None:
        self.budget, self.hold_steps = budget, hold_steps
        self._held = 0

    def can_start(self, obs: np.ndarray, info: Mapping[str, Any]) -> bool:
        # The hand empty and open, and the arm away from its home pose: closing short of Eq. 20 is allowed (and
        # may fail), which the `miss` perturbation relies on; closing at home, before any reach, is not (a learned
        # manager that did so started every reach with the fingers shut).
        q = obs[GRIPPER_QPOS]
        away = float(info.get("home_error", np.inf)) > GRASP_HOME_TOLERANCE
        return away and not info.get("object_held", False) and (q[0] - q[1]) > 2 * CLOSED_WIDTH

    def start(self, env: Any) -> None:
        self._held = 0
        self._torque_scale = float(env.unwrapped.torque_scale)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return grasp_action(obs[QDOT], self._torque_scale)

    def termination(self, obs: np.ndarray, info: Mapping[str, Any]) -> Optional[Reason]:
        self._held = self._held + 1 if info.get("object_held") else 0
        if self._held >= self.hold_steps:
            return Reason.SUCCESS
        q = obs[GRIPPER_QPOS]
        if q[0] - q[1] < CLOSED_WIDTH:
            return Reason.FAILED  # closed on air
        return None


class ReleaseOption(Option):
    """Scripted release after place: open the gripper, rise 10 cm, and wait for the object to settle.

    Initiation: the object held, or touching a finger; a held object of a single-object task only above its quarter.

    Succeeds once the object is placed by the strict criterion (`envs.placement`: in its quarter, no gripper geom
    touching it, the fingers open, at rest); fails on its budget. It never ends with a finger on the object.
    """

    name = "release"
    budget_reason = Reason.FAILED

    def __init__(self, budget: int = 40) -> None:
        self.budget = budget
        self.policy = ScriptedRetreat()

    def can_start(self, obs: np.ndarray, info: Mapping[str, Any]) -> bool:
        # Held (both pads on it), or still touching a finger: after place one pad can lose the box that leans on
        # the other, and the fingers must still open. A held object only above its quarter (info
        # "object_over_target"), in a single-object task: opening the hand anywhere else drops it where it cannot
        # be placed (a learned manager released just after the grasp, in the left bin, and looped on re-grasps).
        # Among several objects the fixed order drops an object it failed on, to try it again in a later pass.
        held = bool(info.get("object_held", False))
        if not (held or info.get("fingers_on_object", False)):
            return False
        return not held or info.get("multi_object", False) or bool(info.get("object_over_target", True))

    def start(self, env: Any) -> None:
        self.policy.bind(env)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.policy(obs)

    def termination(self, obs: np.ndarray, info: Mapping[str, Any]) -> Optional[Reason]:
        # object_placed is the strict criterion, so the fingers are off this object; among several objects
        # (multi-object info) also off every other one, so a reach can follow
        return Reason.SUCCESS if info.get("object_placed") and not info.get("any_held", False) else None


def release_outside_episode(env: Any, budget: int = 40) -> bool:
    """Run the release on the unwrapped env without episode bookkeeping (after a place episode ended).

    Returns whether the object was placed (the strict criterion, `envs.placement`) within `budget` steps.
    """
    opt = ReleaseOption(budget)
    opt.start(env)
    for _ in range(budget):
        env.advance(env.check_action(opt.act(env.observe())))
        if env.object_placed():
            return True
    return False


# ---------------------------------------------------------------------------------------------- registration
def _scripted_or(policy: Optional[Policy], fallback: type) -> Policy:
    return policy if policy is not None else fallback()


def _register() -> None:
    from options.policies import ScriptedPlace, ScriptedReach
    from options.registry import Flag, OptionSpec, failed_after_starting, register_option, succeeded

    register_option(OptionSpec(
        "reach", lambda p: ReachOption(_scripted_or(p, ScriptedReach)), trained=True, object_parameterized=True,
        flags=(Flag("reach_eq20", succeeded, "reach", "the reach option ended in Eq. 20"),
               Flag("reach_scripted", lambda r: r.scripted_finish, "scripted reach",
                    "a reach was finished by the scripted reach (the task's stall_guard or descent_guard)")),
        description="move the grip site to the object's grasp point P_pick (SAC; terminates on Eq. 20)"))
    register_option(OptionSpec(
        "grasp", lambda p: GraspOption(),
        flags=(Flag("grasp", succeeded, "grasp", "the grasp option ended with the object held"),),
        description="joints braked, gripper closing (scripted, section 4.3)"))
    register_option(OptionSpec(
        "place", lambda p: PlaceOption(_scripted_or(p, ScriptedPlace)), trained=True, object_parameterized=True,
        flags=(Flag("place_eq21", succeeded, "place", "the place option ended in Eq. 21"),
               Flag("place_scripted", lambda r: r.scripted_finish, "scripted place",
                    "a place was finished by the scripted place (the task's place_stall_guard)"),
               Flag("dropped", failed_after_starting, "dropped",
                    "the object left the hand during place (after a successful grasp, before release)")),
        description="carry the held object over the wall to its release point P_place (SAC; terminates on Eq. 21)"))
    register_option(OptionSpec(
        "release", lambda p: ReleaseOption(),
        description="open the gripper and rise 10 cm (scripted); succeeds when the object is placed: in its quarter, "
                    "out of the hand, at rest"))


_register()
