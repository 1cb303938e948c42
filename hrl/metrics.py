"""Aggregates episode results into the rates that `hrl run` prints and writes as JSON."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from hrl.episode import EpisodeResult

#: The options whose flags every table shows (the paper's and the release); others' show once they ran.
CORE_OPTIONS: tuple[str, ...] = ("reach", "grasp", "place", "release")


def flags_shown(results: Sequence[EpisodeResult]):
    """The `options.registry.Flag`s to report: the core options' and those any of `results` set."""
    from options.registry import all_flags, episode_flags

    seen = {k for r in results for k in r.flags}
    core = {f.name for f in episode_flags(CORE_OPTIONS)}
    return [f for f in all_flags() if f.name in core or f.name in seen]


#: The outcome columns after the option flags: the strict criterion (`envs.placement`: in its quarter, out of the
#: hand, at rest), then robosuite's own `_check_success` beside it (it passes boxes still held low in their quarter).
OUTCOME_KEYS: tuple[tuple[str, str], ...] = (("placed", "object_placed"), ("rs check", "robosuite_placed"))


def rate_keys(results: Sequence[EpisodeResult] = ()) -> list[str]:
    """The JSON rate keys: the registered options' flags (`options.registry`: reach_eq20, grasp, place_eq21,
    dropped for the built-ins; others once they ran), then object_placed (the strict criterion) and
    robosuite_placed (robosuite's own check)."""
    return [f.name for f in flags_shown(results)] + [k for _, k in OUTCOME_KEYS]


def rates(results: Sequence[EpisodeResult]) -> dict[str, float]:
    """Fraction of episodes where each outcome held (0..1); NaN-free for an empty list (all 0)."""
    n = max(len(results), 1)
    return {k: sum(bool(getattr(r, k)) for r in results) / n for k in rate_keys(results)}


def end_states(results: Sequence[EpisodeResult]) -> dict[str, float]:
    """Fraction of episodes by where the object lay at the end (placed, upright, toppled, floor, moving); in a
    multi-object task, fraction of (episode, object) pairs, each object with its own end state, so that the
    fractions add up to 1 there too (per object: `per_object_placed`)."""
    from envs.pick_place_env import OBJECT_STATES

    if results and results[0].objects_placed:
        pairs = [s for r in results for s in r.end_states.values()]
        n = max(len(pairs), 1)
        return {k: sum(s == k for s in pairs) / n for k in OBJECT_STATES}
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
        "placed_without_eq21": placed_without_eq21(results),
        "mean_steps": float(np.mean([r.steps for r in results])) if results else 0.0,
        "mean_switches": float(np.mean([r.switches for r in results])) if results else 0.0,
        "wall_s": wall_s,
        "failures": failures(results),
        **({"objects": per_object_placed(results)} if results and results[0].objects_placed else {}),
    }


def placed_without_eq21(results: Sequence[EpisodeResult]) -> float:
    """Fraction of episodes that placed the object (the strict criterion) with the hand never meeting Eq. 21: the
    object left the hand before place ended. 0 where no episode ran place."""
    n = max(len(results), 1)
    return sum(bool(r.object_placed) and not r.flags.get("place_eq21", True) for r in results) / n


def per_object_placed(results: Sequence[EpisodeResult]) -> dict[str, dict[str, Any]]:
    """Multi-object tasks: per object, the rate at which it ended in its bin, and where it lay at the end
    (fractions of episodes by `envs.pick_place_env.OBJECT_STATES`)."""
    from envs.pick_place_env import OBJECT_STATES

    n = max(len(results), 1)
    out: dict[str, dict[str, Any]] = {}
    for o in results[0].objects_placed:
        out[o] = {"placed": sum(r.objects_placed.get(o, False) for r in results) / n,
                  "end_states": {k: sum(r.end_states.get(o) == k for r in results) / n for k in OBJECT_STATES}}
    return out


def failures(results: Sequence[EpisodeResult]) -> list[dict[str, Any]]:
    """The episodes that did not place their object: reset seed (replay one with `--seed` and
    `--episodes 1 --log-mcap DIR`), object, where it lay at the end, the episode's steps (the
    horizon, `envs.pick_place_env.PICK_PLACE_HORIZON`, when time ran out), the options run as
    `option:reason:steps` in order, the final contact state (`fingers_on_object`), what the strict criterion
    missed (`unplaced_because`: not_in_quarter, fingers_on_object, fingers_closed, moving) and robosuite's check."""
    return [{"seed": r.seed, "object": r.object, "end_state": r.end_state, "steps": r.steps,
             "options": r.option_sequence(), "fingers_on_object": r.fingers_on_object,
             "unplaced_because": list(r.unplaced_because), "robosuite_placed": r.robosuite_placed}
            for r in results if not r.object_placed]


def _columns(rows: Sequence[dict[str, Any]]) -> list[tuple[str, str]]:
    """(header, rate key) of the table: each flag some row reports, then placed."""
    from options.registry import all_flags

    keys = {k for s in rows for k in s["rates"]}
    return [(f.column or f.name, f.name) for f in all_flags() if f.name in keys] + [
        (h, k) for h, k in OUTCOME_KEYS if k in keys or k == "object_placed"]


def format_table(rows: Sequence[dict[str, Any]],
                 placed: str = "in its quarter, out of the hand, at rest: the strict criterion") -> str:
    """A plain-text table: one row per manager summary, then one per (manager, object); `placed` says what the
    placed column means (the task's `Task.success_text`)."""
    cols = _columns(rows)
    w = [max(8, len(h) + 1) for h, _ in cols]
    head = f"{'manager':<10}{'episodes':>9}" + "".join(f"{h:>{n}}" for (h, _), n in zip(cols, w)) + f"{'steps':>8}{'switch':>8}{'ep/s':>7}"
    sub = f"          (reach = Eq. 20, place = Eq. 21, placed = {placed}; rs check = robosuite's own)"
    lines = [head, sub, "-" * len(head)]
    for s in rows:
        r = s["rates"]
        lines.append(
            f"{s['manager']:<10}{s['episodes']:>9}" + "".join(f"{r.get(k, 0.0):>{n}.1%}" for (_, k), n in zip(cols, w))
            + f"{s['mean_steps']:>8.1f}{s['mean_switches']:>8.2f}{s['episodes'] / max(s['wall_s'], 1e-9):>7.2f}"
        )
    lines.append("")
    lines.append("object at the end (a failure's cause: toppled and floor cannot be picked again by the top-down grasp)")
    for s in rows:
        if "end_states" in s:
            lines.append(f"{s['manager']:<10}" + "  ".join(f"{k} {v:.1%}" for k, v in s["end_states"].items()))
    if any("objects" in s for s in rows):
        lines.append("")
        lines.append("per object (multi-object task): in its bin at the end | where it lay")
        for s in rows:
            for o, v in s.get("objects", {}).items():
                lines.append(f"{s['manager']:<10}{o:<8}{v['placed']:>8.1%}   "
                             + "  ".join(f"{k} {x:.1%}" for k, x in v["end_states"].items() if x))
    lines.append("")
    lines.append(f"{'manager':<10}{'object':<8}{'episodes':>9}" + "".join(f"{h:>{n}}" for (h, _), n in zip(cols, w)))
    for s in rows:
        for obj, r in s["per_object"].items():
            lines.append(f"{s['manager']:<10}{obj:<8}{r['episodes']:>9}"
                         + "".join(f"{r.get(k, 0.0):>{n}.1%}" for (_, k), n in zip(cols, w)))
    return "\n".join(lines)
