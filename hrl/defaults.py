"""Shipped default checkpoints (hrl/assets/) and how a command resolves the policies it runs."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional
from hrl.errors import UserError

ASSETS = Path(__file__).resolve().parent / "assets"
#: The trained option policies that `hrl run` uses when no checkpoint is given.
SHIPPED = {"reach": ASSETS / "reach.pt", "place": ASSETS / "place.pt", "manager": ASSETS / "manager.pt",
           "reach_recovery": ASSETS / "reach_recovery.pt"}


#: The learned manager shipped for each task (`hrl run --task T --manager learned` without a checkpoint).
SHIPPED_MANAGERS = {"pick_place": ASSETS / "manager.pt", "pick_place_sac": ASSETS / "manager.pt",
                    "sort": ASSETS / "sort_manager.pt",
                    "sort_can_bread": ASSETS / "sort_can_bread_manager.pt",
                    "sort_cereal_milk": ASSETS / "sort_cereal_milk_manager.pt"}


def shipped_manager(task: str) -> Optional[Path]:
    """The shipped learned manager of `task`, or None where none is shipped."""
    p = SHIPPED_MANAGERS.get(task)
    return p if p is not None and p.is_file() else None


def shown(path: Optional[Path]) -> str:
    """How a checkpoint is named in output and results: relative to the working folder, or 'scripted'."""
    if path is None:
        return "scripted"
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return Path(path).name


def task_shipped(task: Any, option: str) -> tuple[bool, Optional[Path]]:
    """(whether `task` declares its own shipped options, the file it names for `option`): a task with
    `Task.shipped` (Lift) runs its own trained policies, or the scripted controller where it names none or the file
    is not there; (False, None) for the PickPlace family, which uses `SHIPPED`."""
    own = getattr(task, "shipped", None)
    if own is None:
        return False, None
    name = own.get(option)
    return True, (ASSETS / name if name is not None and (ASSETS / name).is_file() else None)


def resolve_checkpoint(option: str, given: Optional[str], scripted: bool, task: Any = None) -> Optional[Path]:
    """The checkpoint to run for `option`: the given one, else the shipped one (the task's own where it declares
    them, `task_shipped`); None means scripted.

    Raises FileNotFoundError with what to do when there is neither and `scripted` is False.
    """
    if scripted:
        return None
    if given is not None:
        p = Path(given)
        if not p.is_file():
            raise FileNotFoundError(f"--{option}-checkpoint {given} does not exist")
        return p
    own, path = task_shipped(task, option)
    if own:
        return path
    if SHIPPED[option].is_file():
        return SHIPPED[option]
    raise FileNotFoundError(
        f"no {option} checkpoint given and none shipped ({SHIPPED[option].name} is not in hrl/assets); "
        f"train one with `hrl train-option {option}` and pass --{option}-checkpoint, or run with --scripted"
    )


def resolve_recovery(given: Optional[str], reach_given: Optional[str], scripted: bool, task: Any = None
                     ) -> Optional[Path]:
    """The reach policy for re-reaches that start away from home (`options.ByStartPose`), or None (the
    reach policy for every reach): the given one ('none' for None), else the shipped one unless
    the reach is scripted or given (a reach of one's own runs every reach). A recovery reach given
    with a scripted reach is a ValueError: it would never run."""
    if given is not None:
        if given == "none":
            return None
        if scripted:
            raise UserError("--reach-recovery-checkpoint needs a trained reach (not --scripted)")
        p = Path(given)
        if not p.is_file():
            raise FileNotFoundError(f"--reach-recovery-checkpoint {given} does not exist")
        return p
    if task_shipped(task, "reach_recovery")[0]:
        return task_shipped(task, "reach_recovery")[1]
    if scripted or reach_given is not None or not SHIPPED["reach_recovery"].is_file():
        return None
    return SHIPPED["reach_recovery"]


def load_options(reach: Optional[Path], place: Optional[Path], reach_recovery: Optional[Path] = None) -> Any:
    """The option list (reach, grasp, place, release) with these checkpoints (None: scripted).

    With `reach_recovery`, a reach that starts away from home runs that policy (`options.ByStartPose`).
    """
    from hrl.stack import build_options
    from hrl.train.checkpoint import load_policy
    from options.policies import ByStartPose

    reach_policy = None if reach is None else load_policy(reach, "reach")
    if reach_policy is not None and reach_recovery is not None:
        reach_policy = ByStartPose(reach_policy, load_policy(reach_recovery, "reach"))
    return build_options(reach_policy, None if place is None else load_policy(place, "place"))


def task_options(task: Any, reach: Optional[Path], place: Optional[Path], reach_recovery: Optional[Path] = None,
                 learned: bool = False) -> list:
    """The option list a manager runs on `task` (an `envs.tasks.Task`): reach, grasp, place, release with these
    checkpoints (None: scripted), the task's other options (home for sort), or, for a learned manager on a task
    with `manager_options`, those (pick_place for sort), built from the same options."""
    from options.registry import build_options

    options = list(load_options(reach, place, reach_recovery))
    options += build_options([n for n in task.options if n not in {o.name for o in options}])
    if learned and task.manager_options:
        return build_options(task.manager_options, built=options)
    return options
