"""The real robosuite env: observation, reward, seeding, gymnasium's checker, input errors."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs
from envs import OBS_LAYOUT
from envs.layout import P_EE
from envs.rewards import REACH_WEIGHTS, energy_forces


def test_observation_matches_robosuite_slice_by_slice(reach_can):
    env = reach_can
    obs, _ = env.reset(seed=3)
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
    ro = env.robosuite._get_observations(force_update=True)
    L = OBS_LAYOUT
    np.testing.assert_allclose(obs[L["s_ee"]][:3], ro["robot0_eef_pos"], atol=1e-6)
    np.testing.assert_allclose(obs[L["s_ee"]][3:], ro["robot0_eef_quat"], atol=1e-6)
    np.testing.assert_allclose(obs[L["s_pick"]][:3], ro["Can_pos"], atol=1e-6)  # the can's grasp point is its body
    np.testing.assert_allclose(obs[L["s_pick"]][3:], ro["Can_quat"], atol=1e-6)
    np.testing.assert_allclose(obs[L["s_pick_rel"]], obs[L["s_ee"]] - obs[L["s_pick"]], atol=1e-6)
    np.testing.assert_allclose(obs[L["p_place_rel"]], obs[L["s_ee"]][:3] - obs[L["p_place"]], atol=1e-6)
    np.testing.assert_allclose(obs[L["cos_q"]], ro["robot0_joint_pos_cos"], atol=1e-6)
    np.testing.assert_allclose(obs[L["sin_q"]], ro["robot0_joint_pos_sin"], atol=1e-6)
    np.testing.assert_allclose(obs[L["qdot"]], ro["robot0_joint_vel"], atol=1e-5)
    np.testing.assert_allclose(obs[L["gripper"]][:2], ro["robot0_gripper_qpos"], atol=1e-6)
    np.testing.assert_allclose(obs[L["gripper"]][2:], ro["robot0_gripper_qvel"], atol=1e-5)
    # P_place lies in the can's bin quarter, pulled from its centre toward the robot, above the walls (envs.place_goal)
    rs = env.robosuite
    centre = rs.target_bin_placements[rs.object_id][:2]
    quarter = np.asarray(rs.bin_size[:2]) / 4
    p = obs[L["p_place"]]
    assert np.all(p[:2] > centre - quarter + 0.029) and np.all(p[:2] < centre + quarter - 0.029)
    assert np.linalg.norm(p[:2] - env._base_xy) < np.linalg.norm(centre - env._base_xy)
    assert rs.bin2_pos[2] + 0.10 < p[2] < rs.bin2_pos[2] + 0.15
    assert obs.dtype == np.float32 and obs.shape == (52,)


def test_reward_is_eq12_18_recomputed_from_sim(reach_can):
    env = reach_can
    env.reset(seed=1)
    for _ in range(10):
        obs, reward, _, _, info = env.step(env.action_space.sample())
        d = env.data.site_xpos[env.refs.site_id] - env.p_pick()
        f = energy_forces(env.data.actuator_force, env._arm_act_idx, env._finger_act_idx)
        expect = REACH_WEIGHTS.k_x * d[0] ** 2 + REACH_WEIGHTS.k_y * d[1] ** 2 + REACH_WEIGHTS.k_z * d[2] ** 2
        expect += -0.00003 * np.abs(f).sum()
        assert reward == pytest.approx(expect, rel=1e-6, abs=1e-9)
        assert reward == pytest.approx(sum(info["reward_terms"].values()))
        assert set(info["reward_terms"]) == {"r_x", "r_y", "r_z", "r_energy"}


def test_yaw_weight_adds_the_alignment_term_to_the_reach_reward():
    env = envs.make("reach", seed=0, object="cereal", yaw_weight=0.1)
    env.reset(seed=2)
    _, reward, _, _, info = env.step(np.zeros(8, dtype=np.float32))
    e = env.grasp_yaw_error()
    assert info["reward_terms"]["r_yaw"] == pytest.approx(-0.1 * np.sin(e) ** 2)
    assert reward == pytest.approx(sum(info["reward_terms"].values()))
    with pytest.raises(ValueError, match="yaw_weight must be >= 0"):
        envs.make("reach", yaw_weight=-1.0)
    env = envs.make("reach", seed=0, object="cereal", yaw_weight=0.1, yaw_shape="abs")
    env.reset(seed=2)
    _, _, _, _, info = env.step(np.zeros(8, dtype=np.float32))
    assert info["reward_terms"]["r_yaw"] == pytest.approx(-0.1 * abs(env.grasp_yaw_error()) / (np.pi / 2))
    with pytest.raises(ValueError, match="unknown yaw_shape 'cube'"):
        envs.make("reach", yaw_shape="cube")


def test_directed_yaw_sends_the_hand_one_way_from_home():
    """With yaw_shape="directed" a can beside a y wall (grasp yaw 0 or pi, both a quarter turn from
    the home pose) is always a clockwise quarter turn away, and the term is -w |e| / (pi/2)."""
    from envs.objects import directed_yaw, grasp_yaw

    env = envs.make("reach", seed=0, object="can", yaw_weight=0.1, yaw_shape="directed")
    seen = 0
    for seed in range(40):
        env.reset(seed=seed)
        raw = grasp_yaw("can", env.object_yaw(), env.p_pick()[:2], env.bin1_xy, env.bin_half)
        assert env.grasp_yaw() == pytest.approx(directed_yaw(raw))
        if abs(np.cos(raw)) > 0.999:  # closing along x (not a corner's in-between yaw): a quarter turn from home
            seen += 1
            assert np.degrees(env.grasp_yaw_error()) == pytest.approx(-90.0, abs=6.0)
    assert seen >= 3
    _, _, _, _, info = env.step(np.zeros(8, dtype=np.float32))
    assert info["reward_terms"]["r_yaw"] == pytest.approx(-0.1 * abs(env.grasp_yaw_error()) / (np.pi / 2))


def test_align_weight_adds_the_align_term_to_the_reach_reward():
    import mujoco

    from envs.layout import P_EE
    from envs.rewards import align_term

    env = envs.make("reach", seed=0, object="cereal", yaw_weight=0.1, yaw_shape="directed", align_weight=0.2)
    obs, _ = env.reset(seed=2)
    # pose the box right under the open hand (its top 1.5 cm below the fingertips), turned a quarter
    # turn from the hand: the hand is low over it and turned, where the term costs its full weight
    qadr = env.model.jnt_qposadr[env.model.body_jntadr[env._obj_body]]
    env.data.qpos[qadr:qadr + 3] = obs[P_EE] - np.array([0.0, 0.0, 0.09])
    env.data.qpos[qadr + 3:qadr + 7] = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]  # yaw 90 degrees
    env.data.qvel[env.model.body_dofadr[env._obj_body]:][:6] = 0.0
    mujoco.mj_forward(env.model, env.data)
    _, reward, _, _, info = env.step(np.zeros(8, dtype=np.float32))
    d = env.data.site_xpos[env.refs.site_id] - env.p_pick()
    want = align_term(env.grasp_yaw_error(), float(np.hypot(d[0], d[1])), float(d[2]), 0.2)
    assert want == pytest.approx(-0.2)
    assert info["reward_terms"]["r_align"] == pytest.approx(want, abs=1e-6)
    assert reward == pytest.approx(sum(info["reward_terms"].values()))
    with pytest.raises(ValueError, match="align_weight must be >= 0"):
        envs.make("reach", align_weight=-0.1)


def test_tilt_weight_charges_for_an_object_knocked_over():
    """The knock-over term (`envs.rewards.tilt_term`): with the can laid on its side by hand (a quarter turn about x,
    so the world z of its axis is cos 90 degrees = 0), the step costs tilt_weight * (1 - 0); an upright scene costs
    nothing, and without the weight there is no term."""
    import mujoco

    from envs.rewards import tilt_term

    assert tilt_term(np.array([1.0, 1.0, 0.5]), np.array([0.5, 1.0, 0.9]), 2.0) == pytest.approx(-1.0)  # 2 * 0.5
    env = envs.make("sort_reach", seed=0, tilt_weight=0.5)
    plain = envs.make("sort_reach", seed=0)
    try:
        env.reset(seed=3)
        plain.reset(seed=3)
        _, _, _, _, info = env.step(np.zeros(8, dtype=np.float32))
        assert info["reward_terms"]["r_tilt"] == pytest.approx(0.0, abs=1e-3)
        assert "r_tilt" not in plain.step(np.zeros(8, dtype=np.float32))[4]["reward_terms"]
        base = env.unwrapped
        body = base._object_body(base.object_index("can"))
        qadr = base.model.jnt_qposadr[base.model.body_jntadr[body]]
        base.data.qpos[qadr + 2] += 0.03  # lifted clear of the floor, then laid down
        base.data.qpos[qadr + 3:qadr + 7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]  # w, x, y, z
        mujoco.mj_forward(base.model, base.data)
        _, reward, _, _, info = env.step(np.zeros(8, dtype=np.float32))
        assert info["reward_terms"]["r_tilt"] == pytest.approx(-0.5, abs=0.02)
        assert reward == pytest.approx(sum(info["reward_terms"].values()))
    finally:
        env.close()
        plain.close()
    with pytest.raises(ValueError, match="tilt_weight must be >= 0"):
        envs.make("reach", tilt_weight=-0.1)


def test_same_seed_same_trajectory():
    a = envs.make("reach", seed=5)
    b = envs.make("reach", seed=99)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(40, 8))
    for seed in (11, 12):
        oa, ia = a.reset(seed=seed)
        ob, ib = b.reset(seed=seed)
        assert ia["object"] == ib["object"]
        np.testing.assert_array_equal(oa, ob)
        for act in actions:
            oa, ra, *_ = a.step(act)
            ob, rb, *_ = b.step(act)
            np.testing.assert_array_equal(oa, ob)
            assert ra == rb
    objs = {a.reset(seed=s)[1]["object"] for s in range(12)}
    assert len(objs) >= 3, "the object should be drawn per episode"


def test_full_action_moves_the_end_effector(reach_can):
    env = reach_can
    obs, _ = env.reset(seed=0)
    start = obs[P_EE].copy()
    for _ in range(20):  # 1 s
        obs, *_ = env.step(np.array([0, 1, 0, 0, 0, 0, 0, 0], dtype=np.float32))
    assert np.linalg.norm(obs[P_EE] - start) > 0.05
    # and a zero action holds still (gravity compensation)
    env.reset(seed=0)
    obs0 = env.last_obs[P_EE].copy()
    for _ in range(20):
        obs, *_ = env.step(np.zeros(8))
    assert np.linalg.norm(obs[P_EE] - obs0) < 0.01


@pytest.mark.parametrize("task", ["reach", "place", "pick_place"])
def test_gymnasium_check_env(task):
    env = envs.make(task, seed=0, object="can" if task == "place" else None)
    check_env(env, skip_render_check=True)
    env.close()


def test_bad_input_is_a_clear_value_error(reach_can):
    with pytest.raises(ValueError, match="pick_place, pick_place_sac, reach, place"):
        envs.make("fly")
    with pytest.raises(ValueError, match="milk, bread, cereal, can"):
        envs.make("reach", object="banana")
    with pytest.raises(ValueError, match="valid overrides: .*horizon"):
        envs.make("reach", hoizon=3)
    env = reach_can
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(7))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([0, 0, np.nan, 0, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.array([0, 0, 0, 0, 0, 0, 0, np.inf]))
    env.step(np.zeros(8))  # still usable after the rejected actions


def test_terminated_and_truncated_stay_apart():
    env = envs.make("reach", seed=0, object="can", horizon=5)
    env.reset(seed=0)
    flags = [env.step(np.zeros(8))[2:4] for _ in range(5)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(8))


def test_termination_on_the_horizon_step_is_not_a_truncation():
    """Eq. 20 met on the very step the horizon ends: terminated, not truncated (the bootstrap must stop)."""
    from envs.start_states import scripted_reach_action

    probe = envs.make("reach", seed=0, object="can")
    probe.reset(seed=0)
    k = next(t for t in range(1, 300) if probe.step(probe.check_action(scripted_reach_action(probe)))[2])
    env = envs.make("reach", seed=0, object="can", horizon=k)
    env.reset(seed=0)
    flags = [env.step(env.check_action(scripted_reach_action(env)))[2:4] for _ in range(k)]
    assert flags[-1] == (True, False) and all(f == (False, False) for f in flags[:-1])


def test_object_state_tells_upright_toppled_and_floor():
    import mujoco

    env = envs.make("pick_place", seed=0, object="cereal")
    env.reset(seed=1)
    u = env.unwrapped
    assert u.object_state() == "upright"
    rs = u.robosuite
    adr = u.model.joint(rs.objects[rs.object_id].joints[0]).qposadr[0]
    pos = u.data.qpos[adr:adr + 3].copy()
    u.data.qpos[adr + 3:adr + 7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]  # 90 degrees about x
    mujoco.mj_forward(u.model, u.data)
    assert u.object_state() == "toppled"
    u.data.qpos[adr:adr + 3] = [pos[0], pos[1], 0.3]
    mujoco.mj_forward(u.model, u.data)
    assert u.object_state() == "floor"
    dof = u.model.joint(rs.objects[rs.object_id].joints[0]).dofadr[0]
    u.data.qvel[dof:dof + 3] = [0.0, 0.0, -1.0]  # falling at 1 m/s
    mujoco.mj_forward(u.model, u.data)
    assert u.object_state() == "moving"
