"""Options on the real env: scripted reach per object (Eq. 20), grasp on a can and on air, contract errors."""

import numpy as np
import pytest

import envs
from envs.start_states import run_reach
from options import GraspOption, NoPolicyError, PlaceOption, ReachOption, Reason, ScriptedReach, run_option


@pytest.mark.parametrize("obj", envs.OBJECTS)
def test_scripted_reacher_meets_eq20_on_each_object(obj):
    env = envs.make("reach", seed=0, object=obj)
    hits = 0
    for seed in range(3):
        env.reset(seed=seed)
        res = run_option(env, ReachOption(ScriptedReach()))
        hits += res.reason is Reason.SUCCESS
        assert res.terminated == (res.reason is Reason.SUCCESS)  # the reach task terminates on Eq. 20
    assert hits == 3
    env.close()


def test_grasp_holds_a_can_between_open_fingers(pick_can):
    env = pick_can
    env.reset(seed=0)
    assert run_reach(env)  # the scripted reacher puts the open fingers around the can on the table
    obs = env.observe()
    assert np.linalg.norm(obs[:3] - env.p_pick()) < 0.02 and not env.object_held()
    res = run_option(env, GraspOption(), obs, dict(env._info(obs), object_held=False))
    assert res.reason is Reason.SUCCESS, res
    assert env.object_held()
    # joints held still: the grip site hardly moves while the fingers close
    assert np.linalg.norm(env.observe()[:3] - obs[:3]) < 0.03


def test_grasp_brakes_a_moving_arm_to_a_stop(pick_can):
    """Section 4.3's "joints still": with action 0 the arm coasts on, the grasp action stops it."""
    from envs.scripted import GRASP_ACTION, grasp_action

    env = pick_can
    speeds = {}
    for name in ("zero", "brake"):
        env.reset(seed=0)
        for _ in range(4):  # set the arm moving
            env.advance(np.array([0, 0.6, 0, -0.6, 0, 0.6, 0.6, -1.0]))
        for _ in range(10):
            q = env.data.qvel[env.refs.dof_idx]
            env.advance(GRASP_ACTION if name == "zero" else grasp_action(q, env.torque_scale))
        speeds[name] = float(np.abs(env.data.qvel[env.refs.dof_idx]).max())
    assert speeds["brake"] < 0.02 < speeds["zero"], speeds


def test_grasp_fails_on_empty_air(pick_can):
    """Closed short of Eq. 20 (the scripted reach stopped 6-12 cm above the can, where the `miss` perturbation ends a
    reach), the fingers close on air: the grasp runs and fails."""
    from envs.start_states import scripted_reach_action

    env = pick_can
    env.reset(seed=0)
    for _ in range(300):
        if np.linalg.norm(env.data.site_xpos[env.refs.site_id] - env.p_pick()) < 0.10:
            break
        env.advance(env.check_action(scripted_reach_action(env)))
    obs = env.observe()
    assert 0.06 < np.linalg.norm(obs[:3] - env.p_pick()) < 0.10
    res = run_option(env, GraspOption(), obs, dict(env._info(obs), object_held=False))
    assert res.reason is Reason.FAILED
    assert 0 < res.steps <= GraspOption().budget
    assert not env.object_held()


def test_grasp_cannot_start_at_home(pick_can):
    """At the home pose (every joint within robosuite's 0.02 rad start noise of its init_qpos, read here from MuJoCo)
    the grasp's initiation set does not hold: a manager cannot close the hand before any reach. Moved away, it can."""
    from options.builtin import GRASP_HOME_TOLERANCE

    env = pick_can
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        q_home = np.asarray(env.robosuite.robots[0].init_qpos)
        assert np.abs(env.data.qpos[env.refs.qpos_idx] - q_home).max() < 0.05 < GRASP_HOME_TOLERANCE
        assert not GraspOption().can_start(obs, info)
        res = run_option(env, GraspOption(), obs, info)
        assert res.reason is Reason.FAILED and res.steps == 0
    for _ in range(10):  # the shoulder and elbow swung down a little
        env.advance(np.array([0, 0.6, 0, -0.6, 0, 0, 0, -1.0]))
    obs = env.observe()
    info = env._info(obs)
    assert info["home_error"] > GRASP_HOME_TOLERANCE and GraspOption().can_start(obs, info)


def test_options_without_policy_refuse_with_a_message(reach_can):
    env = reach_can
    env.reset(seed=0)
    with pytest.raises(NoPolicyError, match="hrl train-option reach"):
        run_option(env, ReachOption())


def test_place_cannot_start_without_the_object(reach_can):
    env = reach_can
    env.reset(seed=0)
    res = run_option(env, PlaceOption(policy=lambda o: np.zeros(8)))
    assert res.reason is Reason.FAILED and res.steps == 0


def test_place_task_starts_with_the_object_held():
    env = envs.make("place", seed=0, object="can")
    obs, info = env.reset(seed=0)
    assert info["object_held"] and info["reach_eq20"]
    env.close()


def test_place_cannot_start_again_once_eq21_holds():
    """After a successful place the object is still held, but place is not startable (its termination set is
    outside its initiation set): a manager masking what cannot start must release, not place again. Before the place,
    above the left bin, release cannot start."""
    from options import ReleaseOption, ScriptedPlace

    env = envs.make("place", seed=0, object="can")
    obs, info = env.reset(seed=0)
    place = PlaceOption(policy=ScriptedPlace())
    assert place.can_start(obs, info)
    # Held above the left bin (robosuite's bin1_pos and bin_size): opening the hand there drops it out of its bin,
    # so release cannot start yet.
    rs = env.robosuite
    xy = env.data.xpos[rs.obj_body_id[rs.objects[env.target_bin].name]][:2]
    assert np.all(np.abs(xy - np.asarray(rs.bin1_pos)[:2]) < np.asarray(rs.bin_size)[:2] / 2)
    assert info["object_held"] and not info["object_over_target"]
    assert not ReleaseOption().can_start(obs, info)
    res = run_option(env, place, obs, info)
    assert res.reason is Reason.SUCCESS and res.info["place_eq21"] and res.info["object_held"]
    assert not place.can_start(res.obs, res.info)
    assert res.info["object_over_target"] and ReleaseOption().can_start(res.obs, res.info)
    env.close()
