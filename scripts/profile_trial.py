"""Where a trial's time goes: timers around the functions of a scaled-down reach training, place training and reach
evaluation put each second in a category (env step, reset, start-state production, acting, SAC update, replay
sampling, logging, checkpoints, demonstrations), then scale it to the packaged recipes' full counts (issue 27,
docs/PERFORMANCE.md). Timers, not cProfile: cProfile's per-call cost on torch's many small Python calls slowed the
SAC update several-fold and skewed the split.

    python scripts/profile_trial.py --json results/profile/trial.json

A call inside another timed call counts for the outer one only, so the categories add up to the wall time with
"other" (the loop's own Python, progress bar, vector-env bookkeeping); `nested_s` shows what the outer ones spent
(demonstrations > env step, reset > start-state production, ...). The cost per env step and per demonstration step
times the recipe's counts gives the full-run estimate, to set beside the stage times `hrl reproduce` measured.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

ROOT = Path(__file__).resolve().parents[1]


class Timers:
    """Wall-clock seconds per category, from wrappers put around the functions that do each job. A call made
    inside another timed call counts for the outer one only (so the categories add up), and also under
    `nested` (outer > inner) to show what the outer one spent it on."""

    def __init__(self) -> None:
        self.s: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self.nested: dict[str, float] = {}
        self._stack: list[str] = []
        self._undo: list[tuple[Any, str, Any]] = []

    def wrap(self, owner: Any, attr: str, label: str) -> None:
        fn = getattr(owner, attr)
        timers = self

        def timed(*a: Any, **kw: Any) -> Any:
            outer = timers._stack[0] if timers._stack else None
            timers._stack.append(label)
            t0 = time.perf_counter()
            try:
                return fn(*a, **kw)
            finally:
                dt = time.perf_counter() - t0
                timers._stack.pop()
                if outer is None:
                    timers.s[label] = timers.s.get(label, 0.0) + dt
                    timers.calls[label] = timers.calls.get(label, 0) + 1
                elif outer != label:
                    key = f"{outer} > {label}"
                    timers.nested[key] = timers.nested.get(key, 0.0) + dt

        setattr(owner, attr, timed)
        self._undo.append((owner, attr, fn))

    def restore(self) -> None:
        for owner, attr, fn in reversed(self._undo):
            setattr(owner, attr, fn)
        self._undo.clear()


def _instrument() -> Timers:
    from torch.utils.tensorboard import SummaryWriter

    from envs.pick_place_env import PickPlaceEnv
    from hrl.sac.agent import SACAgent
    from hrl.sac.buffer import ReplayBuffer
    from hrl.train.sac_trainer import Trainer

    t = Timers()
    for owner, attr, label in (
        (Trainer, "_collect_demos", "demonstrations"),
        (Trainer, "save", "checkpoints"),
        (PickPlaceEnv, "_produce_start_state", "start-state production"),
        (PickPlaceEnv, "reset", "reset"),
        (PickPlaceEnv, "step", "env step"),
        (SACAgent, "act", "acting (policy forward)"),
        (SACAgent, "update", "SAC update"),
        (ReplayBuffer, "sample", "replay sampling"),
        (ReplayBuffer, "add_batch", "replay insert"),
        (SACAgent, "update_obs_stats", "observation statistics"),
        (SummaryWriter, "add_scalar", "TensorBoard scalars"),
    ):
        t.wrap(owner, attr, label)
    return t


def _timed(fn: Callable[[], Any]) -> tuple[Timers, float]:
    t = _instrument()
    t0 = time.perf_counter()
    try:
        fn()
    finally:
        t.restore()
    return t, time.perf_counter() - t0


def _report(t: Timers, wall: float) -> dict[str, Any]:
    cats = {k: {"s": v, "calls": t.calls[k], "share": v / wall} for k, v in sorted(t.s.items(), key=lambda kv: -kv[1])}
    rest = wall - sum(t.s.values())
    return {"wall_s": wall, "categories": cats, "other_s": rest, "other_share": rest / wall, "nested_s": t.nested}


def profile_training(option: str, steps: int, demo_steps: int, reach: str | None) -> dict[str, Any]:
    from hrl import api
    from hrl import recipes

    r = recipes.load(option, "default")
    with tempfile.TemporaryDirectory() as tmp:
        train = {"steps": steps, "demo_steps": demo_steps, "checkpoint_every": max(steps // 2, 1)}
        if reach:
            train["reach_checkpoint"] = reach
        t, wall = _timed(lambda: api.train_option(option, Path(tmp) / "run", train=train))
    out = _report(t, wall)
    out.update(steps=steps, demo_steps=demo_steps)
    demo = t.s.get("demonstrations", 0.0)
    per_step = (wall - demo - t.s.get("checkpoints", 0.0)) / steps
    per_demo = demo / max(demo_steps, 1)
    full_steps, full_demo = r.train["steps"], r.train.get("demo_steps", 0)
    out["recipe"] = {"steps": full_steps, "demo_steps": full_demo, "per_env_step_ms": per_step * 1e3,
                     "per_demo_step_ms": per_demo * 1e3,
                     "estimate_min": (per_step * full_steps + per_demo * full_demo) / 60}
    return out


def profile_eval(episodes: int) -> dict[str, Any]:
    from hrl import api
    from hrl.defaults import resolve_checkpoint

    ck = str(resolve_checkpoint("reach", None, False))
    t, wall = _timed(lambda: api.evaluate_option("reach", ck, episodes, 0, num_envs=1))
    return dict(_report(t, wall), episodes=episodes)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--reach-steps", type=int, default=6000)
    p.add_argument("--place-steps", type=int, default=3000)
    p.add_argument("--demo-steps", type=int, default=2000)
    p.add_argument("--eval-episodes", type=int, default=40)
    p.add_argument("--json", default=None)
    a = p.parse_args()
    from hrl.defaults import resolve_checkpoint

    res = {
        "reach_training": profile_training("reach", a.reach_steps, a.demo_steps, None),
        "place_training": profile_training("place", a.place_steps, a.demo_steps,
                                           str(resolve_checkpoint("reach", None, False))),
        "reach_eval": profile_eval(a.eval_episodes),
    }
    text = json.dumps(res, indent=2)
    print(text)
    if a.json:
        from hrl.atomic import write_text_atomic

        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(a.json, text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
