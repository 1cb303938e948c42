"""Choose the policy a training run ships among its snapshots, on validation episodes (`TrainConfig.select_from`).

Between two snapshots of one reach run the deterministic policy's Eq. 20 moves by a point or two either way while the
stochastic training success stays flat (docs/PERFORMANCE.md), so the last checkpoint is a draw among policies of about
the same quality. This evaluates every snapshot from `select_from` on, on the same `select_episodes` validation
episodes (reset seeds EVAL_SEED_OFFSET + select_seed + 0, 1, ...; `hrl.seeds.VALIDATION["reach_select"]`, apart from
the validation seeds figures are quoted on and from every test seed), and exports the best as policy.pt: the highest
success (reach: Eq. 20; place: placed, the strict criterion), the later step on a tie.

The scores are written to `selection.json` as they come (atomically), so a killed selection resumes where it stopped
and a finished one is not run again.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, Callable

from hrl.atomic import write_text_atomic
from hrl.train import checkpoint as ckpt
from hrl.train.config import TrainConfig

SELECTION_FILE = "selection.json"
_SNAPSHOT = re.compile(r"policy_(\d+)\.pt$")

#: A snapshot's score on the validation episodes: (option, checkpoint, episodes, seed, cfg, workers) -> success in [0, 1].
Scorer = Callable[[str, Path, int, int, TrainConfig, int], float]


def snapshots(run_dir: str | Path, from_step: int = 0) -> list[tuple[int, Path]]:
    """The run's snapshots at or after `from_step`: (step, path), oldest first."""
    out = []
    for p in (Path(run_dir) / "snapshots").glob("policy_*.pt"):
        m = _SNAPSHOT.search(p.name)
        if m and int(m.group(1)) >= from_step:
            out.append((int(m.group(1)), p))
    return sorted(out)


def validation_score(option: str, path: Path, episodes: int, seed: int, cfg: TrainConfig, workers: int) -> float:
    """The deterministic policy's success on the validation episodes, in the env the run trained in (its task, its
    place starts or after-drop starts): Eq. 20 for reach, the object placed (strict) for place."""
    from hrl.train.evaluate import evaluate_checkpoint

    res = evaluate_checkpoint(option, path, episodes, seed, reach_checkpoint=cfg.reach_checkpoint, object=cfg.object,
                              num_envs=workers, after_drop=cfg.after_drop, place_checkpoint=cfg.place_checkpoint,
                              task=cfg.task, start_pool=cfg.start_pool)
    return float(res["object_placed_rate"] if option == "place" else res["success_rate"])


def choose(scores: dict[int, float]) -> int:
    """The step of the best snapshot: the highest score, the later step on a tie."""
    if not scores:
        raise ValueError("no snapshot to choose from")
    return max(scores, key=lambda step: (scores[step], step))


def select_policy(run_dir: str | Path, cfg: TrainConfig, workers: int = 1,
                  scorer: Scorer = validation_score) -> dict[str, Any]:
    """Score the run's snapshots from `cfg.select_from` on and export the best to RUN_DIR/policy.pt; returns (and
    writes to RUN_DIR/selection.json) the settings, every snapshot's score and the chosen step.

    Raises `hrl.errors.UserError` when the run has no snapshot at or after `select_from`.
    """
    from hrl.errors import UserError

    run_dir = Path(run_dir)
    snaps = dict(snapshots(run_dir, cfg.select_from))  # step -> path
    if not snaps:
        raise UserError(f"{run_dir} has no snapshot at or after step {cfg.select_from} to choose from: train with "
                        f"snapshot_every > 0 (every {cfg.snapshot_every or 'N'} steps) up to at least select_from")
    settings = {"option": cfg.option, "select_from": cfg.select_from, "episodes": cfg.select_episodes,
                "seed": cfg.select_seed}
    path = run_dir / SELECTION_FILE
    record: dict[str, Any] = {"settings": settings, "scores": {}}
    if path.is_file():
        old = json.loads(path.read_text())
        if old.get("settings") == settings:  # the same selection, resumed: keep the scores it has
            record["scores"] = dict(old.get("scores", {}))
    for step, snap in snaps.items():
        if str(step) in record["scores"]:
            continue
        record["scores"][str(step)] = scorer(cfg.option, snap, cfg.select_episodes, cfg.select_seed, cfg, workers)
        write_text_atomic(path, json.dumps(record, indent=2) + "\n")
    scores = {int(k): v for k, v in record["scores"].items() if int(k) in snaps}
    best = choose(scores)
    record["chosen_step"] = best
    record["chosen_score"] = scores[best]
    _export(snaps[best], run_dir / "policy.pt")
    write_text_atomic(path, json.dumps(record, indent=2) + "\n")
    return record


def _export(snapshot: Path, dst: Path) -> Path:
    """Copy a snapshot (a policy export already) to `dst` through `ckpt.save` (atomic), naming its source."""
    state = ckpt.load(snapshot)
    state["source"] = f"snapshots/{snapshot.name} ({SELECTION_FILE})"
    return ckpt.save(dst, state)
