"""Vectorized pick-and-place envs: worker processes for the envs (but the first, which steps in this process, by
default), every array in shared memory.

The per-step traffic through each worker's pipe is one short command and one short reply; actions,
observations, rewards, done flags and the numeric info flags (`LEAN_INFO`) travel through shared
memory. That keeps the main process nearly idle, so N workers on N cores scale close to N x.
(gymnasium's AsyncVectorEnv pickles every step's nested info dict through the pipes and merges
it in the main process: 1.10x for 2 workers on 2 cores, measured.)
"""

from __future__ import annotations

import contextlib
import functools
import multiprocessing as mp
import os
import sys
import time
import traceback
from typing import Any, Callable, Optional, Sequence

import gymnasium as gym
import numpy as np

from envs.layout import ACT_DIM, OBS_DIM
from envs.objects import OBJECTS
from envs.errors import UserError

#: The info entries that `info="lean"` returns, each as an (N,) array; object is the object's name.
LEAN_INFO: tuple[str, ...] = (
    "reach_eq20", "place_eq21", "object_held", "object_placed", "object_in_hand", "dist_to_goal",
    "target_bin", "object",
)
_BOOL_INFO = frozenset({"reach_eq20", "place_eq21", "object_held", "object_placed", "object_in_hand"})
#: Seconds a worker polls for its next command before it blocks: waking a blocked process costs
#: hundreds of microseconds on a virtual machine, while the main process usually answers sooner.
#: Spinning uses the worker's own core, which is idle then, so it is on only while N <= cores.
SPIN_S: float = 0.002
#: Seconds between liveness checks of a worker while waiting for its reply.
_POLL_S: float = 0.5


class WorkerDiedError(RuntimeError):
    """A worker process of a vector env exited; the vector env cannot continue."""


def _from_main(fn: Any) -> bool:
    """Whether unpickling `fn` in a worker needs the main script (a function or lambda defined there)."""
    while isinstance(fn, functools.partial):
        if any(_from_main(a) for a in (*fn.args, *fn.keywords.values()) if callable(a)):
            return True
        fn = fn.func
    return getattr(fn, "__module__", None) == "__main__"


@contextlib.contextmanager
def _main_not_reimported(env_fns: Sequence[Callable[[], Any]]):
    """While workers start: hide the main script's path from multiprocessing when the workers do not need it.

    forkserver and spawn workers re-run the main script (as `__mp_main__`) before anything else. A script
    without an `if __name__ == "__main__":` guard then builds a vector env again inside each worker, which
    multiprocessing refuses (the worker exits with code 1), and a script read from stdin (`python -`) cannot
    be re-run at all. The env factories of `make_vec` live in importable modules, so the workers never need
    the script: with its `__file__` hidden, multiprocessing does not re-run it. Factories defined in the
    script itself keep the normal behaviour (they need it to unpickle).
    """
    main = sys.modules.get("__main__")
    hide = (main is not None and getattr(main, "__spec__", None) is None and hasattr(main, "__file__")
            and not any(_from_main(fn) for fn in env_fns))
    saved = main.__dict__.pop("__file__") if hide else None
    try:
        yield
    finally:
        if hide:
            main.__dict__["__file__"] = saved


class WorkerError(RuntimeError):
    """An env raised inside a worker; the message carries the worker's traceback."""


def _info_row(info: dict[str, Any]) -> list[float]:
    """The LEAN_INFO values of one env's info as floats (NaN where the info lacks one, as reset's does)."""
    return [OBJECTS.index(info[k]) if k == "object" else float(info.get(k, np.nan)) for k in LEAN_INFO]


def _serve(env: Any, index: int, views: dict[str, np.ndarray], full_info: bool, cmd: str, payload: Any) -> Any:
    """Carry out one step / reset / call command on sub-env `index`, writing its arrays into `views` (the shared
    memory); the reply (the info dicts with full_info, a call's result)."""
    if cmd == "step":
        obs, r, te, tr, info = env.step(views["actions"][index])
        views["rewards"][index], views["terminated"][index], views["truncated"][index] = r, te, tr
        views["info"][index][:] = _info_row(info)
        reply: Any = info if full_info else None
        if te or tr:  # SAME_STEP autoreset: keep the real last observation apart
            views["final_obs"][index][:] = obs
            obs, reset_info = env.reset()
            reply = {"final": info, "reset": reset_info} if full_info else None
        views["obs"][index][:] = obs
        return reply
    if cmd == "reset":
        obs, info = env.reset(seed=payload[0], options=payload[1])
        views["obs"][index][:] = obs
        views["info"][index][:] = _info_row(info)
        return info if full_info else None
    if cmd == "call":
        name, args, kwargs = payload
        attr = getattr(env, name)
        return attr(*args, **kwargs) if callable(attr) else attr
    raise ValueError(f"unknown vector-env command {cmd!r}")


def _worker(index: int, env_fn: Callable[[], Any], conn: Any, shm: dict[str, Any], full_info: bool,
            spin_s: float) -> None:
    """Worker loop: build the env, then serve step / reset / call / close commands until close."""
    views = {k: np.frombuffer(v, dtype=dt).reshape(shape) for k, (v, dt, shape) in shm.items()}
    try:
        env = env_fn()
    except Exception:  # noqa: BLE001 - reported to the main process, which raises it
        conn.send(("error", traceback.format_exc()))
        return
    conn.send(("ok", None))
    while True:
        try:
            if spin_s > 0:  # the next command usually comes within a fraction of a millisecond
                t_end = time.perf_counter() + spin_s
                while not conn.poll(0) and time.perf_counter() < t_end:
                    pass
            cmd, payload = conn.recv()
        except (EOFError, KeyboardInterrupt):
            break
        try:
            if cmd == "close":
                env.close()
                conn.send(("ok", None))
                break
            conn.send(("ok", _serve(env, index, views, full_info, cmd, payload)))
        except Exception:  # noqa: BLE001 - reported to the main process, which raises it
            conn.send(("error", traceback.format_exc()))
    conn.close()


class PickPlaceVecEnv(gym.vector.VectorEnv):
    """N `PickPlaceEnv`s, one per worker process (gymnasium's `VectorEnv` API).

    `step(actions (N, 8))` returns obs (N, 52) float32, rewards (N,) float64, terminated and truncated
    (N,) bool, and infos. Autoreset is SAME_STEP: when a sub-env ends, `step` returns the first
    observation of its next episode, and the real last observation is `infos["final_obs"][i]`
    (with `infos["_final_obs"][i]` True). `terminated` and `truncated` stay apart.

    infos, `info="lean"` (default): `final_obs`, `_final_obs`, and each key of `LEAN_INFO` as an (N,)
    array. For a sub-env whose episode ended at this step they are the values of that episode's last
    step (what success counting needs). `info="full"`: gymnasium's merged per-env dicts (reward terms
    included; for ended episodes the reset's info, and the last step's under `final_info`), pickled
    through the pipes, so slower.

    A worker that dies raises `WorkerDiedError` naming it; an exception inside an env raises
    `WorkerError` with the worker's traceback. Neither hangs.

    `spin_s`: seconds each worker polls for its next command before blocking (default `SPIN_S` when
    N <= cores, else 0).

    `inline`: sub-env 0 lives in this process and steps here while the workers step the others (in `step_wait`), so
    N envs take N - 1 workers: on a machine with N cores the main process, which would otherwise wait for the
    workers, steps an env of its own. Its errors are raised as `WorkerError` too, naming it.
    """

    def __init__(self, env_fns: Sequence[Callable[[], Any]], info: str = "lean", context: Optional[str] = None,
                 spin_s: Optional[float] = None, inline: bool = False) -> None:
        if info not in ("lean", "full"):
            raise ValueError(f"info must be 'lean' or 'full', got {info!r}")
        n = len(env_fns)
        self.num_envs = n
        self.full_info = info == "full"
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, shape=(ACT_DIM,), dtype=np.float32)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, n)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, n)
        self.metadata = {"autoreset_mode": gym.vector.AutoresetMode.SAME_STEP}
        ctx = mp.get_context(context or ("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"))
        specs = {
            "actions": (np.float32, (n, ACT_DIM)), "obs": (np.float32, (n, OBS_DIM)),
            "final_obs": (np.float32, (n, OBS_DIM)), "rewards": (np.float64, (n,)),
            "terminated": (np.bool_, (n,)), "truncated": (np.bool_, (n,)), "info": (np.float64, (n, len(LEAN_INFO))),
        }
        shm = {k: (ctx.RawArray("b", int(np.prod(shape)) * np.dtype(dt).itemsize), dt, shape)
               for k, (dt, shape) in specs.items()}
        self._views = {k: np.frombuffer(v, dtype=dt).reshape(shape) for k, (v, dt, shape) in shm.items()}
        if spin_s is None:  # spin only where every worker has a core of its own
            spin_s = SPIN_S if n <= (os.cpu_count() or 1) else 0.0
        self.closed = False
        self._waiting = False
        #: sub-env index -> its worker's pipe and process (every index but 0 with `inline`)
        self.pipes: dict[int, Any] = {}
        self.processes: dict[int, Any] = {}
        self._inline: Any = None
        self._starting = True
        with _main_not_reimported(env_fns):
            for i, fn in enumerate(env_fns):
                if inline and i == 0:
                    continue
                parent, child = ctx.Pipe()
                p = ctx.Process(target=_worker, args=(i, fn, child, shm, self.full_info, spin_s), daemon=True,
                                name=f"PickPlaceVecEnv-{i}")
                p.start()
                child.close()
                self.pipes[i] = parent
                self.processes[i] = p
        if inline:
            try:
                self._inline = env_fns[0]()  # built while the workers build theirs
            except BaseException:
                self.close(terminate=True)
                raise
        self._gather()  # each worker reports that its env was built
        self._starting = False

    # ------------------------------------------------------------------ plumbing
    def _recv(self, i: int) -> Any:
        conn, proc = self.pipes[i], self.processes[i]
        try:
            while not conn.poll(_POLL_S):
                if not proc.is_alive():
                    self._died(i)
            status, payload = conn.recv()
        except (EOFError, BrokenPipeError, ConnectionResetError, OSError):
            proc.join(timeout=1.0)
            self._died(i)
        if status == "error":
            self.close(terminate=True)
            last = payload.strip().splitlines()[-1] if payload.strip() else "unknown error"
            raise WorkerError(f"vector env worker {i} raised {last}\n{payload}")
        return payload

    def _died(self, i: int) -> None:
        dead = [(k, p.pid, p.exitcode) for k, p in self.processes.items() if not p.is_alive()] or \
            [(i, self.processes[i].pid, self.processes[i].exitcode)]
        desc = ", ".join(f"worker {k} (pid {pid}) exit code {code}" for k, pid, code in dead)
        self.close(terminate=True)
        if getattr(self, "_starting", False):
            raise WorkerDiedError(
                f"vector env: {desc} while starting, before building its env; the worker's own traceback is on "
                "stderr above. If it says the bootstrapping phase has not finished, the main script creates the "
                "vector env at import time with env factories defined in the script: put that code under "
                "`if __name__ == \"__main__\":`, or use factories from an importable module (as envs.make_vec does)"
            )
        raise WorkerDiedError(f"vector env: {desc}; make a new vector env")

    def _send_all(self, cmd: str, payloads: Sequence[Any]) -> None:
        """Send command `cmd` to every worker, with payloads[i] for sub-env i."""
        if self.closed:
            raise RuntimeError("the vector env is closed")
        for i, conn in self.pipes.items():
            try:
                conn.send((cmd, payloads[i]))
            except (BrokenPipeError, ConnectionResetError, OSError):
                self._died(i)

    def _gather(self, cmd: Optional[str] = None, payload: Any = None) -> list[Any]:
        """The replies of every sub-env, in index order: the inline one carries out `cmd` here first (while the
        workers carry out theirs), the workers' come through their pipes."""
        out: list[Any] = [None] * self.num_envs
        if self._inline is not None and cmd is not None:
            try:
                out[0] = _serve(self._inline, 0, self._views, self.full_info, cmd, payload)
            except Exception as exc:
                self.close(terminate=True)
                raise WorkerError(f"vector env 0 (in this process) raised {type(exc).__name__}: {exc}\n"
                                  f"{traceback.format_exc()}") from exc
        for i in self.pipes:
            out[i] = self._recv(i)
        return out

    def _lean_infos(self) -> dict[str, Any]:
        v = self._views["info"]
        out: dict[str, Any] = {}
        for j, k in enumerate(LEAN_INFO):
            col = v[:, j]
            if k == "object":
                out[k] = np.array([OBJECTS[int(c)] for c in col])
            elif k in _BOOL_INFO:
                out[k] = col > 0.5
            elif k == "target_bin":
                out[k] = col.astype(np.int64)
            else:
                out[k] = col.copy()
        return out

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: Any = None, options: Optional[dict] = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every sub-env; an int seed seeds sub-env i with seed + i, a list gives one per env."""
        if seed is None or isinstance(seed, (int, np.integer)):
            seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"got {len(seeds)} seeds for {self.num_envs} envs")
        payloads = [(s, options) for s in seeds]
        self._send_all("reset", payloads)
        replies = self._gather("reset", payloads[0])
        infos = self._lean_infos()
        if self.full_info:
            infos = {}
            for i, r in enumerate(replies):
                infos = self._add_info(infos, r, i)
        return self._views["obs"].copy(), infos

    def step_async(self, actions: Any) -> None:
        """Send `actions` (N, 8) to the workers and return at once; `step_wait` collects the results."""
        a = np.asarray(actions, dtype=np.float32)
        if a.shape != (self.num_envs, ACT_DIM):
            raise ValueError(f"actions must have shape ({self.num_envs}, {ACT_DIM}), got {a.shape}")
        if self._waiting:
            raise RuntimeError("step_async called twice without step_wait")
        self._views["actions"][:] = a
        self._send_all("step", [None] * self.num_envs)
        self._waiting = True

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._waiting:
            raise RuntimeError("step_wait called without step_async")
        replies = self._gather("step")
        self._waiting = False
        v = self._views
        done = v["terminated"] | v["truncated"]
        if self.full_info:
            infos: dict[str, Any] = {}
            for i, r in enumerate(replies):
                if done[i]:
                    infos = self._add_info(infos, dict(r["reset"], final_info=r["final"]), i)
                else:
                    infos = self._add_info(infos, r, i)
        else:
            infos = self._lean_infos()
        infos["final_obs"] = v["final_obs"].copy()
        infos["_final_obs"] = done.copy()
        return v["obs"].copy(), v["rewards"].copy(), v["terminated"].copy(), v["truncated"].copy(), infos

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        self.step_async(actions)
        return self.step_wait()

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Call method `name` (or read attribute `name`) of each sub-env; the results, one per env."""
        payload = (name, args, kwargs)
        self._send_all("call", [payload] * self.num_envs)
        return tuple(self._gather("call", payload))

    def close(self, terminate: bool = False) -> None:  # type: ignore[override]
        """Stop the workers (politely, or at once with `terminate`). Safe to call twice."""
        if self.closed:
            return
        self.closed = True
        if self._inline is not None:
            self._inline.close()
        if not terminate:
            for conn, p in zip(self.pipes.values(), self.processes.values()):
                if p.is_alive():
                    try:
                        conn.send(("close", None))
                        if conn.poll(5.0):
                            conn.recv()
                    except (EOFError, BrokenPipeError, ConnectionResetError, OSError):
                        pass
        for p in self.processes.values():
            p.join(timeout=0 if terminate else 5.0)
            if p.is_alive():
                p.terminate()
                p.join(timeout=1.0)
        for conn in self.pipes.values():
            conn.close()

    def __del__(self) -> None:
        if not getattr(self, "closed", True):
            self.close(terminate=True)


def make_vec(task: str, *, num_envs: int, seed: Optional[int] = None, object: Optional[str] = None,
             info: str = "lean", inline: Optional[bool] = None, **overrides: Any) -> PickPlaceVecEnv:
    """`num_envs` copies of `envs.make(task, ...)`; env i is seeded seed + i. Env 0 steps in this process and the
    others in worker processes (`inline`, the default for 2 or more envs), or every env in a worker (`inline=False`;
    the default for one env, so that it steps while this process does something else).

    Overrides must be picklable (module-level functions, not lambdas). Errors in the arguments are
    raised here, before any worker starts.
    """
    from envs import make, validate

    if num_envs < 1:
        raise UserError(f"num_envs must be >= 1, got {num_envs}")
    validate(task, object, overrides)
    fns = [functools.partial(make, task, seed=None if seed is None else seed + i, object=object, **overrides)
           for i in range(num_envs)]
    return PickPlaceVecEnv(fns, info=info, inline=num_envs > 1 if inline is None else inline)

