"""Issue 24's stability check of manager training runs, from each run's best.json and TensorBoard events: the best
greedy validation rate and where, the last evaluation against it (target: within 2 points), the largest drop
below the best after it (target: at most 5 points), and the run's wall-clock minutes (target: 60).

    python scripts/manager_stability.py logs/sort-manager-recipe/seed0 logs/sort-manager-recipe/seed1 \\
        --json results/sort/manager_recipe/stability.json --plot docs/figures/curves.png --labels "seed 0" "seed 1"

`--plot` draws each run's greedy validation rate against its PPO iteration (needs matplotlib).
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


def plot(rows: list[dict], labels: list[str], out: Path) -> None:
    """Each run's greedy validation rate (%) against the iteration it was measured after, one line per run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.0))
    for r, label in zip(rows, labels):
        it = [i + 1 for i, _ in r["evaluations"]]
        ax.plot(it, [100 * v for _, v in r["evaluations"]], marker="o", ms=3, label=label)
    n = rows[0].get("episodes_per_evaluation") or "the"
    ax.set_xlabel("PPO iteration")
    ax.set_ylabel(f"all placed, {n} greedy validation episodes (%)")
    ax.set_ylim(-2, 102)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--json", default=None)
    p.add_argument("--plot", type=Path, default=None, help="also draw the runs' validation curves to this PNG")
    p.add_argument("--labels", nargs="+", default=None, help="one legend label per run (default: the run folders)")
    a = p.parse_args()
    if a.labels is not None and len(a.labels) != len(a.runs):
        p.error(f"--labels takes one label per run: {len(a.runs)} runs, {len(a.labels)} labels")
    rows = [check(r) for r in a.runs]
    for r in rows:
        print(f"{r['run']}: best {r['best']:.1%} at iteration {r['best_iteration']}, last {r['last']:.1%} "
              f"(within 2 points: {r['last_within_2_points']}), largest drop after the best "
              f"{100 * r['largest_drop_after_best']:.1f} points, {r['minutes']:.1f} min")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps({"command": " ".join(["python", *sys.argv]), "runs": rows}, indent=2) + "\n")
    if a.plot:
        plot(rows, a.labels or [str(r) for r in a.runs], a.plot)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
