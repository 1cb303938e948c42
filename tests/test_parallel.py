"""Episodes in worker processes (`hrl.parallel`, `hrl run --workers`): the same per-episode results as one process,
and a worker's error comes back as itself."""

from __future__ import annotations

import functools
import os

import pytest

from hrl.errors import UserError
from hrl.parallel import map_in_workers


class Square:
    """A toy job: i -> (i * i, the worker's pid, its OMP_NUM_THREADS); fails on `bad`."""

    def __init__(self, bad: int = -1, user: bool = False) -> None:
        self.bad, self.user = bad, user

    def __call__(self, i: int):
        if i == self.bad:
            raise (UserError if self.user else ValueError)(f"job {i} is bad")
        return i * i, os.getpid(), os.environ.get("OMP_NUM_THREADS")


class Broken:
    def __init__(self) -> None:
        raise UserError("cannot set up here")


def test_results_in_order_from_several_workers():
    seen = []
    out = map_in_workers(Square, 9, 2, on_result=lambda i, r: seen.append(i))
    assert [r[0] for r in out] == [i * i for i in range(9)]
    assert sorted(seen) == list(range(9))
    assert {r[2] for r in out} == {"1"}  # one BLAS / torch thread per worker
    assert os.getpid() not in {r[1] for r in out}


def test_errors_come_back():
    with pytest.raises(UserError, match="job 3 is bad"):
        map_in_workers(functools.partial(Square, 3, True), 6, 2)
    with pytest.raises(RuntimeError, match="(?s)job 4.*ValueError: job 4 is bad"):
        map_in_workers(functools.partial(Square, 4), 6, 2)
    with pytest.raises(UserError, match="cannot set up here"):
        map_in_workers(Broken, 3, 2)


def _per_episode(results):
    return [(r.seed, r.object, r.steps, r.ret, r.object_placed, r.end_state, r.option_sequence(), dict(r.flags))
            for r in results]


def test_run_in_workers_equals_one_process():
    """The shipped options and the fixed manager on the real simulation, with a drop perturbation: episode by
    episode, two workers give what one process gives."""
    from hrl import api

    one, two = [], []
    kw = dict(episodes=4, seed=777, perturb=("drop:0.5",))
    s1 = api.run("pick_place", "fixed", workers=1, episode_results=one, **kw)
    s2 = api.run("pick_place", "fixed", workers=2, episode_results=two, **kw)
    assert _per_episode(one) == _per_episode(two)
    assert [r.seed for r in two] == [777, 778, 779, 780]
    assert s2["workers"] == 2 and "workers" not in s1
    assert s1["rates"] == s2["rates"]


def test_workers_must_be_positive():
    from hrl import api

    with pytest.raises(UserError, match="--workers must be at least 1"):
        api.run(episodes=1, workers=0)
