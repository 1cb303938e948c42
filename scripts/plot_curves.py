"""Plot learning curves from TensorBoard events: option training (success of the last 20 episodes against env
steps, the default) or any scalar against its step or the wall-clock minutes since the run started.

    python scripts/plot_curves.py OUT.png RUN_DIR[=LABEL] [RUN_DIR[=LABEL] ...]
    python scripts/plot_curves.py OUT.png logs/sort-manager=sort --tag Manager/placed --x minutes --smooth 10 \\
        --ylabel "all four placed, training episodes (%)"

Needs matplotlib (`pip install -e ".[plot]"`).
"""

from __future__ import annotations

import argparse
import glob
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator  # noqa: E402


def curve(run_dir: str, tag: str = "charts/success_rate_20") -> tuple[list[int], list[float], list[float]]:
    """(steps, values, wall times in s) of scalar `tag` over every event file of `run_dir`, by step."""
    steps: dict[int, tuple[float, float]] = {}
    for f in sorted(glob.glob(f"{run_dir}/events.out.tfevents.*")):
        ea = EventAccumulator(f)
        ea.Reload()
        if tag in ea.Tags()["scalars"]:
            steps.update({e.step: (e.value, e.wall_time) for e in ea.Scalars(tag)})
    keys = sorted(steps)
    return keys, [steps[k][0] for k in keys], [steps[k][1] for k in keys]


def smooth(y: list[float], n: int) -> np.ndarray:
    """Trailing mean over the last `n` values (fewer at the start)."""
    y = np.asarray(y, dtype=float)
    return np.array([y[max(0, i - n + 1):i + 1].mean() for i in range(len(y))]) if n > 1 else y


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out")
    p.add_argument("runs", nargs="+", metavar="RUN_DIR[=LABEL]")
    p.add_argument("--tag", default="charts/success_rate_20")
    p.add_argument("--x", choices=("steps", "minutes"), default="steps",
                   help="steps: the scalar's step (thousands of env steps for option training); minutes: wall clock")
    p.add_argument("--smooth", type=int, default=1, help="trailing mean over this many points (default 1: none)")
    p.add_argument("--ylabel", default="success, last 20 training episodes (%)")
    a = p.parse_args(argv)
    fig, ax = plt.subplots(figsize=(7, 4))
    for spec in a.runs:
        path, _, label = spec.partition("=")
        x, y, wall = curve(path, a.tag)
        if not x:
            print(f"{path}: no scalar {a.tag}", file=sys.stderr)
            return 2
        xs = [(w - wall[0]) / 60 for w in wall] if a.x == "minutes" else [s / 1000 for s in x]
        ax.plot(xs, 100 * smooth(y, a.smooth), label=label or path)
    ax.set_xlabel("wall-clock minutes" if a.x == "minutes" else "env steps (thousands)")
    ax.set_ylabel(a.ylabel)
    ax.set_ylim(-2, 102)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
