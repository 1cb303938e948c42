"""The copies of an `OptionVecEnv` in worker processes, stepped at once: manager training on every core.

A manager decision runs a whole option (tens to hundreds of MuJoCo control steps) in each of the N copies. In one
process the copies run one after the other on one core; `CopyWorkers` spreads them over `workers` spawned processes
(copy i in worker i % workers), sends each worker its copies' choices and takes back one `CopyStep` per copy. A
copy's episodes depend on its own seeds alone (`OptionVecEnv`), and PPO's sampling stays in the learner's process,
so a run gives the same episodes, and the same manager, with any number of workers (tests/test_parallel.py).

`call` runs other jobs in the workers while the copies wait: the training's validation episodes
(`hrl.train.manager_eval`), split over the workers between iterations.

`make_copy(i)` must be picklable (a module-level class, `hrl.train.manager_ppo.RealCopyFactory`); each worker calls
it for its copies and runs torch on one thread. A worker's error is raised in the learner's process with its
traceback; a worker that dies is named with its exit code.
"""

from __future__ import annotations

import multiprocessing as mp
from typing import Any, Callable, Optional, Sequence

import numpy as np

from hrl.managers.option_env import CopyStep, ManagerEnv, ManagerEnvConfig, copy_mask, step_copy
from hrl.parallel import error_message, one_thread_env, raise_worker_error

#: Seconds to wait for a worker's answer before checking that it is alive.
POLL_S: float = 1.0


def _serve(make_copy: Callable[[int], tuple[Any, Sequence[Any]]], indices: list[int], cfg: ManagerEnvConfig,
           conn: Any) -> None:
    """A worker: build copies `indices`, then answer "reset", "step" and "call" until "close"."""
    try:
        copies = {i: ManagerEnv(*make_copy(i), cfg) for i in indices}
        context: dict[str, Any] = {}
        first = copies[indices[0]]
        conn.send(("ok", (first.option_names, first.multi)))
        while True:
            msg = conn.recv()
            if msg[0] == "close":
                break
            if msg[0] == "reset":
                _, i, seed = msg
                conn.send(("ok", (copies[i].reset(seed), copy_mask(copies[i]))))
            elif msg[0] == "call":  # a job handed in by a higher layer (a validation evaluation), with this
                conn.send(("ok", msg[1](context)))  # worker's own context dict to keep what it builds
            else:  # ("step", [(i, k, next_seed), ...])
                conn.send(("ok", [step_copy(copies[i], k, s) for i, k, s in msg[1]]))
    except BaseException as exc:  # noqa: BLE001 - sent back to the learner, which raises it
        conn.send(("error", *error_message(exc)))
    finally:
        conn.close()


class CopyWorkers:
    """N manager-env copies in `workers` processes (see the module docstring).

    Args:
        make_copy: (copy index) -> (inner env, its options), picklable.
        num_envs: the number of copies N.
        cfg: the manager env config of every copy.
        workers: processes (at most N; copy i lives in worker i % workers).
    """

    def __init__(self, make_copy: Callable[[int], tuple[Any, Sequence[Any]]], num_envs: int,
                 cfg: ManagerEnvConfig, workers: int) -> None:
        if workers < 1 or num_envs < 1:
            raise ValueError(f"CopyWorkers needs at least one copy and one worker, got {num_envs} and {workers}")
        self.num_envs, self.cfg = num_envs, cfg
        n = min(workers, num_envs)
        self._owner = [i % n for i in range(num_envs)]
        ctx = mp.get_context("spawn")
        self._conns: list[Any] = []
        self._procs: list[Any] = []
        with one_thread_env():
            for w in range(n):
                mine, theirs = ctx.Pipe()
                proc = ctx.Process(target=_serve, args=(make_copy, list(range(w, num_envs, n)), cfg, theirs),
                                   daemon=True)
                proc.start()
                theirs.close()
                self._conns.append(mine)
                self._procs.append(proc)
        try:
            answers = [self._answer(w) for w in range(n)]
        except BaseException:
            self.close()
            raise
        self.option_names: list[str] = list(answers[0][0])
        """The manager's choices, by name (every copy's are the same)."""
        self.multi: bool = bool(answers[0][1])
        """A multi-object task."""
        if any(list(a[0]) != self.option_names for a in answers):
            self.close()
            raise ValueError("all copies must have the same options in the same order")

    def _answer(self, w: int) -> Any:
        """Worker w's next answer; its error raised here (a UserError as itself)."""
        conn, proc = self._conns[w], self._procs[w]
        while not conn.poll(POLL_S):
            if not proc.is_alive():
                raise RuntimeError(f"manager-env worker {w} died (exit code {proc.exitcode}); rerun with --workers 1 "
                                   "to see the error in this process")
        msg = conn.recv()
        if msg[0] == "error":
            raise_worker_error(*msg[1:], f"running manager-env worker {w}")
        return msg[1]

    def reset(self, i: int, seed: int) -> tuple[np.ndarray, Optional[np.ndarray]]:
        """Reset copy i with `seed`: its manager observation and can-start mask."""
        w = self._owner[i]
        self._conns[w].send(("reset", i, seed))
        return self._answer(w)

    def step(self, ks: Sequence[int], next_seeds: Sequence[int]) -> list[CopyStep]:
        """Run choice ks[i] in every copy i at once (a copy whose episode ends resets with next_seeds[i])."""
        jobs: list[list[tuple[int, int, int]]] = [[] for _ in self._conns]
        for i, (k, s) in enumerate(zip(ks, next_seeds)):
            jobs[self._owner[i]].append((i, int(k), int(s)))
        for conn, job in zip(self._conns, jobs):
            conn.send(("step", job))
        out: list[Optional[CopyStep]] = [None] * self.num_envs
        for w, job in enumerate(jobs):
            for (i, _, _), res in zip(job, self._answer(w)):
                out[i] = res
        return out  # type: ignore[return-value]

    @property
    def num_workers(self) -> int:
        return len(self._conns)

    def call(self, jobs: Sequence[Callable[[dict[str, Any]], Any]]) -> list[Any]:
        """Run jobs[w](context) in worker w, all at once (one job per worker); their results in order. `context` is
        a dict each worker keeps between calls (for what a job builds once, such as an evaluation env)."""
        if len(jobs) != len(self._conns):
            raise ValueError(f"one job per worker: {len(self._conns)} workers, {len(jobs)} jobs")
        for conn, job in zip(self._conns, jobs):
            conn.send(("call", job))
        return [self._answer(w) for w in range(len(jobs))]

    def close(self) -> None:
        """Stop the workers (idempotent)."""
        for conn in self._conns:
            try:
                conn.send(("close",))
            except (BrokenPipeError, OSError):
                pass
        for proc in self._procs:
            proc.join(timeout=10)
            if proc.is_alive():
                proc.terminate()
        for conn in self._conns:
            conn.close()
        self._conns, self._procs = [], []
