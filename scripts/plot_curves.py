"""Plot option-training learning curves (success of the last 20 episodes against env steps).

    python scripts/plot_curves.py OUT.png RUN_DIR[=LABEL] [RUN_DIR[=LABEL] ...]

Reads `charts/success_rate_20` from each run's TensorBoard events. Needs matplotlib
(`pip install -e ".[plot]"`).
"""

from __future__ import annotations

import glob
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator  # noqa: E402


def curve(run_dir: str, tag: str = "charts/success_rate_20") -> tuple[list[int], list[float]]:
    steps: dict[int, float] = {}
    for f in sorted(glob.glob(f"{run_dir}/events.out.tfevents.*")):
        ea = EventAccumulator(f)
        ea.Reload()
        if tag in ea.Tags()["scalars"]:
            steps.update({e.step: e.value for e in ea.Scalars(tag)})
    keys = sorted(steps)
    return keys, [steps[k] for k in keys]


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    out, runs = argv[0], argv[1:]
    fig, ax = plt.subplots(figsize=(7, 4))
    for spec in runs:
        path, _, label = spec.partition("=")
        x, y = curve(path)
        ax.plot([s / 1000 for s in x], [100 * v for v in y], label=label or path)
    ax.set_xlabel("env steps (thousands)")
    ax.set_ylabel("success, last 20 training episodes (%)")
    ax.set_ylim(-2, 102)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
