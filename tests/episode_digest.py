"""Fingerprints of single-object episodes, to show that a refactor leaves them unchanged.

`digests()` runs the reach, place and pick_place tasks on fixed seeds (seeded random actions for the
first two, the fixed manager with the shipped policies for the third) and returns, per episode, a
sha256 of every observation and reward in order plus the episode's outcome. The file
`tests/data/episode_fingerprints.json` holds what the code gave (recorded with `python tests/episode_digest.py`)
and the CPU that recorded it; `tests/test_registry.py` compares the current code with it.

History: first recorded before options and tasks moved into registries (issue 17, where they were unchanged);
re-recorded once for the strict "placed" criterion (issue 22): the random-action reach and place episodes kept
their fingerprints, and every pick_place episode changed, since release now runs until the object is out of the
hand and at rest (release 1-9 steps before, 11-12 after) and the retry manager's re-reach after a drop into the
bin runs until the object settles. Re-recorded for the reach's tip guard (issue 23, `Task.tip_guard`): of the 11
episodes only pick_place seed 36 changed. Its re-reach after a place that failed (the box tipped more than 6 degrees
while it settled) is now finished by the scripted reach, in 50 steps instead of the policy's 28; the episode is
placed either way.

The random-action episodes are pure MuJoCo and match bit for bit on every machine measured. The pick_place
episodes run the shipped torch policies, whose float32 arithmetic differs in the last bits between CPUs (an AMD
EPYC gave one place a step shorter than the machine that first recorded them): on another CPU they are compared by
outcome and option sequence (names and reasons, not step counts).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

FIXTURE = Path(__file__).resolve().parent / "data" / "episode_fingerprints.json"


def machine() -> str:
    """The CPU model and the torch version: what the policy-driven fingerprints depend on besides the code."""
    import platform

    import torch

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}; torch {torch.__version__}"


def coarse(episode: dict[str, Any]) -> dict[str, Any]:
    """What a policy-driven episode is compared by on another CPU: object, outcome and the option names and reasons."""
    keep = {k: episode[k] for k in ("task", "manager", "perturb", "seed", "object", "placed", "end_state") if k in episode}
    keep["options"] = [":".join(o.split(":")[:2]) for o in episode.get("options", [])]
    return keep


def _random_episode(task: str, seed: int, steps: int) -> dict[str, Any]:
    import envs

    env = envs.make(task, seed=seed)
    h = hashlib.sha256()
    obs, info = env.reset(seed=seed)
    h.update(obs.tobytes())
    rng = np.random.default_rng(seed)
    ret, ended = 0.0, ""
    for t in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 8).astype(np.float32))
        h.update(obs.tobytes())
        h.update(np.float64(r).tobytes())
        ret += r
        if term or trunc:
            ended = f"{'terminated' if term else 'truncated'}@{t + 1}"
            break
    env.close()
    return {"task": task, "seed": seed, "object": info["object"], "sha256": h.hexdigest(),
            "return": round(float(ret), 9), "ended": ended}


def _manager_episodes(seeds: list[int], manager: str = "fixed", perturb: tuple[str, ...] = ()) -> list[dict[str, Any]]:
    import envs
    from hrl.defaults import SHIPPED, load_options
    from hrl.episode import run_episode
    from hrl.managers import FixedManager, RetryManager
    from hrl.perturb import apply_perturbations, parse_perturbs

    options = load_options(SHIPPED["reach"], SHIPPED["place"], SHIPPED["reach_recovery"])
    env = envs.make("pick_place", seed=seeds[0])
    env, options = apply_perturbations(env, options, parse_perturbs(list(perturb)), seed=seeds[0])
    out = []
    for seed in seeds:
        h = hashlib.sha256()

        def on_step(i: int, a: np.ndarray, o: np.ndarray, r: float, inf: Any) -> None:
            h.update(o.tobytes())
            h.update(np.float64(r).tobytes())

        m = FixedManager() if manager == "fixed" else RetryManager()
        res = run_episode(env, m, options, seed=seed, on_step=on_step, max_decisions=16 if manager == "fixed" else 10)
        out.append({"task": "pick_place", "manager": manager, "perturb": list(perturb), "seed": seed, "object": res.object, "sha256": h.hexdigest(),
                    "options": res.option_sequence(), "placed": res.object_placed, "end_state": res.end_state,
                    "return": round(float(res.ret), 9)})
    env.close()
    return out


def digests() -> list[dict[str, Any]]:
    """The fingerprints: 3 reach and 2 place episodes of random actions, 4 fixed-manager pick_place
    episodes and 2 of the retry manager with every object dropped during place."""
    out = [_random_episode("reach", s, 60) for s in (11, 12, 13)]
    out += [_random_episode("place", s, 40) for s in (21, 22)]
    out += _manager_episodes([31, 32, 33, 34])
    out += _manager_episodes([35, 36], "retry", ("drop:1.0",))
    return out


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    FIXTURE.write_text(json.dumps({"machine": machine(), "episodes": digests()}, indent=1) + "\n")
    print(f"wrote {FIXTURE}")
