"""The Lift family (robosuite's Lift scene, `envs.lift`, tasks in `envs.tasks.lift`) on the real simulation."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs
from envs.layout import P_EE
from envs.predicates import place_done


def test_lift_is_listed_and_made_through_gymnasium():
    assert {"lift", "lift_reach"} <= set(envs.TASKS)
    env = gymnasium.make("hrl/Lift-v0", seed=0)
    obs, info = env.reset(seed=0)
    assert obs.shape == (52,) and info["object"] == "cube"
    check_env(env.unwrapped, skip_render_check=True)
    env.close()
    with pytest.raises(ValueError, match="cube"):
        envs.make("lift", object="milk")


def test_lift_steps_and_resets_bit_for_bit_as_robosuite_does():
    """The fast path on Lift (`envs.fast`: its soft reset and step) against robosuite's own reset and step."""
    a, b = envs.make("lift_reach", seed=4, fast=False), envs.make("lift_reach", seed=4)
    rng = np.random.default_rng(0)
    for episode in range(2):
        oa, _ = a.reset(seed=10 + episode)
        ob, _ = b.reset(seed=10 + episode)
        np.testing.assert_array_equal(oa, ob)
        for _ in range(25):
            act = rng.uniform(-1, 1, 8)
            oa, ra, *_ = a.step(act)
            ob, rb, *_ = b.step(act)
            np.testing.assert_array_equal(oa, ob)
            assert ra == rb
    a.close(), b.close()


def test_lift_goal_grasp_point_and_success_agree_with_robosuite():
    """P_pick is the cube's body (robosuite's `cube_body_id`), P_place 10 cm above where it starts, and the success
    on every step of a scripted lift is robosuite's own `Lift._check_success`: false at the start, true by the end."""
    from hrl import api

    env = envs.make("lift", seed=1)
    env.reset(seed=123)
    rs = env.robosuite
    cube = rs.sim.data.body_xpos[rs.cube_body_id].copy()
    np.testing.assert_allclose(env.p_pick(), cube)
    np.testing.assert_allclose(env.p_place, cube + [0, 0, 0.10])
    assert not env.object_placed() and not rs._check_success()

    seen = []

    class Watch:
        def on_step(self, t, a, o, r, info):
            seen.append((env.object_placed(), bool(rs._check_success()), info["place_eq21"]))

        def on_option(self, *a):
            pass

    from hrl.defaults import task_options
    from hrl.episode import run_episode
    from hrl.managers import FixedManager

    task = envs.get_task("lift")
    res = run_episode(env, FixedManager(task.options), task_options(task, None, None), seed=123,
                      on_step=Watch().on_step, on_option=Watch().on_option)
    assert [o.option for o in res.options] == ["reach", "grasp", "place"]
    ours, theirs, _ = zip(*seen)
    assert ours == theirs and not ours[0] and ours[-1]
    assert res.object_placed and res.robosuite_placed
    assert place_done(env.last_obs[P_EE], env.p_place) and env.object_held()
    s = api.run("lift", "fixed", episodes=4, seed=500, scripted=True)
    assert s["rates"]["object_placed"] == s["rates"]["robosuite_placed"] == 1.0


def test_lift_reach_trains_and_evaluates_on_its_own_task(tmp_path):
    """`--task lift_reach`: the demonstrations and the training episodes are Lift's (the cube), and so is the
    evaluation; the scripted reach meets Eq. 20 there."""
    from hrl import api
    from hrl.sac import SACConfig
    from hrl.train.config import TrainConfig
    from hrl.train.sac_trainer import Trainer

    cfg = TrainConfig(task="lift_reach", steps=80, demo_steps=60, checkpoint_every=1000, log_every=40)
    tr = Trainer(cfg, SACConfig(learning_starts=40, batch_size=16, hidden=(16, 16), torch_threads=1), tmp_path)
    from envs.lift import LiftEnv

    env = tr.env.envs[0].unwrapped
    assert isinstance(env, LiftEnv) and env.task.name == "lift_reach"
    assert tr.train() == 0 and len(tr.demos) == 60 and env.object_name == "cube"
    res = api.evaluate_option("reach", None, 4, 7, task="lift_reach")
    assert res["task"] == "lift_reach" and set(res["per_object"]) == {"cube"} and res["success_rate"] == 1.0
    with pytest.raises(Exception, match="runs the options"):
        TrainConfig(option="place", task="lift_reach")


def test_every_lift_env_has_the_same_cube_and_its_own_episodes():
    """robosuite draws the cube's size from the env's seed at model load; the scene fixes it (`envs.lift.MODEL_SEED`),
    so a policy trained on one env meets the same cube on any other, while the seeds still give their own episodes."""
    a, b = envs.make("lift", seed=1), envs.make("lift", seed=50000)
    np.testing.assert_array_equal(a.robosuite.cube.size, b.robosuite.cube.size)
    np.testing.assert_array_equal(a.model.geom_size, b.model.geom_size)
    a.reset(seed=3), b.reset(seed=3)
    np.testing.assert_array_equal(a.p_pick(), b.p_pick())
    b.reset(seed=4)
    assert not np.array_equal(a.p_pick(), b.p_pick())
    a.close(), b.close()
