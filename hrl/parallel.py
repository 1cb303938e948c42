"""Run independent jobs (episodes) in worker processes, each with its own per-process set-up.

`map_in_workers(make, n_items, workers, on_result)` starts `workers` spawned processes. Each calls `make()` once
(building its env, options and manager), then takes item indices from a shared queue until none is left and sends
each `job(i)` back; the results come back in index order. Which worker runs which item does not matter when a job's
result depends on its index alone (an episode on its seed: `hrl.api.run`), so the results equal one process's.

Each worker runs torch and the BLAS libraries on one thread (OMP_NUM_THREADS=1): with several processes on the cores,
intra-op threads only contend. A job that raises stops the run with the worker's error (a `UserError` as itself), and
a worker that dies (killed, out of memory) is named with its exit code.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import queue as queue_mod
import traceback
from typing import Any, Callable, Iterator, Optional, Protocol, Sequence

from hrl.errors import UserError

#: Seconds between checks that the workers are still alive while waiting for a result.
POLL_S: float = 1.0
#: Added to the error when a worker dies before any result: the usual cause in a user's script.
_MAIN_GUARD_HINT: str = (" If this was called from a script, put the call under `if __name__ == \"__main__\":`: each "
                         "worker is a spawned process that imports the script again, and without the guard the script "
                         "starts its own workers there, which Python refuses (see the worker's traceback above)")


class Job(Protocol):
    def __call__(self, index: int) -> Any: ...


def error_message(exc: BaseException) -> tuple[bool, str, str]:
    """What a worker sends back for an error: (is it a UserError, its text, its traceback)."""
    return isinstance(exc, UserError), str(exc), traceback.format_exc()


def raise_worker_error(user: bool, text: str, tb: str, where: str) -> None:
    """Raise a worker's error (`error_message`) here: a UserError as itself, anything else as a RuntimeError that
    says `where` it happened and carries the worker's traceback."""
    if user:
        raise UserError(text)
    raise RuntimeError(f"a worker process failed while {where}: {text}\n--- worker traceback ---\n{tb}")


def _worker(make: Callable[[], Job], tasks: Any, results: Any) -> None:
    try:
        job = make()
    except BaseException as exc:  # noqa: BLE001 - sent back to the parent, which raises it
        results.put(("error", -1, *error_message(exc)))
        return
    try:
        while True:
            i = tasks.get()
            if i is None:
                break
            try:
                results.put(("ok", i, job(i)))
            except BaseException as exc:  # noqa: BLE001
                results.put(("error", i, *error_message(exc)))
                return
    finally:
        close = getattr(job, "close", None)
        if close is not None:
            close()


@contextlib.contextmanager
def one_thread_env() -> Iterator[None]:
    """OMP_NUM_THREADS=1 and MKL_NUM_THREADS=1 in this process's environment while the block runs, so that the
    processes it spawns (which inherit it) run torch and BLAS on one thread; restored afterwards."""
    saved = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    os.environ.update(OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def map_in_workers(make: Callable[[], Job], n_items: int, workers: int,
                   on_result: Optional[Callable[[int, Any], None]] = None) -> list[Any]:
    """[job(0), ..., job(n_items - 1)] with `job = make()` built once in each of `workers` spawned processes.

    `make` must be picklable (a module-level class or a functools.partial of one). `on_result(i, result)` is called
    in this process as each result arrives (a progress bar). A job's error is raised here: a `UserError` as itself,
    anything else as a RuntimeError carrying the worker's traceback.
    """
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    ctx = mp.get_context("spawn")
    tasks, results = ctx.Queue(), ctx.Queue()
    for i in range(n_items):
        tasks.put(i)
    n = min(workers, n_items)
    for _ in range(n):
        tasks.put(None)
    procs = [ctx.Process(target=_worker, args=(make, tasks, results), daemon=True) for _ in range(n)]
    with one_thread_env():
        for p in procs:
            p.start()
    out: list[Any] = [None] * n_items
    done = 0
    try:
        while done < n_items:
            try:
                msg = results.get(timeout=POLL_S)
            except queue_mod.Empty:
                dead = [p for p in procs if p.exitcode not in (None, 0)]
                if dead:
                    raise RuntimeError(f"a worker process died (exit code {dead[0].exitcode}) with {n_items - done} "
                                       "jobs left; rerun with fewer workers, or with one to see the error in "
                                       f"this process.{_MAIN_GUARD_HINT if done == 0 else ''}") from None
                if all(p.exitcode == 0 for p in procs):
                    raise RuntimeError(f"the workers exited with {n_items - done} jobs left")
                continue
            if msg[0] == "error":
                _, i, user, text, tb = msg
                raise_worker_error(user, text, tb, "setting up" if i < 0 else f"job {i}")
            _, i, res = msg
            out[i] = res
            done += 1
            if on_result is not None:
                on_result(i, res)
    finally:
        for p in procs:
            if p.is_alive() and done < n_items:
                p.terminate()
        for p in procs:
            p.join(timeout=30)
        tasks.close()
        results.close()
    return out


def map_jobs(make: Callable[[], Job], n_items: int, workers: int,
             on_result: Optional[Callable[[int, Any], None]] = None) -> list[Any]:
    """[job(0), ..., job(n_items - 1)]: in `workers` processes (`map_in_workers`) when more than one, else with one
    `job = make()` in this process, closed at the end (its `close()`, where it has one)."""
    if min(workers, n_items) > 1:
        return map_in_workers(make, n_items, min(workers, n_items), on_result=on_result)
    job = make()
    try:
        out = []
        for i in range(n_items):
            out.append(job(i))
            if on_result is not None:
                on_result(i, out[-1])
        return out
    finally:
        close = getattr(job, "close", None)
        if close is not None:
            close()


def default_workers() -> int:
    """As many workers as this process may use cores (`os.sched_getaffinity`, else `os.cpu_count`)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


__all__: Sequence[str] = ("map_in_workers", "default_workers", "one_thread_env")
