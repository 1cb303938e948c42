"""Reproduce the paper's Tables 1-2 and Figures 7-8: train and evaluate independent trials, then write RESULTS.

Per trial k (training seed k): train reach (the default recipe), evaluate it on 1,000 test episodes
(Table 1, Eq. 20), train place from that reach's states and the braked grasp (Algorithm 1), and evaluate
the fixed reach-grasp-place-release pipeline on 1,000 test episodes (Table 2: Eq. 21 and object in its
bin). Once, over trial 0's options: fine-tune the recovery reach and train the learned manager (PPO,
under drop:0.3); then each trial's learned-manager rows (nominal and drop:0.3) over its own options.
Test seeds (`hrl.seeds`) are used for these tables only.

Resumable: a stage whose artifact exists is skipped and an interrupted training resumes from its newest
checkpoint, so the same command continues where the last one stopped (four trials take several hours on
two cores). --trial K runs one trial (and, for K = 0, the shared stages), so a scheduler can spread
trials over machines sharing OUT: each trial folder is locked by the process working on it, e.g. a SLURM
array `hrl reproduce --trial $SLURM_ARRAY_TASK_ID --out /shared/run`, then `hrl reproduce --trials 4 --out
/shared/run` once to fill in the learned rows and write the report. --parallel N runs N trials at once on
this machine, with the cores split between them.

OUT gets trial<k>/ (run folders, table JSONs, stages.json with the wall-clock per stage) and shared/;
OUT/results.json collects them, and --results (docs/RESULTS.md) with its figures is generated from it.
Each finished stage's small artifacts (policies, configs, curves, tables) are copied to --keep
(results/reproduce, committed): on a new machine, or after `logs/` is deleted, the same command restores
them into OUT first and runs only the stages that are missing.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path
from typing import Optional

NAME = "reproduce"
HELP = "train and evaluate the paper's trials (Tables 1-2, Figures 7-8) and generate docs/RESULTS.md; resumable"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--trials", type=int, default=4, help="trials 0..N-1 (default 4, as the paper)")
    p.add_argument("--trial", type=int, default=None, metavar="K", help="run trial K only (see above)")
    p.add_argument("--out", default="logs/reproduce", metavar="DIR", help="output folder (default logs/reproduce)")
    p.add_argument("--keep", default="results/reproduce", metavar="DIR|none",
                   help="folder (committed) that gets each finished stage's small artifacts: policies, configs, "
                        "curves, tables; OUT is filled from it first, so a new machine skips every finished stage "
                        "(default results/reproduce; none: OUT only)")
    p.add_argument("--parallel", type=int, default=1, metavar="N", help="trials run at once (default 1)")
    p.add_argument("--budget", default=None, metavar="FILE",
                   help="JSON of `hrl.reproduce.Budget` fields: episodes per table, manager iterations, per-stage "
                        "recipe overrides (e.g. tiny budgets for a smoke test)")
    p.add_argument("--results", default="docs/RESULTS.md", metavar="FILE",
                   help="the generated report (default docs/RESULTS.md; figures beside it in figures/)")
    p.add_argument("--report-only", action="store_true", help="only collect results.json and regenerate the report")
    p.add_argument("--from-json", default=None, metavar="FILE",
                   help="with --report-only: render the report from this results.json (e.g. the committed "
                        "results/reproduce/results.json) instead of collecting OUT")
    p.add_argument("--no-report", action="store_true", help=argparse.SUPPRESS)  # trial subprocesses of --parallel


def main(args: argparse.Namespace) -> int:
    from hrl.errors import UserError
    from hrl.reproduce import Budget, Plan

    if args.trials < 1 or args.parallel < 1:
        raise UserError("--trials and --parallel must be at least 1")
    if args.trial is not None and not 0 <= args.trial:
        raise UserError("--trial must be >= 0")
    out = Path(args.out)
    keep = None if args.keep in ("none", "") else Path(args.keep)
    if keep is not None and keep.resolve() == out.resolve():
        raise UserError("--keep must be another folder than --out (it gets copies of OUT's finished artifacts)")
    budget = Budget.from_file(args.budget)
    report = (lambda: None) if args.no_report else (lambda: _report(out, budget, Path(args.results), keep))
    if args.report_only:
        if args.from_json:
            from hrl.reproduce.report import write_report

            write_report(Path(args.from_json), Path(args.results))
            print(f"reproduce: wrote {args.results} from {args.from_json}", file=sys.stderr)
        else:
            report()
        return 0
    trials = [args.trial] if args.trial is not None else list(range(args.trials))
    if args.parallel > 1 and len(trials) > 1:
        code = _parallel(args, trials)
        if code:
            return code
    plan = Plan(out, trials, budget, include_shared=args.trial in (None, 0), keep=keep)
    code = plan.run(on_stage_done=report)
    report()
    return code


def _report(out: Path, budget, results: Path, keep: Optional[Path] = None) -> None:
    from hrl.reproduce.keep import copy_atomic
    from hrl.reproduce.report import write_report, write_results

    if not out.is_dir():
        return
    res = write_results(out, budget.to_dict())
    if keep is not None:
        copy_atomic(res, keep / "results.json")
    write_report(res, results)
    print(f"reproduce: wrote {res} and {results}", file=sys.stderr)


def _parallel(args: argparse.Namespace, trials: list[int]) -> int:
    """Each trial's own stages in its own process, `args.parallel` at a time, threads split between them."""
    threads = max(1, (os.cpu_count() or 1) // args.parallel)
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads))
    pending, running, failed = list(trials), [], 0
    while pending or running:
        while pending and len(running) < args.parallel:
            k = pending.pop(0)
            cmd = [sys.executable, "-m", "hrl.cli", "reproduce", "--trial", str(k), "--out", args.out, "--no-report",
                   "--keep", args.keep]
            if args.budget:
                cmd += ["--budget", args.budget]
            print(f"reproduce: trial {k} in its own process ({threads} threads)", file=sys.stderr)
            running.append(subprocess.Popen(cmd, env=env))
        done = running.pop(0)
        failed = failed or done.wait()
    return failed
