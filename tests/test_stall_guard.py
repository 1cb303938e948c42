"""The scripted finish of a stalled reach (`Task.stall_guard`, `options.policies.StallGuard`) in the real pick_place
env: a reach policy that never moves the hand is handed over after the task's limits and then meets Eq. 20 (read from
the env's own step info); without the guard (`pick_place_sac`) it times out; a reach that makes progress is not
handed over; and the distances that trigger it, set by hand."""

from __future__ import annotations

import numpy as np

import envs
from envs.layout import P_EE, P_PICK
from envs.tasks import StallLimits, get_task
from options.base import Reason
from options.builtin import ReachOption
from options.policies import ScriptedReach, StallGuard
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
