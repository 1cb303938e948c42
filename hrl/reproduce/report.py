"""`hrl reproduce`'s results: collect the stage artifacts into one JSON, and render docs/RESULTS.md and the
figures from that JSON alone (never edited by hand: change the JSON, get another page)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from envs.tasks import StallLimits
from envs.tasks.pick_place import PICK_PLACE_PLACE_STALL_GUARD, PICK_PLACE_STALL_GUARD
from hrl.atomic import write_atomic, write_text_atomic

#: The paper's figures (Tables 1 and 2): reach 100% in every trial; pick-and-place per trial and mean.
PAPER = {"table1": [1.0, 1.0, 1.0, 1.0], "table2": [0.942, 0.927, 0.935, 0.926]}
#: Issue targets, shown beside the measured figures.
TARGETS = {"reach_min": 0.99, "fixed_eq21_min": 0.95, "fixed_eq21_mean": 0.96, "fixed_placed_min": 0.96,
           "object_gap": 0.03, "learned_nominal_min": 0.995, "learned_drop_min": 0.88, "trial_minutes": 60.0}
OBJECTS = ("milk", "bread", "cereal", "can")
#: Moving-average window of Figures 7 and 8 (episodes), as the paper draws them.
WINDOW = 10


# ---------------------------------------------------------------------------- collecting
def _read(path: Path) -> Optional[dict[str, Any]]:
    return json.loads(path.read_text()) if path.is_file() else None


def episodes_from_events(run_dir: Path) -> list[list[float]]:
    """[[env step, episode return, success 0/1], ...] from the run's TensorBoard event files, or, without them (a
    run folder restored from the kept artifacts, `hrl.reproduce.keep`), from its `episodes.json`."""
    if not run_dir.is_dir() or not list(run_dir.glob("events.out.tfevents.*")):
        kept = run_dir / "episodes.json"
        return json.loads(kept.read_text()) if kept.is_file() else []
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    acc.Reload()
    tags = acc.Tags().get("scalars", [])
    if "charts/episodic_return" not in tags:
        return []
    ret = acc.Scalars("charts/episodic_return")
    succ = {e.step: e.value for e in acc.Scalars("charts/success")} if "charts/success" in tags else {}
    return [[int(e.step), round(float(e.value), 4), float(succ.get(e.step, math.nan))] for e in ret]


def _trim_eval(d: Optional[dict[str, Any]]) -> Optional[dict[str, Any]]:
    if d is None:
        return None
    keep = {k: d[k] for k in ("episodes", "seed", "success_rate", "mean_steps", "rates", "per_object", "end_states",
                              "wall_s", "perturb", "options", "checkpoint", "placed_without_eq21",
                              "scripted_finish_rate", "guards_of") if k in d}
    keep["failures"] = len(d.get("failures", []))
    return keep


def _recipe(run_dir: Path) -> Optional[dict[str, Any]]:
    cfg = _read(run_dir / "config.json")
    if cfg is None:
        return None
    from hrl.recipes import beyond_paper

    return {"recipe": cfg["train"].get("recipe") or "default", "steps": cfg["train"]["steps"],
            "beyond_paper": beyond_paper(cfg["train"], cfg["sac"])}


def _span_stage(run_dir: Path) -> Optional[dict[str, Any]]:
    """A training stage that `hrl reproduce` did not time itself (trained before, or by hand): the span from its
    first TensorBoard event file's creation (the run's start) to its policy.pt, gaps between sittings included."""
    policy = run_dir / "policy.pt"
    starts = [float(p.name.split(".")[3]) for p in run_dir.glob("events.out.tfevents.*")
              if len(p.name.split(".")) > 4 and p.name.split(".")[3].isdigit()]
    if not policy.is_file() or not starts:
        return None
    from hrl.train import checkpoint as ckpt

    return {"wall_s": policy.stat().st_mtime - min(starts), "calls": 0, "timed_by": "event file to policy.pt",
            "env_steps": int(ckpt.load(policy).get("step") or 0)}


def _stages(d: Path) -> dict[str, Any]:
    st = _read(d / "stages.json") or {}
    for name in ("reach", "place"):
        if name not in st and (span := _span_stage(d / name)) is not None:
            st[name] = span
    return st


def _weights(path: Path) -> Optional[list]:
    """The tensors that decide how a checkpoint acts (an option's actor and normalizer, a manager's actor)."""
    from hrl.torch_io import safe_torch_load

    try:
        st = safe_torch_load(path)
    except ValueError:
        return None
    if isinstance(st, dict) and isinstance(st.get("agent"), dict):
        parts = [st["agent"].get("actor", {}), st["agent"].get("obs_rms", {})]
    elif isinstance(st, dict) and isinstance(st.get("actor_state_dict"), dict):
        parts = [st["actor_state_dict"]]
    else:
        return None
    return [(k, v) for d in parts for k, v in sorted(d.items())]


def _same_weights(a: Optional[list], b: Optional[list]) -> bool:
    import torch

    return a is not None and b is not None and len(a) == len(b) and all(
        ka == kb and torch.equal(va, vb) for (ka, va), (kb, vb) in zip(a, b))


def _shipped(out: Path) -> dict[str, Any]:
    """Where each policy in hrl/assets comes from: the trial artifact with the same weights, else its own
    training config (an earlier run)."""
    from hrl.defaults import SHIPPED
    from hrl.train.checkpoint import file_hash

    artifacts = [*out.glob("trial*/*/policy.pt"), *out.glob("shared/*/policy.pt"), *out.glob("shared/manager/model_*.pt"),
                 *out.glob("trial*/manager/manager.pt")]
    weights = [(p, _weights(p)) for p in artifacts]
    res: dict[str, Any] = {}
    for name, path in SHIPPED.items():
        if not path.is_file():
            continue
        mine = _weights(path)
        match = next((str(p.relative_to(out)) for p, w in weights if _same_weights(mine, w)), None)
        cfg = _read(path.with_name(f"{name}_config.json")) or {}
        t = cfg.get("train", {})
        res[name] = {"sha256_16": file_hash(path), "from": match,
                     "seed": t.get("seed"), "steps": t.get("steps") or t.get("iterations")}
    return res


def _manager_choice(run: Path) -> Optional[dict[str, Any]]:
    """How the trial's manager was chosen: the best greedy validation evaluation (iteration, rate, episodes) and the
    evaluations made; None before the stage ran (or for a manager trained without evaluations)."""
    best = _read(run / "best.json")
    if not best:
        return None
    return {k: best.get(k) for k in ("iteration", "placed", "episodes", "first_seed", "history")}


def collect(out: Path, budget: dict[str, Any]) -> dict[str, Any]:
    """Everything the report needs, from the artifacts under `out` (missing stages are None)."""
    trials: dict[str, Any] = {}
    for d in sorted(out.glob("trial*"), key=lambda p: int(p.name[5:]) if p.name[5:].isdigit() else -1):
        if not d.name[5:].isdigit():
            continue
        trials[d.name[5:]] = {
            "table1_reach": _trim_eval(_read(d / "table1_reach.json")),
            "table1_reach_option": _trim_eval(_read(d / "table1_reach_option.json")),
            "table2_fixed": _trim_eval(_read(d / "table2_fixed.json")),
            "learned_nominal": _trim_eval(_read(d / "learned_nominal.json")),
            "learned_drop03": _trim_eval(_read(d / "learned_drop03.json")),
            "manager": _manager_choice(d / "manager"),
            "stages": _stages(d),
            "recipes": {"reach": _recipe(d / "reach"), "place": _recipe(d / "place")},
            "curves": {"reach": episodes_from_events(d / "reach"), "place": episodes_from_events(d / "place")},
        }
    shared = out / "shared"
    return {
        "shipped": _shipped(out),
        "generated_by": "hrl reproduce",
        "budget": budget,
        "paper": PAPER,
        "targets": TARGETS,
        "trials": trials,
        "shared": {"stages": _read(shared / "stages.json") or {},
                   "recipes": {"recovery": _recipe(shared / "reach_recovery")}},
    }


def write_results(out: Path, budget: dict[str, Any], path: Optional[Path] = None) -> Path:
    res = collect(out, budget)
    return write_text_atomic(path or out / "results.json", json.dumps(res, indent=1) + "\n")


# ---------------------------------------------------------------------------- rendering
def _stall_text(limits: StallLimits, goal: str) -> str:
    """A stall guard's limits as the legend says them: "after 100 steps, no nearer P_pick by 5 mm in 30 steps"."""
    return f"after {limits.after} steps, no nearer {goal} by {limits.progress * 1000:g} mm in {limits.window} steps"


def _pct(x: Optional[float]) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f}%"


def _mean_std(xs: Sequence[float]) -> str:
    xs = [x for x in xs if x is not None]
    if not xs:
        return "—"
    sd = float(np.std(xs, ddof=1)) if len(xs) > 1 else float("nan")
    return f"{100 * np.mean(xs):.1f}%" + (f" ± {100 * sd:.1f}" if not math.isnan(sd) else " (one trial)")


def _rate(t: Optional[dict[str, Any]], key: str) -> Optional[float]:
    if t is None:
        return None
    if key in ("success_rate", "scripted_finish_rate"):  # an `hrl eval-option` table's own keys
        return t.get(key)
    return (t.get("rates") or {}).get(key)


def _obj_rate(t: Optional[dict[str, Any]], obj: str, key: str) -> Optional[float]:
    if t is None or obj not in (t.get("per_object") or {}):
        return None
    row = t["per_object"][obj]
    return row.get(key) if key in row else (row.get("rates") or {}).get(key)


def _strict_measured(t: Optional[dict[str, Any]]) -> bool:
    """Whether a table was measured with the strict criterion (it reports robosuite's check beside it)."""
    return t is not None and "robosuite_placed" in (t.get("rates") or {})


def _strict(t: Optional[dict[str, Any]]) -> Optional[float]:
    """The strict "placed" rate, or None for a table measured before the criterion existed."""
    return _rate(t, "object_placed") if _strict_measured(t) else None


def _rs(t: Optional[dict[str, Any]]) -> Optional[float]:
    """robosuite's own check: its own column, or "placed" itself in a table measured before the strict criterion."""
    if t is None:
        return None
    return _rate(t, "robosuite_placed") if _strict_measured(t) else _rate(t, "object_placed")


def _rs_cell(t: Optional[dict[str, Any]]) -> str:
    return _pct(_rs(t)) + ("" if t is None or _strict_measured(t) else " †")


def _without_eq21(t: Optional[dict[str, Any]]) -> Optional[float]:
    return None if t is None or "placed_without_eq21" not in t else float(t["placed_without_eq21"])


def _object_gap(trials: dict[str, Any], ks: list[str]) -> Optional[float]:
    """Largest shortfall (0..1) of the cereal's or milk's mean strict placed rate below the bread's or can's (the
    fixed manager's Table 2), over the trials measured with the strict criterion; None without any."""
    rate = {o: [_obj_rate(trials[k]["table2_fixed"], o, "object_placed") for k in ks
                if _strict_measured(trials[k]["table2_fixed"])] for o in OBJECTS}
    if not all(rate[o] and None not in rate[o] for o in OBJECTS):
        return None
    mean = {o: float(np.mean(v)) for o, v in rate.items()}
    return max(0.0, max(mean[b] for b in ("bread", "can")) - min(mean[t] for t in ("cereal", "milk")))


#: The learned-manager rows of a trial and their label in the tables.
LEARNED_ROWS: dict[str, str] = {"learned_nominal": "nominal", "learned_drop03": "drop:0.3"}

#: A trial's own stages (the shared recovery reach runs once for all trials and is not counted).
_TRIAL_STAGE_NAMES = ("reach", "table1_reach", "table1_reach_option", "place", "table2_fixed", "manager",
                      "learned_nominal", "learned_drop03")


def _trial_minutes(stages: dict[str, Any]) -> Optional[float]:
    """Wall-clock minutes of a trial's own stages, once all of them ran; None before."""
    if not all(n in stages for n in _TRIAL_STAGE_NAMES):
        return None
    return sum(float(stages[n]["wall_s"]) for n in _TRIAL_STAGE_NAMES) / 60


def _met(value: Optional[float], target: float) -> str:
    if value is None:
        return "not measured yet"
    return "met" if value >= target else f"missed by {100 * (target - value):.1f} points"


def render(res: dict[str, Any], fig_dir: Optional[Path] = None, fig_rel: str = "figures") -> str:
    """RESULTS.md from `res` (the JSON of `collect`); also writes the figures into `fig_dir` if given."""
    trials = res["trials"]
    ks = list(trials)
    L: list[str] = ["# Results", "",
                    "Generated by `hrl reproduce` from `results.json`; do not edit by hand. Each trial k trains reach "
                    "(training seed k), then place from that reach's states and the braked grasp (Algorithm 1), "
                    "and is evaluated on its own test seeds (`hrl.seeds`: reset seeds from "
                    "5,000,000,000 + 1,000,000 k, used for nothing else). The paper's figures are beside ours.", ""]
    b = res.get("budget", {})
    L += [f"Budget: {b.get('episodes_reach')} reach episodes (Table 1), {b.get('episodes_fixed')} pick-and-place "
          f"episodes with the fixed manager (Table 2), {b.get('episodes_learned')} per learned-manager row, per trial."
          + (" Overrides of the recipes' training budgets: `" + json.dumps(b["overrides"]) + "`." if b.get("overrides") else ""),
          ""]
    # Table 1
    L += ["## Table 1: reach (Eq. 20)", "",
          "The trained reach policy alone, from home (`hrl eval-option reach`), per object. *The option* is the same "
          "episodes with the reach as pick_place runs it (`hrl eval-option reach --guards-of pick_place`): a reach that "
          "stalls is finished by the scripted reach (`Task.stall_guard`); *scripted finish* is how often.", "",
          "| trial | episodes | Eq. 20, the policy alone | " + " | ".join(OBJECTS)
          + " | Eq. 20, the option | scripted finish | paper |",
          "|---|---|---|" + "---|" * len(OBJECTS) + "---|---|---|"]
    r1, r1o, r1s = [], [], []
    for i, k in enumerate(ks):
        t, to = trials[k]["table1_reach"], trials[k].get("table1_reach_option")
        r1.append(_rate(t, "success_rate"))
        r1o.append(_rate(to, "success_rate"))
        r1s.append(_rate(to, "scripted_finish_rate"))
        paper = PAPER["table1"][int(k)] if int(k) < len(PAPER["table1"]) else None
        L.append(f"| {k} | {t['episodes'] if t else '—'} | {_pct(r1[-1])} | "
                 + " | ".join(_pct(_obj_rate(t, o, "success_rate")) for o in OBJECTS)
                 + f" | {_pct(r1o[-1])} | {_pct(r1s[-1])} | {_pct(paper)} |")
    L += [f"| mean ± sd | | {_mean_std(r1)} | " + " | ".join(
        _mean_std([_obj_rate(trials[k]['table1_reach'], o, 'success_rate') for k in ks]) for o in OBJECTS)
        + f" | {_mean_std(r1o)} | {_mean_std(r1s)} | {_mean_std(PAPER['table1'])} |", ""]
    # Table 2
    old = [k for k in ks for row in ("table2_fixed", "learned_nominal", "learned_drop03")
           if trials[k][row] is not None and not _strict_measured(trials[k][row])]
    L += ["## Table 2: pick-and-place with the fixed manager (reach, grasp, place, release)", "",
          "Eq. 21 is the paper's criterion (the hand reached P_place). *Placed* is the strict one: the object in its "
          "quarter of the right bin, out of the hand (no gripper contact, fingers open) and at rest "
          "(`envs.placement`); *robosuite's check* is robosuite's own `_check_success` at the episode's end, which "
          "passes a milk or cereal box still held low in its quarter.", ""]
    if old:
        L += [f"Trial(s) {', '.join(sorted(set(old)))}: some tables were measured before the strict criterion existed "
              "and their policies were not kept, so they show robosuite's check only (marked †). robosuite's check "
              "also ended those episodes then, some with the box still in the hand during place, so their Eq. 21 "
              "is lower than the same policies would give now.", ""]
    L += ["*Placed without Eq. 21*: the object ended placed although the hand never met Eq. 21 (it left the hand "
          "before place ended). *Scripted reach*: episodes in which a reach stalled (short of Eq. 20 "
          f"{_stall_text(PICK_PLACE_STALL_GUARD, 'P_pick')}) and the scripted reach finished it (`Task.stall_guard`). "
          "*Scripted place*: the same for a place (short of Eq. 21 "
          f"{_stall_text(PICK_PLACE_PLACE_STALL_GUARD, 'P_place')}) and the scripted place (`Task.place_stall_guard`). "
          "`hrl run --task pick_place_sac` runs without either; — where the table was measured before it existed.", "",
          "| trial | episodes | reach | scripted reach | grasp | Eq. 21 | scripted place | placed (strict) "
          "| robosuite's check | placed without Eq. 21 | dropped | paper (Eq. 21) |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    cols = ("reach_eq20", "reach_scripted", "grasp", "place_eq21", "place_scripted")
    for k in ks:
        t = trials[k]["table2_fixed"]
        paper = PAPER["table2"][int(k)] if int(k) < len(PAPER["table2"]) else None
        L.append(f"| {k} | {t['episodes'] if t else '—'} | " + " | ".join(_pct(_rate(t, c)) for c in cols)
                 + f" | {_pct(_strict(t))} | {_rs_cell(t)} | {_pct(_without_eq21(t))} | {_pct(_rate(t, 'dropped'))} "
                 f"| {_pct(paper)} |")
    L += ["| mean ± sd | | " + " | ".join(_mean_std([_rate(trials[k]["table2_fixed"], c) for k in ks]) for c in cols)
          + f" | {_mean_std([_strict(trials[k]['table2_fixed']) for k in ks])}"
          + f" | {_mean_std([_rs(trials[k]['table2_fixed']) for k in ks])}"
          + f" | {_mean_std([_without_eq21(trials[k]['table2_fixed']) for k in ks])}"
          + f" | {_mean_std([_rate(trials[k]['table2_fixed'], 'dropped') for k in ks])} | {_mean_std(PAPER['table2'])} |",
          ""]
    L += ["Per object (Eq. 21 / placed, strict), mean over the trials measured with it:", "",
          "| object | Eq. 21 | placed (strict) |", "|---|---|---|"]
    for o in OBJECTS:
        L.append(f"| {o} | {_mean_std([_obj_rate(trials[k]['table2_fixed'], o, 'place_eq21') for k in ks])} | "
                 f"{_mean_std([_obj_rate(trials[k]['table2_fixed'], o, 'object_placed') for k in ks if _strict_measured(trials[k]['table2_fixed'])])} |")
    L.append("")
    # Learned manager
    L += ["## The learned manager", "",
          "The recovery reach is fine-tuned once, over trial 0's options. Each trial trains its own learned manager "
          "(rsl-rl PPO under `drop:0.3`, training seed = the trial) over its own reach and place, and keeps the best "
          "of its greedy evaluations on validation seeds (under `drop:0.3` too); the rows run it on test seeds.", "",
          "| trial | manager chosen (iteration, validation placed) | row | episodes | Eq. 21 | placed (strict) | "
          "robosuite's check | dropped |", "|---|---|---|---|---|---|---|---|"]
    for k in ks:
        m = trials[k].get("manager")
        chosen = f"{m['iteration'] + 1}, {_pct(m['placed'])} of {m.get('episodes') or '?'}" if m else "—"
        for row, label in LEARNED_ROWS.items():
            t = trials[k][row]
            L.append(f"| {k} | {chosen} | {label} | "
                     f"{t['episodes'] if t else '—'} | "
                     f"{_pct(_rate(t, 'place_eq21'))} | {_pct(_strict(t))} | {_rs_cell(t)} | {_pct(_rate(t, 'dropped'))} |")
    for row, label in LEARNED_ROWS.items():
        ts = [trials[k][row] for k in ks]
        L.append(f"| mean ± sd | | {label} | | "
                 f"{_mean_std([_rate(t, 'place_eq21') for t in ts])} | {_mean_std([_strict(t) for t in ts])} | "
                 f"{_mean_std([_rs(t) for t in ts])} | {_mean_std([_rate(t, 'dropped') for t in ts])} |")
    L.append("")
    # targets
    fixed_eq21 = [_rate(trials[k]["table2_fixed"], "place_eq21") for k in ks]
    fixed_bin = [_strict(trials[k]["table2_fixed"]) for k in ks]
    learned = [_strict(trials[k]["learned_nominal"]) for k in ks]
    # Table 2's reach column counts as the option's only where the table says how often the scripted reach finished
    fixed_reach = [_rate(t2, "reach_eq20") if _rate(t2, "reach_scripted") is not None else None
                   for t2 in (trials[k]["table2_fixed"] for k in ks)]

    def worst(xs: list) -> Optional[float]:
        xs = [x for x in xs if x is not None]
        return min(xs) if xs and len(xs) == len(ks) else None

    def worst_of_measured(xs: list) -> tuple[Optional[float], str]:
        """The worst of the trials measured with the strict criterion, and how many of the trials those are."""
        got = [x for x in xs if x is not None]
        return (min(got) if got else None), ("" if len(got) == len(ks) else f" ({len(got)} of {len(ks)} trials)")

    drop = [_strict(trials[k]["learned_drop03"]) for k in ks]
    (fb, fb_n), (lw, lw_n), (dw, dw_n) = worst_of_measured(fixed_bin), worst_of_measured(learned), worst_of_measured(drop)
    (ew, ew_n) = worst_of_measured(fixed_eq21)
    (rw, rw_n) = worst_of_measured(r1)
    (ow, ow_n) = worst_of_measured(r1o)
    (pw, pw_n) = worst_of_measured(fixed_reach)
    eq21_known = [x for x in fixed_eq21 if x is not None]
    eq21_mean = float(np.mean(eq21_known)) if eq21_known and len(eq21_known) == len(ks) else None
    gap = _object_gap(trials, ks)
    minutes = [_trial_minutes(trials[k]["stages"]) for k in ks]
    known_min = [m for m in minutes if m is not None]
    longest, mw_n = (max(known_min) if known_min else None), ("" if len(known_min) == len(ks) else
                                                             f" ({len(known_min)} of {len(ks)} trials)")
    time_met = ("not measured yet" if longest is None else "met" if longest <= TARGETS["trial_minutes"]
                else f"missed by {longest - TARGETS['trial_minutes']:.0f} min")
    L += ["## Targets", "", "| target | measured | |", "|---|---|---|",
          f"| reach Eq. 20 >= 99.0% in every trial: the policy alone (Table 1) | worst {_pct(rw)}{rw_n} | "
          f"{_met(rw, TARGETS['reach_min'])} |",
          f"| reach Eq. 20 >= 99.0% in every trial: the option, with the scripted finish, on Table 1's episodes | worst "
          f"{_pct(ow)}{ow_n} | {_met(ow, TARGETS['reach_min'])} |",
          f"| reach Eq. 20 >= 99.0% in every trial: in the pipeline, with the scripted finish (Table 2) | worst "
          f"{_pct(pw)}{pw_n} | {_met(pw, TARGETS['reach_min'])} |",
          f"| fixed manager Eq. 21 >= 95% in every trial | worst {_pct(ew)}{ew_n} | {_met(ew, TARGETS['fixed_eq21_min'])} |",
          f"| fixed manager Eq. 21 mean >= 96% | {_mean_std(fixed_eq21)} | {_met(eq21_mean, TARGETS['fixed_eq21_mean'])} |",
          f"| fixed manager placed (strict) >= 96% in every trial | worst {_pct(fb)}{fb_n} | "
          f"{_met(fb, TARGETS['fixed_placed_min'])} |",
          f"| fixed manager placed: cereal and milk within 3 points of bread and can | "
          f"{'largest gap ' + format(100 * gap, '.1f') + ' points' if gap is not None else '—'} | "
          f"{_met(None if gap is None else -gap, -TARGETS['object_gap'])} |",
          f"| learned manager placed (strict) >= 99.5% nominal in every trial | worst {_pct(lw)}{lw_n} | "
          f"{_met(lw, TARGETS['learned_nominal_min'])} |",
          f"| learned manager placed (strict) >= 88% under drop:0.3 | worst {_pct(dw)}{dw_n} | "
          f"{_met(dw, TARGETS['learned_drop_min'])} |",
          f"| one trial's own stages in at most 60 min | longest "
          f"{'—' if longest is None else format(longest, '.0f') + ' min'}{mw_n} | {time_met} |",
          ""]
    # recipes
    L += ["## What each recipe adds to the paper's plain SAC", ""]
    for k in ks:
        for opt, r in trials[k]["recipes"].items():
            if r:
                L.append(f"- trial {k} {opt} (recipe `{r['recipe']}`, {r['steps']} env steps): "
                         + ("; ".join(r["beyond_paper"]) or "nothing"))
    rec = res["shared"]["recipes"].get("recovery")
    if rec:
        L.append(f"- recovery reach (recipe `{rec['recipe']}`, {rec['steps']} env steps): " + "; ".join(rec["beyond_paper"]))
    L.append("")
    # time
    L += ["## Env steps and wall-clock per stage", "", "| trial | stage | env steps | wall-clock |", "|---|---|---|---|"]
    for k in ks:
        for name, st in trials[k]["stages"].items():
            how = " (from its event file to its policy.pt)" if st.get("timed_by") else ""
            L.append(f"| {k} | {name} | {st.get('env_steps', '')} | {st['wall_s'] / 60:.1f} min{how} |")
    for name, st in res["shared"]["stages"].items():
        L.append(f"| shared | {name} | {st.get('env_steps', '')} | {st['wall_s'] / 60:.1f} min |")
    L.append("")
    # shipped policies
    L += ["## The shipped policies (hrl/assets)", "",
          "Chosen on validation seeds only (`hrl.seeds`); a shipped file with the same weights as a trial's artifact "
          "names that trial.", ""]
    for name, sp in (res.get("shipped") or {}).items():
        src = f"trial artifact `{sp['from']}`" if sp.get("from") else (
            f"an earlier run (training seed {sp.get('seed')}, {sp.get('steps')} steps/iterations), not one of these trials")
        L.append(f"- `{name}.pt`: {src}")
    L.append("")
    # figures
    L += ["## Figures 7 and 8: training curves", "",
          f"Each trial's episode return (moving average of the last {WINDOW} episodes) and the mean over trials, as "
          "the paper draws them; below, the success rate over the same window.", "",
          f"![Figure 7: reach]({fig_rel}/fig7_reach.png)", "", f"![Figure 8: place]({fig_rel}/fig8_place.png)", ""]
    if fig_dir is not None:
        for option, name, title in (("reach", "fig7_reach.png", "Figure 7: reach"),
                                    ("place", "fig8_place.png", "Figure 8: place")):
            plot_curves({k: trials[k]["curves"][option] for k in ks}, fig_dir / name, title)
    return "\n".join(L) + "\n"


def moving_average(x: np.ndarray, window: int = WINDOW) -> np.ndarray:
    """Mean of the last `window` values at each index (fewer at the start), (N,) -> (N,)."""
    x = np.asarray(x, dtype=float)
    if len(x) == 0:
        return x
    c = np.cumsum(np.insert(x, 0, 0.0))
    idx = np.arange(1, len(x) + 1)
    lo = np.maximum(0, idx - window)
    return (c[idx] - c[lo]) / (idx - lo)


def plot_curves(curves: dict[str, list[list[float]]], path: Path, title: str) -> Optional[Path]:
    """Return and success-rate curves per trial and their mean over trials (on a common env-step grid)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_r, ax_s) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    grid_end = min((c[-1][0] for c in curves.values() if c), default=0)
    grid = np.linspace(0, grid_end, 200) if grid_end > 0 else None
    means_r, means_s = [], []
    for k, c in curves.items():
        if not c:
            continue
        a = np.asarray(c, dtype=float)
        steps, ret, succ = a[:, 0], moving_average(a[:, 1]), moving_average(np.nan_to_num(a[:, 2]))
        ax_r.plot(steps, ret, lw=0.8, alpha=0.7, label=f"trial {k}")
        ax_s.plot(steps, succ, lw=0.8, alpha=0.7, label=f"trial {k}")
        if grid is not None:
            means_r.append(np.interp(grid, steps, ret))
            means_s.append(np.interp(grid, steps, succ))
    if grid is not None and len(means_r) > 1:
        ax_r.plot(grid, np.mean(means_r, 0), color="k", lw=2, label="mean over trials")
        ax_s.plot(grid, np.mean(means_s, 0), color="k", lw=2, label="mean over trials")
    ax_r.set_ylabel(f"episode return ({WINDOW}-episode mean)")
    ax_s.set_ylabel(f"success ({WINDOW}-episode mean)")
    ax_s.set_xlabel("env steps")
    ax_s.set_ylim(-0.02, 1.02)
    ax_r.set_title(title)
    for ax in (ax_r, ax_s):
        ax.grid(alpha=0.3)
    if any(curves.values()):
        ax_r.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, lambda f: fig.savefig(f, format="png", dpi=110))
    plt.close(fig)
    return path


def write_report(results_json: Path, md_path: Path, fig_dir: Optional[Path] = None) -> Path:
    """docs/RESULTS.md (and its figures) from `results_json`."""
    res = json.loads(results_json.read_text())
    fig_dir = fig_dir or md_path.parent / "figures"
    try:
        rel = str(fig_dir.resolve().relative_to(md_path.parent.resolve()))
    except ValueError:
        rel = str(fig_dir)
    return write_text_atomic(md_path, render(res, fig_dir, rel))
