"""An asynchronous collector for SAC ("SAC with N actors", docs/SCALING.md, with one actor): a process that
steps the option's env with the newest actor weights while the learner updates.

The learner (`hrl.train.sac_trainer.Trainer`, `collector="async"`) owns the agent, the replay buffer, the logs and
the checkpoints. The collector process owns the env and a copy of the actor. They meet in three places:

- **Transitions** go learner-ward in chunks of `update_every` env steps (one `Chunk` per queue message).
- **Weights** go collector-ward through shared memory: the learner publishes the actor's parameters and the
  observation statistics after each chunk's updates, under a lock, with a version (the learner's update count);
  the collector copies them before each chunk when the version has changed.
- **Credits** bound how far the collector runs ahead: it takes one before each chunk and the learner gives one
  back after it has stored that chunk and run its updates. With `ahead` credits the actor is at most
  `ahead` chunks of updates behind the learner.

The update-to-data ratio is the recipe's exactly: the learner runs `SACConfig.updates_due(prev, step)` updates
after storing each chunk, so after S env steps it has run the same number of updates as the serial loop. What
differs is which weights acted (up to `ahead` chunks old), so runs are not bit-for-bit reproducible; the serial
loop (`collector="serial"`) is, and resumes bit for bit.
"""

from __future__ import annotations

import os
import queue as queue_mod
import traceback
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from hrl.errors import UserError
from hrl.parallel import one_thread_env

#: Chunks the collector may run ahead of the learner (see the module docstring).
AHEAD: int = 2
#: Seconds between checks that the collector is still alive while waiting for a chunk.
POLL_S: float = 1.0


@dataclass
class Chunk:
    """`n` consecutive transitions of the collector's env, and the episodes that ended in them.

    Arrays: obs and next_obs (n, obs_dim) float32 (next_obs is the true last observation where an episode
    ended), actions (n, act_dim) float32 in [-1, 1], rewards (n,) with the success bonus added, terminated and
    truncated (n,) bool. `ends`: (success, return, length) per finished episode, in order. `version`: the learner
    update count of the weights that acted (-1: the random warm-up). `replays`: see the field.
    """

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    ends: list[tuple[bool, float, int]] = field(default_factory=list)
    version: int = -1
    replays: int = 0
    """Episodes started in this chunk that restart an earlier failed one (`TrainConfig.replay_failed`)."""
    labels: Optional[np.ndarray] = None
    """(n, act_dim): the scripted reach's action at each obs (`TrainConfig.expert_labels`), else None."""

    def __len__(self) -> int:
        return len(self.rewards)


def replayed_starts(info: dict[str, Any], done: Any = None) -> int:
    """How many of a vector env's resets in this step restored a failed start (reset info `replayed_start`,
    `envs.replay_starts`), among the envs where `done` (default: all)."""
    flags = info.get("replayed_start")
    if flags is None:
        return 0
    flags = np.asarray(flags, dtype=bool)
    return int(flags.sum() if done is None else flags[np.asarray(done, dtype=bool)].sum())


class SharedWeights:
    """The actor's parameters and the observation statistics in shared memory, with a version and a lock."""

    def __init__(self, agent: Any, ctx: Any) -> None:
        self.tensors = {**{f"actor.{k}": v.detach().cpu().clone().share_memory_()
                           for k, v in agent.actor.state_dict().items()},
                        **{f"obs_rms.{k}": v.detach().cpu().clone().share_memory_()
                           for k, v in agent.obs_rms.state_dict().items()}}
        self.lock = ctx.Lock()
        self.version = ctx.Value("q", -1, lock=False)

    def publish(self, agent: Any) -> None:
        """Copy `agent`'s actor and observation statistics in (learner side); the version becomes its update count."""
        import torch

        src = {**{f"actor.{k}": v for k, v in agent.actor.state_dict().items()},
               **{f"obs_rms.{k}": v for k, v in agent.obs_rms.state_dict().items()}}
        with self.lock, torch.no_grad():
            for k, t in self.tensors.items():
                t.copy_(src[k])
            self.version.value = int(agent.num_updates)

    def pull(self, actor: Any, obs_rms: Any, have: int) -> int:
        """Copy the shared weights into `actor` and `obs_rms` (collector side) when their version is not `have`;
        returns the version now held."""
        import torch

        if self.version.value == have:
            return have
        with self.lock, torch.no_grad():
            for name, module in (("actor.", actor), ("obs_rms.", obs_rms)):
                for k, v in module.state_dict().items():
                    v.copy_(self.tensors[name + k])
            return int(self.version.value)


def _collect(cfg: Any, sac: Any, dims: tuple[int, int], start: tuple[int, int], weights: SharedWeights,
             out: Any, credits: Any, stop: Any) -> None:
    """The collector process: chunks of transitions from env step start[0] (episode start[1]) to cfg.steps."""
    try:
        _collect_loop(cfg, sac, dims, start, weights, out, credits, stop)
    except BaseException as exc:  # noqa: BLE001 - sent to the learner, which raises it
        out.put(("error", isinstance(exc, UserError), str(exc), traceback.format_exc()))


def _collect_loop(cfg: Any, sac: Any, dims: tuple[int, int], start: tuple[int, int], weights: SharedWeights,
                  out: Any, credits: Any, stop: Any) -> None:
    import torch

    from hrl.sac.networks import Actor, RunningMeanStd
    from hrl.train.sac_trainer import episode_seed, make_option_vec

    torch.set_num_threads(1)
    parent = os.getppid()
    obs_dim, act_dim = dims
    actor = Actor(obs_dim, act_dim, sac.hidden)
    rms = RunningMeanStd(obs_dim, clip=sac.obs_clip)
    gen = torch.Generator()
    gen.manual_seed(sac.seed + 2)
    step, episode = start
    rng = np.random.default_rng([cfg.seed, 5, step])
    env = make_option_vec(cfg, 1)
    label = expert_labeller(cfg, env)
    try:
        obs, _ = env.reset(seed=episode_seed(cfg, episode))
        have, ret, length = -1, 0.0, 0
        while step < cfg.steps:
            while not credits.acquire(timeout=POLL_S):
                if stop.is_set() or os.getppid() != parent:  # stopped, or the learner died (kill -9)
                    return
            if stop.is_set():
                return
            n = min(sac.update_every - step % sac.update_every, cfg.steps - step)
            rows: list[tuple] = []
            labels: list[np.ndarray] = []
            ends: list[tuple[bool, float, int]] = []
            replays = 0
            if step + n > sac.learning_starts or cfg.init_from:
                have = weights.pull(actor, rms, have)
            for _ in range(n):
                if step < sac.learning_starts and not cfg.init_from:  # a fine-tune warms up with its own policy
                    a = rng.uniform(-1.0, 1.0, size=(1, act_dim)).astype(np.float32)
                else:
                    with torch.inference_mode():
                        x = torch.as_tensor(obs, dtype=torch.float32)
                        a = actor.sample_action(rms(x) if sac.normalize_obs else x, gen).numpy()
                if label is not None:  # the state the sim is in, before the step
                    labels.append(label())
                next_obs, r, term, trunc, info = env.step(a)
                r = r + cfg.success_bonus * term
                real_next = next_obs.copy()
                if term[0] or trunc[0]:
                    real_next[0] = info["final_obs"][0]
                rows.append((obs[0], a[0], float(r[0]), real_next[0], bool(term[0]), bool(trunc[0])))
                ret, length = ret + float(r[0]), length + 1
                if term[0] or trunc[0]:
                    ends.append((bool(term[0]), ret, length))
                    replays += replayed_starts(info)
                    ret, length = 0.0, 0
                obs, step = next_obs, step + 1
            o, a_, r_, nx, te, tr = zip(*rows)
            out.put(("chunk", Chunk(np.stack(o), np.stack(a_), np.asarray(r_), np.stack(nx), np.asarray(te),
                                    np.asarray(tr), ends, have if step > sac.learning_starts else -1, replays,
                                    np.stack(labels) if labels else None)))
    finally:
        env.close()


def expert_labeller(cfg: Any, env: Any) -> Optional[Any]:
    """With `cfg.expert_labels`: a callable giving the scripted reach's action (act_dim,) float32 in [-1, 1] at the
    state the in-process vector env `env`'s one env is in; else None."""
    if not cfg.expert_labels:
        return None
    from envs.start_states import scripted_reach_action

    inner = env.envs[0].unwrapped
    return lambda: np.clip(scripted_reach_action(inner), -1.0, 1.0).astype(np.float32)


class AsyncCollector:
    """The learner's end: starts the collector process, hands out its chunks, publishes weights, gives credits."""

    def __init__(self, cfg: Any, sac: Any, agent: Any, step: int, episode: int, ahead: int = AHEAD) -> None:
        import torch.multiprocessing as tmp

        ctx = tmp.get_context("spawn")
        self.weights = SharedWeights(agent, ctx)
        self.weights.publish(agent)
        self.out, self.credits, self.stop = ctx.Queue(), ctx.Semaphore(ahead), ctx.Event()
        with one_thread_env():
            self.proc = ctx.Process(target=_collect, daemon=True,
                                    args=(cfg, sac, (agent.obs_dim, agent.act_dim), (step, episode), self.weights,
                                          self.out, self.credits, self.stop))
            self.proc.start()

    def get(self) -> Chunk:
        """The next chunk; raises the collector's error (a UserError as itself), or names its exit code if it died."""
        while True:
            try:
                msg = self.out.get(timeout=POLL_S)
            except queue_mod.Empty:
                if self.proc.exitcode is not None:
                    raise RuntimeError(f"the collector process exited (code {self.proc.exitcode}) before the run "
                                       "ended; rerun with collector 'serial' to see the error in this process") from None
                continue
            if msg[0] == "chunk":
                return msg[1]
            _, user, text, tb = msg
            if user:
                raise UserError(text)
            raise RuntimeError(f"the collector process failed: {text}\n--- collector traceback ---\n{tb}")

    def done_with_chunk(self, agent: Any) -> None:
        """After a chunk is stored and its updates run: publish `agent`'s weights, return a credit."""
        self.weights.publish(agent)
        self.credits.release()

    def close(self) -> None:
        """Stop the collector (it exits at its next credit wait) and reap it."""
        self.stop.set()
        self.credits.release()
        self.proc.join(timeout=30)
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(timeout=5)
        self.out.close()
        self.out.cancel_join_thread()


__all__ = ("AsyncCollector", "Chunk", "SharedWeights", "AHEAD", "expert_labeller")
