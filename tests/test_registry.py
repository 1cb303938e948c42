"""Options declared once and chosen by name; tasks as data; the single-object episodes unchanged by the refactor."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_single_object_episodes_match_their_fingerprints():
    """Reach, place and pick_place (fixed and retry managers, shipped policies) on fixed seeds: every observation
    and reward, bit for bit, and every outcome, as recorded in the fixture (`tests/episode_digest.py`). The
    policy-driven pick_place episodes compare bit for bit on the CPU that recorded them, by outcome and option
    sequence on another (torch's float32 kernels differ between CPUs)."""
    from episode_digest import FIXTURE, coarse, digests, machine

    fixture = json.loads(FIXTURE.read_text())
    before, same_cpu = fixture["episodes"], fixture["machine"] == machine()
    now = digests()
    assert len(now) == len(before)
    for a, b in zip(now, before):
        if b["task"] == "pick_place" and not same_cpu:
            assert coarse(a) == coarse(b), f"episode {b['task']} seed {b['seed']} changed"
        else:
            assert a == b, f"episode {b['task']} seed {b['seed']} changed"


@pytest.fixture
def toy():
    import importlib

    import toy_option

    yield importlib.reload(toy_option)  # registered again after an earlier test's teardown
    from options.registry import unregister_option

    unregister_option("pause")


def test_a_toy_option_from_one_module_is_listed_chosen_by_name_counted_and_logged(toy, tmp_path, pick_can):
    import envs  # noqa: F401
    from hrl.episode import run_episode
    from hrl.managers import FixedManager
    from hrl.mcaplog import EpisodeLogger, episode_outcome
    from mcap.reader import make_reader
    from hrl.metrics import format_table, summarize
    from options.registry import build_options, registered

    assert "pause" in registered()
    names = ("pause", "reach", "grasp", "place", "release")
    options = build_options(names)  # scripted reach and place
    path = tmp_path / "ep.mcap"
    with EpisodeLogger(path, pick_can, {"seed": 3}) as log:
        res = run_episode(pick_can, FixedManager(names), options, seed=3, on_step=log.on_step,
                          on_option=log.on_option)
        log.close(episode_outcome(res))
    assert [r.option for r in res.options][:2] == ["pause", "reach"] and res.options[0].steps == 3
    assert res.paused and res.flags["paused"]
    summary = summarize("fixed", 3, [res], 1.0)
    assert summary["rates"]["paused"] == 1.0 and "paused" in format_table([summary])
    with open(path, "rb") as f:  # mcap's own reader
        reader = make_reader(f, validate_crcs=True)
        events = [json.loads(m.data) for _, c, m in reader.iter_messages() if c.topic == "/hrl/option"]
    with open(path, "rb") as f:
        meta = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}["episode"]
    assert [e["option"] for e in events if e["event"] == "start"][:2] == ["pause", "reach"]
    assert json.loads(meta["outcome.paused"]) is True
    assert [t[0] for t in json.loads(meta["outcome.timeline"])][:2] == ["pause", "reach"]
    # nothing else in the project names it
    hits = subprocess.run(["git", "grep", "-l", "-w", "-e", "pause", "-e", "PauseOption", "--", "hrl", "options", "envs"],
                          cwd=ROOT, capture_output=True, text=True).stdout.split()
    assert hits == [], hits


def test_flags_of_options_that_never_ran_stay_out_of_the_tables(toy):
    from hrl.episode import EpisodeResult
    from hrl.metrics import rates

    r = EpisodeResult(seed=0, object="can", target_bin=3)
    assert "paused" not in rates([r]) and set(rates([r])) >= {"reach_eq20", "grasp", "place_eq21", "dropped",
                                                              "object_placed"}
    with pytest.raises(AttributeError, match="no field or option flag"):
        r.not_a_flag


def test_registry_refuses_a_taken_name_and_an_unknown_one():
    from hrl.errors import UserError
    from options.registry import OptionSpec, build_options, register_option

    with pytest.raises(ValueError, match="already registered"):
        register_option(OptionSpec("reach", lambda p: None))
    with pytest.raises(UserError, match="no option named 'fly'; registered options: reach, grasp, place, release"):
        build_options(["fly"])
    with pytest.raises(UserError, match="runs no trained policy"):
        build_options(["grasp"], {"grasp": lambda o: o})


def test_a_manager_checkpoint_refuses_another_option_set_naming_both():
    from hrl.defaults import SHIPPED
    from hrl.errors import CheckpointError
    from hrl.managers.learned import LearnedManager

    with pytest.raises(CheckpointError) as e:
        LearnedManager(SHIPPED["manager"], option_names=["reach", "grasp", "place", "release", "home"])
    msg = str(e.value)
    assert "['reach', 'grasp', 'place', 'release']" in msg and "'home'" in msg
    m = LearnedManager(SHIPPED["manager"])
    with pytest.raises(CheckpointError, match="trained over options"):
        m.choose(np.zeros(52, np.float32), {}, {"reach": True, "grasp": True, "pause": True}, [])


def test_tasks_are_data_looked_up_by_name():
    import envs
    from envs.tasks import TASKS, Task, goal_pick, on_info, eq20
    from hrl.errors import UserError

    assert {"pick_place", "reach", "place", "sort", "sort_can_bread", "sort_cereal_milk"} <= set(TASKS)
    assert TASKS["sort"].objects == ("milk", "bread", "cereal", "can") and TASKS["sort"].multi_object
    assert TASKS["pick_place"].horizon == 700 and TASKS["reach"].horizon == 300
    with pytest.raises(UserError, match="unknown task 'fly'"):
        envs.make("fly")
    with pytest.raises(UserError, match="has all its objects"):
        envs.make("sort", object="can")
    with pytest.raises(ValueError, match="objects must be distinct"):
        Task("bad", ("can", "can"), "home", goal_pick, on_info("reach_eq20"), eq20, 10)


def test_options_use_only_the_documented_env_interface(pick_can):
    """Every `env.X` the option modules touch is in `envs.protocol.OptionEnv` (or gymnasium's API), and a real
    env satisfies the protocol."""
    import re

    from envs.protocol import OptionEnv

    allowed = set(OptionEnv.__annotations__) | {n for n in dir(OptionEnv) if not n.startswith("_")}
    allowed |= {"step", "reset", "unwrapped"}
    used = set()
    for path in (ROOT / "options").glob("*.py"):
        code = re.sub(r'""".*?"""', "", path.read_text(), flags=re.S)  # not the docstrings
        used |= set(re.findall(r"\b(?:env|e|self\._env|self\.env)\.([A-Za-z_]\w*)", code))
    assert used and used <= allowed, used - allowed
    pick_can.reset(seed=0)
    assert isinstance(pick_can.unwrapped, OptionEnv)


def test_gymnasium_ids_come_from_the_task_table_and_a_new_task_gets_one():
    import dataclasses

    import gymnasium

    import envs
    from envs.registration import gym_id
    from envs.tasks import TASKS, get_task

    assert {gym_id(t) for t in TASKS} <= set(gymnasium.registry)
    assert gym_id("sort_can_bread") == "hrl/SortCanBread-v0" and "hrl/Sort-v0" in gymnasium.registry
    short = dataclasses.replace(get_task("pick_place"), name="pick_place_short", horizon=50)
    envs.register_task(short)
    try:
        env = gymnasium.make("hrl/PickPlaceShort-v0", object="can")
        assert env.unwrapped.task is short and env.unwrapped.horizon == 50
        env.close()
    finally:
        TASKS.pop("pick_place_short")
        gymnasium.registry.pop("hrl/PickPlaceShort-v0")


def test_a_toy_task_from_one_module_is_listed_made_through_gymnasium_and_run_by_the_fixed_manager(toy):
    """The task's own options run, in its order: the fixed manager reads `Task.options` (the toy pause first)."""
    import gymnasium

    import toy_task
    from envs.tasks import TASKS
    from hrl import api

    try:
        assert "pause_then_pick" in TASKS
        env = gymnasium.make("hrl/PauseThenPick-v0", seed=3, object="can")
        obs, info = env.reset(seed=3)
        assert obs.shape == (52,) and info["object"] == "can"
        env.close()
        results: list = []
        s = api.run("pause_then_pick", "fixed", episodes=1, seed=3, object="can", scripted=True, episode_results=results)
        assert [r.option for r in results[0].options] == ["pause", "reach", "grasp", "place", "release"]
        assert s["rates"]["paused"] == 1.0 and s["task"] == "pause_then_pick"
        hits = subprocess.run(["git", "grep", "-l", "-e", "pause_then_pick", "-e", "PauseThenPick", "--", "hrl",
                               "options", "envs"], cwd=ROOT, capture_output=True, text=True).stdout.split()
        assert hits == [], hits
    finally:
        TASKS.pop(toy_task.TASK.name, None)
