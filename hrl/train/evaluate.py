"""Deterministic evaluation of a trained option: Eq. 20 for reach; Eq. 21, object in bin and drops for place."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np

from hrl.progress import progress
from hrl.train import checkpoint as ckpt
from hrl.train.config import TrainConfig
from hrl.train.sac_trainer import make_option_env

#: Evaluation episodes use seeds far from training's (training uses seed * 1_000_003 + e).
EVAL_SEED_OFFSET = 10**9


def evaluate_policy(env: Any, option: str, policy: Callable[[np.ndarray], np.ndarray], episodes: int,
                    seed: int, desc: str = "eval", log_mcap: Optional[str | Path] = None,
                    metadata: Optional[dict[str, Any]] = None) -> dict[str, Any]:
    """Run `episodes` episodes (seeds seed, seed+1, ...) of `policy` on `env` and tally the outcomes.

    With `log_mcap`, each episode is written to DIR/ep_NNNNNN.mcap as one option run.
    """
    import contextlib

    from hrl.mcaplog import EpisodeLogger, episode_path
    from options.base import Reason
    from options.builtin import release_outside_episode
    from options.runner import OptionResult

    success = placed = dropped = 0
    steps: list[int] = []
    sim_steps, t0 = 0, time.perf_counter()
    with progress(total=episodes, desc=desc, unit="ep") as bar:
        for i in range(episodes):
            obs, info = env.reset(seed=EVAL_SEED_OFFSET + seed + i)
            bind = getattr(policy, "bind", None)
            if bind is not None:  # scripted controllers read the sim of the episode they act in
                bind(env.unwrapped)
            n, terminated, truncated, lost, ret = 0, False, False, False, 0.0
            log = (EpisodeLogger(episode_path(log_mcap, i), env, dict(metadata or {}, seed=EVAL_SEED_OFFSET + seed + i))
                   if log_mcap else contextlib.nullcontext())
            with log:
                if log_mcap:
                    log.on_option("start", option, 0)
                while not (terminated or truncated):
                    action = policy(obs)
                    obs, reward, terminated, truncated, info = env.step(action)
                    n += 1
                    ret += reward
                    lost |= option == "place" and not info["object_in_hand"]
                    if log_mcap:
                        log.on_step(n, action, obs, reward, info)
                if log_mcap:
                    reason = Reason.SUCCESS if terminated else Reason.TIMEOUT
                    log.on_option("end", OptionResult(option, reason, n, ret, obs, info, terminated, truncated), n)
                    log.close({"success": bool(terminated), "steps": n, "return": ret})
            success += bool(terminated)
            steps.append(n)
            sim_steps += n
            if option == "place":
                dropped += lost
                if terminated and not lost:
                    # Eq. 21 met with the object in hand: open the gripper and let it fall into the bin
                    placed += release_outside_episode(env.unwrapped)
            bar.update(1)
            bar.set_postfix(success=f"{success / (i + 1):.0%}")
    wall = time.perf_counter() - t0
    out: dict[str, Any] = {
        "option": option,
        "episodes": episodes,
        "seed": seed,
        "success_rate": success / episodes,
        "mean_steps": float(np.mean(steps)),
        "steps_per_s": sim_steps / wall,
    }
    if option == "place":
        out["object_placed_rate"] = placed / episodes
        out["dropped_rate"] = dropped / episodes
    return out


def evaluate_checkpoint(option: str, checkpoint: Optional[str | Path], episodes: int, seed: int,
                        reach_checkpoint: Optional[str] = None, object: Optional[str] = None,
                        log_mcap: Optional[str] = None) -> dict[str, Any]:
    """Evaluate an option checkpoint (or the scripted controller when `checkpoint` is None)."""
    cfg = TrainConfig(option=option, seed=seed, reach_checkpoint=reach_checkpoint, object=object)
    env = make_option_env(cfg)
    if checkpoint is None:
        from options import ScriptedPlace, ScriptedReach

        policy: Callable[[np.ndarray], np.ndarray] = ScriptedReach() if option == "reach" else ScriptedPlace()
    else:
        policy = ckpt.load_policy(checkpoint)
    from hrl.mcaplog import file_digest

    meta = {"manager": f"eval-option {option}", "checkpoints": {option: file_digest(checkpoint)}}
    result = evaluate_policy(env, option, policy, episodes, seed, desc=f"eval {option}", log_mcap=log_mcap,
                             metadata=meta)
    result["checkpoint"] = str(checkpoint) if checkpoint else "scripted"
    return result
