"""The manager's semi-MDP as an rsl-rl `VecEnv`: one step runs the chosen option to its end in each of N envs.

Each of the N copies is a `ManagerEnv`: an inner env with the gymnasium API (`envs.make("pick_place")`, or a fake
in tests) plus the option list. The inner interface is only what `options.run_option` needs:

- `env.reset(seed=...) -> (obs, info)` and `env.step(action) -> (obs, reward, terminated, truncated, info)`;
- `env.unwrapped`, which each option's `start()` receives;
- `info["object_placed"]` (strict success) and `info["object_held"]`; missing keys read as False.

Manager observation (`manager_observation`): the inner observation (Eq. 9: 52 values for pick_place), a one-hot of
the last option run (K + 1 slots, the last one "none" at the episode start), a one-hot of why it ended (success,
timeout, failed, none) and the object_held flag: 52 + K + 1 + 4 + 1 = 62 values for the four options.

Reward of a decision (`ManagerEnvConfig`): `success_reward` when the episode ends with the object placed, minus
`step_cost` per low-level control step the option took, minus `decision_cost` per decision, minus `invalid_penalty`
for choosing an option that cannot start (which then ends at once as `failed`, 0 steps). The discount is per decision, not per control step (the
semi-MDP is treated as an MDP over decisions; the step cost carries the time).

An episode ends on `object_placed` or when the inner env terminates (terminal: no bootstrap), or on the inner env's
horizon or after `max_decisions` decisions (`time_outs`: rsl-rl bootstraps them with the value).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence

import numpy as np
import torch
from tensordict import TensorDict

from hrl.managers.categorical import MASK_KEY
from hrl.managers.choices import available, choices, is_multi_object, select_choice
from hrl.managers.multi_obs import manager_input
from options.base import Option, Reason
from options.runner import OptionResult, run_option
from rsl_rl.env import VecEnv
from hrl.errors import UserError

#: Observation key of the manager's input.
POLICY_KEY: str = "policy"

#: Order of the termination-reason one-hot; a fourth slot means "none" (no option run yet this episode).
REASONS: tuple[Reason, ...] = (Reason.SUCCESS, Reason.TIMEOUT, Reason.FAILED)


@dataclass(frozen=True)
class ManagerEnvConfig:
    """Rewards and limits of the option-level env."""

    success_reward: float = 1.0
    """Paid once, at the decision that ends the episode with the object placed (robosuite's strict check)."""

    step_cost: float = 0.001
    """Cost per low-level control step of the chosen option (a 300-step option costs 0.3)."""

    decision_cost: float = 0.01
    """Cost per decision. Without it, an option that ends at once for free (reach when Eq. 20 already holds: 1
    step) is a loop the manager can idle in until the time-out, as a first real training run did."""

    invalid_penalty: float = 0.01
    """Cost of choosing an option whose initiation set does not hold (it fails at once, 0 steps)."""

    max_decisions: int = 10
    """Decisions per episode before a time-out."""

    mask_invalid: bool = True
    """True: options that cannot start are masked out of the policy (observation key `mask`). False: the policy may
    choose them; they end at once with `failed` and `invalid_penalty`."""

    def __post_init__(self) -> None:
        if self.max_decisions < 1:
            raise UserError(f"max_decisions must be at least 1, got {self.max_decisions}")
        if min(self.step_cost, self.decision_cost, self.invalid_penalty) < 0:
            raise UserError("step_cost, decision_cost and invalid_penalty are costs: give them as values >= 0")


def manager_obs_dim(inner_obs_dim: int, num_options: int) -> int:
    """Size of the manager observation for an inner observation of `inner_obs_dim` and K options."""
    return inner_obs_dim + (num_options + 1) + (len(REASONS) + 1) + 1


def last_choice_one_hots(last_option: Optional[int], last_reason: Optional[Reason], num_options: int) -> np.ndarray:
    """float32 (K + 1 + 4,): one-hot of the last option (the last slot "none" at the episode start), then of why it
    ended (success, timeout, failed, none)."""
    opt = np.zeros(num_options + 1, dtype=np.float32)
    opt[num_options if last_option is None else last_option] = 1.0
    why = np.zeros(len(REASONS) + 1, dtype=np.float32)
    why[len(REASONS) if last_reason is None else REASONS.index(Reason(last_reason))] = 1.0
    return np.concatenate([opt, why])


def manager_observation(
    obs: np.ndarray,
    info: Mapping[str, Any],
    last_option: Optional[int],
    last_reason: Optional[Reason],
    num_options: int,
) -> np.ndarray:
    """The manager's input (float32): obs | one-hot last option (K+1) | one-hot last reason (4) | object_held."""
    held = np.array([float(bool(info.get("object_held", False)))], dtype=np.float32)
    return np.concatenate([np.asarray(obs, dtype=np.float32).ravel(),
                           last_choice_one_hots(last_option, last_reason, num_options), held])


@dataclass
class Decision:
    """What one manager step did."""

    reward: float
    terminated: bool  # the object was placed, or the inner env terminated
    truncated: bool  # the inner env's horizon, or max_decisions
    result: OptionResult
    valid: bool  # the chosen option could start


class ManagerEnv:
    """One inner env and its options, stepped one decision (one whole option) at a time.

    The manager's actions are the env's choices (`hrl.managers.choices.choices`): the option names, and in a
    multi-object task "option@object" for the object-parameterized options. In a multi-object task the
    observation is `hrl.managers.multi_obs.multi_object_observation`, the success reward is paid per
    object placed (success_reward / M, taken back if it leaves its bin) plus success_reward when all are.
    """

    def __init__(self, env: Any, options: Sequence[Option], cfg: ManagerEnvConfig = ManagerEnvConfig()) -> None:

        self.env, self.options, self.cfg = env, list(options), cfg
        self._by_name = {o.name: o for o in self.options}
        self.choices: list[str] = choices(env, self.options)
        if len(self.choices) < 2:
            raise ValueError(f"a manager needs at least 2 choices, got {self.choices}")
        self.multi = is_multi_object(env)
        self.num_options = len(self.choices)
        self._placed = 0
        self.obs: np.ndarray = np.zeros(0, dtype=np.float32)
        self.info: Mapping[str, Any] = {}
        self.last_option: Optional[int] = None
        self.last_reason: Optional[Reason] = None
        self.decisions = 0
        self.steps = 0

    @property
    def option_names(self) -> list[str]:
        """The manager's choices, by name (recorded in its checkpoints as `option_names`)."""
        return list(self.choices)

    def reset(self, seed: Optional[int] = None) -> np.ndarray:
        """Start an episode of the inner env; returns the manager observation."""
        self.obs, self.info = self.env.reset(seed=seed)
        self.last_option = self.last_reason = None
        self.decisions = self.steps = self._placed = 0
        return self.observation()

    def observation(self) -> np.ndarray:
        if self.multi:  # every object's pose and state (`hrl.managers.multi_obs`)
            return manager_input(self.env.unwrapped, self.last_option, self.last_reason, self.num_options)
        return manager_observation(self.obs, self.info, self.last_option, self.last_reason, self.num_options)

    def can_start(self) -> np.ndarray:
        """(K,) bool: each choice's initiation set at the current state."""

        can = available(self.env, self._by_name, self.choices, self.obs, self.info)
        return np.array([can[c] for c in self.choices], dtype=bool)

    def step(self, k: int) -> Decision:
        """Run choice `k` to its end (an option that cannot start fails at once: 0 steps)."""

        if not 0 <= k < self.num_options:
            raise ValueError(f"option index must be in [0, {self.num_options}), got {k}")
        name, obj, self.obs, self.info = select_choice(self.env, self.choices[k], self.obs, self.info)
        option = self._by_name[name]
        valid = bool(option.can_start(self.obs, self.info))
        r = run_option(self.env, option, self.obs, self.info)
        r.object = obj
        self.obs, self.info = r.obs, r.info
        self.last_option, self.last_reason = k, r.reason
        self.decisions += 1
        self.steps += r.steps
        reward = -self.cfg.step_cost * r.steps - self.cfg.decision_cost - (0.0 if valid else self.cfg.invalid_penalty)
        if self.multi:
            now = sum(self.info.get("objects_placed", {}).values())
            reward += self.cfg.success_reward * (now - self._placed) / len(self.env.unwrapped.objects)
            self._placed = now
            placed = bool(self.info.get("all_placed", False))
        else:
            placed = bool(self.info.get("object_placed", False))
        if placed:
            reward += self.cfg.success_reward
        terminated = placed or r.terminated
        if self.multi and not terminated and not self.can_start().any():
            terminated = True  # nothing can start any more (the rest toppled or out of reach): no decision helps
        truncated = not terminated and (r.truncated or self.decisions >= self.cfg.max_decisions)
        return Decision(reward, terminated, truncated, r, valid)


@dataclass
class CopyStep:
    """One copy's decision, as `OptionVecEnv.step` needs it: the reward (float), whether the episode ended (`done`) and
    by a time-out (`time_out`), whether the option could start (`valid`); for an episode that ended, `placed` (1.0 or
    0.0), its decisions and low-level steps; then the manager observation (obs_dim,) float32 and the choices' masks
    (K,) bool (None without `mask_invalid`), both of the next episode's first state where it ended."""

    reward: float
    done: bool
    time_out: bool
    valid: bool
    placed: float
    decisions: int
    steps: int
    obs: np.ndarray
    mask: Optional[np.ndarray]


def step_copy(copy: ManagerEnv, k: int, next_seed: int) -> CopyStep:
    """Run choice `k` in `copy`; where the episode ends, reset it with `next_seed` (its next episode's seed)."""
    d = copy.step(k)
    done = d.terminated or d.truncated
    placed = float(bool(copy.info.get("all_placed", copy.info.get("object_placed", False)))) if done else 0.0
    decisions, steps = copy.decisions, copy.steps
    obs = copy.reset(next_seed) if done else copy.observation()
    return CopyStep(d.reward, done, done and d.truncated, d.valid, placed, decisions, steps, obs, copy_mask(copy))


def copy_mask(copy: ManagerEnv) -> Optional[np.ndarray]:
    """The copy's can-start mask (K,) bool, or None where its config does not mask invalid choices."""
    return copy.can_start() if copy.cfg.mask_invalid else None


class LocalCopies:
    """The copies in this process, behind the interface of `hrl.managers.copy_workers.CopyWorkers` (num_envs,
    option_names, cfg, multi, reset, step, close), stepped one after the other."""

    def __init__(self, copies: Sequence[ManagerEnv]) -> None:
        if not copies:
            raise ValueError("OptionVecEnv needs at least one ManagerEnv")
        names = copies[0].option_names
        if any(c.option_names != names for c in copies):
            raise ValueError("all copies must have the same options in the same order")
        self.copies = list(copies)
        self.num_envs, self.option_names = len(copies), list(names)
        self.cfg, self.multi = copies[0].cfg, copies[0].multi

    def reset(self, i: int, seed: int) -> tuple[np.ndarray, Optional[np.ndarray]]:
        return self.copies[i].reset(seed), copy_mask(self.copies[i])

    def step(self, ks: Sequence[int], next_seeds: Sequence[int]) -> list[CopyStep]:
        return [step_copy(c, k, s) for c, k, s in zip(self.copies, ks, next_seeds)]

    def close(self) -> None:
        pass


class OptionVecEnv(VecEnv):
    """N `ManagerEnv`s behind rsl-rl's `VecEnv` contract, on the CPU: in this process, stepped one after the other,
    or in worker processes (`hrl.managers.copy_workers.CopyWorkers`), stepped at once. Both give the same episodes.

    Episodes reset automatically: `step` returns the first observation of the next episode where `dones` is set.
    Episode e of copy i uses the inner seed `seed + i + num_envs * e`.
    """

    def __init__(self, copies: Any, seed: int = 0, device: str = "cpu") -> None:
        local = isinstance(copies, (list, tuple))
        self._backend: Any = LocalCopies(copies) if local else copies
        #: the copies in this process (a list of ManagerEnv), or None when `workers` holds them
        self.copies: Optional[list[ManagerEnv]] = self._backend.copies if local else None
        #: the `CopyWorkers` that hold the copies, or None in this process
        self.workers: Any = None if local else copies
        self.num_envs = self._backend.num_envs
        """Number of copies N."""
        self._names, self.cfg, self.multi = list(self._backend.option_names), self._backend.cfg, self._backend.multi
        """cfg: the env config (rsl-rl's logger stores it); multi: a multi-object task."""
        self.num_options = len(self._names)
        """K: the number of options to choose from."""
        self.num_actions = 1
        """One option index per env, as a float (N, 1) tensor (see `hrl.managers.categorical`)."""
        self.max_episode_length = self.cfg.max_decisions
        """Decisions per episode before a time-out."""
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long)
        """Decisions taken so far in each copy's episode, (N,)."""
        self.device = device
        """Where the returned tensors live."""
        self.seed = seed
        self._episodes = [0] * self.num_envs
        self._masks: list[Optional[np.ndarray]] = [None] * self.num_envs
        self._obs = np.stack([self._reset(i) for i in range(self.num_envs)])
        self.obs_dim = self._obs.shape[1]
        """Size of the manager observation."""

    @property
    def option_names(self) -> list[str]:
        return list(self._names)

    def _seed(self, i: int) -> int:
        """The seed of copy i's next episode."""
        return self.seed + i + self.num_envs * self._episodes[i]

    def _reset(self, i: int) -> np.ndarray:
        seed = self._seed(i)
        self._episodes[i] += 1
        obs, self._masks[i] = self._backend.reset(i, seed)
        return obs

    def _observations(self) -> TensorDict:
        # a copy: rsl-rl keeps this tensor until after the next step(), which rewrites self._obs in place
        td = {POLICY_KEY: torch.tensor(self._obs, dtype=torch.float32, device=self.device)}
        if self.cfg.mask_invalid:
            td[MASK_KEY] = torch.as_tensor(np.stack(self._masks), dtype=torch.bool, device=self.device)
        return TensorDict(td, batch_size=[self.num_envs], device=self.device)

    def get_observations(self) -> TensorDict:
        """{"policy": (N, obs_dim) float32} and, with `mask_invalid`, {"mask": (N, K) bool}."""
        return self._observations()

    def close(self) -> None:
        """Stop the worker processes, if any."""
        self._backend.close()

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        """Run each copy's chosen option to its end.

        Args:
            actions: option indices, (N, 1) float (or (N,)).

        Returns:
            obs (TensorDict, batch N), rewards (N,) float32, dones (N,) bool, extras with "time_outs" (N,) bool
            (truncations: the inner horizon or max_decisions) and "log" (per finished episode: placed, decisions,
            low-level steps; per decision: the share of options chosen that could not start).
        """
        idx = torch.as_tensor(actions).detach().reshape(self.num_envs, -1)[:, 0].round().long().cpu().numpy()
        ks = [int(np.clip(k, 0, self.num_options - 1)) for k in idx]
        # the seed each copy's next episode takes if this decision ends its episode (counted only if it does)
        seeds = [self._seed(i) for i in range(self.num_envs)]
        results = self._backend.step(ks, seeds)
        rewards = np.array([r.reward for r in results], dtype=np.float32)
        dones = np.array([r.done for r in results], dtype=bool)
        time_outs = np.array([r.time_out for r in results], dtype=bool)
        ended = [r for r in results if r.done]
        for i, r in enumerate(results):
            self._obs[i], self._masks[i] = r.obs, r.mask
            self._episodes[i] += r.done
        invalid = sum(not r.valid for r in results)
        self.episode_length_buf += 1
        self.episode_length_buf[torch.as_tensor(dones)] = 0
        log: dict[str, torch.Tensor] = {"Manager/invalid_choice": torch.tensor(invalid / self.num_envs)}
        if ended:
            log["Manager/placed"] = torch.tensor([r.placed for r in ended])
            log["Manager/decisions"] = torch.tensor([float(r.decisions) for r in ended])
            log["Manager/low_level_steps"] = torch.tensor([float(r.steps) for r in ended])
        extras = {"time_outs": torch.as_tensor(time_outs, device=self.device), "log": log}
        return (
            self._observations(),
            torch.as_tensor(rewards, device=self.device),
            torch.as_tensor(dones, device=self.device),
            extras,
        )
