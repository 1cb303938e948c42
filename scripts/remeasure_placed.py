"""Re-measure every shipped table under the strict "placed" criterion (issue 22), on the seeds each was first
measured on, with the same options; then `scripts/compare_placed.py` puts old and new side by side.

Each job is one `hrl run` whose `--json` is the table's file; a job whose file already holds a strict-criterion
result (a `robosuite_placed` rate) is skipped, so a killed run resumes by running the script again. Jobs run in
`--workers` processes at once (one torch thread each), longest first.

    python scripts/remeasure_placed.py --workers 2            # all of them (about 75 min of two cores)
    python scripts/remeasure_placed.py --only pipeline_fixed  # one
    python scripts/remeasure_placed.py --list
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hrl.seeds import per_object_seed, sort_seed, table_seed  # noqa: E402

#: Trial 0's options are the shipped ones (`results/reproduce/before_place_goal/results.json` matches them by sha256).
TRIAL0 = ["--reach-checkpoint", "hrl/assets/reach.pt", "--place-checkpoint", "hrl/assets/place.pt"]
TRIAL0_LEARNED = TRIAL0 + ["--reach-recovery-checkpoint", "hrl/assets/reach_recovery.pt",
                           "--manager-checkpoint", "hrl/assets/manager.pt"]

#: name -> (the `hrl run` arguments it was first measured with, its JSON file, rough minutes on one core).
JOBS: dict[str, tuple[list[str], str, float]] = {
    "pipeline_fixed": (["--manager", "fixed", "--episodes", "500", "--seed", "20000"], "results/pipeline/fixed.json", 6),
    "pipeline_learned": (["--manager", "learned", "--episodes", "500", "--seed", "20000"],
                         "results/pipeline/learned.json", 10),
    "managers_nominal": (["--manager", "fixed,retry,learned", "--scripted", "--episodes", "500", "--seed", "10000"],
                         "results/managers/nominal.json", 13),
    "managers_drop03": (["--manager", "fixed,retry,learned", "--scripted", "--episodes", "500", "--seed", "10000",
                         "--perturb", "drop:0.3"], "results/managers/drop03.json", 18),
    "trial0_table2_fixed": (["--manager", "fixed", "--episodes", "1000", "--seed", str(table_seed(0, "table2_fixed")),
                             *TRIAL0, "--reach-recovery-checkpoint", "none"],
                            "results/reproduce/before_place_goal/trial0/table2_fixed.json", 12),
    "trial0_learned_nominal": (["--manager", "learned", "--episodes", "300",
                                "--seed", str(table_seed(0, "learned_nominal")), *TRIAL0_LEARNED],
                               "results/reproduce/before_place_goal/trial0/learned_nominal.json", 5),
    "trial0_learned_drop03": (["--manager", "learned", "--episodes", "300", "--seed", str(table_seed(0, "learned_drop03")),
                               *TRIAL0_LEARNED, "--perturb", "drop:0.3"],
                              "results/reproduce/before_place_goal/trial0/learned_drop03.json", 6),
    **{f"learned_{o}": (["--manager", "learned", "--object", o, "--episodes", "300", "--seed", str(per_object_seed(o))],
                        f"results/placed/learned_{o}.json", 5) for o in ("milk", "bread", "cereal", "can")},
    "sort_fixed": (["--task", "sort", "--manager", "fixed", "--episodes", "500", "--seed", str(sort_seed("sort"))],
                   "results/sort/sort_fixed.json", 30),
    "sort_learned": (["--task", "sort", "--manager", "learned", "--episodes", "200", "--seed", str(sort_seed("sort"))],
                     "results/sort/sort_learned.json", 12),
    "sort_can_bread_fixed": (["--task", "sort_can_bread", "--manager", "fixed", "--episodes", "300",
                              "--seed", str(sort_seed("sort_can_bread"))], "results/sort/sort_can_bread_fixed.json", 9),
    "sort_cereal_milk_fixed": (["--task", "sort_cereal_milk", "--manager", "fixed", "--episodes", "300",
                                "--seed", str(sort_seed("sort_cereal_milk"))], "results/sort/sort_cereal_milk_fixed.json", 9),
}


def done(path: Path) -> bool:
    """Whether `path` holds a result measured with the strict criterion (robosuite's check beside it)."""
    if not path.is_file():
        return False
    d = json.loads(path.read_text())
    return all("robosuite_placed" in s.get("rates", {}) for s in (d if isinstance(d, list) else [d]))


def run(name: str) -> tuple[str, int, float]:
    argv, out, _ = JOBS[name]
    txt = ROOT / Path(out).with_suffix(".txt")
    txt.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    log = ROOT / "logs" / "remeasure" / f"{name}.log"  # the progress bar and any traceback
    log.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with open(txt.with_suffix(".txt.part"), "w") as f, open(log, "w") as err:
        code = subprocess.call([sys.executable, "-m", "hrl.cli", "run", *argv, "--json", out], cwd=ROOT, env=env,
                               stdout=f, stderr=err)
    if code == 0:
        txt.with_suffix(".txt.part").replace(txt)
    return name, code, time.perf_counter() - t0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--workers", type=int, default=2, help="jobs at once (default 2, one per core)")
    p.add_argument("--only", nargs="*", default=None, metavar="NAME", help="these jobs only (see --list)")
    p.add_argument("--list", action="store_true", help="list the jobs and whether each is done, then exit")
    a = p.parse_args()
    names = a.only or list(JOBS)
    unknown = [n for n in names if n not in JOBS]
    if unknown:
        p.error(f"unknown job(s) {', '.join(unknown)}; see --list")
    if a.list:
        for n in names:
            argv, out, mins = JOBS[n]
            print(f"{n:<24} {'done' if done(ROOT / out) else 'to run':<7} ~{mins:>3.0f} min  hrl run {' '.join(argv)} --json {out}")
        return 0
    todo = sorted((n for n in names if not done(ROOT / JOBS[n][1])), key=lambda n: -JOBS[n][2])
    print(f"{len(names) - len(todo)} of {len(names)} done; running {len(todo)} in {a.workers} processes", flush=True)
    failed = 0
    with ThreadPoolExecutor(a.workers) as pool:
        for name, code, wall in pool.map(run, todo):
            print(f"{name}: {'ok' if code == 0 else f'FAILED (exit {code})'} in {wall / 60:.1f} min", flush=True)
            failed += code != 0
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
