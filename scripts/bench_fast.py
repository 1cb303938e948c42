"""Benchmark `envs.fast.FastStepper` against robosuite's `env.step` and raw MuJoCo, in one run.

Prints control steps/s (1 control step = 25 x 0.002 s of physics) for:
  robosuite `env.step` (reference), FastStepper (exact), raw `mujoco.mj_step(m, d, 25)` with the
  control held (the physics limit of one core), a held-compensation variant (compensation computed
  once per control step: not exact, its divergence is printed), an `mjcb_control` callback variant
  (exact, but a process-global hook, so not used), robosuite's soft reset time and `fast_reset`'s.

    python scripts/bench_fast.py [--episodes 6] [--steps 300]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any, Callable

import mujoco
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from envs.fast import FastStepper, fast_reset  # noqa: E402
from envs.scene import make_pick_place, reseed  # noqa: E402


def _arm_ctrl(fs: FastStepper, a: np.ndarray) -> None:
    """Hold-variant control: arm goal + the compensation currently in data (one value per control step)."""
    np.clip(np.clip(a[:7] * fs._a_scale, fs._tau_lo, fs._tau_hi) + fs._bias_arm, fs._arm_lo, fs._arm_hi,
            out=fs._ctrl_arm)
    grip = fs._g_bias + fs._g_weight * fs._gripper.format_action(a[7:])
    fs._ctrl_grip[:] = np.clip(grip, fs._grip_lo, fs._grip_hi)


def held_step(fs: FastStepper, a: np.ndarray) -> None:
    """Not exact: compensation from the first substep's state, held for all 25 substeps."""
    m, d = fs._model, fs._data
    mujoco.mj_step1(m, d)
    _arm_ctrl(fs, a)
    mujoco.mj_step2(m, d)
    mujoco.mj_step(m, d, fs._nsub - 1)


def raw_step(fs: FastStepper, a: np.ndarray) -> None:
    """The physics limit: one Python-level call of 25 mj_step with the control held."""
    _arm_ctrl(fs, a)
    mujoco.mj_step(fs._model, fs._data, fs._nsub)


def callback_stepper(fs: FastStepper) -> Callable[[np.ndarray], None]:
    """Exact variant through mujoco's global control callback (runs inside mj_step, after mj_step1's stages)."""
    g, ctrl, bias, lo, hi = fs._goal, fs._ctrl_arm, fs._bias_arm, fs._arm_lo, fs._arm_hi

    def cb(m: Any, d: Any) -> None:
        np.add(g, bias, out=ctrl)
        np.maximum(ctrl, lo, out=ctrl)
        np.minimum(ctrl, hi, out=ctrl)

    def step(a: np.ndarray) -> None:
        np.clip(a[:7] * fs._a_scale, fs._tau_lo, fs._tau_hi, out=g)
        fs._ctrl_grip[:] = np.clip(fs._g_bias + fs._g_weight * fs._gripper.format_action(a[7:]),
                                   fs._grip_lo, fs._grip_hi)
        mujoco.set_mjcb_control(cb)
        try:
            mujoco.mj_step(fs._model, fs._data, fs._nsub)
        finally:
            mujoco.set_mjcb_control(None)
        fs.env.timestep += 1
        fs.env.cur_time += fs.env.control_timestep

    return step


def timed(
    env: Any, variants: dict[str, Callable[[np.ndarray], Any]], actions: np.ndarray
) -> dict[str, tuple[float, float]]:
    """(wall, CPU) seconds in each variant's step over episodes of actions.

    Episodes are interleaved across variants (episode 0 of each, then episode 1, ...) so that a
    change of load on a shared machine hits all variants alike; resets are not timed.
    """
    totals = {name: [0.0, 0.0] for name in variants}
    for ep, acts in enumerate(actions):
        for name, step in variants.items():
            reseed(env, ep)
            env.reset()
            t0, c0 = time.perf_counter(), time.process_time()
            for a in acts:
                step(a)
            totals[name][0] += time.perf_counter() - t0
            totals[name][1] += time.process_time() - c0
    return {name: (w, c) for name, (w, c) in totals.items()}


def divergence(steps: int) -> float:
    """Max |qpos| difference (rad or m) between the exact stepper and the held variant over `steps` steps."""
    a_env, b_env = make_pick_place("can", seed=0), make_pick_place("can", seed=0)
    for e in (a_env, b_env):
        reseed(e, 0)
        e.reset()
    fa, fb = FastStepper(a_env), FastStepper(b_env)
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(steps):
        a = rng.uniform(-1, 1, 8)
        fa.step(a)
        held_step(fb, a)
        worst = max(worst, float(np.abs(a_env.sim.data.qpos - b_env.sim.data.qpos).max()))
    return worst


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=6)
    p.add_argument("--steps", type=int, default=300)
    args = p.parse_args()
    env = make_pick_place("can", seed=0)
    fs = FastStepper(env)
    actions = np.random.default_rng(0).uniform(-1, 1, (args.episodes, args.steps, 8))
    n = args.episodes * args.steps

    variants: dict[str, Callable[[np.ndarray], Any]] = {
        "robosuite env.step": env.step,
        "FastStepper.step (exact)": fs.step,
        "raw mj_step(m, d, 25), held ctrl": lambda a: raw_step(fs, a),
        "held compensation (inexact)": lambda a: held_step(fs, a),
        "mjcb_control callback (exact)": callback_stepper(fs),
    }
    secs = timed(env, variants, actions)
    ref, limit = secs["robosuite env.step"], secs["raw mj_step(m, d, 25), held ctrl"]
    print(f"{n} control steps per variant (1 step = 25 x 0.002 s); wall clock, and CPU time in brackets")
    print(f"{'variant':36s} {'steps/s':>16s} {'x robosuite':>16s} {'% of physics':>18s}")
    for name, (w, c) in secs.items():
        print(f"{name:36s} {n / w:7.0f} ({n / c:6.0f}) {ref[0] / w:7.2f} ({ref[1] / c:6.2f}) "
              f"{100 * limit[0] / w:7.1f}% ({100 * limit[1] / c:5.1f}%)")

    resets = []
    for i in range(100):
        t0 = time.perf_counter()
        env.reset()
        resets.append(time.perf_counter() - t0)
    fast = []
    for i in range(100):
        t0 = time.perf_counter()
        fast_reset(env)
        fast.append(time.perf_counter() - t0)
    print(f"robosuite soft reset (hard_reset=False): median {1e3 * np.median(resets):.2f} ms, "
          f"p90 {1e3 * np.percentile(resets, 90):.2f} ms")
    print(f"fast_reset (equivalent):                 median {1e3 * np.median(fast):.2f} ms, "
          f"p90 {1e3 * np.percentile(fast, 90):.2f} ms")
    print(f"held-compensation divergence, {args.steps} random steps: max |dqpos| = {divergence(args.steps):.2e}")


if __name__ == "__main__":
    main()
