"""Aggregates episode results into the rates that `hrl run` prints and writes as JSON."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from hrl.episode import EpisodeResult

#: JSON rate keys -> EpisodeResult attribute.
RATE_KEYS: dict[str, str] = {
    "reach_eq20": "reach_eq20",
    "grasp": "grasp",
    "place_eq21": "place_eq21",
    "object_placed": "object_placed",
    "dropped": "dropped",
}


def rates(results: Sequence[EpisodeResult]) -> dict[str, float]:
    """Fraction of episodes where each outcome held (0..1); NaN-free for an empty list (all 0)."""
    n = max(len(results), 1)
    return {k: sum(bool(getattr(r, a)) for r in results) / n for k, a in RATE_KEYS.items()}


def end_states(results: Sequence[EpisodeResult]) -> dict[str, float]:
    """Fraction of episodes by where the object lay at the end (placed, upright, toppled, floor, moving)."""
    from envs.pick_place_env import OBJECT_STATES

    n = max(len(results), 1)
    return {k: sum(r.end_state == k for r in results) / n for k in OBJECT_STATES}


def summarize(manager: str, seed: int, results: Sequence[EpisodeResult], wall_s: float) -> dict[str, Any]:
    """The documented JSON of `hrl run`."""
    objects = sorted({r.object for r in results})
    return {
        "manager": manager,
        "episodes": len(results),
        "seed": seed,
        "rates": rates(results),
        "per_object": {o: dict(rates([r for r in results if r.object == o]), episodes=sum(r.object == o for r in results)) for o in objects},
        "end_states": end_states(results),
        "mean_steps": float(np.mean([r.steps for r in results])) if results else 0.0,
        "mean_switches": float(np.mean([r.switches for r in results])) if results else 0.0,
        "wall_s": wall_s,
        "failures": failures(results),
    }


def failures(results: Sequence[EpisodeResult]) -> list[dict[str, Any]]:
    """The episodes that did not place their object: reset seed (replay one with `--seed` and
    `--episodes 1 --log-mcap DIR`), object, where it lay at the end, the episode's steps (the
    horizon, `envs.pick_place_env.PICK_PLACE_HORIZON`, when time ran out), and the options run as
    `option:reason:steps` in order."""
    return [{"seed": r.seed, "object": r.object, "end_state": r.end_state, "steps": r.steps,
             "options": r.option_sequence()}
            for r in results if not r.object_placed]


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """A plain-text table: one row per manager summary, then one per (manager, object)."""
    head = f"{'manager':<10}{'episodes':>9}{'reach':>8}{'grasp':>8}{'place':>8}{'placed':>8}{'dropped':>9}{'steps':>8}{'switch':>8}{'ep/s':>7}"
    sub = "          (reach = Eq. 20, place = Eq. 21, placed = object in its bin: the strict criterion)"
    lines = [head, sub, "-" * len(head)]
    for s in rows:
        r = s["rates"]
        lines.append(
            f"{s['manager']:<10}{s['episodes']:>9}{r['reach_eq20']:>8.1%}{r['grasp']:>8.1%}{r['place_eq21']:>8.1%}"
            f"{r['object_placed']:>8.1%}{r['dropped']:>9.1%}{s['mean_steps']:>8.1f}{s['mean_switches']:>8.2f}"
            f"{s['episodes'] / max(s['wall_s'], 1e-9):>7.2f}"
        )
    lines.append("")
    lines.append("object at the end (a failure's cause: toppled and floor cannot be picked again by the top-down grasp)")
    for s in rows:
        if "end_states" in s:
            lines.append(f"{s['manager']:<10}" + "  ".join(f"{k} {v:.1%}" for k, v in s["end_states"].items()))
    lines.append("")
    lines.append(f"{'manager':<10}{'object':<8}{'episodes':>9}{'reach':>8}{'grasp':>8}{'place':>8}{'placed':>8}{'dropped':>9}")
    for s in rows:
        for obj, r in s["per_object"].items():
            lines.append(
                f"{s['manager']:<10}{obj:<8}{r['episodes']:>9}{r['reach_eq20']:>8.1%}{r['grasp']:>8.1%}"
                f"{r['place_eq21']:>8.1%}{r['object_placed']:>8.1%}{r['dropped']:>9.1%}"
            )
    return "\n".join(lines)
