"""Run the pick-and-place pipeline with a scripted finish for a stalled place, on validation episodes.

`pick_place` with its `place_stall_guard` replaced by the limits given (`envs.tasks.StallLimits`: after `--after`
steps, short of Eq. 21, the hand no nearer P_place by `--progress` m than `--window` steps before, the scripted place
finishes; `--window 0` runs no place guard), and its reach's `tip_guard` by `--tip` (degrees; 0: none), over a trial's
reach and place, in `--workers` processes.
Prints the placed rate (strict), Eq. 21's, the share of places handed over and the failures' option sequences;
`--json` writes `hrl run`'s summary.

    python scripts/eval_place_guard.py --reach R --place P --after 100 --window 30 --progress 0.005 \\
        --episodes 1000 --seed 20000 --json OUT
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from envs.tasks import TASKS, StallLimits, get_task, register_task  # noqa: E402

#: The variant's task name; registered again in every worker process (they import this module as their main).
VARIANT = "pick_place_place_guard"


def _add_limit_args(ap: argparse.ArgumentParser) -> None:
    """The guard's limits, for the variant's registration below and for `main`'s --help."""
    ap.add_argument("--window", type=int, default=30, help="steps over which progress is measured (0: no guard)")
    ap.add_argument("--progress", type=float, default=0.005, help="least progress (m) over the window")
    ap.add_argument("--after", type=int, default=100, help="steps before a place may be handed over")
    ap.add_argument("--tip", type=float, default=get_task("pick_place").tip_guard or 0.0,
                    help="the reach's tip guard, degrees (0: none; default pick_place's)")


def _limits(argv: list[str]) -> tuple[StallLimits | None, float | None]:
    ap = argparse.ArgumentParser(add_help=False)
    _add_limit_args(ap)
    a, _ = ap.parse_known_args(argv)
    return None if a.window == 0 else StallLimits(a.window, a.progress, a.after), (a.tip or None)


if VARIANT not in TASKS:  # module level: spawn workers re-run it with the parent's argv
    _place, _tip = _limits(sys.argv[1:])
    register_task(dataclasses.replace(get_task("pick_place"), name=VARIANT, place_stall_guard=_place, tip_guard=_tip))


def main() -> int:
    from hrl import api
    from hrl.atomic import write_text_atomic

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reach", required=True, help="the trial's reach policy.pt")
    ap.add_argument("--place", required=True, help="the trial's place policy.pt")
    _add_limit_args(ap)
    ap.add_argument("--manager", default="fixed", help="fixed, or learned with --manager-checkpoint")
    ap.add_argument("--manager-checkpoint", default=None)
    ap.add_argument("--reach-recovery", default=None, help="the recovery reach policy.pt (default: none)")
    ap.add_argument("--perturb", action="append", default=[], help="as hrl run's, e.g. drop:0.3")
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=20000)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    res = api.run(VARIANT, a.manager, a.episodes, a.seed, reach_checkpoint=a.reach, place_checkpoint=a.place,
                  reach_recovery_checkpoint=a.reach_recovery, manager_checkpoint=a.manager_checkpoint,
                  perturb=a.perturb, workers=a.workers)
    limits = get_task(VARIANT).place_stall_guard  # as registered from these arguments
    res["place_stall_guard"] = None if limits is None else dataclasses.asdict(limits)
    res["tip_guard"] = get_task(VARIANT).tip_guard
    if a.json:
        write_text_atomic(a.json, json.dumps(res, indent=1) + "\n")
    r = res["rates"]
    print(f"guard {res['place_stall_guard']}, tip {res['tip_guard']}: placed {r['object_placed']:.3f}, "
          f"Eq. 21 {r['place_eq21']:.3f}, scripted place {r['place_scripted']:.3f}, "
          f"scripted reach {r['reach_scripted']:.3f}")
    for f in res["failures"]:
        print(f"  {f['seed']} {f['object']} {f['end_state']}: {' '.join(f['options'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
