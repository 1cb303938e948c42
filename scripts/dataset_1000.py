"""Issue 25's measurement: N learned-manager pick-and-place episodes run twice on the same seeds, without and with a
robomimic dataset, then every placed episode's actions replayed through robosuite's own step (robomimic's route) and
the stored states of a sample loaded back.

    python scripts/dataset_1000.py --episodes 1000 --out logs/demos_1000 --json results/datasets/learned_1000.json

Reports the wall-clock the recording adds, the dataset's size, whether both runs gave the same episodes, the share of
placed episodes whose action replay ends placed (and exactly on the recorded final state), and the largest state-replay
difference. Seeds: `hrl.seeds.DATASET_BASE` (test seeds, used for nothing else).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import shutil
import sys
import time
from pathlib import Path

import h5py

from hrl import api
from hrl.atomic import write_text_atomic
from hrl.datasets.replay import replay_actions, replay_states
from hrl.seeds import DATASET_BASE


def _replay(args: tuple[str, str]) -> dict:
    path, demo = args
    r = replay_actions(path, demo)
    return {"demo": demo, **{k: (float(v) if isinstance(v, float) else v) for k, v in r.items()}}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=1000)
    p.add_argument("--seed", type=int, default=DATASET_BASE)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--state-sample", type=int, default=50, help="demos whose stored states are loaded back")
    p.add_argument("--out", default="logs/demos_1000", help="the dataset folder (replaced)")
    p.add_argument("--json", default="results/datasets/learned_1000.json")
    a = p.parse_args()
    out = Path(a.out)
    if out.exists():
        shutil.rmtree(out)
    api.run("pick_place", "learned", 2 * a.workers, a.seed, workers=a.workers)  # warm-up, untimed: imports, caches
    per_plain: list = []
    t0 = time.perf_counter()
    plain = api.run("pick_place", "learned", a.episodes, a.seed, workers=a.workers, episode_results=per_plain)
    wall_plain = time.perf_counter() - t0
    per_rec: list = []
    t0 = time.perf_counter()
    rec = api.run("pick_place", "learned", a.episodes, a.seed, workers=a.workers, episode_results=per_rec,
                  dataset=str(out))
    wall_rec = time.perf_counter() - t0
    path = out / "dataset.hdf5"
    same = [(x.seed, x.object_placed, x.steps) for x in per_plain] == [(x.seed, x.object_placed, x.steps) for x in per_rec]
    with h5py.File(path, "r") as f:
        demos = sorted(f["data"].keys(), key=lambda d: int(d.split("_")[1]))
        placed = [d.decode() if isinstance(d, bytes) else str(d) for d in f["mask/placed"][()]]
        steps = int(sum(f["data"][d].attrs["num_samples"] for d in demos))
    t0 = time.perf_counter()
    with mp.get_context("spawn").Pool(a.workers) as pool:
        replays = pool.map(_replay, [(str(path), d) for d in placed], chunksize=4)
    wall_replay = time.perf_counter() - t0
    t0 = time.perf_counter()
    state_err = max(replay_states(path, d) for d in demos[: a.state_sample])
    wall_states = time.perf_counter() - t0
    ok = [r for r in replays if r["placed"]]
    exact = [r for r in replays if r.get("state_error", 1.0) == 0.0]
    res = {
        "command": " ".join(["python", *sys.argv]), "episodes": a.episodes, "first_seed": a.seed, "workers": a.workers,
        "placed_rate": rec["rates"]["object_placed"], "same_episodes_with_and_without_recording": same,
        "wall_s": {"without_dataset": wall_plain, "with_dataset": wall_rec, "action_replay": wall_replay,
                   "state_replay": wall_states},
        "recording_adds": (wall_rec - wall_plain) / wall_plain,
        "dataset": {"demos": len(demos), "placed_demos": len(placed), "steps": steps,
                    "bytes": os.path.getsize(path), "bytes_per_step": os.path.getsize(path) / max(steps, 1)},
        "action_replay": {"replayed": len(replays), "ends_placed": len(ok), "rate": len(ok) / max(len(replays), 1),
                          "exact_final_state": len(exact),
                          "worst_object_error_m": max((r["object_error_m"] for r in replays),
                                                              default=0.0),
                          "not_placed": [r for r in replays if not r["placed"]]},
        "state_replay": {"demos": min(a.state_sample, len(demos)), "max_obs_difference": state_err},
        "plain_rates": plain["rates"],
    }
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(Path(a.json), json.dumps(res, indent=2) + "\n")
    print(json.dumps({k: v for k, v in res.items() if k not in ("plain_rates",)}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
