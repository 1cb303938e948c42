"""hrl run --dataset: episodes recorded in robomimic's HDF5 layout, checked against the MCAP logs of the same episodes
(mcap's own reader), against the simulator (stored states back to observations, stored actions through robosuite's
own step), across worker processes, and after a kill."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from envs.layout import OBS_LAYOUT

ROOT = Path(__file__).resolve().parents[1]
#: Slots of Eq. 9 that are read from the joint state itself; the Cartesian ones (s_ee, s_pick, ...) come from
#: MuJoCo's kinematics, which after a control step lag the integrated state by one 2 ms substep.
JOINT_SLOTS = ("p_place", "cos_q", "sin_q", "qdot", "gripper")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Three scripted pick-and-place episodes, recorded with their MCAP logs, in this process."""
    from hrl import api

    tmp = tmp_path_factory.mktemp("ds")
    summary = api.run("pick_place", "fixed", episodes=3, seed=5, scripted=True, workers=1, dataset=str(tmp / "one"),
                      log_mcap=str(tmp / "mcap"))
    return tmp, summary


def _steps(path: Path) -> list[dict]:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [json.loads(m.data) for _, c, m in make_reader(f).iter_messages() if c.topic == "/hrl/step"]


def test_round_trip_against_the_mcap_logs(recorded):
    tmp, summary = recorded
    path = tmp / "one" / "dataset.hdf5"
    assert summary["dataset"]["episodes_recorded"] == 3 and not (tmp / "one" / "episodes").exists()
    with h5py.File(path, "r") as f:
        env_args = json.loads(f["data"].attrs["env_args"])
        assert env_args["env_name"] == "PickPlace" and env_args["type"] == 1
        assert json.loads(f["data"].attrs["hrl"])["control_hz"] == 20
        assert f["data"].attrs["total"] == sum(f["data"][d].attrs["num_samples"] for d in f["data"])
        for k in range(3):
            g = f["data"][f"demo_{k}"]
            steps = _steps(tmp / "mcap" / "fixed" / f"ep_{k:06d}.mcap")
            n = g.attrs["num_samples"]
            assert n == len(steps) == len(g["actions"]) == len(g["obs/eq9"]) == len(g["next_obs/eq9"])
            assert g.attrs["seed"] == 5 + k
            np.testing.assert_allclose(g["actions"][()], [s["action"] for s in steps], rtol=0, atol=1e-7)
            np.testing.assert_allclose(g["rewards"][()], [s["reward"] for s in steps], rtol=1e-12)
            names = json.loads(g.attrs["option_names"])
            assert [names[i] for i in g["option"][()]] == [s["option"] for s in steps]
            segs = json.loads(g.attrs["segments"])
            assert [s["option"] for s in segs] == ["reach", "grasp", "place", "release"]
            assert segs[0]["start"] == 0 and segs[-1]["end"] == n
            assert all(a["end"] == b["start"] for a, b in zip(segs, segs[1:]))
            for key, sl in OBS_LAYOUT.items():
                np.testing.assert_array_equal(g[f"obs/{key}"][()], g["obs/eq9"][()][:, sl])
            np.testing.assert_array_equal(g["obs/eq9"][1:], g["next_obs/eq9"][:-1])
            assert g["dones"][-1] == 1 and g["dones"][()].sum() == 1
            assert json.loads(g.attrs["outcome"])["placed"] is True
        assert sorted(f["mask/placed"][()]) == [b"demo_0", b"demo_1", b"demo_2"]


def test_stored_states_give_the_stored_observations(recorded):
    """Each stored state, loaded into the env, gives back the stored observation: exactly in the joint slots and at
    the reset, and within the one-substep kinematic lag (3 mm) in the Cartesian ones."""
    import envs

    tmp, _ = recorded
    with h5py.File(tmp / "one" / "dataset.hdf5", "r") as f:
        g = f["data/demo_1"]
        states, obs, obj = g["states"][()], g["obs/eq9"][()], str(g.attrs["object"])
    env = envs.make("pick_place", seed=0)
    env.reset(seed=123)  # another episode: the state alone must bring the scene back
    got = np.stack([env.load_flat_state(s, obj) for s in states])
    env.close()
    np.testing.assert_array_equal(got[0], obs[0])
    for key in JOINT_SLOTS:
        np.testing.assert_array_equal(got[:, OBS_LAYOUT[key]], obs[:, OBS_LAYOUT[key]])
    assert np.abs(got - obs).max() < 3e-3


def test_stored_actions_replay_in_robosuite(recorded):
    """robomimic's route: robosuite built from env_args alone, the demo's model XML and first state, its actions
    through robosuite's own step: the replay is exact, and the object ends placed, where the episode left it."""
    from hrl.datasets.replay import replay_actions

    tmp, _ = recorded
    for demo in ("demo_0", "demo_2"):
        r = replay_actions(tmp / "one" / "dataset.hdf5", demo)
        assert r["placed"] and r["stored_placed"] and r["state_error"] == 0.0 and r["object_error_m"] == 0.0, r


def test_workers_record_the_same_demos(recorded, tmp_path):
    from hrl import api

    tmp, _ = recorded
    api.run("pick_place", "fixed", episodes=3, seed=5, scripted=True, workers=2, dataset=str(tmp_path / "two"))
    with h5py.File(tmp / "one" / "dataset.hdf5", "r") as a, h5py.File(tmp_path / "two" / "dataset.hdf5", "r") as b:
        for k in range(3):
            for key in ("actions", "states", "obs/eq9", "option"):
                np.testing.assert_array_equal(a[f"data/demo_{k}/{key}"][()], b[f"data/demo_{k}/{key}"][()])


def test_bad_input_is_refused_in_one_line(recorded, tmp_path):
    from hrl import api
    from hrl.errors import UserError

    tmp, _ = recorded
    with pytest.raises(UserError, match="not empty; add --append"):
        api.run(episodes=1, scripted=True, dataset=str(tmp / "one"))
    with pytest.raises(UserError, match="unknown dataset format 'hdf6'; choose one of robomimic"):
        api.run(episodes=1, scripted=True, dataset=str(tmp_path / "x"), dataset_format="hdf6")
    assert not (tmp_path / "x").exists()


def test_a_killed_run_leaves_every_finished_episode_readable_and_append_goes_on(tmp_path):
    out = tmp_path / "killed"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    p = subprocess.Popen([sys.executable, "-m", "hrl.cli", "run", "--scripted", "--episodes", "30", "--seed", "40",
                          "--workers", "1", "--dataset", str(out)], cwd=ROOT, env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 240
        while time.time() < deadline and len(list((out / "episodes").glob("ep_*.hdf5"))) < 2:
            time.sleep(0.5)
        os.kill(p.pid, signal.SIGKILL)
    finally:
        p.wait()
    files = sorted((out / "episodes").glob("ep_*.hdf5"))
    assert len(files) >= 2
    with h5py.File(out / "dataset.hdf5", "r") as f:  # the index: every finished episode, through its link
        held = len(f["data"])
        assert held in (len(files), len(files) - 1)  # the newest episode's file can precede its index entry
        assert [f["data"][f"demo_{k}"].attrs["seed"] for k in range(held)] == list(range(40, 40 + held))
    from hrl import api

    api.run(episodes=1, seed=90, scripted=True, dataset=str(out), append=True)
    with h5py.File(out / "dataset.hdf5", "r") as f:
        seeds = [int(f["data"][f"demo_{k}"].attrs["seed"]) for k in range(len(f["data"]))]
    assert seeds == list(range(40, 40 + len(files))) + [90]
    assert not (out / "episodes").exists()


def test_sort_episodes_record_one_span_per_option_and_object(tmp_path):
    from hrl import api

    api.run("sort", "fixed", episodes=1, seed=3, scripted=True, workers=1, dataset=str(tmp_path / "sort"))
    with h5py.File(tmp_path / "sort" / "dataset.hdf5", "r") as f:
        g = f["data/demo_0"]
        segs = json.loads(g.attrs["segments"])
        outcome = json.loads(g.attrs["outcome"])
        assert g.attrs["object"] == "milk+bread+cereal+can"
    spans = [s["option"] for s in segs]
    for obj in ("milk", "bread", "cereal", "can"):
        if outcome["objects_placed"][obj]:
            assert [f"{o}@{obj}" for o in ("reach", "grasp", "place", "release")] == \
                [s for s in spans if s.endswith("@" + obj) and not s.startswith("home")][:4]
    assert sum(outcome["objects_placed"].values()) >= 3


def test_camera_frames_are_recorded_every_control_step(tmp_path):
    from hrl import api

    api.run("pick_place", "fixed", episodes=1, seed=5, scripted=True, workers=1, dataset=str(tmp_path / "cam"),
            camera="frontview", camera_size=(64, 48))
    with h5py.File(tmp_path / "cam" / "dataset.hdf5", "r") as f:
        g = f["data/demo_0"]
        n = g.attrs["num_samples"]
        img, nxt = g["obs/frontview_image"], g["next_obs/frontview_image"]
        assert img.shape == (n, 48, 64, 3) and img.dtype == np.uint8 and nxt.shape == img.shape
        assert img[0].std() > 0 and not np.array_equal(img[0], img[n - 1])  # a picture, and the arm moved
        np.testing.assert_array_equal(img[1:], nxt[:-1])


def test_lift_episodes_record_and_replay(tmp_path):
    """robosuite's Lift (`envs.lift`) records too: env_args name robosuite's Lift, the stored states give back the
    stored observations (the lift goal included: it comes from where the cube started), and the stored actions,
    through robosuite's own Lift step, lift the cube as the episode did (robosuite's own success)."""
    from hrl import api
    from hrl.datasets.replay import replay_actions, replay_states

    api.run("lift", "fixed", episodes=2, seed=9, scripted=True, workers=1, dataset=str(tmp_path / "lift"))
    path = tmp_path / "lift" / "dataset.hdf5"
    with h5py.File(path, "r") as f:
        assert json.loads(f["data"].attrs["env_args"])["env_name"] == "Lift"
        assert str(f["data/demo_0"].attrs["object"]) == "cube"
    for demo in ("demo_0", "demo_1"):
        assert replay_states(path, demo, task="lift") < 3e-3
        r = replay_actions(path, demo)
        assert r["placed"] and r["stored_placed"] and r["state_error"] == 0.0, r
