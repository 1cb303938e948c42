"""SACAgent: acting and the SAC update (paper Eq. 1-8, 19); the agent never runs an env."""

from __future__ import annotations

import contextlib
import copy
import math
from typing import Any, Callable, NamedTuple, Optional

import numpy as np
import torch

from hrl.sac.buffer import ReplayBatch
from hrl.sac.config import SACConfig, resolve_update_dtype
from hrl.sac.networks import Actor, EnsembleQ, RunningMeanStd, polyak_update


class _Losses(NamedTuple):
    """One update's losses: `parts` (len(names),) for logging, the three summed by the backward pass (scalars),
    the critics' Q(s, a) (2, B) and log pi(a|s) at the sampled actions (B,)."""

    parts: torch.Tensor
    names: list[str]
    qf: torch.Tensor
    actor: torch.Tensor
    alpha: torch.Tensor
    q: torch.Tensor
    log_pi: torch.Tensor


class NonFiniteLossError(RuntimeError):
    """A SAC loss was NaN or inf; nothing was stepped, so the last good checkpoint is still valid."""


class SACAgent:
    """Soft actor-critic with twin critics, target critics and an (optionally learned) temperature."""

    def __init__(self, obs_dim: int, act_dim: int, cfg: SACConfig = SACConfig()) -> None:
        self.obs_dim, self.act_dim, self.cfg = obs_dim, act_dim, cfg
        self.device = torch.device(cfg.device)
        if cfg.torch_threads > 0:
            torch.set_num_threads(cfg.torch_threads)
        # Seed the initialization without touching the global torch RNG (no global seeding).
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(cfg.seed)
            self.actor = Actor(obs_dim, act_dim, cfg.hidden).to(self.device)
            self.qf = EnsembleQ(obs_dim, act_dim, cfg.hidden, n=2, layer_norm=cfg.critic_layer_norm).to(self.device)
        self.qf_target = copy.deepcopy(self.qf).requires_grad_(False)
        self.log_alpha = torch.nn.Parameter(torch.tensor(math.log(cfg.init_alpha), device=self.device))
        self.target_entropy = float(-act_dim if cfg.target_entropy is None else cfg.target_entropy)
        self.obs_rms = RunningMeanStd(obs_dim, clip=cfg.obs_clip).to(self.device)
        self.generator = torch.Generator(device=self.device)
        """The agent's own noise source: act() and update() draw eps ~ N(0, I) from it."""
        self.generator.manual_seed(cfg.seed + 1)
        # fused=True: one kernel per optimizer step on CPU and GPU (measurably faster than the loop).
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, fused=True)
        self.critic_opt = torch.optim.Adam(self.qf.parameters(), lr=cfg.critic_lr, fused=True)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=cfg.alpha_lr, fused=True)
        self.num_updates = 0
        """Gradient updates done so far (drives policy_delay)."""
        self.update_dtype = resolve_update_dtype(cfg.update_dtype, cfg.device)
        """The precision the update's products run in: cfg.update_dtype, with "auto" resolved for this machine."""

    # ---------------------------------------------------------------- acting
    def normalize(self, obs: torch.Tensor) -> torch.Tensor:
        """Running-mean/std normalization of obs (..., obs_dim) when cfg.normalize_obs, else identity."""
        return self.obs_rms(obs) if self.cfg.normalize_obs else obs

    def update_obs_stats(self, obs: np.ndarray) -> None:
        """Fold collected observations (N, obs_dim) into the normalizer; the trainer calls it per env step."""
        if self.cfg.normalize_obs:
            self.obs_rms.update(np.asarray(obs, dtype=np.float32))

    @torch.inference_mode()
    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """obs (N, obs_dim) or (obs_dim,) -> float32 actions (N, act_dim) or (act_dim,) in [-1, 1]."""
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32), device=self.device)
        single = x.ndim == 1
        x = self.normalize(x.reshape(-1, self.obs_dim))
        a = self.actor.deterministic(x) if deterministic else self.actor.sample_action(x, self.generator)
        a = a.cpu().numpy()
        return a[0] if single else a

    def random_act(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Uniform actions (n, act_dim) in [-1, 1] for the learning_starts warm-up."""
        return rng.uniform(-1.0, 1.0, size=(n, self.act_dim)).astype(np.float32)

    def policy_fn(self, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
        """A callable obs (obs_dim,) -> action (act_dim,) for options; it reads this agent's live weights."""

        def policy(obs: np.ndarray) -> np.ndarray:
            return self.act(obs, deterministic=deterministic)

        return policy

    # ---------------------------------------------------------------- learning
    def update(self, batch: ReplayBatch, demo: Optional[ReplayBatch] = None) -> dict[str, float]:
        """One SAC gradient update on batch; returns namespaced scalars for logging.

        All losses come from the pre-update parameters and share one backward pass: the actor loss reads
        the critics with detached weights, so each loss reaches only its own parameters. Noise is drawn
        from self.generator: first for a' at s', then for a at s. Raises NonFiniteLossError before any
        optimizer step when a loss is NaN/inf.
        """
        with self._precision():
            losses = self._losses(batch, demo)
        return self._step(losses)

    def _precision(self) -> Any:
        """The update's forward passes: a bfloat16 autocast where `update_dtype` resolves to "bfloat16", else nothing."""
        if self.update_dtype == "bfloat16":
            return torch.autocast(self.device.type, dtype=torch.bfloat16)
        return contextlib.nullcontext()

    def _losses(self, batch: ReplayBatch, demo: Optional[ReplayBatch]) -> "_Losses":
        """Eq. 2-7's losses from the pre-update parameters, float32 (see `update`)."""
        cfg = self.cfg
        obs, next_obs = self.normalize(batch.obs), self.normalize(batch.next_obs)
        rewards = batch.rewards * cfg.reward_scale
        alpha = self.log_alpha.detach().exp()

        # Soft TD target, Eq. 2, 3, 5: y = r + gamma * (1 - terminated) * (min_k Q_bar_k(s', a') - alpha log pi(a'|s')).
        with torch.no_grad():
            next_actions, next_log_pi = self.actor.sample(next_obs, self.generator)
            min_q_next = self.qf_target(next_obs, next_actions).min(dim=0).values  # (B,)
            soft_v_next = min_q_next - alpha * next_log_pi  # Eq. 3
            # Only termination stops the bootstrap; a time-limit truncation still bootstraps.
            if batch.horizon is None:
                target_q = rewards + cfg.gamma * (1.0 - batch.terminated) * soft_v_next
            else:  # n-step transitions (`hrl.sac.nstep`): the sum of m rewards, then gamma^m ahead
                target_q = rewards + torch.pow(cfg.gamma, batch.horizon) * (1.0 - batch.terminated) * soft_v_next

        # Critic loss, Eq. 4: J_Q(theta_k) = 0.5 * mean_B (Q_k(s, a) - y)^2 for each k; qf_loss is their sum.
        q = self.qf(obs, batch.actions)  # (2, B)
        qf_losses = 0.5 * (q - target_q).pow(2).mean(dim=1)  # (2,)
        qf_loss = qf_losses.sum()

        # Actor loss, Eq. 7: J_pi(phi) = mean_B [alpha log pi(f_phi(eps; s)|s) - min_k Q_k(s, f_phi(eps; s))].
        actions_pi, log_pi = self.actor.sample(obs, self.generator)
        min_q_pi = self.qf(obs, actions_pi, detach_params=True).min(dim=0).values
        actor_loss = (alpha * log_pi - min_q_pi).mean()
        # Optional behaviour cloning on demonstration transitions (cfg.bc_weight; DDPGfD/TD3+BC style):
        # the deterministic action tanh(mean) is pulled toward the demonstrated action.
        bc_loss = torch.zeros((), device=self.device)
        if demo is not None and cfg.bc_weight > 0:
            bc_loss = (self.actor.deterministic(self.normalize(demo.obs)) - demo.actions).pow(2).sum(-1).mean()
            actor_loss = actor_loss + cfg.bc_weight * bc_loss

        # Temperature loss: J(alpha) = mean_B [-log_alpha (log pi(a|s) + target_entropy)] (SAC-v2, SB3 form).
        if cfg.autotune:
            alpha_loss = -(self.log_alpha * (log_pi.detach() + self.target_entropy)).mean()
        else:
            alpha_loss = torch.zeros((), device=self.device)

        names = ["losses/qf1", "losses/qf2", "losses/actor", "losses/alpha"]
        parts = [qf_losses[0], qf_losses[1], actor_loss, alpha_loss]
        if demo is not None and cfg.bc_weight > 0:
            names.append("losses/bc")
            parts.append(bc_loss)
        return _Losses(torch.stack(parts), names, qf_loss, actor_loss, alpha_loss, q, log_pi)

    def _step(self, loss: "_Losses") -> dict[str, float]:
        """Check the losses, one backward pass, the optimiser steps and Eq. 19; the scalars to log."""
        cfg = self.cfg
        losses, names, log_pi = loss.parts, list(loss.names), loss.log_pi
        alpha = self.log_alpha.detach().exp()
        if not bool(torch.isfinite(losses).all()):
            bad = {n: v for n, v in zip(names, losses.tolist()) if not math.isfinite(v)}
            raise NonFiniteLossError(
                f"non-finite SAC loss at update {self.num_updates}: {bad}; no optimizer was stepped. Check the "
                "batch for NaN/inf rewards or observations, or lower the learning rates / reward_scale."
            )

        step_policy = self.num_updates % cfg.policy_delay == 0  # TD3-style delay of actor and alpha
        total = loss.qf + (loss.actor + loss.alpha if step_policy else 0.0)
        for opt in (self.critic_opt, self.actor_opt, self.alpha_opt):
            opt.zero_grad(set_to_none=True)
        total.backward()  # grads of Eq. 5 (critics) and Eq. 8 (actor, reparameterized); each loss its own params
        self.critic_opt.step()
        if step_policy:
            self.actor_opt.step()
            if cfg.autotune:
                self.alpha_opt.step()

        polyak_update(self.qf, self.qf_target, cfg.tau)  # Eq. 19
        self.num_updates += 1

        names += ["charts/alpha", "charts/q_mean", "charts/entropy"]
        charts = torch.stack([alpha, loss.q.detach().mean(), -log_pi.detach().mean()])
        return dict(zip(names, torch.cat([losses.detach(), charts]).tolist()))  # one device sync

    # ---------------------------------------------------------------- checkpointing
    def state_dict(self) -> dict[str, Any]:
        """Networks, target critics, optimizers, log_alpha, obs normalizer, noise generator and the config."""
        return {
            "config": self.cfg.to_dict(),
            "dims": (self.obs_dim, self.act_dim),
            "actor": self.actor.state_dict(),
            "qf": self.qf.state_dict(),
            "qf_target": self.qf_target.state_dict(),
            "log_alpha": self.log_alpha.detach().clone(),
            "obs_rms": self.obs_rms.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "alpha_opt": self.alpha_opt.state_dict(),
            "generator": self.generator.get_state(),
            "num_updates": self.num_updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore everything state_dict() saved; the dims must match this agent's."""
        dims = tuple(state["dims"])
        if dims != (self.obs_dim, self.act_dim):
            raise ValueError(f"checkpoint is for (obs_dim, act_dim) = {dims}, agent has {(self.obs_dim, self.act_dim)}")
        self.actor.load_state_dict(state["actor"])
        self.qf.load_state_dict(state["qf"])
        self.qf_target.load_state_dict(state["qf_target"])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        self.obs_rms.load_state_dict(state["obs_rms"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.alpha_opt.load_state_dict(state["alpha_opt"])
        if torch.device(state["config"]["device"]).type == self.device.type:  # CPU/CUDA states differ
            self.generator.set_state(state["generator"])
        self.num_updates = int(state["num_updates"])

    @classmethod
    def from_state_dict(cls, state: dict[str, Any], device: Optional[str] = None) -> "SACAgent":
        """Rebuild an agent from a checkpoint alone (its saved config), optionally on another device."""
        cfg_d = dict(state["config"])
        if device is not None:
            cfg_d["device"] = device
        agent = cls(*state["dims"], SACConfig.from_dict(cfg_d))
        agent.load_state_dict(state)
        return agent
