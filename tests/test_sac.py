"""Tests of hrl.sac: hand-computed SAC losses, polyak, replay buffer, log-prob, NaN guard, learning, checkpoints."""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import io
import json
import math

import numpy as np
import pytest
import torch
from torch.distributions import Normal

from hrl.sac import (
    Actor,
    EnsembleQ,
    NonFiniteLossError,
    ReplayBatch,
    ReplayBuffer,
    SACAgent,
    SACConfig,
    polyak_update,
)

OBS, ACT = 6, 3


@pytest.fixture(autouse=True)
def one_torch_thread():
    """Tiny nets run fastest on one thread (and a busy 2-core box makes 2 threads 10x slower); restore after."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def tiny_cfg(**kw) -> SACConfig:
    base = dict(hidden=(32, 32), batch_size=8, buffer_size=64, learning_starts=0, normalize_obs=False, torch_threads=0)
    base.update(kw)
    return SACConfig(**base)


def make_batch(b: int = 4, seed: int = 0, **flags: list[float]) -> ReplayBatch:
    g = torch.Generator().manual_seed(seed)
    return ReplayBatch(
        obs=torch.randn(b, OBS, generator=g),
        actions=torch.rand(b, ACT, generator=g) * 2 - 1,
        rewards=torch.randn(b, generator=g),
        next_obs=torch.randn(b, OBS, generator=g),
        terminated=torch.tensor(flags.get("terminated", [0.0] * b)),
        truncated=torch.tensor(flags.get("truncated", [0.0] * b)),
    )


def plain_q(qf: EnsembleQ, obs: torch.Tensor, act: torch.Tensor) -> list[torch.Tensor]:
    """Each critic member as an ordinary MLP from the stacked weights: [(B,), (B,)]."""
    x = torch.cat([obs, act], -1)
    out = []
    for k in range(qf.n):
        h = x
        for i, (w, b) in enumerate(zip(qf.weights, qf.biases)):
            h = h @ w[k] + b[k]
            if i < len(qf.weights) - 1:
                if qf.layer_norm:  # per-sample standardization over the hidden units
                    h = (h - h.mean(-1, keepdim=True)) / torch.sqrt(h.var(-1, unbiased=False, keepdim=True) + 1e-5)
                h = torch.relu(h)
        out.append(h[:, 0])
    return out


def plain_sample(actor: Actor, obs: torch.Tensor, eps: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """tanh-Gaussian action and log-density with torch.distributions and the textbook correction, in float64."""
    mean, log_std = (t.double() for t in actor(obs))
    u = mean + log_std.exp() * eps.double()
    a = torch.tanh(u)
    logp = Normal(mean, log_std.exp()).log_prob(u).sum(-1) - torch.log(1 - a.pow(2)).sum(-1)
    return a, logp


# (a) critic target and losses by hand ------------------------------------------------------------
@pytest.mark.parametrize("dtype,rel", [("float32", 1e-4), ("bfloat16", 2e-2)])
def test_update_losses_match_hand_computation(dtype: str, rel: float):
    """The losses against a float32/float64 computation by hand; with bfloat16 products (8 bits of mantissa) to 2%."""
    cfg = tiny_cfg(init_alpha=0.3, gamma=0.9, reward_scale=2.0, update_dtype=dtype)
    agent = SACAgent(OBS, ACT, cfg)
    with torch.no_grad():  # make the target critics differ from the online ones
        for p in agent.qf_target.parameters():
            p.add_(0.05 * torch.randn(p.shape, generator=torch.Generator().manual_seed(1)))
    batch = make_batch(4, terminated=[0, 1, 0, 1], truncated=[0, 0, 1, 1])
    g = torch.Generator().manual_seed(0)
    g.set_state(agent.generator.get_state())  # update() draws eps for s' first, then for s
    eps_next, eps = torch.randn(4, ACT, generator=g), torch.randn(4, ACT, generator=g)
    with torch.no_grad():
        alpha = 0.3
        a_next, logp_next = plain_sample(agent.actor, batch.next_obs, eps_next)
        qt1, qt2 = plain_q(agent.qf_target, batch.next_obs, a_next.float())
        y = 2.0 * batch.rewards + 0.9 * (1 - batch.terminated) * (torch.minimum(qt1, qt2) - alpha * logp_next.float())
        q1, q2 = plain_q(agent.qf, batch.obs, batch.actions)
        a_pi, logp = plain_sample(agent.actor, batch.obs, eps)
        qp1, qp2 = plain_q(agent.qf, batch.obs, a_pi.float())
        expected = {
            "losses/qf1": float(0.5 * ((q1 - y) ** 2).mean()),
            "losses/qf2": float(0.5 * ((q2 - y) ** 2).mean()),
            "losses/actor": float((alpha * logp.float() - torch.minimum(qp1, qp2)).mean()),
            "losses/alpha": float(-(math.log(alpha) * (logp + (-ACT))).mean()),
            "charts/alpha": alpha,
            "charts/q_mean": float(torch.stack([q1, q2]).mean()),
            "charts/entropy": float(-logp.mean()),
        }
        # termination: no bootstrap at all; truncation alone: bootstraps like a plain step.
        assert torch.allclose(y[1], 2.0 * batch.rewards[1]) and torch.allclose(y[3], 2.0 * batch.rewards[3])
        assert not torch.allclose(y[2], 2.0 * batch.rewards[2])
    info = agent.update(batch)
    assert set(info) == set(expected)
    for k, v in expected.items():
        assert info[k] == pytest.approx(v, rel=rel, abs=rel / 10), k
    assert all(p.dtype == torch.float32 for p in [*agent.actor.parameters(), *agent.qf.parameters()])


def test_bfloat16_update_moves_the_weights_as_the_float32_one():
    """Ten updates from the same state and batches: the bfloat16 run's weight change points the float32 run's way
    (cosine > 0.99) and has its size (within 5%)."""
    runs = {}
    for dtype in ("float32", "bfloat16"):
        agent = SACAgent(OBS, ACT, tiny_cfg(hidden=(64, 64), batch_size=32, update_dtype=dtype))
        before = torch.cat([p.detach().flatten().clone() for p in agent.qf.parameters()])
        for i in range(10):
            agent.update(make_batch(32, seed=i))
        runs[dtype] = torch.cat([p.detach().flatten() for p in agent.qf.parameters()]) - before
    d32, d16 = runs["float32"], runs["bfloat16"]
    assert float(torch.nn.functional.cosine_similarity(d32, d16, dim=0)) > 0.99
    assert float(d16.norm() / d32.norm()) == pytest.approx(1.0, abs=0.05)


def test_terminated_ignores_next_state_and_truncated_bootstraps():
    agent = SACAgent(OBS, ACT, tiny_cfg())
    one = make_batch(1, terminated=[1.0])
    garbage = one._replace(next_obs=one.next_obs * 1e3 + 7.0)
    with torch.no_grad():
        q1, q2 = (float(q) for q in plain_q(agent.qf, one.obs, one.actions))
    r = float(one.rewards)
    for b in (one, garbage):
        info = copy.deepcopy(agent).update(b)
        assert info["losses/qf1"] == pytest.approx(0.5 * (q1 - r) ** 2, rel=1e-5)
        assert info["losses/qf2"] == pytest.approx(0.5 * (q2 - r) ** 2, rel=1e-5)
    plain = copy.deepcopy(agent).update(make_batch(1))
    truncated = copy.deepcopy(agent).update(make_batch(1, truncated=[1.0]))
    terminated = copy.deepcopy(agent).update(make_batch(1, terminated=[1.0]))
    assert truncated["losses/qf1"] == plain["losses/qf1"]
    assert truncated["losses/qf1"] != pytest.approx(terminated["losses/qf1"])


def test_policy_delay_steps_actor_every_other_update():
    agent = SACAgent(OBS, ACT, tiny_cfg(policy_delay=2))
    snap = lambda: [p.detach().clone() for p in agent.actor.parameters()]  # noqa: E731
    for i, moves in enumerate([True, False, True]):
        before = snap()
        agent.update(make_batch(8, seed=i))
        assert any(not torch.equal(a, b) for a, b in zip(before, snap())) == moves, i


# (b) polyak -----------------------------------------------------------------------------------------
def test_polyak_update_exact():
    online, target = EnsembleQ(OBS, ACT, (32, 32)), EnsembleQ(OBS, ACT, (32, 32))
    tau = 0.3
    expected = [tau * p + (1 - tau) * tp for p, tp in zip(online.parameters(), target.parameters())]
    polyak_update(online, target, tau)
    for e, tp in zip(expected, target.parameters()):
        assert torch.equal(tp, e)  # the same float ops in the same order: bit-exact


def test_agent_update_applies_polyak_after_critic_step():
    agent = SACAgent(OBS, ACT, tiny_cfg(tau=0.25))
    before = [p.detach().clone() for p in agent.qf_target.parameters()]
    agent.update(make_batch(8))
    for tb, p, tp in zip(before, agent.qf.parameters(), agent.qf_target.parameters()):
        torch.testing.assert_close(tp, 0.25 * p.detach() + 0.75 * tb, rtol=0, atol=1e-7)
        assert not tp.requires_grad


# (c) replay buffer ------------------------------------------------------------------------------------
def test_buffer_wraps_and_keeps_flags_apart():
    buf = ReplayBuffer(OBS, ACT, capacity=5)
    for start, n in ((0, 3), (3, 4)):  # 7 transitions into 5 slots
        ids = np.arange(start, start + n, dtype=np.float32)
        buf.add_batch(
            np.repeat(ids[:, None], OBS, 1), np.zeros((n, ACT)), ids, np.repeat(ids[:, None], OBS, 1) + 0.5,
            terminated=ids % 2 == 0, truncated=ids % 3 == 0,
        )  # fmt: skip
    assert (len(buf), buf.pos) == (5, 2)
    np.testing.assert_array_equal(buf.rewards, [5, 6, 2, 3, 4])  # 5 and 6 overwrote 0 and 1
    np.testing.assert_array_equal(buf.terminated, [False, True, True, False, True])
    np.testing.assert_array_equal(buf.truncated, [False, True, False, True, False])
    batch = buf.sample(16, np.random.default_rng(0))
    assert batch.obs.shape == (16, OBS) and batch.next_obs.shape == (16, OBS) and batch.actions.shape == (16, ACT)
    for t in (batch.rewards, batch.terminated, batch.truncated):
        assert t.shape == (16,)
    assert all(t.dtype == torch.float32 for t in batch if t is not None)  # horizon: None for one-step replay
    torch.testing.assert_close(batch.next_obs[:, 0], batch.rewards + 0.5)  # rows stay aligned
    torch.testing.assert_close(batch.terminated, (batch.rewards % 2 == 0).float())
    torch.testing.assert_close(batch.truncated, (batch.rewards % 3 == 0).float())

    other = ReplayBuffer(OBS, ACT, capacity=5)
    other.load_state_dict(buf.state_dict())
    assert (len(other), other.pos) == (5, 2)
    np.testing.assert_array_equal(other.obs, buf.obs)
    other.add(np.ones(OBS), np.ones(ACT), 9.0, np.ones(OBS), True, False)
    assert other.rewards[2] == 9.0 and other.terminated[2] and not other.truncated[2]
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(OBS, ACT, capacity=6).load_state_dict(buf.state_dict())


# (d) tanh-Gaussian log-prob --------------------------------------------------------------------------
def test_actor_log_prob_matches_independent_density():
    actor = Actor(OBS, ACT, (32, 32))
    obs = torch.randn(64, OBS, generator=torch.Generator().manual_seed(3)) * 3
    a, logp = actor.sample(obs, torch.Generator().manual_seed(4))
    eps = torch.randn(64, ACT, generator=torch.Generator().manual_seed(4))
    a_ref, logp_ref = plain_sample(actor, obs, eps)
    torch.testing.assert_close(a.double(), a_ref, rtol=0, atol=1e-6)
    torch.testing.assert_close(logp.double(), logp_ref, rtol=1e-4, atol=1e-4)
    with torch.no_grad():
        mean, log_std = actor(obs)
    assert float(log_std.min()) >= -5.0 and float(log_std.max()) <= 2.0
    torch.testing.assert_close(actor.deterministic(obs), torch.tanh(mean))


# (e) NaN guard ---------------------------------------------------------------------------------------
def test_nan_reward_raises_before_any_step():
    agent = SACAgent(OBS, ACT, tiny_cfg())
    batch = make_batch(4)
    batch.rewards[2] = float("nan")
    before = copy.deepcopy(agent.state_dict())
    with pytest.raises(NonFiniteLossError, match="losses/qf1"):
        agent.update(batch)
    after = agent.state_dict()
    for name in ("actor", "qf", "qf_target"):
        for k, v in before[name].items():
            assert torch.equal(v, after[name][k]), (name, k)
    assert after["num_updates"] == 0 and torch.equal(before["log_alpha"], after["log_alpha"])


# (f) learning ----------------------------------------------------------------------------------------
def test_sac_learns_one_step_toy_problem():
    """Bandit-like 1-step task: reward = -||a - a*||^2, every transition terminal."""
    cfg = tiny_cfg(batch_size=64, buffer_size=5000, actor_lr=1e-2, critic_lr=1e-2, alpha_lr=3e-3, init_alpha=0.1)
    agent, buf, rng = SACAgent(4, 2, cfg), ReplayBuffer(4, 2, cfg.buffer_size), np.random.default_rng(0)
    target = np.array([0.6, -0.4], dtype=np.float32)
    probe = rng.normal(size=(256, 4)).astype(np.float32)

    def score() -> float:  # mean reward of the deterministic policy
        return float(-((agent.act(probe, deterministic=True) - target) ** 2).sum(1).mean())

    start = score()
    for step in range(300):
        obs = rng.normal(size=(8, 4)).astype(np.float32)
        act = agent.random_act(8, rng) if step < 20 else agent.act(obs)
        rew = -((act - target) ** 2).sum(1)
        buf.add_batch(obs, act, rew, obs, terminated=np.ones(8, bool), truncated=np.zeros(8, bool))
        agent.update(buf.sample(cfg.batch_size, rng))
    end = score()
    assert end > -0.03 and end - start > 0.2, (start, end)  # seen: -0.77 -> -0.003 (seeds 0-2: <= -0.38 -> > -0.007)


# (g) checkpoints, acting, config ------------------------------------------------------------------------
def test_state_dict_round_trip_gives_identical_actions_and_updates():
    cfg = tiny_cfg(normalize_obs=True)
    agent = SACAgent(OBS, ACT, cfg)
    rng = np.random.default_rng(0)
    agent.update_obs_stats(rng.normal(2.0, 3.0, size=(100, OBS)))
    for s in range(3):
        agent.update(make_batch(8, seed=s))
    f = io.BytesIO()
    torch.save(agent.state_dict(), f)
    f.seek(0)
    clone = SACAgent.from_state_dict(torch.load(f))  # default weights_only=True must accept it
    obs = rng.normal(size=(5, OBS)).astype(np.float32)
    np.testing.assert_array_equal(agent.act(obs, deterministic=True), clone.act(obs, deterministic=True))
    np.testing.assert_array_equal(agent.act(obs), clone.act(obs))  # noise generator restored too
    assert agent.update(make_batch(8, seed=9)) == clone.update(make_batch(8, seed=9))  # optimizers restored


def test_obs_normalizer_matches_numpy_statistics():
    agent = SACAgent(OBS, ACT, tiny_cfg(normalize_obs=True))
    data = np.random.default_rng(1).normal(3.0, 2.0, size=(300, OBS)).astype(np.float32)
    for chunk in np.split(data, [7, 100, 101]):
        agent.update_obs_stats(chunk)
    np.testing.assert_allclose(agent.obs_rms.mean.numpy(), data.mean(0, dtype=np.float64), rtol=1e-10)
    np.testing.assert_allclose(agent.obs_rms.var.numpy(), data.var(0, dtype=np.float64), rtol=1e-10)
    z = agent.normalize(torch.as_tensor(data, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(z.mean(0), 0.0, atol=1e-5)
    np.testing.assert_allclose(z.std(0), 1.0, atol=1e-4)


def test_act_shapes_bounds_and_policy_fn():
    agent = SACAgent(OBS, ACT, tiny_cfg())
    obs = np.random.default_rng(0).normal(size=(7, OBS)) * 100
    a = agent.act(obs)
    assert a.shape == (7, ACT) and a.dtype == np.float32 and np.all(np.abs(a) <= 1)
    assert agent.act(obs[0]).shape == (ACT,)
    pi = agent.policy_fn()
    # deterministic by default: tanh of the mean half of the actor's output on the normalized observation
    import torch

    with torch.no_grad():
        x = torch.as_tensor(obs[:1], dtype=torch.float32)
        mean = agent.actor.net(x)[0, :ACT]  # tiny_cfg: normalize_obs=False
    np.testing.assert_allclose(pi(obs[0]), torch.tanh(mean).numpy(), rtol=1e-6, atol=1e-6)
    assert not np.allclose(agent.act(obs[:1])[0], pi(obs[0]))  # the stochastic action is a sample


def test_config_round_trips_and_rejects_unknown_keys(tmp_path):
    cfg = SACConfig(hidden=(64, 64), updates_per_step=0.5, target_entropy=-4.0)
    assert SACConfig.from_dict(cfg.to_dict()) == cfg
    path = tmp_path / "sac.json"
    cfg.save(path)
    assert SACConfig.load(path) == cfg and json.loads(path.read_text())["hidden"] == [64, 64]
    with pytest.raises(ValueError, match="bogus"):
        SACConfig.from_dict({"gamma": 0.9, "bogus": 1})
    with pytest.raises(ValueError, match="tau"):
        SACConfig(tau=0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.gamma = 0.5  # type: ignore[misc]


@pytest.mark.parametrize("utd, every, expected", [(1.0, 1, 10), (0.5, 1, 5), (2.0, 1, 20), (0.5, 4, 4), (2.0, 5, 20)])
def test_updates_due_schedule(utd: float, every: int, expected: int):
    cfg = SACConfig(learning_starts=100, updates_per_step=utd, update_every=every)
    per_step = [cfg.updates_due(s - 1, s) for s in range(1, 111)]
    assert sum(per_step[:100]) == 0 and sum(per_step) == expected
    assert all(n == 0 for s, n in zip(range(1, 111), per_step) if (s - 100) % every)  # only at chunk ends
    assert cfg.updates_due(0, 110) == expected  # vector envs may jump several steps


def test_bc_term_pulls_the_policy_toward_demonstrated_actions():
    import numpy as np

    from hrl.sac import ReplayBuffer, SACAgent, SACConfig

    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    cfg = SACConfig(hidden=(32, 32), batch_size=64, bc_weight=10.0, learning_starts=0, torch_threads=1)
    agent = SACAgent(4, 2, cfg)
    obs = rng.normal(size=(256, 4)).astype(np.float32)
    demo_act = np.tile(np.array([[0.5, -0.5]], dtype=np.float32), (256, 1))
    buf, demos = ReplayBuffer(4, 2, 256), ReplayBuffer(4, 2, 256)
    for b in (buf, demos):
        b.add_batch(obs, demo_act, np.zeros(256), obs, np.zeros(256), np.zeros(256))
    before = np.abs(agent.act(obs, deterministic=True) - demo_act).mean()
    for _ in range(200):
        out = agent.update(buf.sample(64, rng), demos.sample(64, rng))
    after = np.abs(agent.act(obs, deterministic=True) - demo_act).mean()
    assert "losses/bc" in out and after < 0.15 and after < before / 3


# ---------------------------------------------------------------- n-step returns (hrl.sac.nstep)
def _windows(n: int, gamma: float, rewards: list[float], terminated: bool, truncated: bool) -> list[tuple]:
    from hrl.sac.nstep import NStepWindow

    out: list[tuple] = []
    w = NStepWindow(n, gamma, lambda o, a, r, nx, te, tr, horizon: out.append(
        (int(o[0, 0]), float(r[0]), int(nx[0, 0]), bool(te[0]), bool(tr[0]), int(horizon[0]))))
    last = len(rewards) - 1
    for t, r in enumerate(rewards):  # the state s_t is the number t; the true next state of step t is t + 1
        w.add(np.array([t]), np.zeros(1), r, np.array([t + 1]), terminated and t == last, truncated and t == last)
    return out


def test_n_step_windows_against_hand_computed_returns():
    """n = 3, gamma = 0.5, rewards 1, 2, 3, 4, the episode ending on the fourth step. Each row: (s_t, R, s_{t+m},
    terminated, truncated, m). A termination cuts every open window and stops its bootstrap; a time-limit
    truncation cuts them too but keeps the bootstrap from the true last state."""
    assert _windows(3, 0.5, [1, 2, 3, 4], terminated=True, truncated=False) == [
        (0, 1 + 0.5 * 2 + 0.25 * 3, 3, False, False, 3),
        (1, 2 + 0.5 * 3 + 0.25 * 4, 4, True, False, 3),
        (2, 3 + 0.5 * 4, 4, True, False, 2),
        (3, 4.0, 4, True, False, 1)]
    assert _windows(3, 0.5, [1, 2, 3, 4], terminated=False, truncated=True)[1:] == [
        (1, 4.5, 4, False, True, 3), (2, 5.0, 4, False, True, 2), (3, 4.0, 4, False, True, 1)]
    assert _windows(1, 0.5, [1, 2], terminated=True, truncated=False) == [(0, 1.0, 1, False, False, 1),
                                                                            (1, 2.0, 2, True, False, 1)]


def test_n_step_target_is_the_one_step_target_with_gamma_to_the_m():
    """An update on m-step transitions equals the update of an agent whose gamma is gamma^m on the same batch without
    horizons (to float32 rounding of gamma^m); with m = 1 everywhere it equals the plain one-step update bit for bit."""
    for m, gamma in ((1, 0.99), (3, 0.9)):
        a, b = SACAgent(OBS, ACT, tiny_cfg(gamma=gamma)), SACAgent(OBS, ACT, tiny_cfg(gamma=gamma**m))
        batch = make_batch(8, seed=3, terminated=[0, 1, 0, 0, 1, 0, 0, 0])
        la = a.update(batch._replace(horizon=torch.full((8,), float(m))))
        lb = b.update(batch)
        if m == 1:
            assert la == lb
        else:
            assert la.keys() == lb.keys() and all(math.isclose(la[k], lb[k], rel_tol=1e-6) for k in la), (la, lb)


def test_n_step_training_stores_the_discounted_sums_of_the_one_step_stream(tmp_path):
    """On the real reach env, before learning starts (random actions from the same seed): the n = 3 run's stored
    rewards are the gamma-discounted sums of the n = 1 run's, window by window, cut at each episode's end."""
    from hrl.train.config import TrainConfig
    from hrl.train.sac_trainer import Trainer

    runs = {}
    for n in (1, 3):
        cfg = TrainConfig(steps=320, checkpoint_every=10**6, log_every=10**6)
        tr = Trainer(cfg, tiny_cfg(n_step=n, learning_starts=10**6, gamma=0.9, buffer_size=1000), tmp_path / f"n{n}")
        assert tr.train() == 0
        runs[n] = tr.buffer
    one, three = runs[1], runs[3]
    ends = np.flatnonzero(one.terminated[:320] | one.truncated[:320])
    assert len(ends) >= 1  # 320 steps hold at least one 300-step episode end
    assert len(three) == 320 - (2 if ends[-1] != 319 else 0)  # the last window still open holds two steps back
    for t in range(len(three)):
        end = ends[ends >= t][0] if (ends >= t).any() else None
        m = 3 if end is None else min(3, end - t + 1)
        assert three.horizon[t] == m
        np.testing.assert_allclose(three.rewards[t], sum(0.9**k * one.rewards[t + k] for k in range(m)), rtol=1e-6)
        np.testing.assert_array_equal(three.next_obs[t], one.next_obs[t + m - 1])
        assert three.terminated[t] == one.terminated[t + m - 1]
    assert one.horizon[:320].max() == 1


def test_auto_update_dtype_is_bfloat16_only_on_a_cpu_with_native_bfloat16_products(monkeypatch):
    """"auto" follows the CPU's flags (AVX512-BF16 or AMX: bfloat16; plain AVX2/AVX512: float32); an explicit dtype
    is kept; the agent runs its update under the resolved one."""
    from hrl.sac import config as sac_config

    monkeypatch.setattr(sac_config, "cpu_flags", lambda: frozenset({"avx2", "avx512f", "avx512_bf16"}))
    assert sac_config.resolve_update_dtype("auto") == "bfloat16"
    assert SACAgent(OBS, ACT, tiny_cfg(update_dtype="auto")).update_dtype == "bfloat16"
    monkeypatch.setattr(sac_config, "cpu_flags", lambda: frozenset({"avx2", "avx512f"}))
    assert sac_config.resolve_update_dtype("auto") == "float32"
    agent = SACAgent(OBS, ACT, tiny_cfg(update_dtype="auto"))
    assert agent.update_dtype == "float32" and isinstance(agent._precision(), contextlib.nullcontext)
    assert sac_config.resolve_update_dtype("bfloat16") == "bfloat16"
    assert sac_config.resolve_update_dtype("float32") == "float32"
