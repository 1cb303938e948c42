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


def _vec_rollout(workers: int, choices: list[list[int]]):
    """Manager decisions on real robosuite pick_place copies (scripted options), in this process or in workers."""
    import numpy as np
    import torch

    from hrl.managers.copy_workers import CopyWorkers
    from hrl.managers.option_env import ManagerEnv, ManagerEnvConfig, OptionVecEnv
    from hrl.train.manager_ppo import RealCopyFactory, TrainManagerConfig

    make = RealCopyFactory(TrainManagerConfig(seed=3))
    cfg = ManagerEnvConfig(max_decisions=4)
    copies = CopyWorkers(make, 3, cfg, workers) if workers > 1 else [ManagerEnv(*make(i), cfg) for i in range(3)]
    vec = OptionVecEnv(copies, seed=3)
    try:
        first = vec.get_observations()
        out = [(first["policy"].numpy(), first["mask"].numpy())]
        for ks in choices:
            obs, rew, done, extras = vec.step(torch.tensor(ks, dtype=torch.float32)[:, None])
            out.append((obs["policy"].numpy(), obs["mask"].numpy(), rew.numpy(), done.numpy(),
                        extras["time_outs"].numpy(), {k: v.numpy() for k, v in extras["log"].items()}))
        return out, np.array(vec._episodes)
    finally:
        vec.close()


def test_manager_copies_in_workers_step_as_in_one_process():
    """Three pick_place copies (one worker holds two) stepped through reach, grasp, place, release and an invalid
    choice, past episode ends (max 4 decisions): every observation, mask, reward, done flag and log entry equals the
    in-process copies', and the workers ran in other processes."""
    import numpy as np

    order = [[0, 0, 1], [1, 1, 0], [2, 2, 2], [3, 3, 3], [0, 1, 0], [1, 0, 1]]
    one, eps_one = _vec_rollout(1, order)
    two, eps_two = _vec_rollout(2, order)
    assert (eps_one == eps_two).all() and eps_one.sum() > 3  # episodes ended and reset with the same seeds
    for a, b in zip(one, two):
        for x, y in zip(a, b):
            if isinstance(x, dict):
                assert x.keys() == y.keys() and all(np.array_equal(x[k], y[k]) for k in x)
            else:
                assert np.array_equal(x, y)


def test_train_manager_with_workers_gives_the_same_manager(tmp_path):
    """Two PPO iterations over real pick_place copies (scripted options), each followed by a greedy validation of 3
    episodes under drop:0.5: one process and two workers (the validation episodes split between them) give the same
    weights bit for bit and the same validation history."""
    import json

    import torch

    from hrl.train.manager_ppo import TrainManagerConfig, train_manager

    weights, history = [], []
    for w in (1, 2):
        cfg = TrainManagerConfig(iterations=2, num_envs=2, num_steps_per_env=2, hidden_dims=(8,), eval_every=1,
                                 eval_episodes=3, patience=0, perturb=("drop:0.5",), run_dir=str(tmp_path / f"w{w}"),
                                 workers=w, progress=False, num_mini_batches=1)
        res = train_manager(cfg)
        weights.append(torch.load(res.checkpoint, weights_only=False)["actor_state_dict"])
        history.append(json.loads((tmp_path / f"w{w}" / "best.json").read_text())["history"])
    assert weights[0].keys() == weights[1].keys()
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    assert history[0] == history[1] and len(history[0]) == 2


def test_a_script_without_the_main_guard_is_told_what_to_do(tmp_path):
    """A script that starts workers at its top level, with no `if __name__ == "__main__":`: each spawned worker imports
    it again and Python refuses the nested start; the error the script gets says to add the guard."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    script = tmp_path / "no_guard.py"
    script.write_text("import sys\nsys.path.insert(0, %r)\nfrom tests.test_parallel import Square\n"
                      "from hrl.parallel import map_in_workers\nprint(map_in_workers(Square, 4, 2))\n" % str(root))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode != 0
    assert "a worker process died" in proc.stderr and 'if __name__ == "__main__":' in proc.stderr
