"""Benchmarks measured as ratios to plain robosuite stepping taken in the same run (machines are noisy)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable

import mujoco
import numpy as np
from hrl.errors import UserError


def _rate(fn: Callable[[], None], n: int) -> float:
    """Calls per second of `fn` over `n` calls."""
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return n / (time.perf_counter() - t0)


def _stepper(env: Any, rng: np.random.Generator, full: bool) -> Callable[[], None]:
    """Random-action stepping: `full` through env.step (obs, reward, info), else the raw advance."""
    state = {"t": 0}

    def step() -> None:
        a = rng.uniform(-1, 1, 8).astype(np.float32)
        if full:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        else:
            env.advance(a)
            state["t"] += 1
            if state["t"] % 300 == 0:
                env.robosuite.reset() if env._fast is None else env.reset()

    return step


def _random_buffer(rng: np.random.Generator) -> Any:
    """A replay buffer of 5,000 random transitions (Eq. 9 observations, Eq. 10 actions), to time SAC updates on."""
    from hrl.sac import ReplayBuffer

    buf = ReplayBuffer(52, 8, 10_000)
    x = rng.normal(size=(5000, 52)).astype(np.float32)
    buf.add_batch(x, rng.uniform(-1, 1, (5000, 8)), rng.normal(size=5000), x, np.zeros(5000), np.zeros(5000))
    return buf


class _Reference:
    """Plain robosuite stepping (JOINT_TORQUE, robosuite's own step and reset): timed when made and again at
    `finish`, whose mean every ratio of a benchmark divides by (the machine drifts)."""

    def __init__(self, seed: int) -> None:
        import envs

        self.rng = np.random.default_rng(seed)
        self.env = envs.make("reach", seed=seed, fast=False)
        self.env.reset(seed=seed)
        self.before = self.measure()

    def measure(self) -> float:
        return _rate(_stepper(self.env, self.rng, full=False), 600)

    def finish(self) -> dict[str, Any]:
        """{"robosuite_steps_per_s": the mean, "robosuite_before_after": both}; closes the env."""
        after = self.measure()
        self.env.close()
        return {"robosuite_steps_per_s": (self.before + after) / 2, "robosuite_before_after": [self.before, after]}


def bench_sim(steps: int = 1500, vec_sizes: tuple[int, ...] = (1, 2, 4), seed: int = 0) -> dict[str, Any]:
    """Control steps/s of: robosuite (reference), our env, the physics limit, and vector envs."""
    import envs

    rng = np.random.default_rng(seed)
    plain = envs.make("reach", seed=seed, fast=False)
    plain.reset(seed=seed)
    fast = envs.make("reach", seed=seed)
    fast.reset(seed=seed)
    out: dict[str, Any] = {}
    # interleave the measurements so that background load hits them alike
    ref, ours, raw = [], [], []
    m, d = fast.model, fast.data
    nsub = int(round(fast.robosuite.control_timestep / m.opt.timestep))
    for _ in range(3):
        ref.append(_rate(_stepper(plain, rng, full=False), steps // 3))
        ours.append(_rate(_stepper(fast, rng, full=True), steps // 3))
        fast.reset(seed=seed)
        raw.append(_rate(lambda: mujoco.mj_step(m, d, nsub), steps // 3))
    fast.reset(seed=seed)
    out["robosuite_steps_per_s"] = float(np.median(ref))
    out["fast_env_steps_per_s"] = float(np.median(ours))
    out["physics_limit_steps_per_s"] = float(np.median(raw))
    out["fast_env_ratio"] = out["fast_env_steps_per_s"] / out["robosuite_steps_per_s"]
    out["physics_limit_ratio"] = out["physics_limit_steps_per_s"] / out["robosuite_steps_per_s"]
    out["fast_env_fraction_of_physics_limit"] = out["fast_env_steps_per_s"] / out["physics_limit_steps_per_s"]
    resets = []
    for i in range(50):
        t0 = time.perf_counter()
        fast.reset(seed=i)
        resets.append(time.perf_counter() - t0)
    out["reset_ms_median"] = float(np.median(resets) * 1e3)
    plain.close()
    fast.close()
    vec: dict[str, float] = {}
    rates: dict[int, list[float]] = {n: [] for n in vec_sizes}
    vecs = {n: envs.make_vec("reach", num_envs=n, seed=seed) for n in vec_sizes}
    try:
        acts = {n: rng.uniform(-1, 1, (64, n, 8)).astype(np.float32) for n in vec_sizes}
        for n, v in vecs.items():
            v.reset(seed=seed)
            for a in acts[n][:8]:
                v.step(a)  # warm up
        for _ in range(3):  # interleaved rounds, as above: the median of each size
            for n, v in vecs.items():
                k = max(steps // (2 * n), 64)
                t0 = time.perf_counter()
                for i in range(k):
                    v.step(acts[n][i % 64])
                rates[n].append(n * k / (time.perf_counter() - t0))
    finally:
        for v in vecs.values():
            v.close()
    vec = {str(n): float(np.median(r)) for n, r in rates.items()}
    out["vec_steps_per_s"] = vec
    base = vec[str(vec_sizes[0])] / vec_sizes[0]
    out["vec_scaling_efficiency"] = {k: s / (int(k) * base) for k, s in vec.items()}
    out["vec_ratio"] = {k: s / out["robosuite_steps_per_s"] for k, s in vec.items()}
    return out


#: End-to-end training variants of `bench_train`: name -> (SAC overrides, torch threads of the learner, how env
#: and learner share the machine: "serial", "env_process" (the env in a worker, stepped while the updates run, the
#: same weights bit for bit) or "async" (`hrl.train.collector`: a collector process acting with the newest
#: weights)). "recipe" is an earlier reach recipe (reach_yaw_bc.json, in git history): batch 256, 2 updates every
#: 4 env steps. "utd025" keeps the batch and halves the update frequency (1 update every 4 steps). "reach" is the
#: packaged reach recipe's SAC settings (`hrl/recipes/reach.json`: UTD 0.25, 2 threads, the behaviour-cloning
#: term on 500 demonstration steps, collected before the clock starts); "_bf16" runs its update's products in bfloat16,
#: "_b128" samples batches of 128 instead of the recipe's 256.
TRAIN_VARIANTS: dict[str, tuple[dict[str, Any], int, str]] = {
    "recipe": ({"updates_per_step": 0.5, "update_every": 2}, 1, "serial"),
    "recipe_2threads": ({"updates_per_step": 0.5, "update_every": 2}, 2, "serial"),
    "recipe_overlapped": ({"updates_per_step": 0.5, "update_every": 2}, 1, "env_process"),
    "utd025": ({"updates_per_step": 0.25, "update_every": 4}, 1, "serial"),
    "utd025_2threads": ({"updates_per_step": 0.25, "update_every": 4}, 2, "serial"),
    "utd025_overlapped": ({"updates_per_step": 0.25, "update_every": 4}, 1, "env_process"),
    "utd025_async": ({"updates_per_step": 0.25, "update_every": 4}, 1, "async"),
    "reach": ({"recipe": "reach"}, 2, "serial"),
    "reach_async": ({"recipe": "reach"}, 1, "async"),
    "reach_async_bf16": ({"recipe": "reach", "update_dtype": "bfloat16"}, 1, "async"),
    "reach_async_b128": ({"recipe": "reach", "batch_size": 128}, 1, "async"),
    # place: the packaged place recipe from the shipped reach's states and the braked grasp (Algorithm 1)
    "place": ({"recipe": "place"}, 2, "serial"),
    "place_async": ({"recipe": "place"}, 1, "async"),
    "place_async_bf16": ({"recipe": "place", "update_dtype": "bfloat16"}, 1, "async"),
    "place_async_b128": ({"recipe": "place", "batch_size": 128}, 1, "async"),
}


def bench_train(steps: int = 3000, seed: int = 0, variants: tuple[str, ...] = tuple(TRAIN_VARIANTS)) -> dict[str, Any]:
    """Reference robosuite stepping, our env, SAC updates/s and end-to-end training steps/s, in one run.

    The reference is measured before and after the training variants and averaged (the machine
    drifts); every ratio divides by that mean. Training variants (`TRAIN_VARIANTS`) run `steps` env
    steps each with updates from step 256 on (one batch), so the figures are the steady state, not
    the random warm-up. "overlapped" steps the env in a worker process while the learner updates.
    """
    import tempfile

    import envs
    from hrl.sac import SACAgent, SACConfig
    from hrl.train.config import TrainConfig
    from hrl.train.sac_trainer import Trainer

    unknown = sorted(set(variants) - set(TRAIN_VARIANTS))
    if unknown:
        raise UserError(f"unknown training variants {unknown}; choose from {', '.join(TRAIN_VARIANTS)}")
    reference = _Reference(seed)
    rng = reference.rng  # the rest draws from the same stream, after the reference's first measurement
    fast = envs.make("reach", seed=seed)
    fast.reset(seed=seed)
    ours = _rate(_stepper(fast, rng, full=True), 1500)
    sac = SACConfig(torch_threads=1, learning_starts=1000)
    agent = SACAgent(52, 8, sac)
    buf = _random_buffer(rng)
    ups = _rate(lambda: agent.update(buf.sample(sac.batch_size, rng)), 200)
    e2e: dict[str, float] = {}
    steady: dict[str, float] = {}
    for name in variants:
        overrides, threads, mode = TRAIN_VARIANTS[name]
        train_kw: dict[str, Any] = {}
        if overrides.get("recipe"):
            from hrl import recipes
            from hrl.defaults import SHIPPED

            option = overrides["recipe"]
            recipe = recipes.load(option)
            extra = {k: v for k, v in overrides.items() if k != "recipe"}
            overrides = {**{k: v for k, v in recipe.sac.items() if k != "torch_threads"}, **extra}
            train_kw = {"option": option, "success_bonus": recipe.train.get("success_bonus", 0.0), "demo_steps": 500}
            if option == "place":
                train_kw["reach_checkpoint"] = str(SHIPPED["reach"])
        sac_cfg = SACConfig(**{**overrides, "torch_threads": threads, "learning_starts": 256})
        with tempfile.TemporaryDirectory() as tmp:
            cfg = TrainConfig(steps=steps, checkpoint_every=10**9, log_every=500, env_process=mode == "env_process",
                              collector="async" if mode == "async" else "serial", **train_kw)
            tr = Trainer(cfg, sac_cfg, tmp)
            t0 = time.perf_counter()
            tr.train()
            e2e[name] = steps / (time.perf_counter() - t0)
            # the steady state: the trainer's own steps/s per log interval, after the first 1,000 steps
            rates = [c["steps_per_s"] for c in tr.curve if c["step"] > 1000]
            steady[name] = float(np.median(rates)) if rates else e2e[name]
    import torch

    torch.set_num_threads(1)  # the 2-thread variant set it process-wide; measure the reference as before
    ref_d = reference.finish()
    ref = ref_d["robosuite_steps_per_s"]
    return {
        **ref_d,
        "env_steps_per_s": ours, "env_ratio": ours / ref,
        "sac_updates_per_s": ups, "sac_updates_ratio": ups / ref,
        "train_steps_per_s": e2e,
        "train_ratio": {k: v / ref for k, v in e2e.items()},
        "train_steady_steps_per_s": steady,
        "train_steady_ratio": {k: v / ref for k, v in steady.items()},
        "train_variants": {k: dict(TRAIN_VARIANTS[k][0], torch_threads=TRAIN_VARIANTS[k][1],
                                   mode=TRAIN_VARIANTS[k][2]) for k in variants},
        "train_config": "batch 256, 256x256 critics with LayerNorm, updates from step 256; env_process: the env "
                        "steps in a worker process while the learner updates; async: a collector process acts "
                        "with the newest weights while the learner updates (start-up included in the time)",
    }


def bench_eval(episodes: int = 40, seed: int = 20000, workers: int = 0) -> dict[str, Any]:
    """Evaluation speed, control steps/s start-up included, against plain robosuite stepping in the same run.

    Four measurements with the shipped policies: the fixed pick-and-place pipeline (`hrl.api.run`, as Table 2 and
    `hrl run`) and the reach evaluation (`hrl.api.evaluate_option`, as Table 1), each in this process and in
    `workers` processes (0: one per core). The reference is taken before and after and averaged; the episodes are
    the same in both modes (`hrl.parallel`), so their steps are too.
    """
    from hrl import api
    from hrl.defaults import resolve_checkpoint
    from hrl.parallel import default_workers

    n = workers or default_workers()
    if episodes < 1 or n < 1:
        raise UserError("--episodes and --workers must be at least 1")
    reference = _Reference(seed)
    rates: dict[str, float] = {}
    for label, w in (("in_process", 1), (f"workers_{n}", n)):
        results: list = []
        t0 = time.perf_counter()
        api.run("pick_place", "fixed", episodes, seed, workers=w, episode_results=results)
        rates[f"pipeline_{label}"] = sum(r.steps for r in results) / (time.perf_counter() - t0)
        reach = api.evaluate_option("reach", str(resolve_checkpoint("reach", None, False)), episodes, seed,
                                    num_envs=w)
        rates[f"reach_{label}"] = float(reach["steps_per_s"])
    ref_d = reference.finish()
    ref = ref_d["robosuite_steps_per_s"]
    return {
        **ref_d,
        "episodes": episodes, "seed": seed, "workers": n,
        "eval_steps_per_s": rates,
        "eval_ratio": {k: v / ref for k, v in rates.items()},
        "workers_speedup": {k: rates[f"{k}_workers_{n}"] / rates[f"{k}_in_process"] for k in ("pipeline", "reach")},
    }


def bench_manager(iterations: int = 3, seed: int = 0, workers: int = 0) -> dict[str, Any]:
    """Learned-manager training speed: PPO iterations of the shipped pick_place recipe's shape (4 envs x 16
    decisions, under drop:0.3, the shipped reach, recovery reach and place), with the envs stepped in this process
    and in `workers` processes (0: one per core), start-up included, no validation; against plain robosuite stepping
    before and after. Both runs collect the same decisions (`hrl.managers.copy_workers`), so their low-level steps
    are equal and the speed-up is a ratio of wall times: the whole run's (the workers' start-up, about 5-10 s,
    included) and the median iteration's collection time (rsl-rl's Perf/collection_time: the steady state).
    """
    import tempfile

    from hrl import api
    from hrl.defaults import SHIPPED
    from hrl.parallel import default_workers

    n = workers or default_workers()
    if iterations < 1 or n < 1:
        raise UserError("--steps (iterations) and --workers must be at least 1")
    reference = _Reference(seed)
    wall: dict[str, float] = {}
    steps: dict[str, float] = {}
    collect: dict[str, float] = {}
    for label, w in (("in_process", 1), (f"workers_{n}", n)):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            api.train_manager("pick_place", run_dir=tmp, iterations=iterations, seed=seed, eval_every=0, workers=w,
                              reach_checkpoint=SHIPPED["reach"], place_checkpoint=SHIPPED["place"],
                              reach_recovery_checkpoint=SHIPPED["reach_recovery"])
            wall[label] = time.perf_counter() - t0
            steps[label] = _logged_steps(Path(tmp))
            collect[label] = _scalar_median(Path(tmp), "Perf/collection_time")
    return {
        **reference.finish(),
        "iterations": iterations, "seed": seed, "workers": n,
        "wall_s": wall, "finished_episode_steps": steps, "collection_s_per_iteration": collect,
        "workers_speedup": wall["in_process"] / wall[f"workers_{n}"],
        "workers_speedup_per_iteration": collect["in_process"] / collect[f"workers_{n}"],
    }


def _scalars(run_dir: Path, suffix: str) -> list[float]:
    """The values of the TensorBoard scalar whose tag ends with `suffix` in `run_dir` ([] where there is none)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir))
    acc.Reload()
    tag = next((t for t in acc.Tags().get("scalars", []) if t.endswith(suffix)), None)
    return [e.value for e in acc.Scalars(tag)] if tag else []


def _logged_steps(run_dir: Path) -> float:
    """The per-iteration means of the finished training episodes' low-level steps, summed: a check that two runs
    collected the same episodes."""
    return float(sum(_scalars(run_dir, "low_level_steps")))


def _scalar_median(run_dir: Path, tag: str) -> float:
    """The median over iterations of a TensorBoard scalar (NaN where it was not logged)."""
    values = _scalars(run_dir, tag)
    return float(np.median(values)) if values else float("nan")


def bench_update(updates: int = 200, seed: int = 0, threads: tuple[int, ...] = (1, 2),
                 dtypes: tuple[str, ...] = ("float32", "bfloat16")) -> dict[str, Any]:
    """The SAC update of the reach recipe (`hrl/recipes/reach.json`: batch 256, 256x256, LayerNorm critics, the
    behaviour-cloning term) against this machine's own matrix-multiply rate, in one run, per torch thread count.

    FLOPs per update come from torch's own counter (`torch.utils.flop_counter`: the matrix products of the forward
    and backward passes). The reference is a 256x256 by 256x256 float32 product, the update's largest shape, timed
    the same way. `update_vs_gemm` is the share of that rate the update reaches: near 1, only fewer FLOPs per env
    step (a smaller batch or network, fewer updates) make training faster; well below it, the update's other
    work (small layers, element-wise ops, the optimiser) does. Keys "N bfloat16" time the same update with
    `SACConfig.update_dtype` "bfloat16" (bfloat16 products), against the same float32 reference.
    """
    import torch
    from torch.utils.flop_counter import FlopCounterMode

    from hrl import recipes
    from hrl.sac import SACAgent, SACConfig

    if updates < 1:
        raise UserError("--steps (updates per measurement) must be at least 1")
    rng = np.random.default_rng(seed)
    sac_d = {k: v for k, v in recipes.load("reach").sac.items() if k != "torch_threads"}
    buf = _random_buffer(rng)
    before = torch.get_num_threads()
    out: dict[str, Any] = {"batch_size": sac_d.get("batch_size"), "recipe": "reach", "per_threads": {}}
    try:
        for n, dtype in [(n, d) for d in dtypes for n in threads]:
            agent = SACAgent(52, 8, SACConfig(**{**sac_d, "update_dtype": dtype}, torch_threads=n))
            bs = agent.cfg.batch_size

            def update() -> None:
                agent.update(buf.sample(bs, rng), buf.sample(bs, rng))

            for _ in range(10):
                update()
            with FlopCounterMode(display=False) as counter:
                update()
            flops = float(counter.get_total_flops())
            ups = _rate(update, updates)
            a, b = torch.randn(256, 256), torch.randn(256, 256)
            gemm = 2 * 256**3 * _rate(lambda: a @ b, 20 * updates)
            out["update_gflop"] = flops / 1e9
            key = str(n) if dtype == "float32" else f"{n} {dtype}"
            out["per_threads"][key] = {"update_ms": 1e3 / ups, "update_gflops": flops * ups / 1e9,
                                          "gemm_gflops": gemm / 1e9, "update_vs_gemm": flops * ups / gemm}
    finally:
        torch.set_num_threads(before)
    return out
