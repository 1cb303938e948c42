"""TrainConfig: what an option-training run does, beside the SAC hyperparameters (`SACConfig`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping, Optional

from hrl.dataclass_io import from_dict
from hrl.errors import UserError
from hrl.seeds import VALIDATION

OPTIONS: tuple[str, ...] = ("reach", "place")
#: Values of `TrainConfig.collector`.
COLLECTORS: tuple[str, ...] = ("serial", "async")


@dataclass(frozen=True)
class TrainConfig:
    """An option-training run of SAC (Algorithm 1)."""

    option: str = "reach"
    """Which option to train: "reach" (task reach) or "place" (task place)."""
    task: Optional[str] = None
    """The task (`envs.tasks`) whose env the option trains and is evaluated on; None: the option's own, "reach" or
    "place" on robosuite's PickPlace. "lift_reach" trains a reach on robosuite's Lift table."""
    recipe: str = ""
    """Name of the packaged recipe (`hrl.recipes`) this config was resolved from; "" when built directly."""
    steps: int = 300_000
    """Total env steps (transitions) to collect."""
    seed: int = 0
    """Seed of the env episodes (episode e uses seed * 1_000_003 + e) and of the agent."""
    checkpoint_every: int = 10_000
    """Env steps between checkpoints (a kill -9 loses at most this many)."""
    keep_checkpoints: int = 2
    """How many of the newest checkpoints to keep in the run folder."""
    snapshot_every: int = 0
    """Every this many env steps (a multiple of checkpoint_every) the acting policy is also kept, as
    `snapshots/policy_<step>.pt` (about 0.3 MB each, never pruned): a run's policies to choose among on validation
    episodes. 0: none (only the last, policy.pt)."""
    select_from: int = 0
    """Choose the policy.pt a run ships among its snapshots at and after this step (`hrl.train.select`): each is
    evaluated on the same `select_episodes` validation episodes and the best is exported (the later on a tie). Between
    two snapshots of one reach run Eq. 20 moves by a point or two, so the last one is a draw. Needs snapshot_every.
    0: ship the last policy."""
    select_episodes: int = 300
    """With select_from: validation episodes per snapshot."""
    select_seed: int = VALIDATION["reach_select"]
    """With select_from: the first validation seed of those episodes (`hrl eval-option --seed`)."""
    save_buffer: bool = True
    """Checkpoints carry the replay buffer's filled part, so --resume continues with the same data."""
    success_bonus: float = 0.0
    """Reward added on the step that meets the option's termination set (Eq. 20/21); 0 is the paper's reward."""
    yaw_weight: float = 0.0
    """reach only: weight of the grasp-alignment term -w * f(yaw error) (`envs.rewards.yaw_term`);
    0 is the paper's reward. Without it the fingers land on top of the cereal box in a third of its episodes."""
    yaw_shape: str = "sin2"
    """reach only: shape of that term, "sin2", "abs" (-w * |e| / (pi/2), the same slope at every error) or
    "directed" (abs over a full turn to one grasp yaw per episode, `envs.objects.directed_yaw`)."""
    align_weight: float = 0.0
    """reach only: weight of the align-before-descending term (`envs.rewards.align_term`): a cost for being
    low over the object while turned more than 20 degrees from the grasp yaw; 0 is the paper's reward."""
    tilt_weight: float = 0.0
    """Weight of the knock-over term (`envs.rewards.tilt_term`): a cost per step for each object tipped since the
    episode's start (the held one excepted), for training among the other objects; 0 is the paper's reward."""
    after_drop: float = 0.0
    """reach only: the fraction of episodes that start where a drop during place leaves the arm and the
    object (`hrl.train.producers.AfterDrop`): the re-reach a manager makes under `--perturb drop`.
    0 (the default) starts every episode from home, as the paper does."""
    place_checkpoint: Optional[str] = None
    """reach with after_drop > 0: the place policy whose carry is interrupted; None uses the scripted place."""
    init_from: Optional[str] = None
    """A checkpoint (ckpt_*.pt of `hrl train-option`, same option) whose agent (weights, optimizers,
    observation statistics) and demonstrations this run starts from, with an empty replay buffer:
    fine-tuning, e.g. with after_drop. `steps` counts this run's own steps. None: a fresh agent."""
    object: Optional[str] = None
    """Fix the object (milk, bread, cereal, can); None draws one per episode as the paper does."""
    reach_checkpoint: Optional[str] = None
    """place: the trained reach policy that produces start states (Algorithm 1); reach with after_drop > 0:
    the one whose first reach precedes the grasp and the drop (`hrl run` starts with the shipped reach,
    so its drops leave other states than the scripted reacher's grasps). None uses the scripted reacher."""
    place_with_object: bool = True
    """place only: train while holding the object (the test condition); False is the paper's variant."""
    start_pool: Optional[str] = None
    """A start pool (`envs.start_pool`, `hrl record-starts`): every training episode starts from one of its states,
    drawn by the episode seed (a pipeline's own starts, e.g. the sort pipeline's reaches among the other objects),
    instead of home (reach) or the reach and grasp of Algorithm 1 (place). None: those."""
    replay_failed: float = 0.0
    """The probability that a training episode starts again where an earlier one failed (cut at the horizon
    without meeting Eq. 20/21; `envs.replay_starts`): more practice on the rare starts that fail. 0 (the
    default of the paper's SAC): every start is fresh."""
    replay_capacity: int = 500
    """With replay_failed > 0: how many failed starts each env keeps (the oldest go first)."""
    demo_steps: int = 0
    """Env steps of the scripted controller (`options.ScriptedReach` / `ScriptedPlace`), with action
    noise, put into the replay buffer before learning starts (learning from demonstrations). 0 = none:
    the warm-up is uniform random actions, as in plain SAC. The reward stays the env's."""
    demo_noise: float = 0.3
    """Std of the Gaussian noise added to the scripted actions of the demonstrations (before clipping)."""
    expert_labels: bool = False
    """reach only: every state a training episode visits also goes to the demonstrations, labelled with the scripted
    reach's action there (`envs.start_states.scripted_reach_action`, clipped to [-1, 1]): DAgger's relabelling (Ross
    et al. 2011), so that the behaviour-cloning term (`SACConfig.bc_weight`, needed) pulls the policy toward the
    scripted reach on the states its own episodes reach, the stalls among them, not only on the scripted reach's.
    False: the demonstrations are the noisy scripted episodes alone."""
    num_envs: int = 1
    """Envs stepped together; more than 1 runs them in worker processes (`envs.make_vec`)."""
    env_process: bool = False
    """With num_envs 1: step the env in a worker process while this process runs the SAC updates
    (overlap; the same weights bit for bit). Off by default: on the 2-core machine here the
    inter-process wake-ups cost more than the one env step per update that the overlap hides
    (`hrl bench train`). More than one env always runs in worker processes."""
    collector: str = "serial"
    """How env steps and SAC updates share the machine. "serial" (the default): one process steps the env and
    runs the updates in turn; deterministic, resumes bit for bit. "async": a collector process steps the env
    with the newest actor weights while this process updates (`hrl.train.collector`), the same number of
    updates per env step, enforced per chunk of `update_every` steps; not bit-for-bit reproducible."""
    log_every: int = 1_000
    """Env steps between TensorBoard scalar writes."""

    def __post_init__(self) -> None:
        if self.option not in OPTIONS:
            raise UserError(f"unknown option {self.option!r}; choose one of {', '.join(OPTIONS)}")
        from envs.rewards import check_yaw_shape

        if self.task is not None:
            from envs.tasks import TASKS

            if self.task not in TASKS:
                raise UserError(f"unknown task {self.task!r}; choose one of {', '.join(TASKS)}")
            if self.option not in TASKS[self.task].options:
                raise UserError(f"the {self.task} task runs the options {', '.join(TASKS[self.task].options)}, not "
                                f"{self.option}; train {self.option} on a task of its own (e.g. "
                                f"{'lift_reach' if self.option == 'reach' else 'place'})")

        check_yaw_shape(self.yaw_shape)
        if self.tilt_weight < 0:
            raise UserError(f"tilt_weight must be >= 0, got {self.tilt_weight}")
        if not 0.0 <= self.after_drop <= 1.0:
            raise UserError(f"after_drop must be a probability in [0, 1], got {self.after_drop}")
        if self.option == "reach" and self.reach_checkpoint and not self.after_drop:
            raise UserError("reach_checkpoint for the reach option is the first reach before a drop: "
                             "it needs after_drop > 0")
        if self.option != "reach" and (self.after_drop or self.place_checkpoint):
            raise UserError("after_drop and place_checkpoint are reach settings (where a re-reach starts)")
        if self.start_pool is not None and (self.after_drop or self.reach_checkpoint):
            raise UserError("start_pool gives every episode's start: it replaces after_drop and reach_checkpoint "
                            "(the starts they would produce); set those to their defaults")
        if self.expert_labels and (self.option != "reach" or self.num_envs != 1 or self.env_process):
            raise UserError("expert_labels labels the reach's states with the scripted reach's action: it needs "
                            "option reach, num_envs 1 and env_process false")
        if self.collector not in COLLECTORS:
            raise UserError(f"unknown collector {self.collector!r}; choose one of {', '.join(COLLECTORS)}")
        if self.collector == "async" and (self.num_envs != 1 or self.env_process):
            raise UserError("collector 'async' steps one env in its own process: set num_envs 1 and "
                            "env_process false, or use collector 'serial'")
        if not 0.0 <= self.replay_failed < 1.0:
            raise UserError(f"replay_failed must be a probability in [0, 1), got {self.replay_failed}")
        if self.replay_capacity < 1:
            raise UserError(f"replay_capacity must be >= 1, got {self.replay_capacity}")
        if min(self.steps, self.checkpoint_every, self.keep_checkpoints, self.num_envs) < 1:
            raise UserError("steps, checkpoint_every, keep_checkpoints and num_envs must be >= 1")
        if self.snapshot_every < 0 or self.snapshot_every % self.checkpoint_every:
            raise UserError(f"snapshot_every ({self.snapshot_every}) must be 0 or a multiple of checkpoint_every "
                            f"({self.checkpoint_every}): a snapshot is the policy of a checkpoint")
        if self.select_from < 0 or self.select_episodes < 1:
            raise UserError(f"select_from must be >= 0 and select_episodes >= 1, got {self.select_from} and "
                            f"{self.select_episodes}")
        if self.select_from and not (self.snapshot_every and self.select_from <= self.steps):
            raise UserError(f"select_from ({self.select_from}) chooses among snapshots: set snapshot_every > 0 and "
                            f"select_from <= steps ({self.steps}), or select_from 0 to ship the last policy")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], source: str = "") -> "TrainConfig":
        """Build from a (possibly partial) dict; missing keys take defaults. An unknown key or a value of the
        wrong type raises `hrl.errors.ConfigError` naming `source` (e.g. the file), the key and the type."""
        return from_dict(cls, d, source)
