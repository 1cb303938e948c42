"""PPO (rsl-rl) training of the learned manager over the option-level VecEnv (`hrl.managers.option_env`).

`train_manager(cfg)` builds `cfg.num_envs` option-level envs, trains a categorical policy over the options with
`rsl_rl.runners.OnPolicyRunner` and writes into `cfg.run_dir`:

- `model_<iteration>.pt`: checkpoints (rsl-rl's format; saved atomically), with the manager's metadata under
  `infos["manager"]` (option names, observation size, masking, network), so `hrl.managers.learned.LearnedManager`
  needs nothing else;
- `best.pt` and `best.json`: the checkpoint with the best deterministic validation rate so far (every
  `eval_every` iterations, `eval_episodes` greedy episodes on the validation seeds `eval_seed`..; `Eval/placed` in
  TensorBoard), and its iteration and rate; training stops once `patience` evaluations in a row have not beaten it;
- `config.json`: the resolved config (ours and the rsl-rl dict handed to the runner);
- TensorBoard event files (rsl-rl's writer: `Loss/*`, `Train/*`, `Manager/placed`, ...), `rsl_rl.log` (what the
  runner prints) and `git/` (rsl-rl's record of the code state).

`cfg.resume` continues from the newest checkpoint in `cfg.run_dir` for `cfg.iterations` more iterations, with the
learning rate the adaptive schedule had reached and the optimiser's state (both in the checkpoint), and the best so
far from `best.json`. The algorithm is rsl-rl's PPO with its adaptive rate kept under a ceiling
(`hrl.train.bounded_ppo.BoundedPPO`: `max_learning_rate`, falling to `max_learning_rate_end` over
`lr_anneal_iterations`, set by the run's iteration count, so a resumed run goes on with the same ceilings).
`entropy_floor` > 0 raises the entropy coefficient while the policy's mean entropy is below
it (x1.5 per iteration, up to 10x `entropy_coef`) and lowers it back once above. It lives
with the other training code (rsl-rl keeps runners apart from the modules they train): the manager itself, in
`hrl/managers/`, needs none of it.
"""

from __future__ import annotations

import contextlib
import copy
import json
import sys
import time
from collections import deque
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence

import numpy as np
import torch

from hrl.atomic import write_atomic, write_text_atomic
from hrl.errors import CheckpointError, RunFolderError, UserError
from hrl.seeds import VALIDATION
from hrl.torch_io import describe_error
from hrl.train.bounded_ppo import RSL_RL_MAX_LR, RSL_RL_MIN_LR, annealed_max_rate
from hrl.managers.option_env import POLICY_KEY, ManagerEnv, ManagerEnvConfig, OptionVecEnv
from options.base import Option
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.utils.logger import Logger
from hrl.managers.learned import CATEGORICAL, MASKED_MLP, latest_checkpoint, load_manager_file

#: (copy index) -> (inner env, its options): builds one of the N copies.
CopyFactory = Callable[[int], tuple[Any, Sequence[Option]]]
#: rsl-rl's PPO with the adaptive rate kept inside [min_learning_rate, max_learning_rate].
BOUNDED_PPO = "hrl.train.bounded_ppo:BoundedPPO"


@dataclass(frozen=True)
class TrainManagerConfig:
    """Everything `train_manager` uses; written, resolved, to `config.json` in the run folder."""

    iterations: int = 50
    """PPO iterations in this call (with `resume`: this many more)."""
    num_envs: int = 2
    """Option-level envs (each a robosuite pick_place env: about 1 s of CPU per episode)."""
    workers: int = 1
    """Processes that step the envs (`hrl.managers.copy_workers`): 1 steps them in turn in this process; more step
    them at once (copy i in worker i % workers), with the same episodes and the same manager. `hrl train-manager`
    and `hrl.api.train_manager` use one per core. The copy factory must be picklable for more than 1."""
    seed: int = 0
    """Seeds the envs (episode e of copy i: seed + i + num_envs * e) and torch (network init, sampling)."""
    run_dir: str = "logs/train-manager"
    resume: bool = False
    task: str = "pick_place"
    """The task (`envs.tasks`): pick_place, or a multi-object one (sort, sort_can_bread, sort_cereal_milk)."""
    object: Optional[str] = None
    """Fix the object (milk, bread, cereal, can); None draws one per episode."""
    perturb: tuple[str, ...] = ()
    """Perturbations to train under (`hrl.perturb`: "drop:P", "miss:P")."""
    reach_checkpoint: Optional[str] = None
    """Trained reach policy (`hrl train-option reach`); None: the scripted reacher."""
    place_checkpoint: Optional[str] = None
    """Trained place policy (`hrl train-option place`); None: the scripted placer."""
    reach_recovery_checkpoint: Optional[str] = None
    """Reach policy for a reach that starts away from home (`options.ByStartPose`, as `hrl run` runs
    it by default); None: `reach_checkpoint` for every reach. Needs a trained `reach_checkpoint`."""
    env: ManagerEnvConfig = field(default_factory=ManagerEnvConfig)

    # PPO (rsl-rl's names)
    num_steps_per_env: int = 16
    """Decisions per env per iteration: an iteration collects num_envs * num_steps_per_env decisions."""
    hidden_dims: tuple[int, ...] = (64, 64)
    activation: str = "elu"
    obs_normalization: bool = True
    learning_rate: float = 1e-3
    schedule: str = "adaptive"
    desired_kl: float = 0.01
    max_learning_rate: float = RSL_RL_MAX_LR
    """Ceiling on the adaptive schedule's rate (`hrl.train.bounded_ppo`; rsl-rl's own: 1e-2)."""
    min_learning_rate: float = RSL_RL_MIN_LR
    """Floor on the rate (rsl-rl's own: 1e-5)."""
    max_learning_rate_end: Optional[float] = None
    """With `lr_anneal_iterations` > 0: the ceiling falls linearly from `max_learning_rate` to this by then."""
    lr_anneal_iterations: int = 0
    """Iterations (counted from the run's first, across resumes) over which the ceiling falls (0: it does not)."""
    entropy_coef: float = 0.01
    gamma: float = 0.99
    lam: float = 0.95
    clip_param: float = 0.2
    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    value_loss_coef: float = 1.0
    max_grad_norm: float = 1.0
    save_interval: int = 10
    """Checkpoint every this many iterations (and after the last)."""
    eval_every: int = 5
    """Deterministic validation evaluation every this many iterations (0: none, and no best.pt)."""
    eval_episodes: int = 20
    """Greedy episodes per evaluation, on seeds eval_seed, eval_seed + 1, ... (the same every time)."""
    eval_seed: int = VALIDATION["manager_eval"]
    patience: int = 6
    """Stop after this many evaluations in a row without a new best (0: never stop early)."""
    entropy_floor: float = 0.0
    """Mean policy entropy (nats) below which the entropy coefficient is raised (0: a fixed coefficient)."""
    recipe: Optional[str] = None
    """The manager recipe (`hrl.recipes`) the settings came from, for the record; None: set by hand."""
    device: str = "cpu"
    progress: bool = True
    """Show a progress bar on a terminal (a line every tenth of the run otherwise)."""

    def __post_init__(self) -> None:
        if self.reach_recovery_checkpoint is not None and self.reach_checkpoint is None:
            raise UserError("reach_recovery_checkpoint needs a trained reach_checkpoint (the scripted reacher "
                             "runs every reach)")
        if self.workers < 1:
            raise UserError(f"workers must be at least 1, got {self.workers}")
        if self.iterations < 1:
            raise UserError(f"iterations must be at least 1, got {self.iterations}")
        if self.num_envs < 1:
            raise UserError(f"num_envs must be at least 1, got {self.num_envs}")
        if self.num_steps_per_env < 1:
            raise UserError(f"num_steps_per_env must be at least 1, got {self.num_steps_per_env}")
        if self.eval_every < 0 or self.eval_episodes < 1 or self.patience < 0 or self.entropy_floor < 0:
            raise UserError("eval_every and patience must be >= 0, eval_episodes >= 1, entropy_floor >= 0")
        if not 0 < self.min_learning_rate <= self.max_learning_rate or self.lr_anneal_iterations < 0 or (
                self.max_learning_rate_end is not None and self.max_learning_rate_end < self.min_learning_rate):
            raise UserError("need 0 < min_learning_rate <= max_learning_rate (and max_learning_rate_end) and "
                             "lr_anneal_iterations >= 0")
        if self.num_envs * self.num_steps_per_env < self.num_mini_batches:
            raise UserError(
                f"num_envs * num_steps_per_env ({self.num_envs * self.num_steps_per_env}) must be at least "
                f"num_mini_batches ({self.num_mini_batches})"
            )


@dataclass
class TrainResult:
    """What a `train_manager` call left behind."""

    run_dir: Path
    checkpoint: Path  # the newest checkpoint
    iterations: int  # iterations done in this run folder, all calls together
    episodes: int  # training episodes finished in this call
    placed_rate: float  # over the last (up to) 100 of them, under the stochastic training policy; NaN if none
    mean_reward: float  # mean manager return over the same episodes; NaN if none
    wall_s: float
    best: Optional[dict[str, Any]] = None  # best.json: the best evaluation's iteration, rate and checkpoint
    stopped_early: bool = False  # `patience` evaluations without a new best ended the run


def rsl_rl_config(cfg: TrainManagerConfig, num_options: int) -> dict[str, Any]:
    """The `train_cfg` dict that `OnPolicyRunner` takes (rsl-rl 5.5 format) for K = `num_options`."""
    actor = {
        "class_name": MASKED_MLP,
        "hidden_dims": list(cfg.hidden_dims),
        "activation": cfg.activation,
        "obs_normalization": cfg.obs_normalization,
        "distribution_cfg": {"class_name": CATEGORICAL, "num_options": num_options},
    }
    critic = {
        "class_name": "rsl_rl.models:MLPModel",
        "hidden_dims": list(cfg.hidden_dims),
        "activation": cfg.activation,
        "obs_normalization": cfg.obs_normalization,
    }
    algorithm = {
        "class_name": BOUNDED_PPO,
        "num_learning_epochs": cfg.num_learning_epochs,
        "num_mini_batches": cfg.num_mini_batches,
        "clip_param": cfg.clip_param,
        "gamma": cfg.gamma,
        "lam": cfg.lam,
        "value_loss_coef": cfg.value_loss_coef,
        "entropy_coef": cfg.entropy_coef,
        "learning_rate": cfg.learning_rate,
        "max_grad_norm": cfg.max_grad_norm,
        "schedule": cfg.schedule,
        "desired_kl": cfg.desired_kl,
        "max_learning_rate": cfg.max_learning_rate,
        "min_learning_rate": cfg.min_learning_rate,
    }
    return {
        "num_steps_per_env": cfg.num_steps_per_env,
        "save_interval": cfg.save_interval,
        # the mask is not an input: it only removes options (hrl.managers.categorical)
        "obs_groups": {"actor": [POLICY_KEY], "critic": [POLICY_KEY]},
        "algorithm": algorithm,
        "actor": actor,
        "critic": critic,
        "logger": "tensorboard",
        "check_for_nan": True,
        "run_name": Path(cfg.run_dir).name,
    }


def rate_ceiling(cfg: TrainManagerConfig, iteration: int) -> float:
    """The ceiling on the learning rate for iteration `iteration` (0-based, the run's count): `max_learning_rate`,
    falling linearly to `max_learning_rate_end` over `lr_anneal_iterations`."""
    end = cfg.max_learning_rate if cfg.max_learning_rate_end is None else cfg.max_learning_rate_end
    return annealed_max_rate(iteration, cfg.max_learning_rate, end, cfg.lr_anneal_iterations)


@dataclass(frozen=True)
class RealCopyFactory:
    """Copies over the robosuite task `cfg.task` with its options (`hrl.defaults.task_options`): the checkpoints of
    `cfg.reach_checkpoint` / `cfg.place_checkpoint`, scripted where None, and `cfg.reach_recovery_checkpoint` for
    reaches away from home, under `cfg.perturb`. Picklable, so worker processes can build their copies."""

    cfg: TrainManagerConfig

    def __call__(self, i: int) -> tuple[Any, Sequence[Option]]:
        import envs
        from hrl.perturb import apply_perturbations, parse_perturbs

        from hrl.defaults import task_options

        cfg = self.cfg
        env = envs.make(cfg.task, seed=cfg.seed + i, object=cfg.object)
        options = task_options(env.task, *(None if c is None else Path(c) for c in
                                                (cfg.reach_checkpoint, cfg.place_checkpoint,
                                                 cfg.reach_recovery_checkpoint)), learned=True)
        return apply_perturbations(env, options, parse_perturbs(cfg.perturb), seed=cfg.seed + i)


def real_copy_factory(cfg: TrainManagerConfig) -> CopyFactory:
    """`RealCopyFactory(cfg)`: the copies of a real training run."""
    return RealCopyFactory(cfg)


def manager_metadata(cfg: TrainManagerConfig, vec: OptionVecEnv) -> dict[str, Any]:
    """What a checkpoint carries so that `LearnedManager` can rebuild its policy."""
    return {
        "format": 1,
        "task": cfg.task,
        "observation": "multi" if vec.multi else "single",
        "option_names": vec.option_names,
        "num_options": vec.num_options,
        "obs_dim": vec.obs_dim,
        "mask_invalid": vec.cfg.mask_invalid,
        "max_decisions": vec.cfg.max_decisions,
        "actor": {"hidden_dims": list(cfg.hidden_dims), "activation": cfg.activation,
                  "obs_normalization": cfg.obs_normalization},
        "env": asdict(vec.cfg),
    }


class _ManagerLogger(Logger):
    """rsl-rl's logger, plus a callback per iteration with the manager's episode stats (for the progress bar)."""

    def __init__(self, on_log: Optional[Callable[[int, dict[str, float]], None]], **kw: Any) -> None:
        super().__init__(**kw)
        self.on_log = on_log
        self.placed: deque[float] = deque(maxlen=100)
        self.episodes = 0

    def log(self, it: int, *args: Any, **kw: Any) -> None:
        self.last_loss = dict(kw.get("loss_dict") or {})
        for e in self.ep_extras:
            if "Manager/placed" in e:
                vals = torch.as_tensor(e["Manager/placed"]).reshape(-1).tolist()
                self.placed.extend(vals)
                self.episodes += len(vals)
        super().log(it, *args, **kw)
        if self.on_log is not None:
            self.on_log(it, self.stats())

    def stats(self) -> dict[str, float]:
        return {
            "placed": float(np.mean(self.placed)) if self.placed else float("nan"),
            "reward": float(np.mean(self.rewbuffer)) if self.rewbuffer else float("nan"),
            "episodes": float(self.episodes),
        }


class ManagerRunner(OnPolicyRunner):
    """`OnPolicyRunner` whose checkpoints are written atomically and carry the manager's metadata."""

    def __init__(self, env: OptionVecEnv, train_cfg: dict, log_dir: str, device: str, meta: dict[str, Any],
                 on_log: Optional[Callable[[int, dict[str, float]], None]] = None) -> None:
        super().__init__(env, train_cfg, log_dir=log_dir, device=device)
        self.meta = meta
        self.logger = _ManagerLogger(
            on_log, log_dir=log_dir, cfg=self.cfg, env_cfg=self.env.cfg, num_envs=self.env.num_envs,
            is_distributed=self.is_distributed, gpu_world_size=self.gpu_world_size,
            gpu_global_rank=self.gpu_global_rank, device=self.device,
        )

    def load(self, path: str, load_cfg: Optional[dict] = None, strict: bool = True,
             map_location: Optional[str] = None) -> dict:
        """rsl-rl's `load`, reading the file with weights_only=True (rsl-rl's own load does not)."""
        loaded = load_manager_file(Path(path))
        try:
            if self.alg.load(loaded, load_cfg, strict):
                self.current_learning_iteration = loaded["iter"]
        except (KeyError, RuntimeError, TypeError, ValueError) as exc:
            raise CheckpointError(f"{path} cannot be resumed by this run: {describe_error(exc)}") from None
        return loaded["infos"]

    def save(self, path: str, infos: Optional[dict] = None) -> None:
        saved = self.alg.save()
        saved["iter"] = self.current_learning_iteration
        saved["infos"] = dict(infos or {}, manager=self.meta)
        # temp file beside `path`, then os.replace: an interrupted save never leaves half a checkpoint
        write_atomic(path, lambda f: torch.save(saved, f))
        self.logger.save_model(path, self.current_learning_iteration)


def _check_resumable(ckpt: Path, meta: Mapping[str, Any]) -> None:
    from hrl.managers.base import normalize_choice

    old = dict(load_manager_file(ckpt)["infos"]["manager"])
    old["option_names"] = [normalize_choice(n) for n in old["option_names"]]  # older runs: "reach:can"
    for key in ("option_names", "obs_dim", "mask_invalid", "actor"):
        if old[key] != meta[key]:
            raise UserError(
                f"--resume: {ckpt} was trained with {key}={old[key]!r} but this run has {key}={meta[key]!r}; "
                "use the same settings, or start a new --run-dir"
            )


def train_manager(cfg: TrainManagerConfig, make_copy: Optional[CopyFactory] = None,
                  on_log: Optional[Callable[[int, dict[str, float]], None]] = None) -> TrainResult:
    """Train (or, with `cfg.resume`, continue) a learned manager; see the module docstring for the run folder.

    Args:
        cfg: the config.
        make_copy: builds copy i as (inner env, options); default: robosuite pick_place with the options of
            `cfg.reach_checkpoint` / `cfg.place_checkpoint` (scripted where None) and `cfg.perturb`.
        on_log: called after every iteration with (iteration, {"placed", "reward", "episodes"}); default: the
            progress bar.

    Raises:
        RunFolderError: another process holds `run_dir` (its `.lock`).
        ValueError: `run_dir` already holds checkpoints and `resume` is off, or the checkpoint to resume does not
            match this config.
        FileNotFoundError: `resume` with no checkpoint in `run_dir`.
    """
    from hrl.runlock import RunLock

    with RunLock(cfg.run_dir):
        return _train_manager(cfg, make_copy, on_log)


def _train_manager(cfg: TrainManagerConfig, make_copy: Optional[CopyFactory],
                   on_log: Optional[Callable[[int, dict[str, float]], None]]) -> TrainResult:
    """`train_manager` with the run folder's lock held."""
    run_dir = Path(cfg.run_dir)
    ckpt = latest_checkpoint(run_dir)
    if ckpt is not None and not cfg.resume:
        raise RunFolderError(
            f"{run_dir} already holds a run (newest checkpoint: {ckpt.name}); pass --resume to continue it, "
            "or --run-dir NEW to start another"
        )
    if cfg.resume and ckpt is None:
        raise FileNotFoundError(f"--resume: no checkpoint model_<iteration>.pt in {run_dir}; train without --resume first")
    run_dir.mkdir(parents=True, exist_ok=True)
    make_copy = make_copy if make_copy is not None else real_copy_factory(cfg)

    t0 = time.perf_counter()
    with torch.random.fork_rng(devices=[]):  # seeded, without touching the caller's global torch RNG
        torch.manual_seed(cfg.seed)
        if min(cfg.workers, cfg.num_envs) > 1:
            from hrl.managers.copy_workers import CopyWorkers

            copies: Any = CopyWorkers(make_copy, cfg.num_envs, cfg.env, cfg.workers)
        else:
            copies = [ManagerEnv(*make_copy(i), cfg.env) for i in range(cfg.num_envs)]
        vec = OptionVecEnv(copies, seed=cfg.seed, device=cfg.device)
        try:
            return _learn(cfg, vec, make_copy, on_log, run_dir, ckpt, t0)
        finally:
            vec.close()


def _learn(cfg: TrainManagerConfig, vec: OptionVecEnv, make_copy: CopyFactory,
           on_log: Optional[Callable[[int, dict[str, float]], None]], run_dir: Path, ckpt: Optional[Path],
           t0: float) -> TrainResult:
    """PPO over `vec` (see `train_manager`), inside the caller's seeded torch RNG."""
    from hrl.progress import progress

    meta = manager_metadata(cfg, vec)
    if ckpt is not None:
        _check_resumable(ckpt, meta)
    train_cfg = rsl_rl_config(cfg, vec.num_options)

    bar = progress(total=cfg.iterations, desc="train-manager", unit="it",
                   disable=None if cfg.progress else True)
    every = max(1, cfg.iterations // 10)

    done = 0
    from hrl.train.manager_eval import EarlyStop, Validation, entropy_floor

    validation = Validation(cfg, make_copy, run_dir, workers=vec.workers) if cfg.eval_every > 0 else None

    def report(it: int, s: dict[str, float]) -> None:
        nonlocal done
        done += 1
        entropy_floor(runner, cfg, it)
        runner.alg.set_max_learning_rate(rate_ceiling(cfg, it + 1))
        if validation is not None:
            validation(it, runner)  # EarlyStop ends the run
        bar.update(1)
        placed = "n/a" if np.isnan(s["placed"]) else f"{s['placed']:.0%}"
        bar.set_postfix(placed=placed, reward=f"{s['reward']:.3f}")
        if on_log is not None:
            on_log(it, s)
        elif cfg.progress and bar.disable and (done % every == 0 or done == cfg.iterations):
            tail = (f"placed {placed}, mean reward {s['reward']:.3f} over the last "
                    f"{min(int(s['episodes']), 100)} episodes" if s["episodes"] else "no episode finished yet")
            print(f"train-manager: iteration {it + 1} ({done}/{cfg.iterations} this call): {tail}",
                  file=sys.stderr)

    with open(run_dir / "rsl_rl.log", "a", encoding="utf-8") as sink, contextlib.redirect_stdout(sink):
        runner = ManagerRunner(vec, copy.deepcopy(train_cfg), str(run_dir), cfg.device, meta, report)
        runner.add_git_repo_to_log(__file__)
        if ckpt is not None:
            runner.load(str(ckpt))
            runner.current_learning_iteration += 1  # rsl-rl stores the last finished iteration
        start_it = runner.current_learning_iteration
        runner.alg.set_max_learning_rate(rate_ceiling(cfg, start_it))
        write_text_atomic(run_dir / "config.json", json.dumps({
            "train": asdict(cfg),
            "rsl_rl": runner.cfg,
            "manager": meta,
            "resumed_from": str(ckpt) if ckpt is not None else None,
            "start_iteration": start_it,
        }, indent=2, default=str))
        try:
            runner.learn(cfg.iterations)
        except EarlyStop as stop:
            print(f"train-manager: stopped early after iteration {runner.current_learning_iteration + 1}: {stop}",
                  file=sys.stderr)
            runner.save(str(run_dir / f"model_{runner.current_learning_iteration}.pt"))
        finally:
            bar.close()
            if runner.logger.writer is not None:  # rsl-rl stops only its own LogWriters
                runner.logger.writer.close()
    stats = runner.logger.stats()  # type: ignore[attr-defined]
    newest = latest_checkpoint(run_dir)
    assert newest is not None, "rsl-rl saves a checkpoint after the last iteration"
    return TrainResult(run_dir, newest, runner.current_learning_iteration + 1, int(stats["episodes"]),
                       stats["placed"], stats["reward"], time.perf_counter() - t0,
                       best=None if validation is None else validation.best,
                       stopped_early=validation is not None and validation.stopped)
