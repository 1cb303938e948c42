"""Vector envs: same episodes as single envs, final observations, worker crashes, the rsl-rl adapter."""

import os
import signal
import time

import numpy as np
import pytest

import envs
from envs.vector import WorkerDiedError, WorkerError


@pytest.fixture(scope="module", params=[True, False], ids=["inline", "workers"])
def vec2(request):
    """Two envs: the first in this process and the second in a worker (the default), or both in workers."""
    v = envs.make_vec("reach", num_envs=2, seed=0, horizon=40, inline=request.param)
    assert (v._inline is not None) == request.param and sorted(v.processes) == ([1] if request.param else [0, 1])
    yield v
    v.close()


def test_vec_matches_single_envs_and_reports_final_obs(vec2):
    singles = [envs.make("reach", seed=i, horizon=40) for i in range(2)]
    obs, _ = vec2.reset(seed=100)
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=100 + i)  # gymnasium seeds sub-env i with seed + i
        np.testing.assert_array_equal(obs[i], o)
    rng = np.random.default_rng(0)
    saw_final = False
    for t in range(45):  # crosses the 40-step horizon: truncation and autoreset
        a = rng.uniform(-1, 1, (2, 8)).astype(np.float32)
        obs, rew, term, trunc, info = vec2.step(a)
        for i, e in enumerate(singles):
            o, r, te, tr, _ = e.step(a[i])
            assert (te, tr) == (bool(term[i]), bool(trunc[i]))
            assert r == pytest.approx(rew[i])
            if te or tr:
                saw_final = True
                assert info["_final_obs"][i]
                np.testing.assert_array_equal(info["final_obs"][i], o)  # the real last observation
                o, _ = e.reset()
            np.testing.assert_array_equal(obs[i], o)
    assert saw_final


def test_lean_info_gives_the_last_step_flags_of_ended_episodes(vec2):
    vec2.reset(seed=7)
    for _ in range(40):
        _, _, term, trunc, info = vec2.step(np.zeros((2, 8), dtype=np.float32))
    assert trunc.all() and not term.any()  # zero torque: the 40-step horizon ends both
    assert info["reach_eq20"].dtype == bool and info["object"].shape == (2,)
    assert set(info["object"]) <= set(envs.OBJECTS)
    assert np.all(info["dist_to_goal"] > 0.02)  # the last step's distance, not the reset's (NaN)
    np.testing.assert_array_equal(info["_final_obs"], [True, True])


def test_full_info_and_worker_exceptions():
    v = envs.make_vec("reach", num_envs=2, seed=0, info="full")
    try:
        v.reset(seed=0)
        _, _, _, _, info = v.step(np.zeros((2, 8), dtype=np.float32))
        assert {"r_x", "r_y", "r_z", "r_energy"} <= set(info["reward_terms"])
        assert info["reward_terms"]["r_x"].shape == (2,)
        bad = np.zeros((2, 8), dtype=np.float32)
        bad[1, 0] = np.nan
        with pytest.raises(WorkerError, match="worker 1 raised ValueError: action contains NaN"):
            v.step(bad)
    finally:
        v.close()
    v = envs.make_vec("reach", num_envs=2, seed=0)  # env 0 in this process: its error names it too
    try:
        v.reset(seed=0)
        bad = np.zeros((2, 8), dtype=np.float32)
        bad[0, 0] = np.nan
        with pytest.raises(WorkerError, match=r"vector env 0 \(in this process\) raised ValueError: action contains NaN"):
            v.step(bad)
        assert v.closed and not v.processes[1].is_alive()
    finally:
        v.close()


def test_killed_worker_is_a_clear_error():
    v = envs.make_vec("reach", num_envs=2, seed=0)
    v.reset(seed=0)
    os.kill(v.processes[1].pid, signal.SIGKILL)
    time.sleep(0.5)
    with pytest.raises(WorkerDiedError, match="worker 1 .* exit code -9"):
        v.step(np.zeros((2, 8), dtype=np.float32))
    v.close()


def test_make_vec_rejects_bad_arguments_before_starting_workers():
    with pytest.raises(ValueError, match="unknown task"):
        envs.make_vec("fly", num_envs=2)
    with pytest.raises(ValueError, match="num_envs"):
        envs.make_vec("reach", num_envs=0)
