"""gymnasium registration, from the task table: every task of `envs.tasks.TASKS` is `gymnasium.make("hrl/<Name>-v0")`
with <Name> its name in CamelCase (`hrl/PickPlace-v0`, `hrl/Reach-v0`, `hrl/Place-v0`, `hrl/Sort-v0`,
`hrl/SortCanBread-v0`, ...), and a task added with `envs.register_task` gets its id there and then.

Keyword arguments are those of `envs.make` (seed, object, and any `PickPlaceEnv` override such as horizon or
start_state). Importing `envs` or `hrl` registers the ids; without any import, gymnasium's module syntax does it:
`gymnasium.make("envs:hrl/Reach-v0")`. (gymnasium 1.0 removed the entry-point plugins through which an installed
package could register ids at gymnasium's import.)
"""

from __future__ import annotations

import functools
from typing import Any


def gym_id(task: str) -> str:
    """The gymnasium id of task `task`: "pick_place" -> "hrl/PickPlace-v0"."""
    return "hrl/" + "".join(part.capitalize() for part in task.split("_")) + "-v0"


def make_task(task: str, **kwargs: Any) -> Any:
    """`envs.make(task, **kwargs)`: the entry point of every id."""
    import envs

    return envs.make(task, **kwargs)


def register_task_id(task: str) -> str:
    """Register `gym_id(task)` with gymnasium (again is a no-op); returns the id."""
    import gymnasium

    env_id = gym_id(task)
    if env_id not in gymnasium.registry:
        # the env truncates at its own horizon; gymnasium's TimeLimit is not added
        gymnasium.register(id=env_id, entry_point=functools.partial(make_task, task), disable_env_checker=False)
    return env_id


def register_envs() -> None:
    """Register an id for every task in the table."""
    from envs.tasks import TASKS

    for name in TASKS:
        register_task_id(name)

