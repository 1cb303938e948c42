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
