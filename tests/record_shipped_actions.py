"""Re-record `tests/data/shipped_actions.npz` after the shipped policies change on purpose: the recorded observations
are kept, the actions are the new policies' (`python tests/record_shipped_actions.py`)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    from hrl.defaults import SHIPPED
    from hrl.train import checkpoint as ckpt

    path = ROOT / "tests" / "data" / "shipped_actions.npz"
    data = dict(np.load(path))
    for name, option in (("reach", "reach"), ("place", "place"), ("reach_recovery", "reach")):
        policy = ckpt.load_policy(SHIPPED[name], option)
        data[f"{name}_act"] = np.stack([policy(o) for o in data[f"{name}_obs"]])
    np.savez(path, **data)
    print(f"wrote {path}")
