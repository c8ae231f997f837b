"""A batch of the dm_control tasks, stepped on every core.

Two backends:

* ``"threads"``: the environments live in this process and a thread pool steps them,
  one share per thread. An agent step's Python (the action's check, the observation,
  the reward; 55-80 us) holds the GIL, its compiled command and substeps (the
  milliseconds of physics: ``auv_ramp_run``, or MuJoCo's ``mj_step`` for low-level
  actions) release it, so the threads' physics runs in parallel with no pickling and
  no process round trip. Chosen by default when the compiled path runs.
* ``"processes"``: worker processes, each stepping its share in turn, the observations
  coming back pickled through a pipe. For the Python reference
  (``task_kwargs={"compiled": False}``, or no compiler), which holds the GIL
  throughout.

For Gymnasium, the registered ids work with Gymnasium's own vectorization::

    import gymnasium, auv_mj.envs.gym_env  # noqa: F401
    vec = gymnasium.make_vec("auv_mj/HoldAttitude-v0", num_envs=4,
                             vectorization_mode="async")

>>> from auv_mj.envs.batch import BatchEnvironment
>>> with BatchEnvironment("hold_attitude", 4, seeds=range(4)) as batch:  # doctest: +SKIP
...     steps = batch.reset()                  # one dm_env.TimeStep per environment
...     steps = batch.step(actions)            # actions: (4, action_dim)

An environment whose episode ended is reset on its next step (dm_control's rule). The
environments' results are those of each stepped alone, to the bit, whatever the
backend and the number of workers (``tests/test_batch.py``).
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from typing import NoReturn

import numpy as np

__all__ = ["BACKENDS", "BatchEnvironment", "ThreadShares", "WorkerLost", "default_backend",
           "shares"]

BACKENDS = ("threads", "processes")


def default_backend(task_kwargs: dict | None = None) -> str:
    """``"threads"`` when the environments' physics runs compiled with the GIL released
    (the compiled library loads, its C hook dispatcher is the one in use, and
    ``task_kwargs`` does not ask for the Python reference); else ``"processes"``."""
    from auv_mj.plant import hooks, native

    if (task_kwargs or {}).get("compiled") is False or native.disabled():
        return "processes"
    if hooks.dispatcher_wanted() == "python" or native.unavailable_reason() is not None:
        return "processes"
    return "threads"


def shares(n: int, workers: int) -> list[slice]:
    """``n`` items in ``workers`` contiguous shares, as even as it goes."""
    bounds = np.linspace(0, n, workers + 1).round().astype(int)
    return [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]


class ThreadShares:
    """``fn(i)`` for ``i`` in ``range(n)`` on a thread pool: each of ``workers`` threads
    takes its contiguous share (:func:`shares`) in order; the results come back in
    order. For work that releases the GIL (the compiled physics)."""

    def __init__(self, n: int, workers: int, name: str = "auv_mj"):
        self.slices = shares(n, workers)
        self._pool = ThreadPoolExecutor(len(self.slices), thread_name_prefix=name)

    def map(self, fn) -> list:
        parts = self._pool.map(lambda sl: [fn(i) for i in range(sl.start, sl.stop)],
                               self.slices)
        return [r for part in parts for r in part]

    def close(self) -> None:
        self._pool.shutdown(wait=True)


class WorkerLost(RuntimeError):
    """A worker process of a :class:`BatchEnvironment` ended (killed, crashed): its
    environments are gone, and the batch refuses every later call."""


def _worker(conn, task_name: str, kwargs_list: list[dict], environment_kwargs) -> None:
    from auv_mj import envs

    try:
        batch = [envs.load(task_name, task_kwargs=k, environment_kwargs=environment_kwargs)
                 for k in kwargs_list]
    except Exception as exc:  # reported to the caller, which raises it
        _reply(conn, ("error", exc))
        conn.close()
        return
    _reply(conn, ("ok", None))
    try:
        while True:
            cmd, payload = conn.recv()
            if cmd == "close":
                break
            try:
                if cmd == "reset":
                    reply = ("ok", [e.reset() for e in batch])
                elif cmd == "step":
                    reply = ("ok", [e.step(a) for e, a in zip(batch, payload)])
                else:  # "specs"
                    reply = ("ok", (batch[0].action_spec(), batch[0].observation_spec()))
            except Exception as exc:  # the environment's error, raised in the caller
                reply = ("error", exc)
            _reply(conn, reply)
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        for e in batch:
            e.close()
        conn.close()


def _reply(conn, reply: tuple) -> None:
    try:
        conn.send(reply)
    except Exception as exc:  # an exception that does not pickle: its text instead
        if reply[0] != "error":
            raise
        conn.send(("error", RuntimeError(f"{type(reply[1]).__name__}: {reply[1]}"
                                         f" (in an environment worker; {exc})")))


class BatchEnvironment:
    """``n`` environments of one task, stepped together across worker processes.

    Args:
        task_name: one of :data:`auv_mj.envs.ALL_TASKS`.
        n: number of environments.
        seeds: one task seed per environment (``task_kwargs['random']``); 0..n-1 if None.
        task_kwargs: the other task arguments, shared (``action_mode``, ...).
        environment_kwargs: as :func:`auv_mj.envs.load`.
        workers: threads or worker processes (default: the cores, at most ``n``).
        backend: ``"threads"``, ``"processes"`` or None (:func:`default_backend`).
    """

    def __init__(self, task_name: str, n: int, *, seeds: Iterable[int] | None = None,
                 task_kwargs: dict | None = None, environment_kwargs: dict | None = None,
                 workers: int | None = None, backend: str | None = None):
        from auv_mj import envs
        from auv_mj.run.batch import default_workers

        if n < 1:
            raise ValueError(f"n = {n!r}: expected at least 1")
        seeds = list(range(n)) if seeds is None else list(seeds)
        if len(seeds) != n:
            raise ValueError(f"{len(seeds)} seeds for {n} environments")
        kwargs = [dict(task_kwargs or {}, random=s) for s in seeds]
        self.n = n
        self.workers = min(n, workers or default_workers())
        self._slices = shares(n, self.workers)  # environments per worker
        self.backend = default_backend(task_kwargs) if backend is None else backend
        if self.backend not in BACKENDS:
            raise ValueError(f"backend = {backend!r}: expected one of {', '.join(BACKENDS)}")
        self._conns, self._procs = [], []
        self._envs: list = []
        self._threads: ThreadShares | None = None
        self._lost: str | None = None
        if self.backend == "threads":
            try:
                self._envs = [envs.load(task_name, task_kwargs=k,
                                        environment_kwargs=environment_kwargs)
                              for k in kwargs]
            except BaseException:
                self.close()
                raise
            self._threads = ThreadShares(n, self.workers, "auv_mj-env")
            return
        ctx = mp.get_context("spawn")
        for sl in self._slices:
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker, daemon=True,
                               args=(child, task_name, kwargs[sl], environment_kwargs))
            proc.start()
            child.close()
            self._conns.append(parent)
            self._procs.append(proc)
        try:
            for i in range(len(self._conns)):
                self._recv(i)  # each worker's environments built, or its error
        except BaseException:
            self.close()
            raise

    def _all(self, cmd: str, actions: np.ndarray | None = None) -> list:
        """``reset`` or ``step`` (with ``actions``, one row per environment) of every
        environment: their ``TimeStep``\\ s, in order."""
        if self._threads is not None:
            envs = self._envs
            if cmd == "reset":
                return self._threads.map(lambda i: envs[i].reset())
            return self._threads.map(lambda i: envs[i].step(actions[i]))
        for i, sl in enumerate(self._slices):
            self._send(i, (cmd, None if actions is None else actions[sl]))
        out, error = [], None
        for i in range(len(self._conns)):
            try:
                out.extend(self._recv(i))
            except WorkerLost:
                raise
            except Exception as exc:  # the others' replies are read first, in step
                error = error or exc
        if error is not None:
            raise error
        return out

    def _send(self, i: int, message: tuple) -> None:
        if self._lost:
            raise WorkerLost(self._lost)
        try:
            self._conns[i].send(message)
        except (ConnectionError, EOFError, OSError):
            self._worker_lost(i)

    def _recv(self, i: int):
        if self._lost:
            raise WorkerLost(self._lost)
        try:
            status, value = self._conns[i].recv()
        except (ConnectionError, EOFError, OSError):
            self._worker_lost(i)
        if status == "error":
            raise value
        return value

    def _worker_lost(self, i: int) -> NoReturn:
        proc, sl = self._procs[i], self._slices[i]
        proc.join(timeout=1.0)
        self._lost = (f"environment worker {i} (pid {proc.pid}) ended, exit code"
                      f" {proc.exitcode}: environments {sl.start}..{sl.stop - 1} of"
                      f" {self.n} are lost; make a new BatchEnvironment")
        raise WorkerLost(self._lost)

    @property
    def environments(self) -> list:
        """The environments, with the ``"threads"`` backend (empty with processes, whose
        environments live in the workers)."""
        return list(self._envs)

    def specs(self):
        """(action spec, observation spec) of one environment (all are alike)."""
        if self._envs:
            return self._envs[0].action_spec(), self._envs[0].observation_spec()
        self._send(0, ("specs", None))
        return self._recv(0)

    def reset(self) -> list:
        """Reset every environment: their first ``TimeStep``\\ s, in order."""
        return self._all("reset")

    def step(self, actions) -> list:
        """Step every environment with its row of ``actions`` ((n, action_dim))."""
        actions = np.asarray(actions, dtype=float)
        if actions.shape[0] != self.n:
            raise ValueError(f"actions for {actions.shape[0]} environments, expected {self.n}")
        return self._all("step", actions)

    def close(self) -> None:
        """Stop the workers and close the environments."""
        if self._threads is not None:
            self._threads.close()
            self._threads = None
        for e in self._envs:
            e.close()
        self._envs = []
        for conn in self._conns:
            try:
                conn.send(("close", None))
            except (BrokenPipeError, OSError):
                pass
        for proc in self._procs:
            proc.join(timeout=10)
            if proc.is_alive():
                proc.terminate()
        self._conns, self._procs = [], []

    def __enter__(self) -> BatchEnvironment:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
