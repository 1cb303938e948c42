"""Replay of failed starts (`envs.replay_starts`) on the real reach env: a failed episode's start comes back as
the start robosuite's reset gives for that episode's seed, a fresh start is robosuite's own, and a start that
meets Eq. 20 is not kept."""

from __future__ import annotations

import numpy as np
import pytest

import envs
from envs.replay_starts import ReplayFailedStarts
from hrl.errors import UserError
from hrl.train.config import TrainConfig
from hrl.train.sac_trainer import option_env_kwargs
from options import ScriptedReach


def _run_out(env, action=None) -> tuple[bool, bool]:
    """Step `env` with zero torques (or `action(obs)`) to the episode's end; (terminated, truncated)."""
    obs = env.last_obs
    while True:
        a = np.zeros(8, np.float32) if action is None else action(obs)
        obs, _, term, trunc, _ = env.step(a)
        if term or trunc:
            return term, trunc


def test_failed_start_is_replayed_as_robosuites_own_start() -> None:
    plain = envs.make("reach", seed=0, horizon=3)
    replay = ReplayFailedStarts(0.999)
    env = envs.make("reach", seed=0, horizon=3, start_state=replay)
    want_first, _ = plain.reset(seed=11)
    want_second, _ = plain.reset(seed=12)

    first, _ = env.reset(seed=11)
    np.testing.assert_array_equal(first, want_first)  # nothing kept yet: robosuite's start, bit for bit
    assert _run_out(env) == (False, True)  # three zero-torque steps cannot reach: cut at the horizon
    assert len(replay.failed) == 0  # kept at the next reset, when the outcome is known
    second, _ = env.reset(seed=12)
    assert replay.replays == 1 and len(replay.failed) == 0  # taken out while it is replayed
    assert np.abs(second - want_second).max() > 1e-3  # not seed 12's own start ...
    np.testing.assert_allclose(second, want_first, atol=1e-6)  # ... but seed 11's, restored
    _run_out(env)
    env.reset(seed=13)
    assert replay.replays == 2  # failed again: kept again, and replayed again


def test_start_that_meets_eq20_is_not_kept() -> None:
    replay = ReplayFailedStarts(0.999)
    env = envs.make("reach", seed=0, object="can", start_state=replay)
    env.reset(seed=21)
    reacher = ScriptedReach()
    reacher.bind(env)
    assert _run_out(env, reacher) == (True, False)
    env.reset(seed=22)
    assert replay.replays == 0 and len(replay.failed) == 0
    env.reset(seed=23)  # a reset before any step ends no episode: nothing kept
    assert len(replay.failed) == 0


def test_replay_failed_config_wraps_the_training_start() -> None:
    kw = option_env_kwargs(TrainConfig(option="reach", replay_failed=0.25, replay_capacity=7))
    producer = kw["start_state"]
    assert isinstance(producer, ReplayFailedStarts) and producer.p == 0.25 and producer.failed.maxlen == 7
    assert producer.inner is None
    assert "start_state" not in option_env_kwargs(TrainConfig(option="reach"))  # the default: robosuite's starts
    for bad in ({"replay_failed": 1.0}, {"replay_failed": -0.1}, {"replay_capacity": 0}):
        with pytest.raises(UserError, match="replay_"):
            TrainConfig(option="reach", **bad)


@pytest.mark.parametrize("collector", ["serial", "async"])
def test_training_counts_its_replayed_starts(tmp_path, collector) -> None:
    """Random warm-up actions never reach, so every 300-step episode is cut at the horizon and kept: of the two
    episodes after the first, each restarts a kept one with probability 0.9, drawn by the env's generator, the same
    draws under either collector."""
    from hrl.sac import SACConfig
    from hrl.train.config import TrainConfig
    from hrl.train.sac_trainer import Trainer

    cfg = TrainConfig(steps=700, checkpoint_every=700, log_every=100, replay_failed=0.9, collector=collector)
    tr = Trainer(cfg, SACConfig(learning_starts=10_000, batch_size=16, hidden=(16, 16), torch_threads=1),
                 tmp_path / collector)
    assert tr.train() == 0
    assert tr.episode == 2 and tr.recent_success.count(1.0) == 0
    assert tr.replays == 2
