"""Measure what MCAP logging adds to an episode's wall time, and the file size, in one run.

Runs N scripted pick-and-place episodes (fixed manager, scripted reach/place) without logging and
with `EpisodeLogger` on the run_episode hooks, `--repeats` times each, alternating the sides so that
drift in machine load hits both alike. The same seed gives the same trajectory, so both sides
simulate the same steps. Each side's time for an episode is its fastest repeat (other processes
only ever add time). Two ratios (logged / plain) are printed:

- wall: wall-clock time, what the target (<= 1.15) is about;
- cpu: CPU time of the simulating thread (`time.thread_time`), which other processes on a busy
  machine do not inflate; on an idle machine the two agree.

Also the file size per 300 steps (target ~1 MB). The one-time scene build (mesh decimation,
cached per model) is reported on its own.

    python scripts/bench_logging.py [--episodes 8] [--repeats 3] [--seed 0] [--out DIR] [--scene-period 2]
                                    [--max-ratio 1.15]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import envs  # noqa: E402
from hrl.episode import run_episode  # noqa: E402
from hrl.managers import FixedManager  # noqa: E402
from hrl.mcaplog import EpisodeLogger, episode_outcome, episode_path  # noqa: E402
from hrl.mcaplog.writer import SCENE_PERIOD_S, scene_spec_for  # noqa: E402
from hrl.stack import build_options  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=8, help="episodes per side (default 8)")
    ap.add_argument("--repeats", type=int, default=3, help="runs per episode and side; the fastest counts (default 3)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the first episode; episode i uses seed+i")
    ap.add_argument("--out", default=None, help="folder for the logs (default: a temporary folder, removed after)")
    ap.add_argument("--scene-period", type=float, default=SCENE_PERIOD_S,
                    help=f"seconds of sim time between scene re-sends (default {SCENE_PERIOD_S:g})")
    ap.add_argument("--typed", action="store_true", help="log through the SDK's typed channels only (the slow reference)")
    ap.add_argument("--max-ratio", type=float, default=None, help="exit 1 if the wall-time ratio exceeds this")
    args = ap.parse_args(argv)

    env = envs.make("pick_place", seed=args.seed)
    options = build_options()
    t = time.perf_counter()
    scene = scene_spec_for(env.unwrapped.model)
    print(f"scene: {scene.n_geoms} visual geoms, {scene.n_triangles} triangles (from {scene.n_source_triangles}), "
          f"built once in {time.perf_counter() - t:.2f} s (cached per model)")
    print(f"load average before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")

    tmp = tempfile.TemporaryDirectory() if args.out is None else None
    out = args.out or tmp.name

    def plain(seed: int) -> tuple[float, float, int]:
        w0, c0 = time.perf_counter(), time.thread_time()
        res = run_episode(env, FixedManager(), options, seed=seed)
        return time.perf_counter() - w0, time.thread_time() - c0, res.steps

    def logged(i: int, seed: int) -> tuple[float, float, int, int]:
        w0, c0 = time.perf_counter(), time.thread_time()
        meta = {"seed": seed, "manager": "fixed"}
        with EpisodeLogger(episode_path(out, i), env, meta, scene_period_s=args.scene_period, typed=args.typed) as log:
            res = run_episode(env, FixedManager(), options, seed=seed,
                              on_step=log.on_step, on_option=log.on_option)
            log.close(episode_outcome(res))
        w, c = time.perf_counter() - w0, time.thread_time() - c0
        return w, c, res.steps, os.path.getsize(episode_path(out, i))

    plain(args.seed)  # warm-up: first-call costs of robosuite and the options, on neither side
    logged(-1, args.seed)
    rows = []
    for i in range(args.episodes):
        seed = args.seed + i
        wp = cp = wl = cl = float("inf")
        for r in range(args.repeats):
            if (i + r) % 2 == 0:
                (w1, c1, steps), (w2, c2, steps_l, size) = plain(seed), logged(i, seed)
            else:
                (w2, c2, steps_l, size), (w1, c1, steps) = logged(i, seed), plain(seed)
            assert steps == steps_l, "logging changed the trajectory"
            wp, cp, wl, cl = min(wp, w1), min(cp, c1), min(wl, w2), min(cl, c2)
        rows.append((steps, wp, wl, cp, cl, size))
        print(f"  seed {seed:>3}: {steps:>4} steps  wall {wp:6.3f} -> {wl:6.3f} s (x{wl / wp:5.3f})  "
              f"cpu {cp:6.3f} -> {cl:6.3f} s (x{cl / cp:5.3f})  {size / 1e3:6.1f} kB")
    steps = sum(r[0] for r in rows)
    wp, wl, cp, cl, size = (sum(r[k] for r in rows) for k in (1, 2, 3, 4, 5))
    ratio = wl / wp
    print(f"overall: {steps} steps; wall plain {wp:.2f} s ({wp / steps * 1e3:.2f} ms/step), logged {wl:.2f} s: "
          f"ratio {ratio:.3f} (+{100 * (ratio - 1):.1f}%, target <= 1.15)")
    print(f"         cpu plain {cp:.2f} s, logged {cl:.2f} s: ratio {cl / cp:.3f} (+{100 * (cl / cp - 1):.1f}%); "
          f"logging costs {(cl - cp) / steps * 1e6:.0f} us of CPU per step")
    print(f"files: {size / len(rows) / 1e3:.0f} kB per episode on average, {size / steps * 300 / 1e6:.2f} MB per 300 steps "
          f"(target ~1 MB); load average after: {os.getloadavg()[0]:.1f}")
    if tmp is not None:
        tmp.cleanup()
    env.close()
    if args.max_ratio is not None and ratio > args.max_ratio:
        print(f"FAIL: ratio {ratio:.3f} > {args.max_ratio}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
