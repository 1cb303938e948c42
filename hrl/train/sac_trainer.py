"""The option-training loop (Algorithm 1): collect with the SAC policy, update, log, checkpoint, resume."""

from __future__ import annotations

import json
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any, Optional

import gymnasium as gym
import numpy as np

from envs.layout import ACT_DIM, OBS_DIM
from hrl.atomic import write_text_atomic
from hrl.errors import CheckpointError, UserError
from hrl.runlock import RunLock, refuse_existing_run
from hrl.progress import progress
from hrl.sac import NonFiniteLossError, ReplayBuffer, SACAgent, SACConfig
from hrl.train import checkpoint as ckpt
from hrl.train.collector import expert_labeller, replayed_starts
from hrl.train.config import TrainConfig
from hrl.train.producers import AfterDrop, ReachThenGrasp

#: Exit status of a run stopped by a non-finite loss.
EXIT_NAN = 3
#: Files that mark a folder as holding a run: starting a new one there (without resume) is refused.
RUN_MARKERS = ("ckpt_*.pt", "config.json", "policy.pt", "curve.json", "events.out.tfevents.*")
#: Demonstration episodes use seeds apart from training's and evaluation's.
DEMO_SEED_OFFSET = 2 * 10**9


def option_env_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """Arguments of `envs.make` for the env an option trains on (task reach, or place per Algorithm 1)."""
    kw: dict[str, Any] = {"seed": cfg.seed, "object": cfg.object}
    if cfg.option == "reach" and cfg.yaw_weight:
        kw["yaw_weight"] = cfg.yaw_weight
        kw["yaw_shape"] = cfg.yaw_shape
    if cfg.option == "reach" and cfg.align_weight:
        kw["align_weight"] = cfg.align_weight
    if cfg.tilt_weight:
        kw["tilt_weight"] = cfg.tilt_weight
    if cfg.option == "reach" and cfg.after_drop > 0:
        kw["start_state"] = AfterDrop(cfg.after_drop, cfg.place_checkpoint, reach_checkpoint=cfg.reach_checkpoint)
    if cfg.option == "place":
        kw.update(start_state=ReachThenGrasp(cfg.reach_checkpoint, grasp=cfg.place_with_object),
                  require_held=cfg.place_with_object)
    if cfg.start_pool is not None:  # the pool's states replace the starts above (TrainConfig checks they are unset)
        from envs.start_pool import PooledStart

        kw["start_state"] = PooledStart(cfg.start_pool)
    if cfg.replay_failed > 0:  # around whichever start the episodes would have
        from envs.replay_starts import ReplayFailedStarts

        kw["start_state"] = ReplayFailedStarts(cfg.replay_failed, cfg.replay_capacity, inner=kw.get("start_state"))
    return kw


def make_option_env(cfg: TrainConfig) -> Any:
    """A single env for `cfg.option` (see `option_env_kwargs`)."""
    import envs

    return envs.make(cfg.task or cfg.option, **option_env_kwargs(cfg))


def make_option_vec(cfg: TrainConfig, num_envs: int) -> Any:
    """`num_envs` envs for `cfg.option`: in worker processes (`envs.make_vec`), or in this process when
    there is one env and `cfg.env_process` is False."""
    import envs

    if num_envs == 1 and not cfg.env_process:
        kw = option_env_kwargs(cfg)
        return _SyncSplitStep([lambda: envs.make(cfg.task or cfg.option, **kw)],
                              autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    return envs.make_vec(cfg.task or cfg.option, num_envs=num_envs, **option_env_kwargs(cfg))


class _SyncSplitStep(gym.vector.SyncVectorEnv):
    """SyncVectorEnv with the step_async / step_wait split of the worker vector env (stepping in step_wait)."""

    def step_async(self, actions: np.ndarray) -> None:
        self._pending = actions

    def step_wait(self) -> Any:
        return self.step(self._pending)


def episode_seed(cfg: TrainConfig, episode: int) -> int:
    """The reset seed of training episode `episode`: runs are reproducible and resume mid-run."""
    return cfg.seed * 1_000_003 + episode


class Trainer:
    """Owns the env, the agent, the buffer and the run folder of one option-training run."""

    def __init__(self, cfg: TrainConfig, sac: SACConfig, run_dir: str | Path, resume: bool = False) -> None:
        self.cfg, self.sac = cfg, sac
        self.run_dir = Path(run_dir)
        if not resume:
            refuse_existing_run(self.run_dir, RUN_MARKERS, f"hrl train-option {cfg.option}")
        self.run_dir.mkdir(parents=True, exist_ok=True)
        #: The training envs of the serial loop; None with the async collector, whose process steps its own.
        self.env: Optional[Any] = make_option_vec(cfg, cfg.num_envs) if cfg.collector != "async" else None
        obs_dim, act_dim = OBS_DIM, ACT_DIM  # Eq. 9 and Eq. 10-11
        self.agent = SACAgent(obs_dim, act_dim, sac)
        self.buffer = ReplayBuffer(obs_dim, act_dim, sac.buffer_size)
        #: The demonstrations alone, for the behaviour-cloning term (sac.bc_weight > 0); with cfg.expert_labels also
        #: every visited state with the scripted reach's action (room for all of them).
        if cfg.expert_labels and sac.bc_weight <= 0:
            raise UserError("expert_labels feed the behaviour-cloning term: set sac bc_weight > 0")
        self.demos = ReplayBuffer(obs_dim, act_dim, self._demo_room())
        #: where collected transitions go: the buffer itself, or n-step windows in front of it (`hrl.sac.nstep`)
        self.store: Any = self._stream(cfg.num_envs)
        self.rng = np.random.default_rng(cfg.seed)
        self.step = 0
        self.episode = 0
        self.recent_success: deque[float] = deque(maxlen=20)
        self.recent_return: deque[float] = deque(maxlen=20)
        #: training episodes that restarted a failed one (`TrainConfig.replay_failed`); not kept over a resume
        self.replays = 0
        self.curve: list[dict[str, float]] = []
        self._lag: Optional[int] = None
        newest = ckpt.newest(self.run_dir) if resume else None
        if newest is not None:
            self._resume(newest)
        elif resume:
            print(f"no checkpoint in {self.run_dir}; starting a new run", file=sys.stderr)
        if self.step == 0 and cfg.init_from:
            self._init_from(cfg.init_from)
        write_text_atomic(self.run_dir / "config.json",
                          json.dumps({"train": cfg.to_dict(), "sac": sac.to_dict()}, indent=2) + "\n")
        from torch.utils.tensorboard import SummaryWriter

        self.writer = SummaryWriter(str(self.run_dir), purge_step=self.step if resume else None)
        if self.step == 0 and cfg.demo_steps > 0:
            self._collect_demos()

    def _demo_room(self) -> int:
        """Transitions this run adds to the demonstrations: its scripted steps, plus one expert-labelled copy of every
        training step with `expert_labels` (at least 1, an empty buffer's minimum)."""
        return max(self.cfg.demo_steps + (self.cfg.steps if self.cfg.expert_labels else 0), 1)

    # ------------------------------------------------------------------ checkpoints
    def state(self) -> dict[str, Any]:
        return {
            "agent": self.agent.state_dict(),
            "buffer": self.buffer.state_dict() if self.cfg.save_buffer else None,
            "demos": self.demos.state_dict() if self.cfg.save_buffer else None,
            "step": self.step,
            "episode": self.episode,
            "rng": self.rng.bit_generator.state,
            "curve": self.curve,
            "recent_success": list(self.recent_success),
            "recent_return": list(self.recent_return),
            "obs_layout": ckpt.layout_record(),
            "train_config": self.cfg.to_dict(),
        }

    def save(self) -> Path:
        path = ckpt.save(self.run_dir / f"ckpt_{self.step:09d}.pt", self.state())
        ckpt.prune(self.run_dir, self.cfg.keep_checkpoints)
        return path

    def _load_data(self, path: Path, state: dict[str, Any], replay: bool = True) -> None:
        """The agent, replay buffer (if `replay`) and demonstrations of the checkpoint `state` read from `path`.

        Raises CheckpointError naming `path` when an entry is missing or does not fit this run.
        """
        try:
            self.agent.load_state_dict(state["agent"])
            if replay and state.get("buffer") is not None:
                self.buffer.load_state_dict(state["buffer"])
            if state.get("demos") is not None:
                self.demos = ReplayBuffer(self.demos.obs_dim, self.demos.act_dim, int(state["demos"]["capacity"]))
                self.demos.load_state_dict(state["demos"])
        except (KeyError, TypeError, ValueError, RuntimeError, AttributeError) as exc:
            raise CheckpointError(f"{path} cannot be resumed by this run: {ckpt.describe_error(exc)}") from None

    def _init_from(self, path: str) -> None:
        """Start from another run's checkpoint (`TrainConfig.init_from`): its agent and demonstrations,
        this run's counters, an empty replay buffer.

        The replay buffer starts empty so that this run's episodes (e.g. with new start states) are
        what the updates sample, not a small part of the other run's; its demonstrations stay in the
        behaviour-cloning term and grow by this run's `demo_steps`, which are collected next.
        """
        state = ckpt.load(path, option=self.cfg.option)
        if ckpt.checkpoint_option(state) is None:
            raise CheckpointError(f"init_from {path} does not say which option it was trained for")
        self._load_data(Path(path), state, replay=False)
        old = self.demos
        self.demos = ReplayBuffer(old.obs_dim, old.act_dim, len(old) + self._demo_room())
        n = len(old)
        if n:
            self.demos.add_batch(old.obs[:n], old.actions[:n], old.rewards[:n], old.next_obs[:n],
                                 old.terminated[:n], old.truncated[:n])
        print(f"initialised from {path}: its agent and {n} demonstration transitions", file=sys.stderr)

    def _resume(self, path: Path) -> None:
        state = ckpt.load(path, option=self.cfg.option)
        self._load_data(path, state)
        try:
            self.step, self.episode = int(state["step"]), int(state["episode"])
            self.rng.bit_generator.state = state["rng"]
        except (KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(f"{path} cannot be resumed by this run: {ckpt.describe_error(exc)}") from None
        self.curve = list(state.get("curve", []))
        self.recent_success.extend(state.get("recent_success", []))
        self.recent_return.extend(state.get("recent_return", []))
        print(f"resumed from {path.name} at step {self.step} (episode {self.episode})", file=sys.stderr)

    def _collect_demos(self) -> None:
        """Fill the buffer with noisy scripted-controller episodes (their own env, their own seeds)."""
        from options import ScriptedPlace, ScriptedReach

        cfg = self.cfg
        env = make_option_env(cfg)
        scripted = ScriptedReach() if cfg.option == "reach" else ScriptedPlace()
        n, episode, successes, episodes = 0, 0, 0, 0
        demo_stream = self._stream(1)
        with progress(total=cfg.demo_steps, desc=f"demos {cfg.option}", unit="step") as bar:
            while n < cfg.demo_steps:
                obs, _ = env.reset(seed=DEMO_SEED_OFFSET + cfg.seed * 1_000_003 + episode)
                scripted.bind(env.unwrapped)
                episode += 1
                done = False
                while not done and n < cfg.demo_steps:
                    a = scripted(obs) + self.rng.normal(0.0, cfg.demo_noise, 8)
                    a = np.clip(a, -1.0, 1.0).astype(np.float32)
                    next_obs, r, term, trunc, _ = env.step(a)
                    demo_stream.add(obs, a, r + cfg.success_bonus * term, next_obs, term, trunc)
                    self.demos.add(obs, a, r + cfg.success_bonus * term, next_obs, term, trunc)
                    self.agent.update_obs_stats(obs[None])
                    obs, done, n = next_obs, term or trunc, n + 1
                    successes += term
                    bar.update(1)
                episodes += done
        env.close()
        self.writer.add_scalar("charts/demo_success_rate", successes / max(episodes, 1), 0)
        print(f"{n} demonstration steps in {episode} episodes, {successes} reached the goal", file=sys.stderr)

    # ------------------------------------------------------------------ loop
    def train(self) -> int:
        """Run until cfg.steps env steps; returns 0, or EXIT_NAN after a non-finite loss."""
        cfg = self.cfg
        self._t_last, self._s_last, self._u_count = time.perf_counter(), self.step, 0
        self._bar = progress(total=cfg.steps, desc=f"train {cfg.option}" + (" (async)" if cfg.collector == "async"
                                                                              else ""), unit="step", initial=self.step)
        try:
            self._async_loop() if cfg.collector == "async" else self._serial_loop()
        except NonFiniteLossError as exc:
            last = ckpt.newest(self.run_dir)
            print(f"\ntraining stopped at step {self.step}: {exc}. The last good checkpoint is "
                  f"{last if last else '(none yet)'}; lower the learning rates or check the reward scale, "
                  "then --resume.", file=sys.stderr)
            return EXIT_NAN
        finally:
            self._bar.close()
            self.writer.flush()
        final = self.save()
        if not cfg.select_from:  # else `train` exports the snapshot chosen on validation episodes
            ckpt.export_policy(final, self.run_dir / "policy.pt")
        write_text_atomic(self.run_dir / "curve.json", json.dumps(self.curve, indent=1))
        if self.env is not None:
            self.env.close()
        return 0

    def _serial_loop(self) -> None:
        """Act, step, store, update in one process (the vector env's workers step while the updates run)."""
        cfg, sac, n = self.cfg, self.sac, self.cfg.num_envs
        obs, _ = self.env.reset(seed=episode_seed(cfg, self.episode))
        label = expert_labeller(cfg, self.env)
        ep_ret, ep_len = np.zeros(n), np.zeros(n, dtype=int)
        while self.step < cfg.steps:
            if self.step < sac.learning_starts and not cfg.init_from:  # a fine-tune warms up with its own policy
                actions = self.agent.random_act(n, self.rng)
            else:
                actions = self.agent.act(obs)
            labels = label()[None] if label is not None else None  # at the state before the step
            # the workers step while this process runs the updates due (overlap); the updates
            # see the transitions up to the previous step
            self.env.step_async(actions)
            prev, self.step = self.step, self.step + n
            losses = self._update(prev)
            next_obs, reward, terminated, truncated, info = self.env.step_wait()
            reward = reward + cfg.success_bonus * terminated
            done = terminated | truncated
            real_next = next_obs.copy()  # the true last observation of episodes that ended
            if done.any():
                real_next[done] = np.stack(info["final_obs"][done])
            self.store.add_batch(obs, actions, reward, real_next, terminated, truncated)
            if labels is not None:
                self.demos.add_batch(obs, labels, reward, real_next, terminated, truncated)
            self.agent.update_obs_stats(obs)
            ep_ret += reward
            ep_len += 1
            for i in np.flatnonzero(done):
                self._end_episode(bool(terminated[i]), float(ep_ret[i]), int(ep_len[i]))
                ep_ret[i], ep_len[i] = 0.0, 0
            self.replays += replayed_starts(info, done)
            obs = next_obs
            self._tick(prev, losses)

    def _async_loop(self) -> None:
        """Store the collector's chunks and run each chunk's updates while it collects the next
        (`hrl.train.collector`); the updates due after S steps are the serial loop's."""
        from hrl.train.collector import AsyncCollector

        import torch

        from hrl.parallel import default_workers

        # the collector takes one core; the learner's intra-op threads get the rest
        torch.set_num_threads(max(1, min(self.sac.torch_threads or torch.get_num_threads(), default_workers() - 1)))
        col = AsyncCollector(self.cfg, self.sac, self.agent, self.step, self.episode)
        try:
            while self.step < self.cfg.steps:
                chunk = col.get()
                if self.store is self.buffer:
                    self.buffer.add_batch(chunk.obs, chunk.actions, chunk.rewards, chunk.next_obs, chunk.terminated,
                                          chunk.truncated)
                else:  # one env's consecutive steps
                    for row in zip(chunk.obs, chunk.actions, chunk.rewards, chunk.next_obs, chunk.terminated,
                                   chunk.truncated):
                        self.store.add(*row)
                if chunk.labels is not None:
                    self.demos.add_batch(chunk.obs, chunk.labels, chunk.rewards, chunk.next_obs, chunk.terminated,
                                         chunk.truncated)
                self.agent.update_obs_stats(chunk.obs)
                prev, self.step = self.step, self.step + len(chunk)
                for success, ret, length in chunk.ends:
                    self._end_episode(success, ret, length)
                self.replays += chunk.replays
                losses = self._update(prev)
                col.done_with_chunk(self.agent)  # the weights and the observation statistics, as they are now
                if chunk.version >= 0:
                    self._lag = self.agent.num_updates - chunk.version
                self._tick(prev, losses)
        finally:
            col.close()

    def _stream(self, num_envs: int) -> Any:
        """The replay buffer, or with `SACConfig.n_step` > 1 an `hrl.sac.nstep.NStepBuffer` of num_envs windows in
        front of it."""
        if self.sac.n_step == 1:
            return self.buffer
        from hrl.sac.nstep import NStepBuffer

        self.buffer.n_step = True
        return NStepBuffer(self.buffer, self.sac.n_step, self.sac.gamma, num_envs)

    def _update(self, prev: int) -> dict[str, float]:
        """The SAC updates due after the step counter went from `prev` to `self.step`; the last one's losses."""
        sac, losses = self.sac, {}
        for _ in range(sac.updates_due(prev, self.step)):
            demo = self.demos.sample(sac.batch_size, self.rng) if sac.bc_weight > 0 and len(self.demos) else None
            losses = self.agent.update(self.buffer.sample(sac.batch_size, self.rng), demo)
            self._u_count += 1
        return losses

    def _tick(self, prev: int, losses: dict[str, float]) -> None:
        """Scalars, progress bar and checkpoint when the step counter crossed their intervals since `prev`."""
        cfg = self.cfg
        if self.step // cfg.log_every != prev // cfg.log_every:
            now = time.perf_counter()
            sps, ups = (self.step - self._s_last) / (now - self._t_last), self._u_count / (now - self._t_last)
            self._t_last, self._s_last, self._u_count = now, self.step, 0
            self._log(losses, sps, ups)
            self._bar.set_postfix(sps=f"{sps:.0f}", success=f"{self._success():.0%}",
                                  ret=f"{np.mean(self.recent_return) if self.recent_return else 0:.1f}")
        if self.step // cfg.checkpoint_every != prev // cfg.checkpoint_every:
            saved = self.save()
            if cfg.snapshot_every and self.step // cfg.snapshot_every != prev // cfg.snapshot_every:
                # from the agent in memory: reading back the checkpoint would read its replay buffer too
                agent = {"agent": self.agent.state_dict(), "obs_layout": ckpt.layout_record(),
                         "train_config": cfg.to_dict(), "step": self.step}
                ckpt.save_policy(agent, self.run_dir / "snapshots" / f"policy_{self.step:09d}.pt", saved.name)
        self._bar.update(self.step - prev)

    def _success(self) -> float:
        return float(np.mean(self.recent_success)) if self.recent_success else 0.0

    def _end_episode(self, success: bool, ret: float, length: int) -> None:
        self.episode += 1
        self.recent_success.append(float(success))
        self.recent_return.append(ret)
        self.writer.add_scalar("charts/episodic_return", ret, self.step)
        self.writer.add_scalar("charts/episodic_length", length, self.step)
        self.writer.add_scalar("charts/success", float(success), self.step)

    def _log(self, losses: dict[str, float], sps: float, ups: float) -> None:
        for k, v in losses.items():
            self.writer.add_scalar(k, v, self.step)
        self.writer.add_scalar("charts/success_rate_20", self._success(), self.step)
        if self.cfg.replay_failed > 0:
            self.writer.add_scalar("charts/replayed_starts", self.replays, self.step)
        self.writer.add_scalar("perf/env_steps_per_s", sps, self.step)
        self.writer.add_scalar("perf/updates_per_s", ups, self.step)
        if self._lag is not None:  # collector "async": learner updates since the acting weights were published
            self.writer.add_scalar("perf/policy_lag_updates", self._lag, self.step)
        self.curve.append({"step": self.step, "success_rate_20": self._success(),
                           "return_20": float(np.mean(self.recent_return)) if self.recent_return else 0.0,
                           "steps_per_s": sps})


def train(cfg: TrainConfig, sac: Optional[SACConfig] = None, run_dir: str | Path = "logs/run",
          resume: bool = False, workers: Optional[int] = None) -> int:
    """Train one option; see `Trainer`. With `cfg.select_from`, then choose policy.pt among the snapshots on
    validation episodes (`hrl.train.select`) in `workers` processes (default: one per core). Holds `run_dir`'s lock
    (`hrl.runlock.RunLock`) throughout, so a second process on the same folder is refused at once; a folder that
    holds a run is refused without `resume`."""
    with RunLock(run_dir):
        rc = Trainer(cfg, sac or SACConfig(seed=cfg.seed), run_dir, resume).train()
        if rc == 0 and cfg.select_from:
            from hrl.parallel import default_workers
            from hrl.train.select import select_policy

            rec = select_policy(run_dir, cfg, workers or default_workers())
            print(f"policy.pt: the snapshot of step {rec['chosen_step']} ({rec['chosen_score']:.1%} on "
                  f"{cfg.select_episodes} validation episodes; every score in {run_dir}/selection.json)",
                  file=sys.stderr)
        return rc
