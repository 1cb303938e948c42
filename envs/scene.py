"""Builds robosuite's PickPlace scene with the Panda under joint-torque control, and reseeds it."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

#: Joint torque (Nm) that an action of +-1 commands on each arm joint (Eq. 10-11). robosuite's
#: default of +-0.1 Nm does not move the Panda at all. +-8 Nm moves the end-effector tens of
#: centimetres per second, lets a scripted reacher finish well inside the 300-step horizon,
#: and stays below the +-12 Nm limit of the wrist joints. robosuite adds gravity compensation
#: on top, so a zero action holds the arm still.
TORQUE_SCALE: float = 8.0

#: Control rate (Hz) and episode length (control steps) of section 6.
CONTROL_FREQ: int = 20
HORIZON: int = 300


def _quiet_robosuite() -> None:
    """robosuite's start-up messages stay hidden unless asked for (`envs.startup`)."""
    from envs.startup import prepare, restore_robosuite_logging, verbose

    prepare()
    import robosuite  # noqa: F401

    restore_robosuite_logging()
    if not verbose():  # the info line "Loading controller configuration from ..." at every make
        logging.getLogger("robosuite").setLevel(logging.ERROR)


def controller_config(torque_scale: float = TORQUE_SCALE) -> dict[str, Any]:
    """robosuite composite-controller config: JOINT_TORQUE on the arm (+-torque_scale Nm), GRIP gripper."""
    from robosuite import load_composite_controller_config

    cfg = load_composite_controller_config(controller="BASIC", robot="Panda")
    gripper = cfg["body_parts"]["right"]["gripper"]
    cfg["body_parts"] = {
        "right": {
            "type": "JOINT_TORQUE",
            "input_max": 1,
            "input_min": -1,
            "output_max": torque_scale,
            "output_min": -torque_scale,
            "torque_limits": None,
            "interpolation": None,
            "ramp_ratio": 0.2,
            "gripper": gripper,
        }
    }
    return cfg


def pick_place_kwargs(obj: str | None, seed: int | None, torque_scale: float = TORQUE_SCALE,
                      all_objects: bool = False) -> dict[str, Any]:
    """The keyword arguments of `robosuite.make("PickPlace", ...)` that `make_pick_place` uses (also what a
    dataset's env_args records, so that robosuite alone can rebuild the scene: `hrl.datasets`)."""
    kwargs: dict[str, Any] = dict(
        robots="Panda",
        controller_configs=controller_config(torque_scale),
        has_renderer=False,
        has_offscreen_renderer=False,
        use_camera_obs=False,
        control_freq=CONTROL_FREQ,
        horizon=10**9,
        ignore_done=True,
        hard_reset=False,
        seed=seed,
    )
    if all_objects:
        kwargs["single_object_mode"] = 0
    else:
        kwargs["single_object_mode"] = 2
        kwargs["object_type"] = obj if obj is not None else "can"
    return kwargs


def make_pick_place(obj: str | None, seed: int | None, torque_scale: float = TORQUE_SCALE,
                    all_objects: bool = False) -> Any:
    """robosuite PickPlace with one object (or, with `all_objects`, all four: `single_object_mode=0`),
    no rendering, soft resets.

    Always single-object mode 2: robosuite's mode 1 draws the object from a Python `set`, whose
    order depends on PYTHONHASHSEED, so the same seed gives different objects in different
    processes. The env draws the object itself and sets `object_id` before each reset.
    Horizon and done handling are ours (`ignore_done=True`): robosuite reports the horizon as a
    termination, which we keep apart as truncation.
    """
    _quiet_robosuite()
    import robosuite as suite

    env = suite.make("PickPlace", **pick_place_kwargs(obj, seed, torque_scale, all_objects))
    _quiet_robosuite()
    return env


def reseed(rs_env: Any, seed: int) -> None:
    """Replace robosuite's generator on the env and on every placement sampler.

    Each sampler keeps its own reference to the generator it was built with, so replacing only
    `env.rng` would leave object poses on the old stream (see MEASURED.md, seeding).
    """
    rng = np.random.default_rng(seed)
    rs_env.rng = rng
    sampler = rs_env.placement_initializer
    sampler.rng = rng
    for sub in getattr(sampler, "samplers", {}).values():
        sub.rng = rng
