"""Issue 24's stability check of manager training runs, from each run's best.json and TensorBoard events: the best
greedy validation rate and where, the last evaluation against it (target: within 2 points), the largest drop
below the best after it (target: at most 5 points), and the run's wall-clock minutes (target: 60).

    python scripts/manager_stability.py logs/sort-manager-recipe/seed0 logs/sort-manager-recipe/seed1 \\
        --json results/sort/manager_recipe/stability.json
"""

from __future__ import annotations

import argparse
import glob
import json
import sys
from pathlib import Path


def wall_minutes(run: Path) -> float:
    """Minutes from the first to the last TensorBoard scalar of the run (every call of a resumed run)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    times = []
    for f in sorted(glob.glob(str(run / "events.out.tfevents.*"))):
        ea = EventAccumulator(f)
        ea.Reload()
        for tag in ea.Tags()["scalars"]:
            times += [e.wall_time for e in ea.Scalars(tag)]
    return (max(times) - min(times)) / 60 if times else float("nan")


def check(run: Path) -> dict:
    best = json.loads((run / "best.json").read_text())
    hist = [(int(i), float(r)) for i, r in best["history"]]
    top = max(r for _, r in hist)
    at = max(i for i, r in hist if r == top)  # a tie goes to the newer evaluation, as best.pt does
    after = [r for i, r in hist if i > at]
    last = hist[-1][1]
    return {"run": str(run), "evaluations": hist, "episodes_per_evaluation": best.get("episodes"),
            "first_seed": best.get("first_seed"), "best": top, "best_iteration": at + 1, "last": last,
            "last_within_2_points": top - last <= 0.02 + 1e-9,
            "largest_drop_after_best": max((top - r for r in after), default=0.0),
            "no_drop_over_5_points": all(top - r <= 0.05 + 1e-9 for r in after), "minutes": wall_minutes(run)}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--json", default=None)
    a = p.parse_args()
    rows = [check(r) for r in a.runs]
    for r in rows:
        print(f"{r['run']}: best {r['best']:.1%} at iteration {r['best_iteration']}, last {r['last']:.1%} "
              f"(within 2 points: {r['last_within_2_points']}), largest drop after the best "
              f"{100 * r['largest_drop_after_best']:.1f} points, {r['minutes']:.1f} min")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps({"command": " ".join(["python", *sys.argv]), "runs": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
