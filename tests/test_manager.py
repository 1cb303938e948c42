"""The learned manager: categorical distribution, option-level VecEnv, PPO on a fake env, perturbations, resume."""

from __future__ import annotations

import dataclasses
import json
from typing import Any, Mapping, Optional

import gymnasium as gym
import numpy as np
import pytest
import torch
from tensordict import TensorDict

from envs.layout import P_EE, P_PICK
from hrl.episode import run_episode
from hrl.managers.categorical import MASK_KEY, MASKED_LOGIT, CategoricalDistribution, MaskedMLPModel, apply_mask
from hrl.managers.learned import LearnedManager, latest_checkpoint
from hrl.train.manager_ppo import ManagerRunner, TrainManagerConfig, manager_metadata, rsl_rl_config, train_manager
from hrl.managers.option_env import POLICY_KEY, ManagerEnv, ManagerEnvConfig, OptionVecEnv, manager_obs_dim
from hrl.perturb import FORMS, Perturbation, apply_perturbations, parse_perturb, parse_perturbs
from options.base import Option, Reason

# ----------------------------------------------------------------------------------------------- fake env
#: The fake task: options must run in this order (not 0, 1, 2, so index order is no hint).
SEQUENCE = (2, 0, 1)
OPTION_STEPS = 3  # control steps each fake option takes


class FakeSeqEnv(gym.Env):
    """Succeeds ("placed") once the options of SEQUENCE have each run to their end, in order.

    The action is the id of the option acting. A step by the option due next advances its progress; after
    OPTION_STEPS of them the stage moves on. A step by any other option resets the stage to 0.
    The observation (4,) is nearly constant: the manager must tell the stage from its last option and reason.
    """

    observation_space = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
    action_space = gym.spaces.Box(-1.0, 10.0, (1,), np.float32)

    def __init__(self, horizon: int = 60) -> None:
        self.horizon = horizon
        self.stage = self.progress = self.t = 0

    def _obs(self) -> np.ndarray:
        return np.array([1.0, self.t / self.horizon, 0.0, 0.0], dtype=np.float32)

    def _info(self, **kw: Any) -> dict[str, Any]:
        return dict(object="fake", target_bin=0, object_held=False, object_placed=self.stage == len(SEQUENCE), **kw)

    def object_placed(self) -> bool:
        return self.stage == len(SEQUENCE)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        self.stage = self.progress = self.t = 0
        return self._obs(), self._info()

    def step(self, action):
        k = int(action[0])
        self.t += 1
        advanced = wrong = False
        if k == SEQUENCE[self.stage]:
            self.progress += 1
            if self.progress == OPTION_STEPS:
                self.stage, self.progress, advanced = self.stage + 1, 0, True
        else:
            self.stage, self.progress, wrong = 0, 0, True
        terminated = self.stage == len(SEQUENCE)
        truncated = not terminated and self.t >= self.horizon
        return self._obs(), 0.0, terminated, truncated, self._info(advanced=advanced, wrong=wrong)


class FakeOption(Option):
    """Acts with its id; succeeds when its stage is done, fails at once when it was not its turn."""

    budget = 10

    def __init__(self, k: int, startable: bool = True) -> None:
        self.k, self.name, self.startable = k, f"opt{k}", startable

    def can_start(self, obs: np.ndarray, info: Mapping[str, Any]) -> bool:
        return self.startable

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.array([self.k], dtype=np.float32)

    def termination(self, obs: np.ndarray, info: Mapping[str, Any]) -> Optional[Reason]:
        if info.get("wrong"):
            return Reason.FAILED
        return Reason.SUCCESS if info.get("advanced") else None


def fake_copy(i: int, startable=(True, True, True)):
    return FakeSeqEnv(), [FakeOption(k, s) for k, s in enumerate(startable)]


def greedy_success(manager, episodes: int = 10) -> float:
    env, options = fake_copy(0)
    hits = [run_episode(env, manager, options, seed=s, max_decisions=8).object_placed for s in range(episodes)]
    return float(np.mean(hits))


# -------------------------------------------------------------------------------- categorical distribution
def test_categorical_matches_torch_log_prob_entropy_and_kl():
    torch.manual_seed(0)
    d = CategoricalDistribution(1, num_options=5)
    logits, other = torch.randn(7, 5), torch.randn(7, 5)
    d.update(logits)
    ref = torch.distributions.Categorical(logits=logits)
    a = torch.tensor([[0.0], [1.0], [4.0], [2.0], [3.0], [1.0], [0.0]])
    assert a.shape == (7, 1) and d.sample().shape == (7, 1) and d.sample().dtype == torch.float32
    torch.testing.assert_close(d.log_prob(a), ref.log_prob(a[:, 0].long()))
    torch.testing.assert_close(d.entropy, ref.entropy())
    torch.testing.assert_close(d.deterministic_output(logits), logits.argmax(-1, keepdim=True).float())
    old = d.params
    d.update(other)
    kl = d.kl_divergence(old, d.params)
    torch.testing.assert_close(kl, torch.distributions.kl_divergence(ref, torch.distributions.Categorical(logits=other)))
    assert d.input_dim == 5 and d.std.shape == (7, 1)


def test_masked_options_get_zero_probability_and_finite_gradients():
    logits = torch.zeros(3, 4, requires_grad=True)
    mask = torch.tensor([[True, False, True, False], [False, False, False, True], [False, False, False, False]])
    d = CategoricalDistribution(1, num_options=4)
    d.update(apply_mask(logits, mask))
    p = d.probs
    assert torch.all(p[0, [1, 3]] == 0) and torch.allclose(p[0, [0, 2]], torch.tensor([0.5, 0.5]))
    assert p[1, 3] == 1.0 and torch.all(p[1, :3] == 0)
    torch.testing.assert_close(p[2], torch.full((4,), 0.25))  # nothing can start: left unmasked
    samples = torch.cat([d.sample() for _ in range(200)], dim=1)
    assert set(samples[0].tolist()) <= {0.0, 2.0} and set(samples[1].tolist()) == {3.0}
    (d.entropy.sum() + d.log_prob(torch.tensor([[0.0], [3.0], [1.0]])).sum()).backward()
    assert torch.isfinite(logits.grad).all() and torch.isfinite(d.entropy).all()
    assert apply_mask(torch.zeros(1, 2), torch.tensor([[True, False]]))[0, 1] == MASKED_LOGIT


def test_masked_model_greedy_output_respects_the_mask():
    obs = TensorDict({POLICY_KEY: torch.randn(6, 3), MASK_KEY: torch.tensor([[False, True, True]] * 6)}, batch_size=[6])
    model = MaskedMLPModel(obs, {"actor": [POLICY_KEY]}, "actor", 1, hidden_dims=[8],
                           distribution_cfg={"class_name": "hrl.managers.categorical:CategoricalDistribution",
                                             "num_options": 3})
    torch.nn.init.constant_(model.mlp[-1].bias, 0.0)
    model.mlp[-1].bias.data[0] = 100.0  # option 0 would win, but it is masked
    assert torch.all(model(obs) != 0.0)
    assert torch.all(model(obs, stochastic_output=True) != 0.0)


# --------------------------------------------------------------------------------------- option-level env
def test_option_env_follows_the_vec_env_contract():
    n, cfg = 4, ManagerEnvConfig(max_decisions=3, mask_invalid=False, step_cost=0.01, decision_cost=0.1)
    vec = OptionVecEnv([ManagerEnv(*fake_copy(i), cfg) for i in range(n)], seed=0)
    obs = vec.get_observations()
    assert vec.num_actions == 1 and vec.num_options == 3 and vec.max_episode_length == 3
    assert obs.batch_size == torch.Size([n]) and MASK_KEY not in obs.keys()
    assert obs[POLICY_KEY].shape == (n, manager_obs_dim(4, 3)) == (n, 4 + 4 + 4 + 1)
    assert obs[POLICY_KEY].dtype == torch.float32
    assert torch.all(obs[POLICY_KEY][:, 4 + 3] == 1) and torch.all(obs[POLICY_KEY][:, 8 + 3] == 1)  # "none" slots

    right = lambda k: torch.full((n, 1), float(k))  # noqa: E731
    obs, rew, dones, extras = vec.step(right(SEQUENCE[0]))
    assert rew.shape == (n,) and rew.dtype == torch.float32 and dones.shape == (n,) and dones.dtype == torch.bool
    assert extras["time_outs"].shape == (n,) and extras["time_outs"].dtype == torch.bool
    torch.testing.assert_close(rew, torch.full((n,), -0.01 * OPTION_STEPS - 0.1))  # 3 steps at 0.01, one decision
    assert not dones.any() and torch.all(obs[POLICY_KEY][:, 4 + SEQUENCE[0]] == 1)
    assert torch.all(obs[POLICY_KEY][:, 8 + 0] == 1)  # last reason: success
    vec.step(right(SEQUENCE[1]))
    obs, rew, dones, extras = vec.step(right(SEQUENCE[2]))  # placed on decision 3 = max_decisions: terminal wins
    torch.testing.assert_close(rew, torch.full((n,), 1.0 - 0.01 * OPTION_STEPS - 0.1))
    assert dones.all() and not extras["time_outs"].any()
    assert extras["log"]["Manager/placed"].tolist() == [1.0] * n
    assert torch.all(obs[POLICY_KEY][:, 4 + 3] == 1) and torch.all(vec.episode_length_buf == 0)  # auto-reset

    for _ in range(3):  # wrong option three times: time-out after max_decisions
        obs, rew, dones, extras = vec.step(right(SEQUENCE[1]))
    torch.testing.assert_close(rew, torch.full((n,), -0.01 - 0.1))  # fails after 1 step
    assert dones.all() and extras["time_outs"].all() and extras["log"]["Manager/placed"].tolist() == [0.0] * n


def test_invalid_choice_fails_at_once_or_is_masked():
    cfg = ManagerEnvConfig(mask_invalid=False, invalid_penalty=0.05, decision_cost=0.01)
    vec = OptionVecEnv([ManagerEnv(*fake_copy(i, (True, False, True)), cfg) for i in range(2)])
    obs, rew, dones, _ = vec.step(torch.ones(2, 1))  # option 1 cannot start
    torch.testing.assert_close(rew, torch.full((2,), -0.05 - 0.01))  # no step taken
    assert torch.all(obs[POLICY_KEY][:, 4 + 1] == 1) and torch.all(obs[POLICY_KEY][:, 8 + 2] == 1)  # opt1, failed
    assert all(c.steps == 0 for c in vec.copies)

    masked = OptionVecEnv([ManagerEnv(*fake_copy(i, (True, False, True)), ManagerEnvConfig()) for i in range(2)])
    m = masked.get_observations()[MASK_KEY]
    assert m.dtype == torch.bool and m.tolist() == [[True, False, True]] * 2


# ------------------------------------------------------------------------------------- PPO learns the order
def test_ppo_learns_the_option_sequence(tmp_path):
    cfg = TrainManagerConfig(
        iterations=20, num_envs=8, num_steps_per_env=16, hidden_dims=(32, 32), seed=1, run_dir=str(tmp_path / "run"),
        env=ManagerEnvConfig(mask_invalid=False, max_decisions=8), num_mini_batches=4, learning_rate=3e-3,
        save_interval=10, progress=False,
    )
    # before training: the greedy policy of a fresh network does not know the order
    vec = OptionVecEnv([ManagerEnv(*fake_copy(i), cfg.env) for i in range(2)])
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(cfg.seed)
        runner = ManagerRunner(vec, rsl_rl_config(cfg, 3), str(tmp_path / "untrained"), "cpu", manager_metadata(cfg, vec))
    before = greedy_success(LearnedManager.from_policy(runner.alg.get_policy(), runner.meta))
    assert before < 0.5

    res = train_manager(cfg, make_copy=fake_copy)
    assert res.checkpoint == tmp_path / "run" / "model_19.pt" and res.iterations == 20
    manager = LearnedManager(res.checkpoint, option_names=["opt0", "opt1", "opt2"])
    assert greedy_success(manager) > 0.9
    env, options = fake_copy(0)
    ep = run_episode(env, manager, options, seed=0)
    assert [r.option for r in ep.options] == [f"opt{k}" for k in SEQUENCE]
    assert res.placed_rate > 0.5  # the stochastic training policy, last 100 episodes

    saved = json.loads((tmp_path / "run" / "config.json").read_text())
    assert saved["train"]["iterations"] == 20 and saved["rsl_rl"]["actor"]["distribution_cfg"]["num_options"] == 3
    assert list((tmp_path / "run").glob("events.out.tfevents.*")), "TensorBoard events"
    assert not list((tmp_path / "run").glob(".*.tmp")), "atomic saves leave no temp files"


def test_resume_continues_from_the_newest_checkpoint(tmp_path):
    cfg = TrainManagerConfig(iterations=2, num_envs=2, num_steps_per_env=4, hidden_dims=(8,), run_dir=str(tmp_path),
                             env=ManagerEnvConfig(mask_invalid=True), progress=False)
    train_manager(cfg, make_copy=fake_copy)
    with pytest.raises(ValueError, match="--resume"):
        train_manager(cfg, make_copy=fake_copy)
    res = train_manager(dataclasses.replace(cfg, resume=True), make_copy=fake_copy)
    assert latest_checkpoint(tmp_path) == tmp_path / "model_3.pt" == res.checkpoint and res.iterations == 4
    assert json.loads((tmp_path / "config.json").read_text())["start_iteration"] == 2
    m = LearnedManager(tmp_path)  # a run folder means its newest checkpoint
    assert m.mask_invalid and m.checkpoint == tmp_path / "model_3.pt"
    with pytest.raises(ValueError, match="trained over options"):
        LearnedManager(tmp_path, option_names=["reach", "grasp", "place"])
    with pytest.raises(FileNotFoundError, match="hrl train-manager"):
        LearnedManager(tmp_path / "nope.pt")
    with pytest.raises(FileNotFoundError, match="--resume"):
        train_manager(TrainManagerConfig(run_dir=str(tmp_path / "empty"), resume=True), make_copy=fake_copy)


# ------------------------------------------------------------------------------------------ perturbations
@pytest.mark.parametrize("bad", ["drop", "drop:", "drop:x", "drop:1.5", "miss:-0.1", "fall:0.2", "drop:nan", ""])
def test_bad_perturb_values_name_the_valid_forms(bad):
    with pytest.raises(ValueError) as e:
        parse_perturb(bad)
    assert FORMS in str(e.value) and "drop:P" in str(e.value)


def test_perturb_parsing():
    assert parse_perturb("drop:0.3") == Perturbation("drop", 0.3)
    assert parse_perturbs(["miss:1", "drop:0"]) == (Perturbation("miss", 1.0), Perturbation("drop", 0.0))
    assert str(parse_perturb("miss:0.25")) == "miss:0.25"
    with pytest.raises(ValueError, match="twice"):
        parse_perturbs(["drop:0.1", "drop:0.2"])


def test_drop_with_p1_drops_the_object_in_a_real_episode(pick_can):
    from hrl.managers import FixedManager
    from hrl.stack import build_options

    env, options = apply_perturbations(pick_can, build_options(), [parse_perturb("drop:1")])
    res = run_episode(env, FixedManager(), options, seed=0)
    assert [r.option for r in res.options] == ["reach", "grasp", "place"], res.timeline()
    assert res.grasp and res.dropped and not res.object_placed, res.timeline()
    assert res.options[-1].reason is Reason.FAILED and res.options[-1].steps <= 60
    assert not pick_can.object_held()


def test_miss_with_p1_cuts_the_first_reach_short(pick_can):
    from hrl.managers import FixedManager
    from hrl.stack import build_options

    env, options = apply_perturbations(pick_can, build_options(), [parse_perturb("miss:1")])
    _, info = env.reset(seed=0)
    d = info["perturbation"]["miss_within"]
    res = run_episode(env, FixedManager(), options, seed=0)
    reach = res.options[0]
    gap = np.linalg.norm(reach.obs[P_EE] - reach.obs[P_PICK])
    assert reach.reason is Reason.SUCCESS and not reach.info["reach_eq20"] and gap < d, (gap, d)


def _result(option: str, reason: Reason) -> Any:
    from options.runner import OptionResult

    return OptionResult(option, reason, 1, 0.0, np.zeros(52, np.float32), {}, False, False)


def test_retry_manager_goes_back_to_reach_after_a_failure_and_releases_a_lucky_drop():
    from hrl.managers import RetryManager

    names = ("reach", "grasp", "place", "release")

    def can(*flags: bool) -> dict[str, bool]:
        return dict(zip(names, flags))

    m, obs, every = RetryManager(), np.zeros(52, np.float32), can(True, True, True, True)
    ok, fail = Reason.SUCCESS, Reason.FAILED
    assert m.choose(obs, {}, every, []) == "reach"
    assert m.choose(obs, {}, every, [_result("reach", ok)]) == "grasp"
    assert m.choose(obs, {}, every, [_result("reach", ok), _result("grasp", ok)]) == "place"
    assert m.choose(obs, {}, every, [_result("reach", ok), _result("grasp", ok), _result("place", fail)]) == "reach"
    assert m.choose(obs, {}, every, [_result("reach", Reason.TIMEOUT)]) == "reach"
    dropped_in_bin = {"object_placed": True}
    assert m.choose(obs, dropped_in_bin, every, [_result("place", fail)]) == "release"
    assert m.choose(obs, dropped_in_bin, every, [_result("place", fail), _result("release", ok)]) is None
    # the hand already at P_pick (reach cannot start): straight to the grasp; neither can start: stop
    assert m.choose(obs, {}, can(False, True, True, True), [_result("grasp", fail)]) == "grasp"
    assert m.choose(obs, {}, can(False, False, True, True), [_result("grasp", fail)]) is None


def test_reach_cannot_start_where_eq20_already_holds():
    """Reach's termination set (Eq. 20) is outside its initiation set: started there it would end at
    once, and a learned manager over the trained options chose it again and again (cereal, drop:0.3)."""
    from envs.layout import P_EE, P_PICK
    from options import ReachOption

    obs = np.zeros(52, np.float32)
    obs[P_PICK] = [0.1, -0.25, 0.85]
    obs[P_EE] = obs[P_PICK] + np.array([0.0, 0.0, 0.05], np.float32)
    assert ReachOption().can_start(obs, {})
    obs[P_EE] = obs[P_PICK] + np.array([0.005, -0.005, 0.01], np.float32)  # inside Eq. 20
    assert not ReachOption().can_start(obs, {})


def test_retry_manager_recovers_a_dropped_can_in_a_real_episode(pick_can):
    from hrl.managers import RetryManager
    from hrl.stack import build_options

    env, options = apply_perturbations(pick_can, build_options(), [parse_perturb("drop:1")])
    res = run_episode(env, RetryManager(), options, seed=0, max_decisions=10)
    names = [r.option for r in res.options]
    assert names[:3] == ["reach", "grasp", "place"] and res.dropped, res.timeline()
    assert len(names) > 3, res.timeline()  # it did not stop at the failed place


# ------------------------------------------------------------------------- training that does not collapse
def test_categorical_kl_against_a_hand_computed_value():
    d = CategoricalDistribution(1, num_options=2)
    d.update(torch.log(torch.tensor([[0.5, 0.5]])))
    old = d.params
    d.update(torch.log(torch.tensor([[0.9, 0.1]])))
    # 0.5 ln(0.5/0.9) + 0.5 ln(0.5/0.1) = 0.5 (-0.5877867) + 0.5 (1.6094379)
    torch.testing.assert_close(d.kl_divergence(old, d.params), torch.tensor([0.5108256]))


def _tiny(tmp_path, **kw):
    base = dict(iterations=2, num_envs=2, num_steps_per_env=8, hidden_dims=(16,), run_dir=str(tmp_path),
                env=ManagerEnvConfig(mask_invalid=False, max_decisions=8), num_learning_epochs=1, num_mini_batches=2,
                learning_rate=1e-3, eval_every=0, progress=False)
    return TrainManagerConfig(**dict(base, **kw))


def _saved_lr_and_adam_step(path):
    opt = torch.load(path, weights_only=True)["optimizer_state_dict"]
    return opt["param_groups"][0]["lr"], int(next(iter(opt["state"].values()))["step"])


def test_the_adaptive_schedule_follows_the_kl_and_resume_keeps_it(tmp_path):
    """rsl-rl's adaptive schedule divides the learning rate by 1.5 when a mini-batch's KL from the rollout policy is
    above twice the target and multiplies it by 1.5 below half of it; two mini-batches per iteration here, so two
    Adam steps. A resumed run goes on from the rate and the Adam state it had reached: after four iterations under a
    tiny target the rate is at most 1e-3 / 1.5^4, and one more iteration keeps lowering it (restarted, it would be at
    least 1e-3 / 1.5^2 after one iteration, and Adam at step 2)."""
    high = train_manager(_tiny(tmp_path / "high", desired_kl=1e-9, iterations=4), make_copy=fake_copy)
    lr, step = _saved_lr_and_adam_step(high.checkpoint)
    assert step == 8 and lr <= 1e-3 / 1.5 ** 4 + 1e-12
    low = train_manager(_tiny(tmp_path / "low", desired_kl=10.0), make_copy=fake_copy)
    assert _saved_lr_and_adam_step(low.checkpoint)[0] >= 1e-3 * 1.5 ** 2 - 1e-12
    again = train_manager(_tiny(tmp_path / "high", desired_kl=1e-9, iterations=1, resume=True), make_copy=fake_copy)
    lr2, step2 = _saved_lr_and_adam_step(again.checkpoint)
    assert step2 == 10 and lr2 <= lr / 1.5 + 1e-12


def _scalars(run_dir, tag: str) -> list[float]:
    """The values of TensorBoard scalar `tag` that the run in `run_dir` logged, in order."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir))
    acc.Reload()
    return [e.value for e in acc.Scalars(tag)]


def test_the_rate_ceiling_stops_the_adaptive_schedule_and_falls_by_iteration_across_a_resume(tmp_path):
    """Under a huge KL target rsl-rl's schedule raises the rate 1.5x per mini-batch (after two iterations: at least
    1e-3 x 1.5^2 uncapped, as the test above shows); with a ceiling it stops there. A ceiling falling from 1e-3 to 1e-4
    over 4 iterations holds the rate at 1e-3, 7.75e-4, 5.5e-4, 3.25e-4 (hand-computed: 1e-3 - 0.9e-3 i / 4) in
    iterations 0-3, and a run resumed after iteration 1 goes on with the ceilings of iterations 2 and 3."""
    capped = train_manager(_tiny(tmp_path / "cap", desired_kl=10.0, max_learning_rate=1.2e-3), make_copy=fake_copy)
    assert _saved_lr_and_adam_step(capped.checkpoint)[0] == pytest.approx(1.2e-3)
    falling = dict(desired_kl=10.0, max_learning_rate=1e-3, max_learning_rate_end=1e-4, lr_anneal_iterations=4)
    whole = train_manager(_tiny(tmp_path / "whole", iterations=4, **falling), make_copy=fake_copy)
    want = [1e-3, 7.75e-4, 5.5e-4, 3.25e-4]
    assert _scalars(whole.run_dir, "Loss/learning_rate") == pytest.approx(want, rel=1e-5)
    train_manager(_tiny(tmp_path / "split", iterations=2, **falling), make_copy=fake_copy)
    resumed = train_manager(_tiny(tmp_path / "split", iterations=2, resume=True, **falling), make_copy=fake_copy)
    # a checkpoint holds the rate of the iteration after it: iteration 4's ceiling, the end of the fall
    assert _saved_lr_and_adam_step(resumed.checkpoint)[0] == pytest.approx(1e-4)
    assert _saved_lr_and_adam_step(whole.checkpoint)[0] == pytest.approx(1e-4)
    assert sorted(_scalars(resumed.run_dir, "Loss/learning_rate")) == pytest.approx(sorted(want), rel=1e-5)


def test_bounded_ppo_clamps_what_the_schedule_sets():
    from hrl.train.bounded_ppo import annealed_max_rate

    got = [annealed_max_rate(i, 1e-3, 1e-4, 90) for i in (0, 45, 90, 200)] + [annealed_max_rate(7, 1e-3, 1e-4, 0)]
    assert got == pytest.approx([1e-3, 5.5e-4, 1e-4, 1e-4, 1e-3])
    from hrl.errors import UserError

    with pytest.raises(UserError, match="min_learning_rate"):
        TrainManagerConfig(max_learning_rate=1e-6)


def test_validation_keeps_the_best_checkpoint_and_stops_early(tmp_path):
    """Every iteration's greedy evaluation (3 validation episodes): best.pt is the checkpoint that scored best.json's
    rate (re-measured here from the file), Eval/placed is in TensorBoard, and a run whose evaluation does not beat
    its best (patience 1) stops before its 30 iterations."""
    cfg = _tiny(tmp_path, iterations=30, eval_every=1, eval_episodes=3, eval_seed=100, patience=1)
    res = train_manager(cfg, make_copy=fake_copy)
    assert res.stopped_early and res.iterations < 30
    best = json.loads((tmp_path / "best.json").read_text())
    assert best == res.best and best["since"] == 1 and len(best["history"]) == res.iterations
    assert max(r for _, r in best["history"]) == best["placed"]
    m = LearnedManager(tmp_path / "best.pt")
    env, options = fake_copy(2)
    again = [run_episode(env, m, options, seed=100 + e, max_decisions=8).object_placed for e in range(3)]
    assert np.mean(again) == pytest.approx(best["placed"])
    assert latest_checkpoint(tmp_path) == res.checkpoint == tmp_path / f"model_{res.iterations - 1}.pt"
    assert len(_scalars(tmp_path, "Eval/placed")) == res.iterations


def test_the_entropy_floor_raises_the_coefficient_while_the_entropy_is_below_it(tmp_path):
    from hrl.train.manager_eval import ENTROPY_MAX_FACTOR

    res = train_manager(_tiny(tmp_path, iterations=3, entropy_floor=100.0), make_copy=fake_copy)  # always below
    coefs = _scalars(res.run_dir, "Train/entropy_coef")
    assert coefs == pytest.approx([0.015, 0.0225, 0.03375])
    assert ENTROPY_MAX_FACTOR * 0.01 >= max(coefs)


# ---------------------------------------------------------------------------- manager recipes (hrl train-manager defaults)
def _captured_config(monkeypatch, task: str, **kw):
    """The TrainManagerConfig `api.train_manager` would train with (the training itself replaced)."""
    import hrl.train.manager_ppo as mp
    from hrl import api

    seen = {}
    monkeypatch.setattr(mp, "train_manager", lambda cfg: seen.setdefault("cfg", cfg))
    api.train_manager(task, **kw)
    return seen["cfg"]


def test_train_manager_with_no_flags_trains_the_tasks_recipe(monkeypatch):
    import json
    from importlib import resources

    sort = json.loads(resources.files("hrl.recipes").joinpath("manager_sort.json").read_text())
    for task in ("sort", "sort_can_bread"):  # the two-object variants train as sort does
        cfg = _captured_config(monkeypatch, task)
        assert (cfg.iterations, cfg.num_envs, cfg.num_steps_per_env) == (
            sort["train"]["iterations"], sort["train"]["num_envs"], sort["train"]["steps_per_env"])
        assert cfg.entropy_floor == sort["train"]["entropy_floor"] and cfg.recipe == "sort"
        assert cfg.num_mini_batches == sort["ppo"]["num_mini_batches"] and cfg.eval_episodes == sort["train"]["eval_episodes"]
    cfg = _captured_config(monkeypatch, "pick_place")
    assert cfg.perturb == ("drop:0.3",) and cfg.recipe == "pick_place" and cfg.eval_episodes == 50
    assert cfg.num_mini_batches == 4  # rsl-rl's default where the recipe says nothing


def test_a_flag_overrides_one_setting_of_the_recipe(monkeypatch):
    cfg = _captured_config(monkeypatch, "pick_place", iterations=3, perturb=("none",), ppo={"learning_rate": 5e-4})
    assert cfg.iterations == 3 and cfg.perturb == () and cfg.learning_rate == 5e-4 and cfg.num_envs == 4
    from hrl.errors import UserError

    with pytest.raises(UserError, match="unknown PPO settings"):
        _captured_config(monkeypatch, "pick_place", ppo={"learning_rat": 1e-3})


def test_best_json_keeps_every_evaluation_across_new_bests(tmp_path):
    """Evaluations scoring 50%, 70%, 60%, 70%, 80% (a stand-in runner): best.json names the last as the best and
    keeps all five in its history, not only those since the newest best; the tie at 70% went to the newer one."""
    from types import SimpleNamespace

    from hrl.train.manager_eval import Validation

    rates = iter([0.5, 0.7, 0.6, 0.7, 0.8])
    saved = []
    runner = SimpleNamespace(save=lambda path, infos=None: saved.append(infos["eval"]["iteration"]),
                             logger=SimpleNamespace(writer=None))
    cfg = _tiny(tmp_path, iterations=5, eval_every=1, eval_episodes=2, patience=0)
    v = Validation(cfg, fake_copy, tmp_path)
    v.evaluate = lambda runner: next(rates)  # type: ignore[method-assign]
    for it in range(5):
        v(it, runner)
    best = json.loads((tmp_path / "best.json").read_text())
    assert best["iteration"] == 4 and best["placed"] == 0.8 and saved == [0, 1, 3, 4]
    assert best["history"] == [[0, 0.5], [1, 0.7], [2, 0.6], [3, 0.7], [4, 0.8]]
