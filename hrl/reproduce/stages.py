"""The stages of `hrl reproduce`: per trial, train reach, evaluate it, train place from it, evaluate the
fixed pipeline; once (over trial 0's options), fine-tune the recovery reach; then, per trial, train the learned
manager over that trial's options (its best on validation seeds kept) and measure the learned-manager rows.

Each stage leaves one artifact (a policy, a checkpoint or a JSON file). A stage whose artifact exists is
skipped; a training stage whose run folder holds checkpoints resumes from the newest. Every artifact is
written atomically (the commands it reuses do), so a killed run loses at most the stage in flight, and
`--resume`-style restarts are just running the command again.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional

from hrl.atomic import write_text_atomic
from hrl.errors import UserError
from hrl.seeds import table_seed

#: Stage names in run order; "shared" stages run once, over trial 0's options.
TRIAL_STAGES = ("reach", "table1_reach", "table1_reach_option", "place", "table2_fixed")
SHARED_STAGES = ("recovery",)
LEARNED_STAGES = ("manager", "learned_nominal", "learned_drop03")
#: The manager stage's artifact: the run's best checkpoint on validation seeds, copied once the training ends.
MANAGER_FILE = "manager.pt"


@dataclass
class Budget:
    """How much each stage does. The defaults are the paper's test sizes and the packaged recipes' steps."""

    episodes_reach: int = 1000
    """Table 1: reach episodes per trial."""
    episodes_fixed: int = 1000
    """Table 2: pick-and-place episodes per trial with the fixed manager."""
    episodes_learned: int = 1000
    """Learned-manager rows (nominal and drop:0.3): episodes per trial, each."""
    manager_iterations: Optional[int] = None
    """Each trial's manager (PPO under drop:0.3, over the trial's own options): iterations at most. This and the other
    manager_* settings: None takes pick_place's manager recipe (`hrl/recipes/manager.json`, what `hrl train-manager`
    trains with no flags)."""
    manager_envs: Optional[int] = None
    manager_steps_per_env: Optional[int] = None
    manager_eval_every: Optional[int] = None
    """Greedy validation evaluation every this many iterations; the best is the trial's manager (0: the last)."""
    manager_eval_episodes: Optional[int] = None
    """Validation episodes per evaluation (validation seeds `hrl.seeds.VALIDATION`)."""
    manager_patience: Optional[int] = None
    """Stop after this many evaluations without a new best (0: run every iteration)."""
    overrides: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    """Per training stage ("reach", "place", "recovery"): {"train": {...}, "sac": {...}} over its recipe."""
    eval_envs: int = 2
    """Worker processes of the evaluations (Table 1's reach episodes, Table 2's and the learned rows' pick-and-place
    episodes) and of the manager's training envs and validation; every episode depends on its seed alone, so the
    tables and the manager are the same for any number."""

    @classmethod
    def from_file(cls, path: Optional[str]) -> "Budget":
        if path is None:
            return cls()
        from hrl.dataclass_io import from_dict, read_json

        return from_dict(cls, read_json(path), source=str(path))

    def to_dict(self) -> dict[str, Any]:
        from dataclasses import asdict

        return asdict(self)


class Trial:
    """Paths of one trial's artifacts under OUT/trial<k>/."""

    def __init__(self, out: Path, k: int) -> None:
        self.k, self.dir = k, out / f"trial{k}"
        self.reach_run, self.place_run = self.dir / "reach", self.dir / "place"
        self.manager_run = self.dir / "manager"

    @property
    def reach_policy(self) -> Path:
        return self.reach_run / "policy.pt"

    @property
    def place_policy(self) -> Path:
        return self.place_run / "policy.pt"

    @property
    def manager(self) -> Path:
        return self.manager_run / MANAGER_FILE

    def table(self, name: str) -> Path:
        return self.dir / f"{name}.json"


class Shared:
    """Paths of the once-only artifacts (over trial 0's options) under OUT/shared/."""

    def __init__(self, out: Path) -> None:
        self.dir = out / "shared"
        self.recovery_run = self.dir / "reach_recovery"

    @property
    def recovery_policy(self) -> Path:
        return self.recovery_run / "policy.pt"


#: Stages that resume from their run folder's checkpoints: their calls add up. The others (the tables, the learned
#: rows) start from nothing, so a re-run after its artifact was removed replaces the record.
RESUMABLE_STAGES = ("reach", "place", "recovery", "manager")


def _record(stage_file: Path, stage: str, wall_s: float, extra: dict[str, Any]) -> None:
    """Add this call's wall-clock to the stage's record in OUT/.../stages.json (a resumable stage's calls add up
    over sittings; another stage's record is this call's)."""
    d = json.loads(stage_file.read_text()) if stage_file.is_file() else {}
    if stage not in RESUMABLE_STAGES:
        d.pop(stage, None)
    rec = d.setdefault(stage, {"wall_s": 0.0, "calls": 0})
    rec["wall_s"] = float(rec["wall_s"]) + float(wall_s)
    rec["calls"] = int(rec["calls"]) + 1
    rec.update(extra)
    write_text_atomic(stage_file, json.dumps(d, indent=2) + "\n")


def train_stage(option: str, recipe: str, seed: int, run_dir: Path, budget: Budget, stage: str,
                **train_keys: Any) -> int:
    """Train `option` with the packaged `recipe` (plus the budget's overrides and `train_keys`) into `run_dir`,
    resuming from its newest checkpoint; 0 on success (policy.pt written)."""
    from hrl import api

    over = budget.overrides.get(stage, {})
    # the stage's own keys (which reach, which checkpoint), then the budget's overrides (a smoke test's sizes);
    # always resume: from the newest checkpoint, or a fresh start over a run killed before its first one
    return api.train_option(option, run_dir, recipe=recipe, seed=seed, resume=True,
                            train={**train_keys, **over.get("train", {})}, sac=over.get("sac", {}))


def train_manager_stage(t: Trial, s: Shared, b: Budget) -> int:
    """Train trial `t`'s learned manager (PPO under drop:0.3, training seed t.k) over its reach and place and the shared
    recovery reach, resuming from its newest checkpoint; then copy the best checkpoint on validation seeds (or, with
    evaluation off, the last) to `t.manager`, the stage's artifact. 0 on success."""
    from hrl import api
    from hrl.managers.learned import latest_checkpoint
    from hrl.reproduce.keep import copy_atomic
    from hrl.train.manager_eval import stopped_early

    _, k = api.manager_settings("pick_place", iterations=b.manager_iterations, patience=b.manager_patience)
    iterations, patience = int(k["iterations"]), int(k["patience"])
    done = latest_checkpoint(t.manager_run) if t.manager_run.is_dir() else None
    it = 0 if done is None else int(done.stem.split("_")[1]) + 1
    best_json = t.manager_run / "best.json"
    stopped = best_json.is_file() and stopped_early(json.loads(best_json.read_text()), patience)
    if it < iterations and not stopped:  # not yet at its last iteration, nor stopped early
        api.train_manager("pick_place", run_dir=t.manager_run, num_envs=b.manager_envs,
                          steps_per_env=b.manager_steps_per_env, seed=t.k, perturb=("drop:0.3",),
                          reach_checkpoint=t.reach_policy, reach_recovery_checkpoint=s.recovery_policy,
                          place_checkpoint=t.place_policy, resume=done is not None,
                          iterations=iterations - it, eval_every=b.manager_eval_every,
                          eval_episodes=b.manager_eval_episodes, patience=patience, workers=b.eval_envs)
    best = t.manager_run / "best.pt"
    copy_atomic(best if best.is_file() else latest_checkpoint(t.manager_run), t.manager)
    return 0


def _table(path: Path, make: Callable[[], dict[str, Any]]) -> int:
    """Write the table `make()` returns to `path` (JSON, atomically); 0."""
    write_text_atomic(path, json.dumps(make(), indent=2) + "\n")
    return 0


@dataclass
class Plan:
    out: Path
    trials: list[int]
    budget: Budget
    include_shared: bool = True
    log: Callable[[str], None] = field(default=lambda s: print(s, file=sys.stderr, flush=True))
    keep: Optional[Path] = None
    """The committed folder of finished stages' small artifacts (`hrl.reproduce.keep`): OUT is filled from it before
    anything runs, and each stage that finishes is copied there. None: OUT only."""

    # ------------------------------------------------------------------ one trial
    def trial_stages(self, t: Trial) -> list[tuple[str, Path, Callable[[], int]]]:
        from hrl import api

        b = self.budget
        return [
            ("reach", t.reach_policy,
             lambda: train_stage("reach", "default", t.k, t.reach_run, b, "reach")),
            ("table1_reach", t.table("table1_reach"),
             lambda: _table(t.table("table1_reach"), lambda: api.evaluate_option(
                 "reach", str(t.reach_policy), b.episodes_reach, table_seed(t.k, "table1_reach"),
                 num_envs=b.eval_envs))),
            # the same episodes again, with the reach as pick_place runs it: a stalled reach finished by the scripted one
            ("table1_reach_option", t.table("table1_reach_option"),
             lambda: _table(t.table("table1_reach_option"), lambda: api.evaluate_option(
                 "reach", str(t.reach_policy), b.episodes_reach, table_seed(t.k, "table1_reach"),
                 num_envs=b.eval_envs, guards_of="pick_place"))),
            ("place", t.place_policy,
             lambda: train_stage("place", "default", t.k, t.place_run, b, "place",
                                 reach_checkpoint=str(t.reach_policy))),
            ("table2_fixed", t.table("table2_fixed"),
             lambda: _table(t.table("table2_fixed"), lambda: api.run(
                 "pick_place", "fixed", b.episodes_fixed, table_seed(t.k, "table2_fixed"),
                 reach_checkpoint=str(t.reach_policy), place_checkpoint=str(t.place_policy),
                 reach_recovery_checkpoint="none", workers=b.eval_envs))),
        ]

    def shared_stages(self, s: Shared, t0: Trial) -> list[tuple[str, Path, Callable[[], int]]]:
        b = self.budget

        def recovery() -> int:
            from hrl.train import checkpoint as ckpt

            init = ckpt.newest(t0.reach_run)
            if init is None:
                raise FileNotFoundError(f"{t0.reach_run} has no training checkpoint to fine-tune the recovery reach from")
            return train_stage("reach", "recovery", 0, s.recovery_run, b, "recovery", init_from=str(init),
                               place_checkpoint=str(t0.place_policy))

        return [("recovery", s.recovery_policy, recovery)]

    def learned_stages(self, s: Shared, t: Trial) -> list[tuple[str, Path, Callable[[], int]]]:
        b = self.budget

        def manager() -> int:
            return train_manager_stage(t, s, b)

        def row(name: str, perturb: tuple[str, ...]) -> Callable[[], int]:
            from hrl import api

            return lambda: _table(t.table(name), lambda: api.run(
                "pick_place", "learned", b.episodes_learned, table_seed(t.k, name),
                reach_checkpoint=str(t.reach_policy), reach_recovery_checkpoint=str(s.recovery_policy),
                place_checkpoint=str(t.place_policy), manager_checkpoint=str(t.manager),
                perturb=perturb, workers=b.eval_envs))

        return [("manager", t.manager, manager),
                ("learned_nominal", t.table("learned_nominal"), row("learned_nominal", ())),
                ("learned_drop03", t.table("learned_drop03"), row("learned_drop03", ("drop:0.3",)))]

    # ------------------------------------------------------------------ running
    def all_stages(self) -> list[tuple[str, Optional[int], Path, Callable[[], int]]]:
        """(stage, trial or None for shared, artifact, run) in order: each trial's own stages, then the shared
        ones (after trial 0's place), then the learned rows per trial."""
        shared, t0 = Shared(self.out), Trial(self.out, 0)
        out: list[tuple[str, Optional[int], Path, Callable[[], int]]] = []
        for k in self.trials:
            out += [(n, k, a, f) for n, a, f in self.trial_stages(Trial(self.out, k))]
        if self.include_shared:
            out += [(n, None, a, f) for n, a, f in self.shared_stages(shared, t0)]
        for k in self.trials:
            out += [(n, k, a, f) for n, a, f in self.learned_stages(shared, Trial(self.out, k))]
        return out

    def run(self, on_stage_done: Optional[Callable[[], None]] = None) -> int:
        """Run every pending stage; returns 0, or the first failing stage's exit status."""
        from hrl.runlock import RunLock

        if self.keep is not None:
            from hrl.reproduce.keep import restore

            restored = restore(self.out, self.keep)
            if restored:
                self.log(f"reproduce: {len(restored)} files of finished stages restored from {self.keep}")
        stages = self.all_stages()
        pending = [s for s in stages if not s[2].exists()]
        self.log(f"reproduce: {len(stages) - len(pending)} of {len(stages)} stages done, {len(pending)} to run "
                 f"in {self.out}")
        for i, (name, k, artifact, fn) in enumerate(pending):
            where = "shared (over trial 0's options)" if k is None else f"trial {k}"
            missing = [p for p in self._needs_shared() if not p.exists()] if name in LEARNED_STAGES else []
            if missing:
                self.log(f"reproduce: {where} {name}: waits for {', '.join(map(str, missing))}; skipped this call")
                continue
            self.log(f"reproduce: [{i + 1}/{len(pending)}] {where}: {name} -> {artifact}"
                     + self._eta(pending[i:]))
            folder = self.out / ("shared" if k is None else f"trial{k}")
            t0 = time.perf_counter()
            with RunLock(folder):  # one process per trial folder: trials sharing OUT cannot clash
                if artifact.exists():
                    continue
                try:
                    code = fn()
                except (UserError, FileNotFoundError) as exc:  # the user's to fix: say so, keep what is done
                    self.log(f"reproduce: {where} {name}: {exc}")
                    code = 2
            wall = time.perf_counter() - t0
            if code != 0:
                self.log(f"reproduce: {where} {name} failed (exit {code}); fix it and run the same command again")
                return code
            _record(folder / "stages.json", name, wall, _stage_extra(name, artifact))
            if self.keep is not None:
                from hrl.reproduce.keep import keep_stage

                keep_stage(self.out, self.keep, artifact)
            if on_stage_done is not None:
                on_stage_done()
        return 0

    def _needs_shared(self) -> list[Path]:
        return [Shared(self.out).recovery_policy]

    def _eta(self, rest: list) -> str:
        """'; about N min left' from the stages measured so far (in stages.json files), else nothing."""
        measured = _measured_stage_s(self.out)
        if not measured:
            return ""
        est = sum(measured.get(n, sum(measured.values()) / len(measured)) for n, *_ in rest)
        return f"; about {est / 60:.0f} min left (from the stages measured so far)"


def _measured_stage_s(out: Path) -> dict[str, float]:
    """Mean wall-clock per stage name over every stages.json under `out`."""
    acc: dict[str, list[float]] = {}
    for f in out.glob("*/stages.json"):
        for n, rec in json.loads(f.read_text()).items():
            acc.setdefault(n, []).append(float(rec["wall_s"]))
    return {n: sum(v) / len(v) for n, v in acc.items()}


def _stage_extra(name: str, artifact: Path) -> dict[str, Any]:
    """Env steps of a training stage (from its policy export), for the RESULTS table."""
    if artifact.name == "policy.pt":
        from hrl.train import checkpoint as ckpt

        st = ckpt.load(artifact)
        return {"env_steps": int(st.get("step") or 0)}
    return {}
