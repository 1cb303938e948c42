"""The library API (`hrl.api`) on the real simulation: `api.run` gives the episodes a hand-written loop over the
runner gives, with the same seeds, manager and decision limit; bad input is a one-line UserError."""

from __future__ import annotations

import pytest

from hrl import api
from hrl.errors import UserError


def test_run_matches_a_hand_written_loop_over_the_runner():
    import envs
    from hrl.episode import run_episode
    from hrl.managers import FixedManager
    from options.registry import build_options

    s = api.run("pick_place", "fixed", episodes=2, seed=41, scripted=True)
    env = envs.make("pick_place", seed=41)
    options = build_options(("reach", "grasp", "place", "release"))  # the scripted controllers
    by_hand = [run_episode(env, FixedManager(), options, seed=41 + i, max_decisions=16) for i in range(2)]
    env.close()
    assert s["episodes"] == 2 and s["seed"] == 41 and s["options"] == {"reach": "scripted", "place": "scripted"}
    assert s["rates"]["object_placed"] == sum(r.object_placed for r in by_hand) / 2
    assert s["mean_steps"] == sum(r.steps for r in by_hand) / 2
    assert sorted(s["per_object"]) == sorted({r.object for r in by_hand})


@pytest.mark.parametrize("call, message", [
    (lambda: api.run(manager="nope"), "unknown manager"),
    (lambda: api.run(seed=-5), "--seed must be >= 0"),
    (lambda: api.run(episodes=0), "at least 1"),
    (lambda: api.run("sort", "retry"), "retry manager is for single-object tasks"),
    (lambda: api.evaluate_option("lift", None, 1, 0), "unknown option"),
    (lambda: api.train_manager(iterations=0), "at least 1"),
])
def test_bad_input_is_a_one_line_user_error(call, message):
    with pytest.raises(UserError, match=message) as e:
        call()
    assert "\n" not in str(e.value)


def test_result_json_records_where_it_came_from(tmp_path):
    """Every result JSON carries the command, the commit, the versions and each checkpoint's sha256 (read back
    from the file with hashlib, not from the code that wrote it)."""
    import hashlib
    import json

    from hrl.cli import main as hrl_main

    out = tmp_path / "r.json"
    assert hrl_main(["run", "--scripted", "--episodes", "1", "--seed", "3", "--json", str(out)]) == 0
    p = json.loads(out.read_text())["provenance"]
    import sys

    assert p["argv"][1:] == sys.argv[1:] and "/" not in p["argv"][0]  # the program's name, not this machine's folder
    assert p["checkpoints"] == {"reach": None, "place": None, "reach_recovery": None, "manager": None}
    assert p["versions"]["robosuite"] and p["versions"]["mujoco"] and p["versions"]["torch"]
    assert p["commit"] is None or len(p["commit"].split("+")[0]) == 40
    from hrl.defaults import SHIPPED

    r = api.evaluate_option("reach", str(SHIPPED["reach"]), episodes=1, seed=0)
    assert r["provenance"]["checkpoints"]["reach"] == hashlib.sha256(SHIPPED["reach"].read_bytes()).hexdigest()
