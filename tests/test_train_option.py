"""Real (tiny) SAC option training: checkpoint, TensorBoard, config, resume, mismatch errors, eval JSON."""

import json

import numpy as np
import pytest
import torch

from hrl.cli import main as hrl_main
from hrl.train import checkpoint as ckpt

TINY = {"sac": {"learning_starts": 50, "batch_size": 16, "hidden": [16, 16], "torch_threads": 1},
        "train": {"checkpoint_every": 100, "log_every": 50}}


@pytest.fixture()
def tiny_config(tmp_path):
    p = tmp_path / "tiny.json"
    p.write_text(json.dumps(TINY))
    return p


def test_snapshots_keep_the_policy_of_their_checkpoint(tmp_path, tiny_config):
    """--snapshot-every 200 over 300 steps (checkpoints every 100): one snapshot, at step 200, whose actor is
    ckpt_000000200.pt's, and which acts; a snapshot interval that is not a multiple of the checkpoints' is refused."""
    import torch

    from hrl.errors import UserError
    from hrl.train.config import TrainConfig

    run = tmp_path / "run"
    assert hrl_main(["train-option", "reach", "--recipe", "paper", "--steps", "300", "--run-dir", str(run),
                     "--config", str(tiny_config), "--snapshot-every", "200"]) == 0
    snaps = sorted((run / "snapshots").glob("policy_*.pt"))
    assert [p.name for p in snaps] == ["policy_000000200.pt"]
    snap = torch.load(snaps[0], weights_only=False)["agent"]["actor"]
    full = torch.load(run / "ckpt_000000200.pt", weights_only=False)["agent"]["actor"]
    last = torch.load(run / "ckpt_000000300.pt", weights_only=False)["agent"]["actor"]
    assert all(torch.equal(snap[k], full[k]) for k in full) and not all(torch.equal(snap[k], last[k]) for k in last)
    assert ckpt.load_policy(snaps[0], "reach")(np.zeros(52, dtype=np.float32)).shape == (8,)
    with pytest.raises(UserError, match="multiple of checkpoint_every"):
        TrainConfig(checkpoint_every=100, snapshot_every=150)


def test_training_writes_checkpoint_events_config_and_resumes(tmp_path, tiny_config):
    run = tmp_path / "run"
    assert hrl_main(["train-option", "reach", "--recipe", "paper", "--steps", "200", "--run-dir", str(run), "--config", str(tiny_config)]) == 0
    assert (run / "config.json").is_file()
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["train"]["steps"] == 200 and cfg["sac"]["hidden"] == [16, 16]
    assert list(run.glob("events.out.tfevents.*"))
    assert ckpt.newest(run).name == "ckpt_000000200.pt"
    # an interrupted run (here: one that stopped at 200 of 350) resumes and ends at the requested total
    assert hrl_main(["train-option", "reach", "--recipe", "paper", "--steps", "350", "--run-dir", str(run), "--config", str(tiny_config),
                     "--resume"]) == 0
    state = ckpt.load(ckpt.newest(run))
    assert state["step"] == 350
    assert state["buffer"]["size"] == 350  # the replay buffer came along
    assert state["obs_layout"]["s_ee"] == [0, 7]
    assert len(ckpt.checkpoints(run)) <= 2
    # the run ends with a small policy export that acts like the full checkpoint
    import numpy as np

    full, small = ckpt.load_policy(ckpt.newest(run)), ckpt.load_policy(run / "policy.pt")
    obs = np.random.default_rng(0).normal(size=52).astype(np.float32)
    np.testing.assert_array_equal(full(obs), small(obs))
    assert (run / "policy.pt").stat().st_size < ckpt.newest(run).stat().st_size / 5


@pytest.mark.parametrize("collector", ["serial", "async"])
def test_a_fine_tune_warms_up_with_the_policy_it_starts_from(tmp_path, collector):
    """Before `learning_starts` a new run acts uniformly at random, but a fine-tune (--init-from) acts with the policy
    it starts from: random actions would undo it. The source's actor is made constant by hand (output weights zero,
    mean 0.9, log-std at its floor of -5), so its every action is tanh(0.9) = 0.716 to within 0.02 (std 0.007 before the squash)."""
    cfg = tmp_path / "warm.json"
    cfg.write_text(json.dumps({"sac": dict(TINY["sac"], learning_starts=1000),
                               "train": dict(TINY["train"], collector=collector)}))
    src = tmp_path / "src"
    assert hrl_main(["train-option", "reach", "--recipe", "paper", "--steps", "60", "--run-dir", str(src),
                     "--config", str(cfg)]) == 0
    fresh = ckpt.load(ckpt.newest(src))["buffer"]["actions"].numpy()
    assert fresh.min() < -0.5 and fresh.max() > 0.5  # uniform in [-1, 1]
    state = torch.load(ckpt.newest(src), weights_only=False)
    actor = state["agent"]["actor"]
    out_w = sorted(k for k in actor if k.endswith(".weight"))[-1]  # the output layer: mean (8) | raw log-std (8)
    actor[out_w].zero_()
    bias = actor[out_w.replace("weight", "bias")]
    bias[:8], bias[8:] = 0.9, -50.0  # tanh(-50) = -1: log-std -5, std 0.007
    const = tmp_path / "const.pt"
    torch.save(state, const)
    run = tmp_path / "tune"
    assert hrl_main(["train-option", "reach", "--recipe", "paper", "--steps", "60", "--run-dir", str(run),
                     "--config", str(cfg), "--init-from", str(const)]) == 0
    acts = ckpt.load(ckpt.newest(run))["buffer"]["actions"].numpy()
    assert acts.shape == (60, 8)
    np.testing.assert_allclose(acts, np.tanh(0.9), atol=0.02)  # 6 sd of the noise


def test_mismatched_checkpoint_fails_with_both_sizes(tmp_path, tiny_config):
    run = tmp_path / "run"
    assert hrl_main(["train-option", "reach", "--recipe", "paper", "--steps", "100", "--run-dir", str(run), "--config", str(tiny_config)]) == 0
    state = torch.load(ckpt.newest(run), weights_only=False)
    state["agent"]["dims"] = (40, 8)
    bad = tmp_path / "bad.pt"
    torch.save(state, bad)
    with pytest.raises(ValueError, match="observation size 40 and action size 8.*env has observation size 52"):
        ckpt.load(bad)
    assert hrl_main(["eval-option", "reach", "--checkpoint", str(bad), "--episodes", "1"]) == 2


def test_eval_json_has_the_documented_keys(tmp_path, tiny_config):
    run = tmp_path / "run"
    assert hrl_main(["train-option", "reach", "--recipe", "paper", "--steps", "60", "--run-dir", str(run), "--config", str(tiny_config)]) == 0
    res = {}
    for n in (1, 2):
        out = tmp_path / f"eval{n}.json"
        assert hrl_main(["eval-option", "reach", "--checkpoint", str(ckpt.newest(run)), "--episodes", "3",
                         "--seed", "3", "--num-envs", str(n), "--json", str(out)]) == 0
        res[n] = json.loads(out.read_text())
    assert {"option", "episodes", "seed", "success_rate", "mean_steps", "steps_per_s"} <= set(res[1])
    assert res[1]["option"] == "reach" and res[1]["episodes"] == 3 and res[1]["seed"] == 3
    assert 0.0 <= res[1]["success_rate"] <= 1.0 and res[1]["mean_steps"] > 0
    # the failed episodes by reset seed (a 60-step policy fails), the same from one env and from workers
    failed = res[1]["failures"]
    assert len(failed) == round(3 * (1 - res[1]["success_rate"])) > 0
    assert {f["seed"] for f in failed} <= {10**9 + 3 + e for e in range(3)}
    assert res[2]["failures"] == failed


def test_place_eval_reports_object_placed(tmp_path):
    out = tmp_path / "eval.json"
    assert hrl_main(["eval-option", "place", "--checkpoint", "scripted", "--episodes", "2", "--object", "can",
                     "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert {"object_placed_rate", "dropped_rate"} <= set(res) and res["option"] == "place"


def test_nan_loss_stops_and_keeps_last_good_checkpoint(tmp_path, tiny_config, monkeypatch):
    from hrl.sac import agent as agent_mod
    from hrl.train import sac_trainer

    run = tmp_path / "run"
    real = agent_mod.SACAgent.update
    calls = {"n": 0}

    def poisoned(self, batch, demo=None):
        calls["n"] += 1
        if calls["n"] > 100:  # after the first checkpoint at step 100
            batch = batch._replace(rewards=batch.rewards * float("nan"))
        return real(self, batch, demo)

    monkeypatch.setattr(agent_mod.SACAgent, "update", poisoned)
    code = hrl_main(["train-option", "reach", "--recipe", "paper", "--steps", "400", "--run-dir", str(run), "--config", str(tiny_config)])
    assert code == sac_trainer.EXIT_NAN
    good = ckpt.newest(run)
    assert good is not None and ckpt.load(good)["step"] <= 200
    for p in run.iterdir():
        assert not p.name.endswith(".tmp")


def test_bad_option_and_config_are_clear_errors(tmp_path, capsys):
    assert hrl_main(["train-option", "fly", "--steps", "10", "--run-dir", str(tmp_path / "r")]) == 2
    assert "choose one of reach, place" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"sac": {"gama": 0.9}}))
    assert hrl_main(["train-option", "reach", "--recipe", "paper", "--config", str(bad), "--run-dir", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: unknown SACConfig key(s) ['gama']" in err and err.count("\n") == 1


def test_scripted_demonstrations_fill_the_buffer_with_successes(tmp_path):
    from hrl.sac import SACConfig
    from hrl.train.config import TrainConfig
    from hrl.train.sac_trainer import Trainer

    cfg = TrainConfig(option="reach", steps=10, demo_steps=200, demo_noise=0.1, success_bonus=1.0,
                      object="can", log_every=5)
    t = Trainer(cfg, SACConfig(learning_starts=5, batch_size=8, hidden=(8, 8), torch_threads=1), tmp_path)
    n = len(t.buffer)
    assert n == 200
    term = t.buffer.terminated[:n]
    assert term.sum() >= 2  # the scripted reacher meets Eq. 20 in ~60 steps
    # the success bonus lands exactly on the terminating transitions
    assert (t.buffer.rewards[:n][term] > 0.5).all() and (t.buffer.rewards[:n][~term] < 0).all()
    assert len(t.demos) == 200  # kept apart too, for the behaviour-cloning term


@pytest.mark.parametrize("option,episodes", [("reach", 4), ("place", 2)])
def test_eval_in_worker_processes_matches_one_env(tmp_path, option, episodes):
    """--num-envs 2 runs the same seeded episodes as one env, so every tally is identical."""
    shipped = f"hrl/assets/{option}.pt"
    res = {}
    for n in (1, 2):
        out = tmp_path / f"eval{n}.json"
        assert hrl_main(["eval-option", option, "--checkpoint", shipped, "--episodes", str(episodes), "--seed", "5",
                         "--object", "can", "--num-envs", str(n), "--json", str(out)]) == 0
        res[n] = json.loads(out.read_text())
    keys = ["success_rate", "mean_steps"] + (["object_placed_rate", "dropped_rate"] if option == "place" else [])
    assert [res[1][k] for k in keys] == [res[2][k] for k in keys]
    assert res[2]["num_envs"] == 2
    assert res[1]["per_object"] == res[2]["per_object"] and set(res[1]["per_object"]) == {"can"}


def test_eval_in_workers_runs_the_scripted_controller_too(tmp_path):
    """Whole episodes in the workers, each with its own env and controller: the scripted place (start states
    from the scripted reach and grasp) gives the same episodes in two processes as in one."""
    from hrl import api

    one = api.evaluate_option("place", None, 3, 7, object="milk", num_envs=1)
    two = api.evaluate_option("place", None, 3, 7, object="milk", num_envs=2)
    keys = ["success_rate", "mean_steps", "object_placed_rate", "dropped_rate", "per_object", "failures"]
    assert [one[k] for k in keys] == [two[k] for k in keys] and two["num_envs"] == 2


def test_overlapped_training_learns_exactly_what_sequential_training_does(tmp_path):
    """The env stepping in a worker while the learner updates changes the speed, not the result."""
    from hrl.sac import SACConfig
    from hrl.train.config import TrainConfig
    from hrl.train.sac_trainer import Trainer

    sac = SACConfig(learning_starts=50, batch_size=16, hidden=(16, 16), torch_threads=1)
    actors = []
    for env_process in (False, True):
        cfg = TrainConfig(steps=120, checkpoint_every=1000, log_every=60, env_process=env_process)
        tr = Trainer(cfg, sac, tmp_path / f"run{env_process}")
        assert tr.train() == 0
        actors.append(tr.agent.actor.state_dict())
    for k in actors[0]:
        torch.testing.assert_close(actors[0][k], actors[1][k], rtol=0, atol=0)


def test_async_collector_keeps_the_update_to_data_ratio_and_resumes(tmp_path):
    """collector "async" (a process stepping the real env while this one updates): every env step reaches the
    buffer once, the updates after S steps are exactly the recipe's count (`SACConfig.updates_due`, here 1 per 4
    steps after 40), the episodes are counted, and a second run resumes from the first's checkpoint."""
    import json

    import numpy as np

    from hrl.sac import SACConfig
    from hrl.train.config import TrainConfig
    from hrl.train.sac_trainer import Trainer

    sac = SACConfig(learning_starts=40, batch_size=16, hidden=(16, 16), torch_threads=1, updates_per_step=0.25,
                    update_every=4)
    cfg = TrainConfig(steps=150, checkpoint_every=100, log_every=50, collector="async")
    tr = Trainer(cfg, sac, tmp_path / "run")
    assert tr.train() == 0
    assert (tr.step, len(tr.buffer)) == (150, 150)
    assert tr.agent.num_updates == (150 - 40) // 4 == sac.updates_due(0, 150)
    assert tr._lag is not None and 0 <= tr._lag <= 3  # the acting weights were at most a few updates old
    rewards = tr.buffer.rewards[:150]
    assert np.isfinite(rewards).all() and rewards.std() > 0  # real transitions, not placeholders
    more = Trainer(TrainConfig(steps=230, checkpoint_every=100, log_every=50, collector="async"), sac,
                   tmp_path / "run", resume=True)
    assert more.step == 150 and more.train() == 0
    assert more.agent.num_updates == sac.updates_due(0, 230) and len(more.buffer) == 230
    steps = [c["step"] for c in json.loads((tmp_path / "run" / "curve.json").read_text())]
    assert len(steps) == 4 and steps == sorted(steps) and steps[-1] <= 230  # one row per 50 steps, kept on resume


def test_async_collector_reports_its_error(tmp_path):
    """A collector that cannot build its env (place from a reach checkpoint that is not there) stops the run with
    the collector's own message, not a hang."""
    from hrl.errors import UserError
    from hrl.sac import SACConfig
    from hrl.train.collector import AsyncCollector
    from hrl.train.config import TrainConfig
    from hrl.sac import SACAgent

    cfg = TrainConfig(option="place", steps=20, collector="async", reach_checkpoint=str(tmp_path / "none.pt"))
    sac = SACConfig(hidden=(16, 16), torch_threads=1)
    col = AsyncCollector(cfg, sac, SACAgent(52, 8, sac), 0, 0)
    try:
        with pytest.raises((UserError, RuntimeError), match="none.pt"):
            col.get()
    finally:
        col.close()


def test_async_collector_exits_when_its_learner_is_killed(tmp_path):
    """kill -9 of the training process must not leave its collector process behind."""
    import os
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "learner.py"
    script.write_text(
        "import sys, time\n"
        "from hrl.sac import SACAgent, SACConfig\n"
        "from hrl.train.collector import AsyncCollector\n"
        "from hrl.train.config import TrainConfig\n"
        "if __name__ == '__main__':\n"
        "    sac = SACConfig(hidden=(16, 16), torch_threads=1)\n"
        "    col = AsyncCollector(TrainConfig(steps=10**6, collector='async'), sac, SACAgent(52, 8, sac), 0, 0)\n"
        "    col.get()\n"
        "    print(col.proc.pid, flush=True)\n"
        "    time.sleep(600)\n")
    p = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True,
                         env=dict(os.environ, OMP_NUM_THREADS="1"))
    child = int(p.stdout.readline())
    os.kill(child, 0)  # the collector is running
    p.send_signal(signal.SIGKILL)
    p.wait()
    deadline = time.time() + 20
    while time.time() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        try:  # reap it if it was re-parented to us (a container without init)
            os.waitpid(child, os.WNOHANG)
        except ChildProcessError:
            pass
        time.sleep(0.5)
    else:
        os.kill(child, signal.SIGKILL)
        raise AssertionError("the collector outlived its learner by 20 s")
