"""Policies that options run: a callable obs -> action, or scripted controllers that read the sim."""

from __future__ import annotations

from collections import deque
from typing import Any, Callable, Optional, Protocol

import numpy as np

from envs.objects import GRASP
from envs.scripted import GRASP_ACTION, OPEN, Transfer, pd_action, yaw_error
from envs.layout import OBS_LAYOUT, P_EE, P_PICK
from envs.predicates import place_done, reach_done
from envs.tasks import DescentLimits, StallLimits
from envs.start_states import scripted_reach_action

Policy = Callable[[np.ndarray], np.ndarray]

#: The scripted placer carries the object at this grip-site height over the bin walls (m). The
#: walls' tops are at z = 0.90 m and the cereal, the deepest held object, hangs 13.0 cm below the grip
#: site (`envs.place_goal`): 5 cm to spare.
SAFE_Z: float = 1.08


class Scripted(Protocol):
    """A scripted policy bound to an env at option start."""

    def bind(self, env: Any) -> None: ...

    def __call__(self, obs: np.ndarray) -> np.ndarray: ...


#: A reach that starts with every arm joint within this of its home angle (rad) starts from home
#: (robosuite's start noise is 0.02 rad); after a drop the carry has moved the arm well beyond it.
HOME_JOINT_TOLERANCE: float = 0.25


def turn_to_grasp(env: Any) -> float:
    """The turn (rad, signed, in [-pi, pi)) from the hand's yaw now to the grasp yaw the trained reach goes to
    (`PickPlaceEnv.directed_grasp_yaw`)."""
    return yaw_error(env.data.site_xmat[env.refs.site_id], float(env.directed_grasp_yaw()), full_turn=True)


class ChosenAtStart:
    """A policy in parts, one of them chosen when the option starts (`choose`) and run to the option's end."""

    active: Policy

    def choose(self, env: Any) -> Policy:
        """The part to run from this start."""
        raise NotImplementedError

    def bind(self, env: Any) -> None:
        self.active = self.choose(env)
        bind = getattr(self.active, "bind", None)
        if bind is not None:
            bind(env)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.active(obs)


class ByStartPose(ChosenAtStart):
    """A reach policy in two parts, chosen when the option starts: `home` where the arm starts at its
    home pose (every episode's first reach), `away` elsewhere (a re-reach after a drop or a failed
    grasp, which the policy trained from home rarely completes; `hrl.train.producers.AfterDrop`)."""

    def __init__(self, home: Policy, away: Policy) -> None:
        self.home, self.away = home, away
        self.active = home

    def choose(self, env: Any) -> Policy:
        q = env.data.qpos[env.refs.qpos_idx]
        q_home = np.asarray(env.robosuite.robots[0].init_qpos)
        return self.home if np.abs(q - q_home).max() < HOME_JOINT_TOLERANCE else self.away


class WideTurn(ChosenAtStart):
    """A reach policy in two parts, chosen when the option starts: the scripted reach (`ScriptedReach`) where the
    object's own yaw sets its grasp yaw and the hand must turn more than `min_turn` to it
    (`PickPlaceEnv.directed_grasp_yaw`; `wide`), `policy` elsewhere.

    Near a quarter turn the trained reach's goal, the directed yaw, flips between turning clockwise and
    counter-clockwise, and the policy learnt something in between: among the other objects it turned part of the
    way and came down on a cereal box lying across the bin with its fingers across it, pushing it over
    (docs/SORT.md, "Wide turns"). Turning in place first and then handing over to `policy` did not work: from a
    turned hand it stopped short of P_pick.
    """

    def __init__(self, policy: Policy, min_turn: float) -> None:
        """`min_turn` (rad): the task's `wide_turn` (`envs.tasks.Task`)."""
        self.policy, self.min_turn = policy, min_turn
        self.scripted = ScriptedReach()
        self.active = policy

    def wide(self, env: Any) -> bool:
        """Whether this reach runs scripted: the selected object's grasp yaw follows its own yaw (`envs.objects.GRASP`,
        the cereal's narrow side), and the hand must turn more than `min_turn` to it. Where the grasp yaw is set by the
        bin's walls (milk, bread, can: along the nearest wall, a quarter turn from home or none, or near a corner the
        diagonal with the most clearance; `envs.objects.grasp_yaw`) stay with the policy: scripting them too did
        worse on validation seeds (docs/SORT.md, "Wide turns")."""
        return GRASP[env.object_name].close_axis_yaw is not None and abs(turn_to_grasp(env)) > self.min_turn

    def choose(self, env: Any) -> Policy:
        return self.scripted if self.wide(env) else self.policy


class ScriptedFinish:
    """`policy` runs until `tripped` says its scripted controller should finish (`scripted`: the scripted reach,
    `ScriptedReach`, unless given), and from that step the scripted controller runs to the option's end (`handed`,
    from its `handed_at`-th step). Subclasses say when."""

    def __init__(self, policy: Policy, scripted: Optional[Scripted] = None) -> None:
        self.policy = policy
        self.scripted: Scripted = ScriptedReach() if scripted is None else scripted
        self.env: Any = None
        self.handed, self.handed_at, self._calls = False, 0, 0

    def bind(self, env: Any) -> None:
        self.env, self.handed, self.handed_at, self._calls = env, False, 0, 0
        for part in (self.policy, self.scripted):
            bind = getattr(part, "bind", None)
            if bind is not None:
                bind(env)

    def tripped(self, obs: np.ndarray) -> bool:
        """Whether the scripted reach takes over at this step (called once per step until it has)."""
        raise NotImplementedError

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        self._calls += 1
        if not self.handed and self.tripped(obs):
            self.handed, self.handed_at = True, self._calls
        return self.scripted(obs) if self.handed else self.policy(obs)


class StallGuard(ScriptedFinish):
    """`policy` reaches until it stalls, and from there the scripted reach finishes: after `limits.after` steps,
    short of Eq. 20, with the grip site no nearer P_pick by `limits.progress` than `limits.window` steps before
    (`envs.tasks.StallLimits`, the task's `stall_guard`).

    The trained reach's failures from home are stalls: the hand resting on a bin wall beside a bread in a corner or
    on a cereal box's top, turned 20-60 degrees from the grasp yaw, 2-3 cm above P_pick, until the option's 300 steps
    run out (docs/EXPERIMENTS.md, "A scripted finish for a stalled reach"). The scripted reach rises to its hover
    height when it is off P_pick, turns to the grasp yaw and comes down.

    With `tip` (degrees; the task's `tip_guard`) a reach also hands over at once when the object it reaches for has
    tilted by more than `tip` since the option started. The rest of the failures were cereal boxes pushed over: the
    hand 2-3 cm from P_pick, pressing on the box and tilting it by about half a degree a step until it fell
    (docs/EXPERIMENTS.md, "A scripted finish for a reach that tips the box").
    """

    #: The Eq. 9 slice of the option's goal, and its success test on (P_ee, goal): P_pick and Eq. 20 for reach.
    goal: slice = P_PICK
    done: Callable[[np.ndarray, np.ndarray], bool] = staticmethod(reach_done)

    def __init__(self, policy: Policy, limits: StallLimits, scripted: Optional[Scripted] = None,
                 tip: Optional[float] = None) -> None:
        """`limits`: the task's `stall_guard` (window and after in steps, progress in m); `tip`: its `tip_guard`
        (degrees) or None."""
        super().__init__(policy, scripted)
        self.limits, self.tip = limits, tip
        self._t = 0
        self._dist: deque[float] = deque(maxlen=limits.window + 1)
        self._tilt0 = 0.0

    def bind(self, env: Any) -> None:
        super().bind(env)
        self._t = 0
        self._dist.clear()
        self._tilt0 = env.object_tilt() if self.tip is not None else 0.0

    def stalled(self, obs: np.ndarray) -> bool:
        """Record this step's distance to the goal (m) and say whether the option has stalled (see the class)."""
        self._t += 1
        self._dist.append(float(np.linalg.norm(obs[P_EE] - obs[self.goal])))
        lim = self.limits
        return (self._t > lim.after and len(self._dist) > lim.window
                and self._dist[0] - self._dist[-1] < lim.progress and not self.done(obs[P_EE], obs[self.goal]))

    def tipping(self) -> bool:
        """Whether the object reached for has tilted by more than `tip` degrees since the option started."""
        return self.tip is not None and self.env.object_tilt() - self._tilt0 > self.tip

    def tripped(self, obs: np.ndarray) -> bool:
        stalled = self.stalled(obs)  # every step: it records the distance the stall test looks back on
        return stalled or self.tipping()


class PlaceStallGuard(StallGuard):
    """`policy` places until it stalls, and from there the scripted place (`ScriptedPlace`) finishes: after
    `limits.after` steps, short of Eq. 21, with the grip site no nearer P_place by `limits.progress` than
    `limits.window` steps before (`envs.tasks.StallLimits`, the task's `place_stall_guard`).

    The trained place's time-outs are stalls: the hand 3-6 cm from P_place (for the can, its far quarter) with the
    elbow straight (joint 4 at its limit) and joint 7 at its limit, creeping or still until the option's 300 steps run
    out (docs/EXPERIMENTS.md, "A scripted finish for a stalled place"). The scripted place rises to SAFE_Z unless it is
    already within 3 cm of P_place horizontally, crosses and comes down (`Transfer`).
    """

    goal: slice = OBS_LAYOUT["p_place"]
    done: Callable[[np.ndarray, np.ndarray], bool] = staticmethod(place_done)

    def __init__(self, policy: Policy, limits: StallLimits) -> None:
        """`limits`: the task's `place_stall_guard` (window and after in steps, progress in m)."""
        super().__init__(policy, limits, scripted=ScriptedPlace())


class DescentGuard(ScriptedFinish):
    """Among several objects: `policy` reaches until its hand comes down near P_pick off it, and from there the
    scripted reach finishes: within `limits.height` above P_pick while more than `limits.lateral` from it
    horizontally or more than `limits.yaw` from the grasp yaw (`envs.tasks.DescentLimits`, the task's
    `descent_guard`).

    Among the other objects the trained reach often came down off P_pick: it pushed the object it reached for
    against a wall or over, or stalled beside it, 1-3 cm off (docs/SORT.md, "A guarded descent"). The scripted reach
    centres over P_pick before it descends (`envs.scripted.waypoint`).
    """

    def __init__(self, policy: Policy, limits: DescentLimits) -> None:
        """`limits`: the task's `descent_guard` (height and lateral in m, yaw in rad)."""
        super().__init__(policy)
        self.limits = limits

    def off_course(self, env: Any) -> bool:
        """Whether the hand is within `limits.height` above P_pick and off it (laterally or in yaw) by more than the
        limits allow."""
        lim = self.limits
        d = env.data.site_xpos[env.refs.site_id] - env.p_pick()
        if d[2] >= lim.height:
            return False
        return bool(np.hypot(d[0], d[1]) > lim.lateral or abs(turn_to_grasp(env)) > lim.yaw)

    def tripped(self, obs: np.ndarray) -> bool:
        return self.off_course(self.env)


class ScriptedReach:
    """The fallback reach policy: operational-space control to P_pick from above (`envs.scripted`)."""

    def __init__(self) -> None:
        self.env: Any = None

    def bind(self, env: Any) -> None:
        self.env = env

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return scripted_reach_action(self.env)


class ScriptedPlace:
    """The fallback place policy: lift to SAFE_Z, carry over the wall, descend to P_place (`envs.scripted.Transfer`),
    gripper closing as the grasp closes it."""

    def __init__(self, grip: float = float(GRASP_ACTION[7])) -> None:
        self.env: Any = None
        self.grip = grip
        self.path = Transfer(SAFE_Z)

    def bind(self, env: Any) -> None:
        self.env = env
        self.path.reset()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        e = self.env
        target = self.path.target(e.data.site_xpos[e.refs.site_id], e.p_place)
        return pd_action(e.model, e.data, e.refs, target, e.torque_scale, None, gripper=self.grip)


class CarryOver:
    """Among several objects: carry the held object over the others, then let `policy` finish the place.

    The scripted carry is a `ScriptedPlace` whose `Transfer` crosses higher: it rises to the env's
    `carry_height(clearance)` (the held object's lowest point `clearance` above the highest of the others; at least
    SAFE_Z), crosses at that height, and hands over to `policy` once above P_place, for the descent. The trained
    place, carrying as it learnt alone in the scene, swept the tall boxes (cereal, milk) through their neighbours
    in `sort`.
    """

    def __init__(self, policy: Policy, clearance: float) -> None:
        self.policy, self.clearance = policy, clearance
        self.carry = ScriptedPlace()
        self.handed = False

    def bind(self, env: Any) -> None:
        """Measure the carry height at the place's start (the others lie where they are now)."""
        self.carry.bind(env)
        self.carry.path.safe_z = max(SAFE_Z, float(env.carry_height(self.clearance)))
        self.handed = False

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if not self.handed:
            a = self.carry(obs)
            if self.carry.path.phase != "descend":
                return a
            self.handed = True  # above P_place: the scripted carry's last action is not used
        return self.policy(obs)


class ScriptedRetreat:
    """Open the gripper in place, then rise straight up away from the released object."""

    def __init__(self, open_steps: int = 10, rise: float = 0.1) -> None:
        self.open_steps, self.rise = open_steps, rise
        self.env: Any = None
        self._t = 0
        self._start: Optional[np.ndarray] = None

    def bind(self, env: Any) -> None:
        self.env, self._t = env, 0
        self._start = env.data.site_xpos[env.refs.site_id].copy()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        e = self.env
        self._t += 1
        target = self._start if self._t <= self.open_steps else self._start + np.array([0.0, 0.0, self.rise])
        return pd_action(e.model, e.data, e.refs, target, e.torque_scale, None, gripper=OPEN)


