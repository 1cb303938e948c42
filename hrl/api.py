"""The library API under the CLI: what `hrl run`, `hrl eval-option`, `hrl train-option` and `hrl train-manager` do,
as functions a script calls. The CLI parses flags and prints; `hrl reproduce` calls these as any user script would.

    from hrl import api

    summary = api.run("pick_place", "fixed", episodes=100, seed=20000)     # the JSON of `hrl run --json`
    print(summary["rates"]["object_placed"], summary["per_object"]["cereal"])
    res = api.evaluate_option("reach", "hrl/assets/reach.pt", episodes=200, seed=0, num_envs=2)

Bad input is a `hrl.errors.UserError` (one line that says what to do), as on the command line.
"""

from __future__ import annotations

import contextlib
import functools
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Sequence

from hrl.errors import UserError
from hrl.provenance import provenance

#: The managers `run` knows.
MANAGERS: tuple[str, ...] = ("fixed", "retry", "learned")
#: The camera image (width, height in pixels) and frame rate (Hz) of `--camera` and `--video` unless given.
CAMERA_SIZE: tuple[int, int] = (320, 240)
CAMERA_FPS: float = 10.0


def resolve_options(reach_checkpoint: Optional[str] = None, place_checkpoint: Optional[str] = None,
                    reach_recovery_checkpoint: Optional[str] = None, scripted: bool = False, task: Any = None
                    ) -> tuple[Optional[Path], Optional[Path], Optional[Path]]:
    """(reach, place, recovery reach) checkpoints: the given ones, else the shipped ones (`hrl.defaults`: the task's
    own where it declares them, `Task.shipped`); None is the scripted controller (`scripted`), and for the recovery
    reach also "none" (the reach policy for every reach)."""
    from hrl.defaults import resolve_checkpoint, resolve_recovery

    return (resolve_checkpoint("reach", reach_checkpoint, scripted, task),
            resolve_checkpoint("place", place_checkpoint, scripted, task),
            resolve_recovery(reach_recovery_checkpoint, reach_checkpoint, scripted, task))


def build_manager(name: str, task: Any, env: Any, options: Sequence[Any], manager_checkpoint: Optional[str] = None
                  ) -> tuple[Any, int]:
    """The manager `name` for `task` over `options` in `env`, and its decision limit per episode
    (`hrl.managers.base.decision_limit`; a learned manager keeps the one it was trained with)."""
    from hrl.managers import FixedManager, RetryManager
    from hrl.managers.base import decision_limit
    from hrl.managers.choices import choices

    if name == "learned":
        from hrl.managers.learned import LearnedManager

        if manager_checkpoint is None:
            raise UserError("the learned manager needs a checkpoint (a model_<iteration>.pt of `hrl train-manager`)")
        m = LearnedManager(manager_checkpoint, option_names=choices(env, options))
        return m, m.max_decisions
    if task.multi_object:
        from hrl.managers.fixed import FixedOrderManager

        return FixedOrderManager(task.order or env.unwrapped.objects, task.options), decision_limit("fixed", task)
    if name == "retry":
        return RetryManager(), decision_limit("retry", task)
    if name == "fixed":  # the task's own option sequence (reach, grasp, place, release for pick_place)
        return FixedManager(task.options), decision_limit("fixed", task)
    raise UserError(f"unknown manager {name!r}; choose one of {', '.join(MANAGERS)}")


def check_run(task: Any, manager: str, episodes: int, seed: int, object: Optional[str], perturb: Sequence[str]) -> None:
    """The checks `run` makes before building anything; UserError on the first that fails."""
    if manager not in MANAGERS:
        raise UserError(f"unknown manager {manager!r}; choose one of {', '.join(MANAGERS)}")
    if episodes < 1:
        raise UserError("--episodes must be at least 1")
    if seed < 0:
        raise UserError(f"--seed must be >= 0 (numpy seeds robosuite's resets), got {seed}")
    if task.multi_object and manager == "retry":
        raise UserError(f"the retry manager is for single-object tasks; with --task {task.name} use fixed or learned")
    if task.multi_object and object is not None:
        raise UserError(f"--object fixes the object of a single-object task; {task.name} has {', '.join(task.objects)}")
    if task.multi_object and perturb:
        raise UserError("--perturb is for single-object tasks")


def check_capture(camera: Optional[str], log_mcap: Optional[str], video: Optional[str], fps: float,
                  dataset: Optional[str] = None) -> None:
    """The checks on what `run` records besides the tables (camera, frame rate); UserError on the first that fails."""
    if camera is not None and not (log_mcap or video or dataset):
        raise UserError("--camera adds a camera to the MCAP logs, the videos or the dataset: use it with --log-mcap "
                        "DIR, --video DIR or --dataset DIR")
    if fps <= 0 or fps > 20:
        raise UserError(f"--fps must be in (0, 20] (the control rate is 20 Hz), got {fps}")


def parse_size(text: str) -> tuple[int, int]:
    """"WxH" -> (width, height); UserError unless both are even integers >= 16."""
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise UserError(f"--camera-size must be WIDTHxHEIGHT, e.g. 320x240, got {text!r}") from None
    if w < 16 or h < 16 or w % 2 or h % 2:
        raise UserError(f"--camera-size {text}: width and height must be even and at least 16")
    return w, h


def shipped_manager_checkpoint(task: Any) -> str:
    """The shipped learned manager of `task` (hrl/assets); UserError naming what to pass where there is none."""
    from hrl.defaults import shipped_manager

    shipped = shipped_manager(task.name)
    if shipped is None:
        raise UserError(f"--manager learned needs --manager-checkpoint PATH (a model_<iteration>.pt of "
                        f"`hrl train-manager --task {task.name}`, or its run folder); none is shipped for "
                        f"the {task.name} task in hrl/assets")
    return str(shipped)


@dataclass(frozen=True)
class RunSpec:
    """Everything one process needs to run episodes of `run` (picklable, for the worker processes): the task, the
    manager and the resolved checkpoints (None: scripted), what is recorded, and the digests the MCAP files carry."""

    task: str
    manager: str
    seed: int
    object: Optional[str]
    reach: Optional[Path]
    place: Optional[Path]
    recovery: Optional[Path]
    manager_checkpoint: Optional[str]
    # what is perturbed and recorded: by default nothing, as `run`'s own defaults
    perturb: tuple[str, ...] = ()
    log_mcap: Optional[str] = None
    camera: Optional[str] = None
    camera_size: tuple[int, int] = CAMERA_SIZE
    video: Optional[str] = None
    fps: float = CAMERA_FPS
    checkpoints: dict[str, str] = field(default_factory=dict)
    dataset: bool = False
    """Record each episode (`hrl.datasets.record`): the session returns (result, record)."""


class EpisodeSession:
    """One process's env, options, manager and recorders for `RunSpec`; `session(i)` runs episode i (seed
    spec.seed + i) and returns its `hrl.episode.EpisodeResult`. An episode's result depends on its seed alone, so
    any split of the episodes over processes gives the same results."""

    def __init__(self, spec: RunSpec) -> None:
        import envs
        from envs.tasks import get_task
        from hrl.defaults import task_options
        from hrl.mcaplog.camera_feed import CameraFeed, steps_per_frame
        from hrl.perturb import apply_perturbations, parse_perturbs

        self.spec = spec
        task = get_task(spec.task)
        options = task_options(task, spec.reach, spec.place, spec.recovery, learned=spec.manager == "learned")
        self.perturbations = parse_perturbs(list(spec.perturb))
        env = envs.make(task.name, seed=spec.seed, object=spec.object)
        self.env, self.options = apply_perturbations(env, options, self.perturbations, seed=spec.seed)
        self.manager, self.max_decisions = build_manager(spec.manager, task, self.env, self.options,
                                                         spec.manager_checkpoint)
        self.cam = _camera(self.env, spec.camera, spec.camera_size, bool(spec.video), bool(spec.log_mcap))
        self.freq = float(getattr(self.env.unwrapped.robosuite, "control_freq", 20))
        self.every = steps_per_frame(spec.fps, self.freq)
        self.feed = CameraFeed(self.cam, self.every, self.freq) if self.cam is not None and spec.log_mcap else None
        self.recorder = None
        self.dataset_cam = None
        if spec.dataset:
            from hrl.camera import Camera
            from hrl.datasets.record import EpisodeRecorder

            self.dataset_cam = (Camera(self.env.unwrapped.model, spec.camera, *spec.camera_size) if spec.camera
                                else None)  # a frame every control step, apart from the MCAP and video frames
            self.recorder = EpisodeRecorder(self.env, self.dataset_cam)

    def __call__(self, i: int) -> Any:
        from hrl.episode import run_episode
        from hrl.mcaplog import EpisodeLogger, episode_outcome, episode_path
        from hrl.mcaplog.camera_feed import EpisodeVideo

        spec, env, s = self.spec, self.env, self.spec.seed + i
        clip = (EpisodeVideo(Path(spec.video) / spec.manager, i, env, self.cam, self.every, self.freq)
                if spec.video and self.cam is not None else None)
        hooks = Hooks([] if clip is None else [clip])
        if self.recorder is not None:
            self.recorder.begin(s)
            hooks.sinks.append(self.recorder)
        try:
            with contextlib.ExitStack() as stack:
                log = None
                if spec.log_mcap:
                    meta = {"seed": s, "manager": spec.manager, "checkpoints": spec.checkpoints,
                            "perturb": list(spec.perturb)}
                    log = stack.enter_context(EpisodeLogger(episode_path(Path(spec.log_mcap) / spec.manager, i),
                                                            env, meta, camera=self.feed))
                    hooks.sinks.insert(0, log)
                on = bool(hooks.sinks)
                res = run_episode(env, self.manager, self.options, seed=s, max_decisions=self.max_decisions,
                                  on_step=hooks.on_step if on else None, on_option=hooks.on_option if on else None,
                                  on_part=hooks.on_part if on else None)
                if log is not None:
                    log.close(episode_outcome(res))
        except BaseException:
            if clip is not None:
                clip.abort()
            raise
        if clip is not None:
            clip.close("placed" if res.object_placed else f"failed_{res.end_state or 'unknown'}")
        return res if self.recorder is None else (res, self.recorder.finish(res))

    def close(self) -> None:
        for cam in (self.cam, self.dataset_cam):
            if cam is not None:
                cam.close()
        self.env.close()


def run(task: str = "pick_place", manager: str = "fixed", episodes: int = 20, seed: int = 0, *,
        object: Optional[str] = None, scripted: bool = False, reach_checkpoint: Optional[str] = None,
        place_checkpoint: Optional[str] = None, reach_recovery_checkpoint: Optional[str] = None,
        manager_checkpoint: Optional[str] = None, perturb: Sequence[str] = (), log_mcap: Optional[str] = None,
        camera: Optional[str] = None, camera_size: tuple[int, int] = CAMERA_SIZE, video: Optional[str] = None,
        fps: float = CAMERA_FPS, workers: int = 1, episode_results: Optional[list] = None, dataset: Optional[str] = None,
        dataset_format: str = "robomimic", dataset_only: Optional[str] = None, append: bool = False) -> dict[str, Any]:
    """Episodes seed, seed+1, ... of `task` with `manager` over the task's options; returns the summary that
    `hrl run --json` writes (`hrl.metrics.summarize`: rates overall and per object, end states, failures with their
    seeds, the options used). Checkpoints default to the shipped ones; the same seeds give the same episodes for
    every manager (perturbations included).

    log_mcap: write each episode to DIR/<manager>/ep_NNNNNN.mcap. camera: add that MuJoCo camera's frames to the
    MCAP logs (with log_mcap) or record video (with video: DIR/<manager>/..., camera defaults to frontview).
    workers: run the episodes in that many processes (`hrl.parallel`; 1: in this one), with the same results.
    episode_results: a list that gets each episode's `hrl.episode.EpisodeResult`, in seed order.
    dataset: record every episode into that folder as a `dataset_format` dataset (`hrl.datasets`: robomimic HDF5),
    written as each finishes; dataset_only "placed" keeps the placed ones only; append adds to an existing one."""
    from envs.tasks import get_task
    from hrl.defaults import shown, task_options
    from hrl.metrics import summarize
    from hrl.parallel import map_jobs
    from hrl.perturb import parse_perturbs
    from hrl.progress import progress

    spec = get_task(task)
    check_run(spec, manager, episodes, seed, object, perturb)
    check_capture(camera, log_mcap, video, fps, dataset)
    if workers < 1:
        raise UserError(f"--workers must be at least 1, got {workers}")
    if manager == "learned" and manager_checkpoint is None:
        manager_checkpoint = shipped_manager_checkpoint(spec)
    perturbations = parse_perturbs(list(perturb))  # a bad value is a ValueError that names the valid forms
    reach_ck, place_ck, recovery_ck = resolve_options(reach_checkpoint, place_checkpoint, reach_recovery_checkpoint,
                                                      scripted, spec)
    # a bad checkpoint fails here, before any env is built
    task_options(spec, reach_ck, place_ck, recovery_ck, learned=manager == "learned")
    if manager == "learned":
        from hrl.managers.learned import LearnedManager

        manager_checkpoint = str(LearnedManager(manager_checkpoint).checkpoint)  # a run folder: its newest
    # every checkpoint read once: the result's provenance, and the MCAP metadata's digests from it
    origin = provenance({"reach": reach_ck, "place": place_ck, "reach_recovery": recovery_ck,
                         "manager": manager_checkpoint})
    digest = {k: "scripted" if h is None else "sha256:" + h for k, h in origin["checkpoints"].items()}
    checkpoints = {k: digest[k] for k in ("reach", "place")}
    if recovery_ck is not None:
        checkpoints["reach_recovery"] = digest["reach_recovery"]
    if manager == "learned":
        checkpoints["manager"] = digest["manager"]
    writer = None
    if dataset is not None:
        from hrl.datasets import open_writer

        writer = open_writer(dataset, dataset_format, dataset_only, append, spec, object, manager, checkpoints, origin)
    rs = RunSpec(spec.name, manager, seed, object, reach_ck, place_ck, recovery_ck, manager_checkpoint,
                 tuple(str(p) for p in perturbations), log_mcap, camera, tuple(camera_size), video, fps, checkpoints,
                 dataset=writer is not None)
    n = min(workers, episodes)
    t0 = time.perf_counter()
    with progress(total=episodes, desc=f"run --manager {manager}" + (f" x{n}" if n > 1 else ""), unit="ep") as bar:
        placed = [0, 0]

        def tick(i: int, res: Any) -> None:
            if writer is not None:
                res, record = res
                writer.add(i, res, record)  # in seed order, whatever order the workers finish in
            placed[0] += bool(res.object_placed)
            placed[1] += 1
            bar.set_postfix(placed=f"{placed[0] / placed[1]:.0%}")
            bar.update(1)

        try:
            results = map_jobs(functools.partial(EpisodeSession, rs), episodes, n, on_result=tick)
        finally:
            if writer is not None:
                writer.close()  # every finished episode stays, even after an error or Ctrl-C
    if writer is not None:
        results = [r[0] for r in results]
    if episode_results is not None:
        episode_results.extend(results)
    summary = summarize(manager, seed, results, time.perf_counter() - t0)
    summary["perturb"] = [str(p) for p in perturbations]
    summary["task"] = spec.name
    summary["options"] = {"reach": shown(reach_ck), "place": shown(place_ck)}
    if recovery_ck is not None:
        summary["options"]["reach_recovery"] = shown(recovery_ck)
    summary["provenance"] = origin
    if n > 1:
        summary["workers"] = n
    if writer is not None:
        summary["dataset"] = writer.summary()
    return summary


def _camera(env: Any, name: Optional[str], size: tuple[int, int], video: bool, log_mcap: bool) -> Any:
    """The run's camera (one renderer for every episode), or None without a camera for the logs or a video."""
    if not (video or (name and log_mcap)):
        return None
    from hrl.camera import Camera

    return Camera(env.unwrapped.model, name or "frontview", size[0], size[1])


class Hooks:
    """Fans run_episode's step and option hooks out to several sinks (the MCAP logger, the video)."""

    def __init__(self, sinks: list) -> None:
        self.sinks = sinks

    def on_step(self, *a: Any) -> None:
        for s in self.sinks:
            s.on_step(*a)

    def on_option(self, *a: Any) -> None:
        for s in self.sinks:
            s.on_option(*a)

    def on_part(self, *a: Any) -> None:
        for s in self.sinks:
            if hasattr(s, "on_part"):  # the MCAP logger shows a compound option's parts
                s.on_part(*a)


def evaluate_option(option: str, checkpoint: Optional[str], episodes: int, seed: int, *,
                    reach_checkpoint: Optional[str] = None, object: Optional[str] = None,
                    log_mcap: Optional[str] = None, num_envs: int = 1, after_drop: float = 0.0,
                    place_checkpoint: Optional[str] = None, task: Optional[str] = None,
                    start_pool: Optional[str] = None, guards_of: Optional[str] = None) -> dict[str, Any]:
    """Deterministic evaluation of an option policy (`checkpoint` None: the scripted controller): Eq. 20 for reach;
    Eq. 21, placed and drops for place; overall and per object, with the failed episodes' seeds. `guards_of` (a task,
    e.g. "pick_place"): the option as that task's pipeline runs it, behind its guards, with the share of scripted
    finishes. The dict that `hrl eval-option --json` writes."""
    from hrl.train.config import OPTIONS
    from hrl.train.evaluate import evaluate_checkpoint

    if option not in OPTIONS:
        raise UserError(f"unknown option {option!r}; choose one of {', '.join(OPTIONS)}")
    if episodes < 1:
        raise UserError("--episodes must be at least 1")
    if num_envs < 1:
        raise UserError("--num-envs must be at least 1")
    if (after_drop or place_checkpoint) and option != "reach":
        raise UserError("--after-drop and --place-checkpoint are for the reach option (where a re-reach starts)")
    if not 0.0 <= after_drop <= 1.0:
        raise UserError(f"--after-drop must be a probability in [0, 1], got {after_drop}")
    res = evaluate_checkpoint(option, checkpoint, episodes, seed, reach_checkpoint, object, log_mcap=log_mcap,
                              num_envs=num_envs, after_drop=after_drop, place_checkpoint=place_checkpoint,
                              task=task, start_pool=start_pool, guards_of=guards_of)
    res["provenance"] = provenance({option: checkpoint, "reach_for_starts": reach_checkpoint,
                                    "place_before_drop": place_checkpoint, "start_pool": start_pool})
    return res


def train_option(option: str, run_dir: str | Path, *, recipe: str = "default", seed: int = 0, resume: bool = True,
                 train: Optional[dict[str, Any]] = None, sac: Optional[dict[str, Any]] = None) -> int:
    """Train `option` with the packaged `recipe` (`hrl.recipes`), its train and SAC settings overridden by `train` and
    `sac`, into `run_dir`; with `resume`, from its newest checkpoint (or a fresh start where it has none). Returns 0,
    or the trainer's exit status (a non-finite loss)."""
    from hrl import recipes
    from hrl.sac import SACConfig
    from hrl.train.config import TrainConfig
    from hrl.train.sac_trainer import train as run_training

    r = recipes.load(option, recipe)
    t = {**r.train, "option": option, "seed": seed, "recipe": recipe, **(train or {})}
    s = dict(r.sac, **(sac or {}))
    s.setdefault("seed", seed)
    tc, sc = TrainConfig.from_dict(t, source=f"recipe {option}/{recipe}"), SACConfig.from_dict(s)
    return run_training(tc, sc, run_dir, resume=resume)


def record_starts(task: str, option: str, episodes: int, seed: int, **kw: Any) -> Any:
    """Where `option` starts in `episodes` fixed-manager episodes of `task` (seeds seed, seed+1, ...), as a start pool
    (`envs.start_pool.StartPool`; `hrl.starts.record_starts` for the keywords: checkpoints, scripted, workers)."""
    from hrl.starts import record_starts as record

    return record(task, option, episodes, seed, **kw)


#: `train_manager`'s settings that a manager recipe's "train" may hold, and the `TrainManagerConfig` field of each.
MANAGER_SETTINGS: dict[str, str] = {"iterations": "iterations", "num_envs": "num_envs",
                                    "steps_per_env": "num_steps_per_env", "perturb": "perturb",
                                    "eval_every": "eval_every", "eval_episodes": "eval_episodes",
                                    "patience": "patience", "entropy_floor": "entropy_floor"}


def manager_settings(task: Any, **given: Any) -> tuple[Any, dict[str, Any]]:
    """(the task's manager recipe, every `MANAGER_SETTINGS` key resolved): a given value, else the recipe's, else
    `TrainManagerConfig`'s default. `task` is a Task or its name. What `train_manager` trains with, and what
    `hrl reproduce`'s manager stage counts its iterations and early stop by."""
    from dataclasses import fields

    from envs.tasks import get_task
    from hrl import recipes
    from hrl.train.manager_ppo import TrainManagerConfig

    spec = get_task(task) if isinstance(task, str) else task
    recipe = recipes.manager_recipe(spec.name, spec.multi_object)
    unknown = sorted(set(recipe.train) - set(MANAGER_SETTINGS)) + sorted(set(given) - set(MANAGER_SETTINGS))
    if unknown:
        raise UserError(f"manager recipe {recipe.name}: unknown train keys {unknown}; known: {sorted(MANAGER_SETTINGS)}")
    default = {f.name: f.default for f in fields(TrainManagerConfig)}
    return recipe, {n: next(v for v in (given.get(n), recipe.train.get(n), default[attr]) if v is not None)
                    for n, attr in MANAGER_SETTINGS.items()}


def train_manager(task: str = "pick_place", *, run_dir: Optional[str] = None, iterations: Optional[int] = None,
                  num_envs: Optional[int] = None, steps_per_env: Optional[int] = None, seed: int = 0,
                  resume: bool = False, object: Optional[str] = None, perturb: Optional[Sequence[str]] = None,
                  reach_checkpoint: Optional[Path] = None, place_checkpoint: Optional[Path] = None,
                  reach_recovery_checkpoint: Optional[Path] = None, max_decisions: Optional[int] = None,
                  step_cost: Optional[float] = None, mask_invalid: bool = True, eval_every: Optional[int] = None,
                  eval_episodes: Optional[int] = None, patience: Optional[int] = None,
                  entropy_floor: Optional[float] = None, ppo: Optional[dict[str, Any]] = None,
                  workers: int = 1) -> Any:
    """PPO (rsl-rl) training of the learned manager over `task`'s options (`hrl.train.manager_ppo`); the option
    checkpoints as given (None: scripted). A greedy validation evaluation every `eval_every` iterations keeps the
    best as best.pt and stops after `patience` without a new best (`hrl.train.manager_eval`). Every setting left
    None comes from the task's manager recipe (`hrl.recipes.manager_recipe`: what trained the shipped manager), and
    `ppo` overrides the recipe's PPO fields (`TrainManagerConfig`); `perturb=("none",)` trains without one.
    `workers` processes step the envs and run the validation episodes (1: this one; 0: one per core, as
    `hrl train-manager` does; the same manager for any number; more than 1 spawns processes, so a script calling
    this needs an `if __name__ == "__main__":` guard). Returns its `TrainResult`."""
    from dataclasses import fields

    from hrl.parallel import default_workers

    from envs.tasks import get_task
    from hrl.managers.base import training_decision_limit
    from hrl.managers.option_env import ManagerEnvConfig
    from hrl.perturb import parse_perturbs
    from hrl.train.manager_ppo import TrainManagerConfig, train_manager as ppo_train

    spec = get_task(task)
    recipe, k = manager_settings(spec, iterations=iterations, num_envs=num_envs, steps_per_env=steps_per_env,
                                 perturb=perturb, eval_every=eval_every, eval_episodes=eval_episodes,
                                 patience=patience, entropy_floor=entropy_floor)
    perturb = () if tuple(k["perturb"]) == ("none",) else tuple(k["perturb"])
    if k["iterations"] < 1 or k["num_envs"] < 1 or k["steps_per_env"] < 1:
        raise UserError("--iterations, --num-envs and --steps-per-env must each be at least 1")
    if spec.multi_object and (object is not None or perturb):
        raise UserError(f"--object and --perturb are for single-object tasks; {spec.name} has {', '.join(spec.objects)}")
    max_decisions = training_decision_limit(spec) if max_decisions is None else max_decisions
    if step_cost is None:  # a multi-object episode runs about 1,400 control steps
        step_cost = 0.0002 if spec.multi_object else 0.001
    if max_decisions < 1:
        raise UserError("--max-decisions must be at least 1")
    if step_cost < 0:
        raise UserError("--step-cost is a cost: give a value >= 0")
    if workers < 0:
        raise UserError("--workers must be at least 0 (0: one per core)")
    ppo_keys = {**recipe.ppo, **(ppo or {})}
    own = {f.name for f in fields(TrainManagerConfig)}
    bad = sorted(set(ppo_keys) - own)
    if bad:
        raise UserError(f"unknown PPO settings {bad} (manager recipe {recipe.name}); see hrl.train.manager_ppo."
                        "TrainManagerConfig for the fields")
    steps = k["num_envs"] * k["steps_per_env"]
    ppo_keys.setdefault("num_mini_batches", min(4, steps))
    cfg = TrainManagerConfig(
        iterations=k["iterations"], num_envs=k["num_envs"], num_steps_per_env=k["steps_per_env"], seed=seed,
        **({"run_dir": str(run_dir)} if run_dir is not None else {}), resume=resume, task=spec.name, object=object,
        perturb=tuple(str(p) for p in parse_perturbs(list(perturb))),
        reach_checkpoint=None if reach_checkpoint is None else str(reach_checkpoint),
        place_checkpoint=None if place_checkpoint is None else str(place_checkpoint),
        reach_recovery_checkpoint=None if reach_recovery_checkpoint is None else str(reach_recovery_checkpoint),
        env=ManagerEnvConfig(max_decisions=max_decisions, mask_invalid=mask_invalid, step_cost=step_cost),
        eval_every=k["eval_every"], eval_episodes=k["eval_episodes"], patience=k["patience"],
        entropy_floor=k["entropy_floor"], recipe=recipe.name, workers=workers or default_workers(), **ppo_keys,
    )
    return ppo_train(cfg)
