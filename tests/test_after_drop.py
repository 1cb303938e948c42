"""Reach start states after a drop (the re-reach of `--perturb drop`), snapshots, and fine-tuning from a checkpoint."""

import numpy as np
import pytest

import envs
from envs.start_states import drop_during_place, scripted_reach_grasp, settle_outcome
from hrl.cli import main as hrl_main
from hrl.train import checkpoint as ckpt
from hrl.train.producers import AfterDrop


@pytest.fixture(scope="module")
def drop_env():
    env = envs.make("reach", seed=0, object="can", start_state=AfterDrop(1.0))
    yield env
    env.close()


def test_after_drop_starts_with_the_object_leaving_a_lifted_hand(drop_env, reach_can):
    home, _ = reach_can.reset(seed=3)
    obs, info = drop_env.reset(seed=3)
    u = drop_env
    p_ee, p_pick = obs[:3], u.p_pick()
    assert not info["object_held"] and not info["reach_eq20"]
    assert np.linalg.norm(p_ee - p_pick) >= 0.05  # it has left the hand (envs.DROP_DISTANCE)
    assert np.linalg.norm(p_ee - home[:3]) > 0.05  # the arm is where the carry left it, not at home
    assert settle_outcome(u) == "upright"  # kept only where a top-down grasp can pick it again
    again, _ = drop_env.reset(seed=3)
    np.testing.assert_array_equal(obs, again)  # the reset seed fixes the start state


def test_after_drop_can_start_from_a_trained_first_reach(drop_env):
    """With a reach checkpoint the grasp before the drop is that policy's, not the scripted reacher's."""
    from hrl.defaults import SHIPPED
    from hrl.train.config import TrainConfig

    if not SHIPPED["reach"].is_file():
        pytest.skip("needs the shipped reach")
    env = envs.make("reach", seed=0, object="can", start_state=AfterDrop(1.0, reach_checkpoint=str(SHIPPED["reach"])))
    try:
        obs, info = env.reset(seed=3)
        assert not info["object_held"] and np.linalg.norm(obs[:3] - env.p_pick()) >= 0.05
        assert settle_outcome(env) == "upright"
        assert not np.array_equal(obs, drop_env.reset(seed=3)[0])  # another reach, another grasp, another drop
    finally:
        env.close()
    with pytest.raises(ValueError, match="needs after_drop > 0"):
        TrainConfig(option="reach", reach_checkpoint=str(SHIPPED["reach"]))


def test_after_drop_zero_is_the_start_from_home(reach_can):
    env = envs.make("reach", seed=0, object="can", start_state=AfterDrop(0.0))
    try:
        np.testing.assert_array_equal(env.reset(seed=4)[0], reach_can.reset(seed=4)[0])
    finally:
        env.close()


def test_settle_outcome_leaves_the_state_alone_and_restore_is_exact(drop_env):
    u = drop_env
    u.reset(seed=1)
    snap = u.snapshot()
    before = u.observe()
    outcome = settle_outcome(u)
    np.testing.assert_array_equal(u.observe(), before)
    from envs.scripted import OPEN, grasp_action

    def a():  # joints braked, gripper open
        return grasp_action(u.data.qvel[u.refs.dof_idx], u.torque_scale, gripper=OPEN)

    for _ in range(10):
        u.advance(a())
    after10 = u.observe()
    u.restore(snap)
    np.testing.assert_array_equal(u.observe(), before)
    for _ in range(10):
        u.advance(a())
    np.testing.assert_array_equal(u.observe(), after10)  # stepping on from a restore is bit-identical
    # and the object, left alone, comes to rest where the peek said
    for _ in range(60):
        u.advance(a())
    assert u.object_state() == outcome


def test_a_drop_in_the_right_bin_is_judged_by_its_walls(pick_can):
    """The grasp yaw clears the walls of the bin the object lies in: after a drop that can be the right bin."""
    from envs.objects import grasp_yaw

    u = pick_can
    u.reset(seed=0)
    assert np.array_equal(u.grasp_bin_xy(), u.bin1_xy)
    j = u.model.body(u._obj_body).jntadr[0]
    adr = u.model.jnt_qposadr[j]
    # the can 5 cm inside the right bin's +x wall: the hand turns parallel to that wall
    u.data.qpos[adr:adr + 2] = u.bin2_xy + np.array([u.bin_half[0] - 0.05, 0.0])
    import mujoco

    mujoco.mj_forward(u.model, u.data)
    assert np.array_equal(u.grasp_bin_xy(), u.bin2_xy)
    expect = grasp_yaw("can", u.object_yaw(), u.p_pick()[:2], u.bin2_xy, u.bin_half)
    assert expect == pytest.approx(np.pi / 2)  # closing axis parallel to that x wall
    assert u.grasp_yaw() == pytest.approx(expect)


def test_drop_during_place_opens_the_hand(pick_can):
    from options import ScriptedPlace

    u = pick_can
    u.reset(seed=2)
    assert scripted_reach_grasp(u)
    place = ScriptedPlace()
    place.bind(u)
    assert drop_during_place(u, place, drop_at=5)
    assert not u.object_held()


def test_after_drop_is_a_reach_setting_and_a_probability(capsys):
    from hrl.train.config import TrainConfig

    with pytest.raises(ValueError, match="probability"):
        TrainConfig(option="reach", after_drop=1.5)
    with pytest.raises(ValueError, match="reach settings"):
        TrainConfig(option="place", after_drop=0.5)
    assert hrl_main(["eval-option", "place", "--checkpoint", "scripted", "--after-drop", "0.5"]) == 2
    assert "for the reach option" in capsys.readouterr().err


def test_fine_tuning_starts_from_the_checkpoints_agent(tmp_path):
    from hrl.sac import SACConfig
    from hrl.train.config import TrainConfig
    from hrl.train.sac_trainer import Trainer

    sac = SACConfig(learning_starts=5, batch_size=8, hidden=(8, 8), torch_threads=1)
    base = TrainConfig(option="reach", steps=20, demo_steps=30, object="can", checkpoint_every=20, log_every=10)
    Trainer(base, sac, tmp_path / "base").train()
    src = ckpt.newest(tmp_path / "base")
    cfg = TrainConfig(option="reach", steps=10, demo_steps=15, object="can", init_from=str(src), log_every=5)
    t = Trainer(cfg, sac, tmp_path / "ft")
    old = ckpt.load(src)["agent"]["actor"]
    for k, v in t.agent.state_dict()["actor"].items():
        assert np.array_equal(v.numpy(), old[k].numpy()), k
    assert len(t.demos) == 30 + 15  # its demonstrations, then this run's
    assert len(t.buffer) == 15  # the replay starts with this run's data only
    assert t.train() == 0
    # resuming the fine-tuning run keeps its larger demonstrations buffer
    t2 = Trainer(TrainConfig(**{**cfg.to_dict(), "steps": 12}), sac, tmp_path / "ft", resume=True)
    assert len(t2.demos) == 45 and t2.step == 10
    with pytest.raises(ValueError, match="checkpoint of the 'reach' option, not 'place'"):
        Trainer(TrainConfig(option="place", steps=5, init_from=str(src)), sac, tmp_path / "bad")


def test_turn_reference_is_homes_from_home_and_the_hands_elsewhere():
    from envs.objects import HOME_YAW, START_YAW_TOLERANCE, TURN_REFERENCE_YAW, turn_reference

    assert turn_reference(HOME_YAW + 0.5 * START_YAW_TOLERANCE) == TURN_REFERENCE_YAW
    start = HOME_YAW - np.radians(60)
    assert turn_reference(start) == pytest.approx(start - (HOME_YAW - TURN_REFERENCE_YAW))


def test_wrist_feasible_yaw_swaps_a_turn_past_the_wrist_range():
    from envs.objects import WRIST_LIMIT, wrist_feasible_yaw

    rng = np.random.default_rng(0)
    for yaw in rng.uniform(-np.radians(100), np.radians(80), 50):  # from home every directed turn is in range
        assert wrist_feasible_yaw(yaw, 0.0, 0.78) == yaw
    # the wrist at its end: the hand's yaw falls as q7 rises, so a clockwise turn needs more q7
    assert wrist_feasible_yaw(-np.radians(3), 0.0, WRIST_LIMIT) == pytest.approx(-np.radians(3))  # within slack
    assert wrist_feasible_yaw(-np.radians(40), 0.0, WRIST_LIMIT) == pytest.approx(np.pi - np.radians(40))
    assert wrist_feasible_yaw(np.radians(40), 0.0, WRIST_LIMIT) == pytest.approx(np.radians(40))


def test_after_drop_goal_yaw_is_within_the_wrists_reach():
    from envs.objects import WRIST_LIMIT, WRIST_SLACK

    env = envs.make("reach", seed=0, start_state=AfterDrop(1.0), yaw_shape="directed")
    try:
        for s in range(3):
            env.reset(seed=10 + s)
            q7 = env.data.qpos[env.refs.qpos_idx[6]]
            turn = env.grasp_yaw_error()  # target - hand, over a full turn
            assert abs(q7 - turn) <= WRIST_LIMIT + WRIST_SLACK + 1e-6
            assert abs(turn) <= np.radians(180)
    finally:
        env.close()


def test_by_start_pose_runs_the_recovery_policy_only_away_from_home(reach_can):
    from options import ByStartPose

    home = lambda obs: np.full(8, 0.1, dtype=np.float32)  # noqa: E731
    away = lambda obs: np.full(8, -0.1, dtype=np.float32)  # noqa: E731
    pol = ByStartPose(home, away)
    obs, _ = reach_can.reset(seed=0)
    pol.bind(reach_can)
    assert pol(obs)[0] == pytest.approx(0.1)  # every episode's first reach starts from home
    reach_can.data.qpos[reach_can.refs.qpos_idx[0]] += 0.5  # the arm turned away, as after a carry
    pol.bind(reach_can)
    assert pol(obs)[0] == pytest.approx(-0.1)


def test_recovery_reach_is_the_shipped_default_unless_a_reach_is_given(tmp_path):
    from hrl.defaults import SHIPPED, resolve_recovery

    assert resolve_recovery(None, None, scripted=True) is None
    assert resolve_recovery(None, "my_reach.pt", scripted=False) is None  # one's own reach runs every reach
    assert resolve_recovery("none", None, scripted=False) is None
    if SHIPPED["reach_recovery"].is_file():
        assert resolve_recovery(None, None, scripted=False) == SHIPPED["reach_recovery"]
    with pytest.raises(FileNotFoundError, match="does not exist"):
        resolve_recovery(str(tmp_path / "missing.pt"), None, scripted=False)
    with pytest.raises(ValueError, match="needs a trained reach"):  # it would never run
        resolve_recovery(str(tmp_path / "missing.pt"), None, scripted=True)


def test_train_manager_copies_run_the_recovery_reach_away_from_home(tmp_path):
    """A manager is trained over the reach option `hrl run` runs: ByStartPose when a recovery reach is set."""
    from hrl.defaults import SHIPPED
    from hrl.train.manager_ppo import TrainManagerConfig, real_copy_factory
    from options import ByStartPose

    if not (SHIPPED["reach"].is_file() and SHIPPED["reach_recovery"].is_file()):
        pytest.skip("needs the shipped reach and recovery reach")
    cfg = TrainManagerConfig(run_dir=str(tmp_path), reach_checkpoint=str(SHIPPED["reach"]),
                             reach_recovery_checkpoint=str(SHIPPED["reach_recovery"]))
    env, options = real_copy_factory(cfg)(0)
    try:
        reach = next(o for o in options if o.name == "reach")
        assert isinstance(reach.policy, ByStartPose)
        env_plain, plain = real_copy_factory(TrainManagerConfig(run_dir=str(tmp_path),
                                                                reach_checkpoint=str(SHIPPED["reach"])))(1)
        env_plain.close()
        assert not isinstance(next(o for o in plain if o.name == "reach").policy, ByStartPose)
    finally:
        env.close()
    with pytest.raises(ValueError, match="needs a trained reach_checkpoint"):
        TrainManagerConfig(run_dir=str(tmp_path), reach_recovery_checkpoint=str(SHIPPED["reach_recovery"]))


def test_reach_radius_is_the_grasp_points_distance_from_the_base_axis(reach_can):
    reach_can.reset(seed=5)
    rs = reach_can.robosuite  # robosuite's own robot base and object body, not the env's lookups
    can_xy = rs.sim.data.get_body_xpos(rs.objects[rs.object_id].root_body)[:2]  # the can's grasp point is above it
    want = np.linalg.norm(can_xy - np.asarray(rs.robots[0].base_pos)[:2])
    assert reach_can.reach_radius() == pytest.approx(want)
    assert 0.3 < reach_can.reach_radius() < 0.75  # a start in the left bin is within the top-down reach
