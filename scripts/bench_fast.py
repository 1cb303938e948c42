"""Benchmark `envs.fast.FastStepper` against robosuite's `env.step` and raw MuJoCo, in one run.

Prints control steps/s (1 control step = 25 x 0.002 s of physics) for:
  robosuite `env.step` (reference), FastStepper (exact), raw `mujoco.mj_step(m, d, 25)` with the
  control held (the physics limit of one core), a held-compensation variant (compensation computed
  once per control step: not exact, its divergence is printed), an `mjcb_control` callback variant
  (exact, but a process-global hook, so not used), and robosuite's soft reset time.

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

from envs.fast import FastStepper  # noqa: E402
from envs.scene import make_pick_place, reseed  # noqa: E402


def _arm_ctrl(fs: FastStepper, a: np.ndarray) -> None:
    """Hold-variant control: arm goal + the compensation currently in data (one value per control step)."""
    np.clip(np.clip(a[:7] * fs._a_scale, fs._tau_lo, fs._tau_hi) + fs._bias_arm, fs._arm_lo, fs._arm_hi,
            out=fs._ctrl_arm)
    fs._ctrl_grip[:] = np.clip(fs._g_bias + fs._g_weight * fs._gripper.format_action(a[7:]), fs._grip_lo, fs._grip_hi)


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


def timed(env: Any, step: Callable[[np.ndarray], None], actions: np.ndarray) -> float:
    """Seconds spent in `step` over episodes of actions (resets between episodes, not timed)."""
    total = 0.0
    for ep, acts in enumerate(actions):
        reseed(env, ep)
        env.reset()
        t0 = time.perf_counter()
        for a in acts:
            step(a)
        total += time.perf_counter() - t0
    return total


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
    rates = {name: n / timed(env, step, actions) for name, step in variants.items()}
    ref, limit = rates["robosuite env.step"], rates["raw mj_step(m, d, 25), held ctrl"]
    print(f"{'variant':36s} {'steps/s':>9s} {'x robosuite':>12s} {'% of physics':>13s}")
    for name, r in rates.items():
        print(f"{name:36s} {r:9.0f} {r / ref:12.2f} {100 * r / limit:12.1f}%")

    resets = []
    for i in range(100):
        t0 = time.perf_counter()
        env.reset()
        resets.append(time.perf_counter() - t0)
    lean = []
    for i in range(100):  # the state-changing part of a soft reset only, to show where the time goes
        t0 = time.perf_counter()
        env.sim.reset()
        env._reset_internal()
        env.sim.forward()
        lean.append(time.perf_counter() - t0)
    print(f"robosuite soft reset (hard_reset=False): median {1e3 * np.median(resets):.2f} ms, "
          f"p90 {1e3 * np.percentile(resets, 90):.2f} ms")
    print(f"  of which sim.reset + _reset_internal + sim.forward: median {1e3 * np.median(lean):.2f} ms")
    print(f"held-compensation divergence, {args.steps} random steps: max |dqpos| = {divergence(args.steps):.2e}")


if __name__ == "__main__":
    main()
