"""The scripted finish of a stalled reach (`Task.stall_guard`, `options.policies.StallGuard`) and of a stalled place
(`Task.place_stall_guard`, `PlaceStallGuard`) in the real pick_place env: a policy that never moves the hand is handed
over after the task's limits and then meets Eq. 20 / Eq. 21 (read from the env's own step info); without the guards
(`pick_place_sac`) it times out; a reach that makes progress is not handed over; and the distances that trigger them,
set by hand."""

from __future__ import annotations

import numpy as np

import envs
from envs.layout import OBS_LAYOUT, P_EE, P_PICK
from envs.tasks import StallLimits, get_task
from options.base import Reason
from options.builtin import GraspOption, PlaceOption, ReachOption
from options.policies import PlaceStallGuard, ScriptedReach, StallGuard
from options.runner import run_option


def _still(obs: np.ndarray) -> np.ndarray:
    """A reach policy that never moves the hand: zero torques (gravity is compensated), gripper open."""
    return np.array([0, 0, 0, 0, 0, 0, 0, -1], dtype=np.float32)


def test_a_reach_that_never_moves_is_finished_by_the_scripted_reach() -> None:
    lim = get_task("pick_place").stall_guard
    assert lim is not None
    env = envs.make("pick_place", seed=0, object="can")
    env.reset(seed=3)
    reach = ReachOption(_still)
    r = run_option(env, reach)
    assert r.reason is Reason.SUCCESS and r.info["reach_eq20"] and r.scripted_finish
    assert reach.runs().handed_at == lim.after + 1  # no progress from the first step: handed over once allowed

    plain = envs.make("pick_place_sac", seed=0, object="can")
    plain.reset(seed=3)
    r = run_option(plain, ReachOption(_still))
    assert r.reason is Reason.TIMEOUT and not r.info["reach_eq20"] and not r.scripted_finish
    assert r.steps == 300


def test_a_reach_that_makes_progress_is_not_handed_over() -> None:
    env = envs.make("pick_place", seed=0, object="milk")
    env.reset(seed=4)
    scripted = ScriptedReach()
    reach = ReachOption(scripted)
    r = run_option(env, reach)
    assert r.reason is Reason.SUCCESS and not r.scripted_finish


def test_stall_needs_the_window_the_wait_and_no_eq20() -> None:
    """`StallGuard.stalled` on distances set by hand: window 3 steps, 5 mm, after 4 steps."""
    guard = StallGuard(policy=_still, limits=StallLimits(window=3, progress=0.005, after=4))
    guard._dist.clear()

    def obs(dist: float) -> np.ndarray:
        o = np.zeros(52, dtype=np.float32)
        o[P_PICK] = [0.5, 0.0, 0.9]
        o[P_EE] = [0.5 + dist, 0.0, 0.9]  # off P_pick along x by `dist`
        return o

    got = [guard.stalled(obs(d)) for d in (0.10, 0.10, 0.10, 0.10, 0.10)]
    assert got == [False, False, False, False, True]  # still from the start: stalled at step 5 (after 4)
    guard = StallGuard(policy=_still, limits=StallLimits(window=3, progress=0.005, after=0))
    got = [guard.stalled(obs(d)) for d in (0.100, 0.098, 0.096, 0.094, 0.088)]
    assert got == [False, False, False, False, False]  # 6 mm and 10 mm in 3 steps: progress
    got = [guard.stalled(obs(d)) for d in (0.087, 0.086, 0.085)]
    assert got == [False, False, True]  # 9 mm, 8 mm, then 3 mm in the last 3 steps: stalled
    guard = StallGuard(policy=_still, limits=StallLimits(window=3, progress=0.005, after=0))
    assert [guard.stalled(obs(0.005)) for _ in range(6)] == [False] * 6  # within Eq. 20 (1.22 cm): never stalled


def _still_holding(obs: np.ndarray) -> np.ndarray:
    """A place policy that never moves the hand: zero torques, the gripper closing as the grasp does."""
    return np.array([0, 0, 0, 0, 0, 0, 0, 0.5], dtype=np.float32)


def _held(task: str, obj: str, seed: int):
    """`task`'s env after the scripted reach and the braked grasp: the object in the hand at the place's start."""
    env = envs.make(task, seed=0, object=obj)
    env.reset(seed=seed)
    assert run_option(env, ReachOption(ScriptedReach())).reason is Reason.SUCCESS
    assert run_option(env, GraspOption()).reason is Reason.SUCCESS
    return env


def test_a_place_that_never_moves_is_finished_by_the_scripted_place() -> None:
    lim = get_task("pick_place").place_stall_guard
    assert lim is not None
    env = _held("pick_place", "bread", 5)
    place = PlaceOption(_still_holding)
    r = run_option(env, place)
    assert r.reason is Reason.SUCCESS and r.info["place_eq21"] and r.info["object_held"] and r.scripted_finish
    assert place.runs().handed_at == lim.after + 1

    env = _held("pick_place_sac", "bread", 5)
    r = run_option(env, PlaceOption(_still_holding))
    assert r.reason is Reason.TIMEOUT and not r.info["place_eq21"] and not r.scripted_finish and r.steps == 300


def test_place_stall_is_measured_to_p_place_and_stops_at_eq21() -> None:
    """`PlaceStallGuard.stalled` on distances to P_place set by hand (P_pick far away and moving: not read)."""
    guard = PlaceStallGuard(policy=_still_holding, limits=StallLimits(window=3, progress=0.005, after=0))
    p_place = OBS_LAYOUT["p_place"]

    def obs(dist: float, k: int) -> np.ndarray:
        o = np.zeros(52, dtype=np.float32)
        o[p_place] = [0.2, 0.15, 0.95]
        o[P_EE] = [0.2, 0.15 + dist, 0.95]
        o[P_PICK] = [0.1 * k, -0.3, 0.85]  # would be progress toward P_pick
        return o

    assert [guard.stalled(obs(0.1, k)) for k in range(5)] == [False, False, False, True, True]
    guard = PlaceStallGuard(policy=_still_holding, limits=StallLimits(window=3, progress=0.005, after=0))
    assert [guard.stalled(obs(0.02, k)) for k in range(6)] == [False] * 6  # within Eq. 21 (2.92 cm): never


def test_a_perturbed_place_still_reports_its_scripted_finish() -> None:
    """A place wrapped for `drop:P` (`hrl.perturb.DropPlace`), in an episode whose drop was not drawn, reports the
    scripted place's hand-over as the bare option does: the `place_scripted` flag of the drop:0.3 rows."""
    from hrl.perturb import DropPlace, EpisodeDraws

    env = _held("pick_place", "bread", 5)
    r = run_option(env, DropPlace(PlaceOption(_still_holding), EpisodeDraws()))
    assert r.reason is Reason.SUCCESS and r.scripted_finish


def test_eval_option_with_the_guards_of_pick_place_counts_the_scripted_finishes(tmp_path) -> None:
    """`hrl eval-option reach --guards-of pick_place` on a policy whose actions are all zero (a network with a zeroed
    output layer: the hand never moves): alone it times out at 300 steps in every episode; behind pick_place's guard it
    is handed over at step 101 and meets Eq. 20 (the env's own termination), and the result counts the hand-overs."""
    import torch

    from hrl import api
    from hrl.sac import SACAgent, SACConfig
    from hrl.train import checkpoint as ckpt

    agent = SACAgent(52, 8, SACConfig(hidden=(16, 16)))
    with torch.no_grad():
        agent.actor.net[-1].weight.zero_()
        agent.actor.net[-1].bias.zero_()
    path = ckpt.save_policy({"agent": agent.state_dict(), "obs_layout": ckpt.layout_record(),
                             "train_config": {"option": "reach"}, "step": 0}, tmp_path / "still.pt", "test")
    assert np.all(ckpt.load_policy(path, "reach")(np.ones(52, dtype=np.float32)) == 0.0)
    alone = api.evaluate_option("reach", str(path), 2, 7)
    assert alone["success_rate"] == 0.0 and alone["mean_steps"] == 300 and "scripted_finish_rate" not in alone
    guarded = api.evaluate_option("reach", str(path), 2, 7, guards_of="pick_place")
    after = get_task("pick_place").stall_guard.after
    assert guarded["success_rate"] == 1.0 and guarded["scripted_finish_rate"] == 1.0
    assert guarded["mean_steps"] > after + 1 and guarded["guards_of"] == "pick_place"
    # a task without guards runs the policy alone
    plain = api.evaluate_option("reach", str(path), 1, 7, guards_of="pick_place_sac")
    assert plain["success_rate"] == 0.0 and plain["scripted_finish_rate"] == 0.0


def _tilt_object(env, degrees: float) -> None:
    """Turn the selected object's free joint by `degrees` about the world x axis from upright (its yaw kept), in
    MuJoCo's qpos, and recompute the kinematics: a tilt set by hand."""
    import mujoco

    u = env.unwrapped
    body = u._object_body(u.object_index(u.object_name))
    adr = u.model.jnt_qposadr[u.model.body_jntadr[body]]
    q = u.data.qpos[adr + 3:adr + 7].copy()  # (w, x, y, z), upright: a pure yaw
    half = np.radians(degrees) / 2
    tilt = np.array([np.cos(half), np.sin(half), 0.0, 0.0])
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, tilt, q)  # world-frame tilt after the yaw
    u.data.qpos[adr + 3:adr + 7] = out
    mujoco.mj_forward(u.model, u.data)


def test_object_tilt_reads_a_tilt_set_by_hand() -> None:
    env = envs.make("pick_place", seed=0, object="cereal")
    env.reset(seed=6)
    assert env.unwrapped.object_tilt() < 0.5  # objects start upright, turned about z only
    _tilt_object(env, 10.0)
    assert abs(env.unwrapped.object_tilt() - 10.0) < 1e-6


def test_a_reach_that_tips_its_object_is_handed_over_at_once() -> None:
    """A reach policy that keeps the hand still for 19 steps; then the cereal box is tipped by 7 degrees (set by hand,
    as a push would): behind pick_place's guards the next call hands over, long before the stall limit (step 101).
    Tipped by 3 degrees, or with no tip limit, it is not."""
    tip = get_task("pick_place").tip_guard
    assert tip is not None and 3.0 < tip < 7.0
    lim = get_task("pick_place").stall_guard

    def after_19_steps(tip_limit):
        env = envs.make("pick_place", seed=0, object="cereal")
        env.reset(seed=6)
        guard = StallGuard(_still, lim, tip=tip_limit)
        guard.bind(env.unwrapped)
        obs = env.unwrapped.last_obs
        for _ in range(19):
            obs = env.step(guard(obs))[0]
        assert not guard.handed
        return env, guard, obs

    for by, handed in ((7.0, True), (3.0, False)):
        env, guard, obs = after_19_steps(tip)
        _tilt_object(env, by)
        guard(obs)
        assert guard.handed is handed and guard.handed_at == (20 if handed else 0), (by, guard.handed_at)
    env, guard, obs = after_19_steps(None)  # no tip limit: only the stall hands over
    _tilt_object(env, 7.0)
    guard(obs)
    assert not guard.handed


def test_the_tip_is_counted_from_the_options_start() -> None:
    """An object already leaning when the reach starts (a re-reach after a drop) does not trip the guard by itself."""
    env = envs.make("pick_place", seed=0, object="cereal")
    env.reset(seed=6)
    _tilt_object(env, 20.0)
    guard = StallGuard(_still, get_task("pick_place").stall_guard, tip=get_task("pick_place").tip_guard)
    guard.bind(env.unwrapped)
    assert not guard.tipping()
    _tilt_object(env, 0.0)  # back upright: the tilt fell, it did not grow
    assert not guard.tipping()


def test_tip_guard_needs_a_stall_guard_and_a_positive_angle() -> None:
    import dataclasses

    import pytest

    task = get_task("pick_place")
    with pytest.raises(ValueError, match="tip_guard"):
        dataclasses.replace(task, stall_guard=None)
    with pytest.raises(ValueError, match="tip_guard"):
        dataclasses.replace(task, tip_guard=0.0)
