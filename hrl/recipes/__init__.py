"""Named training recipes: packaged JSON files of TrainConfig and SACConfig overrides, one per (option, name).

`hrl train-option OPTION` trains the recipe `default` (the one behind the shipped policy); `--recipe NAME`
picks another. A recipe file holds `description`, `train` and `sac` (overrides of the dataclass defaults,
which are the paper's plain SAC) and optionally `needs` (TrainConfig keys the caller must set, such as
`init_from` for a fine-tune). `beyond_paper` lists what a resolved config adds to the paper, computed
from the config itself, for `--help`, checkpoints and RESULTS.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources
from typing import Any, Mapping

from hrl.errors import ConfigError

#: (option, recipe name) -> packaged file. "default" is what `hrl train-option OPTION` trains.
RECIPES: dict[tuple[str, str], str] = {
    ("reach", "default"): "reach.json",
    ("reach", "paper"): "reach_paper.json",
    ("reach", "recovery"): "reach_recovery.json",
    ("reach", "nstep"): "reach_nstep.json",
    ("reach", "clutter"): "reach_clutter.json",
    ("place", "default"): "place.json",
    ("place", "paper"): "place_paper.json",
    # the learned manager's PPO (`hrl train-manager --task T`): one recipe per task, else by kind (`manager_recipe`)
    ("manager", "pick_place"): "manager.json",
    ("manager", "sort"): "manager_sort.json",
}


@dataclass(frozen=True)
class Recipe:
    option: str
    name: str
    description: str
    train: dict[str, Any]
    sac: dict[str, Any]
    needs: tuple[str, ...]
    ppo: dict[str, Any] = field(default_factory=dict)
    """A manager recipe's PPO settings (`TrainManagerConfig` fields); its `train` holds `api.train_manager`'s keys."""


def names(option: str) -> list[str]:
    return [n for (o, n) in RECIPES if o == option]


def load(option: str, name: str = "default") -> Recipe:
    """The packaged recipe `name` of `option`; ConfigError listing the names for an unknown one."""
    if (option, name) not in RECIPES:
        known = ", ".join(names(option)) or "(none)"
        raise ConfigError(f"unknown recipe {name!r} for the {option} option; choose one of {known}")
    text = resources.files(__name__).joinpath(RECIPES[(option, name)]).read_text(encoding="utf-8")
    d = json.loads(text)
    return Recipe(option, name, d["description"], dict(d.get("train", {})), dict(d.get("sac", {})),
                  tuple(d.get("needs", ())), dict(d.get("ppo", {})))


def manager_recipe(task: str, multi_object: bool) -> Recipe:
    """The learned manager's training recipe for `task`: its own where one is packaged, else that of its kind
    (`sort` for a multi-object task, `pick_place` for a single-object one)."""
    name = task if ("manager", task) in RECIPES else ("sort" if multi_object else "pick_place")
    return load("manager", name)


def beyond_paper(train: Mapping[str, Any], sac: Mapping[str, Any]) -> list[str]:
    """What a resolved config (TrainConfig.to_dict(), SACConfig.to_dict()) adds to the paper's plain SAC."""
    out = []
    if train.get("success_bonus"):
        out.append(f"success bonus {train['success_bonus']:g}")
    if train.get("yaw_weight"):
        out.append(f"grasp-yaw term ({train.get('yaw_shape')}, weight {train['yaw_weight']:g})")
    if train.get("align_weight"):
        out.append(f"align-before-descend term (weight {train['align_weight']:g})")
    if train.get("tilt_weight"):
        out.append(f"knock-over term (weight {train['tilt_weight']:g})")
    if train.get("demo_steps"):
        out.append(f"{train['demo_steps']} scripted demonstration steps (noise {train.get('demo_noise', 0):g})")
    if sac.get("bc_weight"):
        out.append(f"behaviour cloning on the demonstrations (weight {sac['bc_weight']:g})")
    if train.get("expert_labels"):
        out.append("every visited state labelled with the scripted reach's action for it (DAgger)")
    if train.get("after_drop"):
        out.append(f"{train['after_drop']:.0%} of episodes start after a drop")
    if train.get("replay_failed"):
        out.append(f"{train['replay_failed']:.0%} of episodes restart where an earlier one failed")
    if train.get("init_from"):
        out.append("fine-tuned from a trained checkpoint")
    if train.get("option") == "place" and train.get("place_with_object", True):
        out.append("trained holding the object")
    if sac.get("reward_scale", 1.0) != 1.0:
        out.append(f"reward scale {sac['reward_scale']:g}")
    if sac.get("n_step", 1) > 1:
        out.append(f"{sac['n_step']}-step returns")
    if train.get("select_from"):
        out.append(f"the best snapshot from step {train['select_from']} on {train.get('select_episodes')} validation "
                   "episodes shipped")
    return out


def help_text(option: str | None = None) -> str:
    """One line per recipe: option, name and what it adds to the paper."""
    lines = []
    for (o, n) in RECIPES:
        if (option is None and o != "manager") or o == option:
            r = load(o, n)
            lines.append(f"  {o} {n}: {r.description}")
    return "\n".join(lines)
