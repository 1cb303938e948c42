"""Start pools on the real simulation: the sort pipeline's option starts recorded (`hrl record-starts`), restored per
episode (`envs.start_pool.PooledStart`) with the observation the pipeline's option saw, the same pool for any number
of workers, and clear errors for damaged files and conflicting settings."""

from __future__ import annotations

import json

import numpy as np
import pytest

import envs
from envs.layout import OBS_LAYOUT
from envs.start_pool import PooledStart, StartPool
from hrl.cli import main as hrl_main
from hrl.errors import UserError

#: Eq. 9 slots read from joint coordinates: restored exactly. The Cartesian ones (hand, grasp point) are MuJoCo's
#: kinematics, which after a control step lag the stored qpos by one substep (docs/DATASETS.md): within a few mm.
JOINT_SLOTS = ("cos_q", "sin_q", "qdot", "gripper", "p_place")


@pytest.fixture(scope="module")
def pool_file(tmp_path_factory):
    """The scripted can+bread pipeline's reach starts over 2 episodes, recorded in 2 worker processes."""
    out = tmp_path_factory.mktemp("pool") / "reach.npz"
    assert hrl_main(["record-starts", "reach", "--task", "sort_can_bread", "--episodes", "2", "--seed", "11",
                     "--scripted", "--workers", "2", "--out", str(out)]) == 0
    return out


def test_one_worker_records_the_same_pool(pool_file, tmp_path):
    one = tmp_path / "one.npz"
    assert hrl_main(["record-starts", "reach", "--task", "sort_can_bread", "--episodes", "2", "--seed", "11",
                     "--scripted", "--workers", "1", "--out", str(one)]) == 0
    a, b = StartPool.load(pool_file), StartPool.load(one)
    for k in ("states", "objects", "gripper", "obs", "seeds"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    # each episode reaches for both objects at least once; the first reach of an episode starts at its reset seed
    assert len(a) >= 4 and set(a.seeds) == {11, 12} and a.meta["task"] == "sort_can_bread"
    assert set(a.objects) == {envs.OBJECTS.index("can"), envs.OBJECTS.index("bread")}


def test_a_pooled_start_is_the_state_the_pipeline_reached_from(pool_file):
    """Each reset restores one recorded start, chosen by the reset seed, with its object selected: the first
    observation is the one the pipeline's reach saw (joint slots exactly, the hand and grasp point within 5 mm)."""
    pool = StartPool.load(pool_file)
    env = envs.make("sort_can_bread", seed=0, start_state=PooledStart(pool_file))
    try:
        seen = set()
        for seed in range(8):
            obs, info = env.reset(seed=seed)
            i = int(np.abs(pool.obs - obs).max(axis=1).argmin())
            seen.add(i)
            assert env.object_name == envs.OBJECTS[int(pool.objects[i])] == info["object"]
            for slot in JOINT_SLOTS:
                assert np.allclose(obs[OBS_LAYOUT[slot]], pool.obs[i][OBS_LAYOUT[slot]], atol=1e-6), slot
            assert np.abs(obs - pool.obs[i]).max() < 5e-3
            again, _ = env.reset(seed=seed)
            assert np.array_equal(again, obs)  # a reset seed fixes the start
        assert len(seen) > 1
    finally:
        env.close()


def test_training_and_evaluation_start_from_the_pool(pool_file, tmp_path):
    cfg = tmp_path / "tiny.json"
    cfg.write_text(json.dumps({"sac": {"learning_starts": 50, "batch_size": 16, "hidden": [16, 16], "torch_threads": 1},
                               "train": {"checkpoint_every": 100, "log_every": 50, "demo_steps": 0}}))
    run = tmp_path / "run"
    assert hrl_main(["train-option", "reach", "--task", "sort_reach", "--start-pool", str(pool_file), "--steps", "100",
                     "--run-dir", str(run), "--config", str(cfg)]) == 0
    assert json.loads((run / "config.json").read_text())["train"]["start_pool"] == str(pool_file)
    out = tmp_path / "eval.json"
    pool = StartPool.load(pool_file)
    assert hrl_main(["eval-option", "reach", "--task", "sort_reach", "--start-pool", str(pool_file), "--checkpoint",
                     str(run / "policy.pt"), "--episodes", str(len(pool)), "--num-envs", "2", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["start_pool"] == str(pool_file)
    # an evaluation runs each recorded start once, in order: its objects are the pool's, start for start
    counts = {o: int((pool.objects == envs.OBJECTS.index(o)).sum()) for o in ("can", "bread")}
    assert {o: r["episodes"] for o, r in res["per_object"].items()} == counts
    assert all(0.0 <= r["knocked_over_rate"] <= 1.0 for r in res["per_object"].values())


def test_bad_pools_and_conflicting_settings_are_one_line_errors(tmp_path, capsys):
    from hrl.train.config import TrainConfig

    with pytest.raises(UserError, match="not found"):
        StartPool.load(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(UserError, match="not a readable start pool"):
        StartPool.load(bad)
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(UserError, match="lacks states"):
        StartPool.load(tmp_path / "other.npz")
    with pytest.raises(UserError, match="replaces after_drop"):
        TrainConfig(option="reach", start_pool=str(bad), after_drop=0.5)
    assert hrl_main(["eval-option", "reach", "--task", "sort_reach", "--start-pool", str(bad), "--checkpoint",
                     "scripted", "--episodes", "1", "--num-envs", "1"]) == 2
    assert "not a readable start pool" in capsys.readouterr().err
