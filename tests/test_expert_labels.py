"""DAgger-style labels (`TrainConfig.expert_labels`): every state a reach training episode visits goes to the
demonstrations with the scripted reach's action there, in the serial loop and from the async collector."""

import json

import numpy as np
import pytest

from envs.start_states import scripted_reach_action
from hrl.cli import main as hrl_main
from hrl.errors import UserError
from hrl.train import checkpoint as ckpt
from hrl.train.config import TrainConfig
from hrl.train.sac_trainer import episode_seed, make_option_env

CFG = {"sac": {"learning_starts": 50, "batch_size": 16, "hidden": [16, 16], "torch_threads": 1, "bc_weight": 1.0},
       "train": {"checkpoint_every": 120, "log_every": 60, "demo_steps": 20, "expert_labels": True}}


@pytest.mark.parametrize("collector", ["serial", "async"])
def test_visited_states_are_labelled_with_the_scripted_reach_action(tmp_path, collector):
    """120 training steps (one episode: no success in 120 steps of a random start): the demonstrations hold the 20
    scripted steps and then the 120 visited states, each with the action the scripted reach computes when the episode
    is replayed, action by action, in a fresh env from the same reset seed."""
    (tmp_path / "c.json").write_text(json.dumps(CFG))
    run = tmp_path / "run"
    assert hrl_main(["train-option", "reach", "--recipe", "paper", "--steps", "120", "--run-dir", str(run),
                     "--config", str(tmp_path / "c.json"), "--collector", collector]) == 0
    state = ckpt.load(ckpt.newest(run))
    demos, buf = state["demos"], state["buffer"]
    assert demos["size"] == 20 + 120 and buf["size"] == 20 + 120  # the demonstrations are in the replay buffer too
    labels, obs = demos["actions"][20:].numpy(), demos["obs"][20:].numpy()
    taken = buf["actions"][20:].numpy()
    np.testing.assert_array_equal(obs, buf["obs"][20:].numpy())  # the same states as the replay buffer's
    cfg = TrainConfig.from_dict(json.loads((run / "config.json").read_text())["train"])
    env = make_option_env(cfg)
    o, _ = env.reset(seed=episode_seed(cfg, 0))
    for t, a in enumerate(taken):
        np.testing.assert_allclose(o, obs[t], atol=1e-6)
        expect = np.clip(scripted_reach_action(env.unwrapped), -1.0, 1.0)
        np.testing.assert_allclose(labels[t], expect, atol=1e-6)
        o, *_ = env.step(a)
    env.close()
    assert np.abs(labels - taken).max() > 0.1  # the labels are not the actions taken


def test_expert_labels_need_the_reach_one_env_and_the_bc_term(tmp_path, capsys):
    with pytest.raises(UserError, match="option reach"):
        TrainConfig(option="place", expert_labels=True)
    with pytest.raises(UserError, match="num_envs 1"):
        TrainConfig(num_envs=2, expert_labels=True)
    cfg = dict(CFG, sac=dict(CFG["sac"], bc_weight=0.0))
    (tmp_path / "c.json").write_text(json.dumps(cfg))
    assert hrl_main(["train-option", "reach", "--recipe", "paper", "--steps", "60", "--run-dir", str(tmp_path / "r"),
                     "--config", str(tmp_path / "c.json")]) != 0
    assert "set sac bc_weight > 0" in capsys.readouterr().err
