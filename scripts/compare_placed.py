"""Old and new side by side: every table `scripts/remeasure_placed.py` re-measured under the strict "placed"
criterion, against the same file as committed before the criterion (robosuite's check was "placed" then).

Per table row: Eq. 21 and placed before; Eq. 21, placed (strict) and robosuite's check now; and, from the two
failure lists (same seeds), the episodes placed before and not now, and the reverse. Writes
results/placed/comparison.json and prints a Markdown table (docs/PLACED.md holds it). Then refreshes trial 0's
tables in results/reproduce/before_place_goal/results.json and regenerates the report beside it.

    python scripts/compare_placed.py --before 7761596
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from hrl.reproduce.report import _pct  # noqa: E402
from remeasure_placed import JOBS, done  # noqa: E402


def _rows(d: Any) -> list[dict[str, Any]]:
    return d if isinstance(d, list) else [d]


def _old(commit: str, path: str) -> Any:
    try:
        out = subprocess.run(["git", "show", f"{commit}:{path}"], cwd=ROOT, capture_output=True, text=True, check=True)
    except subprocess.CalledProcessError:
        return None
    return json.loads(out.stdout)


def _changed_policies(commit: str, path: str) -> list[str]:
    """The shipped policy files (hrl/assets/*.pt, the sort manager aside) replaced between the commit that last wrote
    `path` before `commit` and `commit` itself: the old figure was measured with other policies."""
    git = lambda *a: subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True).stdout.strip()  # noqa: E731
    wrote = git("log", "-1", "--format=%h", commit, "--", path)
    if not wrote:
        return []
    names = git("diff", "--name-only", wrote, commit, "--", "hrl/assets").split()
    return sorted(Path(n).stem for n in names if n.endswith(".pt") and "sort" not in n)


def compare(commit: str) -> list[dict[str, Any]]:
    table = []
    for name, (argv, out, _) in JOBS.items():
        if not done(ROOT / out):
            continue
        new = _rows(json.loads((ROOT / out).read_text()))
        old = _old(commit, out)
        old_rows = {r["manager"]: r for r in _rows(old)} if old is not None else {}
        for n in new:
            o = old_rows.get(n["manager"])
            new_fail = {f["seed"] for f in n["failures"]}
            row = {"table": name, "file": out, "manager": n["manager"], "task": n.get("task", "pick_place"),
                   "episodes": n["episodes"], "seed": n["seed"], "command": "hrl run " + " ".join(argv),
                   "new": {"place_eq21": n["rates"].get("place_eq21"), "placed": n["rates"]["object_placed"],
                           "robosuite_placed": n["rates"]["robosuite_placed"],
                           "unplaced_fingers_on_object": sum(bool(f.get("fingers_on_object")) for f in n["failures"]),
                           "per_object": {k: v["object_placed"] for k, v in n["per_object"].items()}}}
            if o is not None and o["episodes"] == n["episodes"] and o["seed"] == n["seed"]:
                row["old"] = {"place_eq21": o["rates"].get("place_eq21"), "placed": o["rates"]["object_placed"],
                              "per_object": {k: v["object_placed"] for k, v in o["per_object"].items()},
                              "policies_replaced_since": _changed_policies(commit, out) if row["task"] == "pick_place"
                              else []}
                if "failures" in o:  # files older than the failure lists have only the rates
                    old_fail = {f["seed"] for f in o["failures"]}
                    row["placed_before_not_now"] = len(new_fail - old_fail)
                    row["placed_now_not_before"] = len(old_fail - new_fail)
            table.append(row)
    return table


def markdown(rows: list[dict[str, Any]]) -> str:
    head = ("| table | manager | episodes | first seed | Eq. 21 before → now | placed before (robosuite's check) | "
            "placed now (strict) | robosuite's check now | lost / gained | unplaced with a finger on it |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        o, n = r.get("old"), r["new"]
        if r["task"] != "pick_place":
            eq = "—"  # an episode's flag ORs over its objects (and inside pick_place it is not counted): no Eq. 21 rate
        elif o:
            eq = f"{_pct(o['place_eq21'])} → {_pct(n['place_eq21'])}"
        else:
            eq = f"— → {_pct(n['place_eq21'])}"
        lg = f"{r['placed_before_not_now']} / {r['placed_now_not_before']}" if "placed_before_not_now" in r else "—"
        mark = " ‡" if o and o["policies_replaced_since"] else ""
        lines.append(f"| {r['table']} | {r['manager']} | {r['episodes']} | {r['seed']} | {eq} | "
                     f"{_pct(o['placed']) + mark if o else '—'} | **{_pct(n['placed'])}** | {_pct(n['robosuite_placed'])} | "
                     f"{lg} | {n['unplaced_fingers_on_object']} |")
    if any(r.get("old", {}).get("policies_replaced_since") for r in rows):
        lines += ["", "‡ measured before the shipped policies were replaced by trial 0's (the old figure used other "
                  "policies, and for `results/managers` other scripted controllers and manager): old and new differ by "
                  "more than the criterion there."]
    lines += ["", "Per object, placed before → now (single-object tables):", "",
              "| table | manager | milk | bread | cereal | can |", "|---|---|---|---|---|---|"]
    for r in rows:
        if r["task"] != "pick_place":
            continue
        o = (r.get("old") or {}).get("per_object", {})
        cells = []
        for obj in ("milk", "bread", "cereal", "can"):
            now = r["new"]["per_object"].get(obj)
            if now is None:
                cells.append("")
                continue
            cells.append(f"{_pct(o.get(obj))} → {_pct(now)}" if obj in o else _pct(now))
        lines.append(f"| {r['table']} | {r['manager']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def refresh_results() -> None:
    """Trial 0's re-measured tables into results/reproduce/before_place_goal/results.json (the trials of the goal before
    issue 23's per-object P_place), and its report beside it."""
    from hrl.atomic import write_text_atomic
    from hrl.reproduce.report import _trim_eval, write_report

    old = ROOT / "results" / "reproduce" / "before_place_goal"
    path = old / "results.json"
    res = json.loads(path.read_text())
    for table in ("table2_fixed", "learned_nominal", "learned_drop03"):
        f = old / "trial0" / f"{table}.json"
        if done(f):
            keep = _trim_eval(json.loads(f.read_text()))
            # the file's option paths are the shipped copies of trial 0's policies; keep the trial's own names
            keep["options"] = res["trials"]["0"][table].get("options", keep.get("options"))
            res["trials"]["0"][table] = keep
    write_text_atomic(path, json.dumps(res, indent=1) + "\n")
    write_report(path, old / "RESULTS.md")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--before", default="7761596", help="the commit before the strict criterion (default 7761596)")
    p.add_argument("--no-refresh", action="store_true", help="do not touch results.json and the report beside it")
    a = p.parse_args()
    rows = compare(a.before)
    out = ROOT / "results" / "placed" / "comparison.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    from hrl.atomic import write_text_atomic

    write_text_atomic(out, json.dumps({"before": a.before, "rows": rows}, indent=1) + "\n")
    print(markdown(rows))
    if not a.no_refresh:
        refresh_results()
    return 0


if __name__ == "__main__":
    sys.exit(main())
