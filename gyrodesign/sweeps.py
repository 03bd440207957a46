"""One sweep engine on ``dask.distributed`` (issue 21).

A sweep is a list of independent tasks (a design map's rows, a Monte-Carlo study's chunks of
samples) and one function applied to each.  Where it runs is the ``Engine``'s business:

- by default a ``LocalCluster`` of worker processes, one per core, each with one BLAS thread
  (``processes.one_thread_each``), started and stopped by the command, with Dask's dashboard
  only when asked (``dashboard``, ``GYRODESIGN_DASHBOARD=1``, ``study run --dashboard``): its
  web server took 0.7-0.9 s of each cluster's start, 5 % of a 15 s design map;
- ``scheduler = "tcp://HOST:PORT"`` (or the environment variable ``GYRODESIGN_SCHEDULER``): an
  existing cluster, e.g. one started by ``dask-jobqueue`` on Slurm;
- ``workers = 0``, or inside a daemonic process (a report worker, which may not have
  children): in this process, one task after the other.

A task carries plain data (vehicles as dataclasses, settings), never a CasADi object: each
worker builds its model once per configuration and keeps it (``model.vehicle_model`` caches
it by structure).  The results come back in task order whatever order the tasks finish in, so
the data written from them does not depend on the number of workers.  A task that raises is
recorded with the task it was and its error (``TaskFailure``); the others complete.  A worker
that dies mid-sweep loses nothing: the scheduler runs its tasks again elsewhere (a task whose
workers die three times is a failure, ``KilledWorker``).  Interrupting the command closes the
local cluster (the ``with`` blocks) and cancels what is left.
"""

from __future__ import annotations

import contextlib
import contextvars
import logging
import multiprocessing
import os
import signal
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass

from .errors import ParameterError
from .processes import environment_restored, one_thread_each
from .validate import shown

__all__ = ["DASHBOARD_VARIABLE", "SCHEDULER_VARIABLE", "Engine", "Sweep", "TaskFailure", "Tasks",
           "recorded", "run_sweep"]

SCHEDULER_VARIABLE = "GYRODESIGN_SCHEDULER"
DASHBOARD_VARIABLE = "GYRODESIGN_DASHBOARD"     # "1": local clusters start Dask's dashboard
MAX_WORKERS = 64


# Dask's address schemes; a host and a port (1-65535) after those that need one
_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")


def _check_address(address) -> None:
    """A Dask scheduler address, e.g. tcp://HOST:8786, or one line why not (a malformed one
    failed inside Dask, as an internal error)."""
    from urllib.parse import urlsplit

    usage = "must be a Dask scheduler address such as tcp://HOST:8786"
    if not isinstance(address, str) or "://" not in address:
        raise ParameterError(f"scheduler = {shown(address)}: {usage}")
    parts = urlsplit(address.strip())
    if parts.scheme not in _SCHEMES:
        raise ParameterError(f"scheduler = {shown(address)}: unknown scheme "
                             f"{shown(parts.scheme)} (allowed: {', '.join(_SCHEMES)}); {usage}")
    if parts.scheme == "inproc":
        return
    try:
        port = parts.port
    except ValueError:
        port = -1
    if not parts.hostname or port is None or not 1 <= port <= 65535:
        raise ParameterError(f"scheduler = {shown(address)}: needs a host and a port from 1 "
                             f"to 65535; {usage}")


def _dashboard() -> bool:
    value = os.environ.get(DASHBOARD_VARIABLE, "").strip()
    if value not in ("", "0", "1"):
        raise ParameterError(f"${DASHBOARD_VARIABLE} = {shown(value)}: must be 1 (a local "
                             "cluster starts Dask's dashboard) or 0")
    return value == "1"


@dataclass(frozen=True)
class Engine:
    """Where a sweep runs (module doc): ``workers`` local processes (None: one per core; 0:
    in this process), or the cluster at ``scheduler``; ``dashboard``: a local cluster starts
    Dask's dashboard (its address in the progress text)."""

    workers: int | None = None
    scheduler: str | None = None
    dashboard: bool = False

    def __post_init__(self):
        if self.workers is not None and (isinstance(self.workers, bool) or
                                         not isinstance(self.workers, int) or
                                         not 0 <= self.workers <= MAX_WORKERS):
            raise ParameterError(f"workers = {self.workers!r}: must be a whole number from 0 "
                                 f"(in this process) to {MAX_WORKERS} (local processes)")
        if self.scheduler is not None:
            _check_address(self.scheduler)

    @classmethod
    def of(cls, workers: int | None = None, scheduler: str | None = None, *,
           default_workers: int | None = None) -> "Engine":
        """The engine a command asks for: the cluster at ``scheduler``, else ``workers``
        local processes (the two together are refused: a cluster's workers are its own),
        else the cluster at ``$GYRODESIGN_SCHEDULER``, else ``default_workers`` (a study's
        ``settings.workers``); a local cluster with a dashboard if ``$GYRODESIGN_DASHBOARD``
        is 1."""
        if workers is not None and scheduler:
            raise ParameterError(f"workers = {workers} with scheduler = {shown(scheduler)}: "
                                 "a cluster's workers are its own; give one or the other")
        dashboard = _dashboard()
        if scheduler or workers is not None:
            return cls(workers, scheduler or None, dashboard)
        variable = os.environ.get(SCHEDULER_VARIABLE, "").strip()
        if not variable:
            return cls(default_workers, None, dashboard)
        try:
            return cls(None, variable, dashboard)
        except ParameterError as exc:
            raise ParameterError(f"${SCHEDULER_VARIABLE}: {exc}") from None

    @property
    def in_process(self) -> bool:
        return self.scheduler is None and (
            self.workers == 0 or multiprocessing.current_process().daemon)

    def text(self) -> str:
        if self.scheduler:
            return f"the cluster at {self.scheduler}"
        if self.in_process:
            return "this process"
        n = self.workers or os.cpu_count() or 1
        return f"{n} local worker process{'es' if n > 1 else ''}"


@dataclass(frozen=True)
class TaskFailure:
    """A task that raised: its place in the sweep, what it was, and the error (one line)."""

    index: int
    task: str
    error: str

    def text(self) -> str:
        return f"{self.task}: {self.error}"


@dataclass(frozen=True)
class Sweep:
    """The results in task order (None where a task failed), the failures, where it ran, how
    long it took, and what its tasks were called."""

    values: tuple
    failures: tuple[TaskFailure, ...]
    engine: str
    seconds: float
    name: str = "task"

    @property
    def ok(self) -> bool:
        return not self.failures

    def text(self) -> str:
        """How it was computed, for a result's account: "64 chunks on 2 local worker
        processes in 4.1 s"."""
        n = len(self.values)
        failed = f" ({len(self.failures)} failed)" if self.failures else ""
        return (f"{n} {self.name}{'' if n == 1 else 's'}{failed} on {self.engine} in "
                f"{self.seconds:.1f} s")


_RECORDED: contextvars.ContextVar[list | None] = contextvars.ContextVar("gyrodesign_sweeps",
                                                                       default=None)


@contextlib.contextmanager
def recorded():
    """The list of every ``Sweep`` that ``run_sweep`` completes inside, in order: a study's
    summary says where and how long its sweeps ran (the data files do not: they are the same
    whatever the engine)."""
    token = _RECORDED.set([])
    try:
        yield _RECORDED.get()
    finally:
        _RECORDED.reset(token)


def _completed(sweep: Sweep) -> Sweep:
    listed = _RECORDED.get()
    if listed is not None:
        listed.append(sweep)
    return sweep


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


# A local worker computes, and each task is long: no statistical profiler (a stack sample
# every 10 ms) and a slow event-loop tick, which otherwise take the GIL from the task.
_QUIET_WORKERS = {"distributed.worker.profile.enabled": False,
                  "distributed.admin.tick.interval": "1s",
                  "distributed.worker.memory.monitor-interval": "1s"}


@contextlib.contextmanager
def _client(engine: Engine):
    """A Dask client of ``engine``'s cluster; a local one is started and stopped here."""
    import dask
    from dask.distributed import Client, LocalCluster
    from distributed.utils import silence_logging_cmgr

    if engine.scheduler:
        with _connected(engine.scheduler) as client:
            yield client
        return
    n = engine.workers or os.cpu_count() or 1
    # Dask's nannies start every worker with MALLOC_TRIM_THRESHOLD_=65536, so that freed
    # memory goes back to the system at once; our tasks allocate and free many small arrays
    # (CasADi calls, numpy temporaries), and half a design map ran 4-35 % slower so in 11 of
    # 12 alternated pairs of plain processes.  glibc's own threshold, which adapts, is kept.
    spawn = "distributed.nanny.pre-spawn-environ"
    environ = {k: v for k, v in dask.config.get(spawn, {}).items()
               if k != "MALLOC_TRIM_THRESHOLD_"}
    # A worker logs at INFO whatever silence_logs says (it reaches the nanny's logger only):
    # every task that raised printed "distributed.worker - ERROR - Compute Failed" and its
    # traceback, and a heartbeat cut by the cluster's close its own (seen in a bench run),
    # beside the sweep's own report of the failure (TaskFailure).  Dask reads its logging
    # level from the environment when the worker imports it.
    environ["DASK_LOGGING__DISTRIBUTED"] = "critical"
    # LocalCluster's own silence_logs ends inside its close, before its event loop stops: a
    # connection to a killed worker that closes after that logs its traceback at INFO (seen
    # on a report stopped by SIGTERM).  This silence outlasts the loop.
    with environment_restored(), one_thread_each(), \
            dask.config.set({**_QUIET_WORKERS, spawn: environ}), \
            silence_logging_cmgr(logging.ERROR), \
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                         dashboard_address=":0" if engine.dashboard else None,
                         silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        try:
            yield client
        except BaseException:
            _kill_workers(cluster)    # stopped: no waiting for busy workers to finish
            raise


CONNECT_S = 20.0     # s a scheduler has to answer


def _connected(address: str):
    """A Client of the scheduler at ``address``, or one line why not within CONNECT_S.
    Dask's own connect waits without end for the handshake of whatever listens at the port
    (seen: a port that accepts and never answers), so it runs on a thread of its own, and
    a port where nothing listens is refused at once."""
    import socket
    import threading
    from urllib.parse import urlsplit

    from dask.distributed import Client

    where = f"scheduler {address} (--scheduler or ${SCHEDULER_VARIABLE})"
    parts = urlsplit(address)
    if parts.scheme == "tcp":
        try:
            socket.create_connection((parts.hostname, parts.port), timeout=CONNECT_S).close()
        except OSError as exc:
            raise ParameterError(f"{where}: no Dask scheduler answers there "
                                 f"({exc.strerror or exc})") from None
    outcome = {}

    def connect():
        try:
            outcome["client"] = Client(address, timeout=f"{CONNECT_S:g}s")
        except Exception as exc:          # reported below, in one line
            outcome["error"] = exc
    thread = threading.Thread(target=connect, name="gyrodesign-connect", daemon=True)
    thread.start()
    thread.join(CONNECT_S + 5.0)
    if "client" in outcome:
        return outcome["client"]
    why = (_one_line(outcome["error"]) if "error" in outcome
           else f"no answer within {CONNECT_S:g} s")
    raise ParameterError(f"{where}: no Dask scheduler answers there ({why})")


def _kill_workers(cluster) -> None:
    """SIGKILL every worker process of a local cluster (a graceful close waits up to 5 s for
    a busy one); the cluster's close then finds them gone."""
    for nanny in list(getattr(cluster, "workers", {}).values()):
        with contextlib.suppress(Exception):    # a worker already gone, or no process
            os.kill(nanny.process.process.pid, signal.SIGKILL)


class Tasks(Sequence):
    """``count`` tasks, the i-th built by ``build(i)`` when asked for, as a sweep comes to it:
    on workers the first tasks run while the next are built.  A design map's 1600 vehicles
    took 1.3 s to build in the command's process before any worker had begun, a tenth of the
    whole map on one worker."""

    def __init__(self, count: int, build):
        self._count, self._build = count, build

    def __len__(self) -> int:
        return self._count

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self._count))]
        if not -self._count <= i < self._count:
            raise IndexError(f"task {i} of {self._count}")
        return self._build(i % self._count)


def _progress_text(name: str, done: int, total: int, start: float, dashboard: str) -> str:
    elapsed = time.perf_counter() - start
    rate = done / elapsed if elapsed > 0 else 0.0
    left = f", about {(total - done) / rate:.0f} s left" if rate > 0 and done < total else ""
    return (f"{done} of {total} {name}s done ({rate:.2g}/s{left})"
            + (f"; dashboard {dashboard}" if dashboard else ""))


def run_sweep(fn, tasks, *, engine: Engine | None = None, describe=None, name: str = "task",
              progress=lambda text: None, on_result=lambda index, value: None,
              fail_fast: bool = False) -> Sweep:
    """``fn(task)`` for every task on ``engine`` (module doc), the earlier tasks first;
    ``describe(index)`` names a task in its failure (default: its number), ``progress(text)``
    after each one done, ``on_result(index, value)`` with each result as it comes.  With
    ``fail_fast`` the first task that raises stops the sweep and its exception propagates."""
    tasks = tasks if isinstance(tasks, Sequence) else list(tasks)   # a Tasks stays lazy
    engine = Engine.of() if engine is None else engine
    describe = describe or (lambda i: f"{name} {i + 1}")
    values, failures, start = [None] * len(tasks), [], time.perf_counter()

    def finished(i, value, error, done, since, dashboard=""):
        if error is not None:
            if fail_fast:
                raise error
            failures.append(TaskFailure(i, describe(i), _one_line(error)))
        else:
            values[i] = value
            on_result(i, value)
        progress(_progress_text(name, done, len(tasks), since, dashboard))
    if engine.in_process:
        for i, task in enumerate(tasks):
            try:
                value, error = fn(task), None
            except Exception as exc:          # the sweep goes on; the failure is reported
                value, error = None, exc
            finished(i, value, error, i + 1, start)
        return _completed(Sweep(tuple(values), tuple(failures), engine.text(),
                                time.perf_counter() - start, name))
    from dask.distributed import as_completed

    token = uuid.uuid4().hex[:12]
    with _client(engine) as client:
        dashboard = client.dashboard_link if engine.dashboard and not engine.scheduler else ""
        # one submission each, so that the earlier tasks have the higher priority
        futures = [client.submit(fn, task, key=f"{name}-{token}-{i}", pure=False,
                                 priority=len(tasks) - i) for i, task in enumerate(tasks)]
        where, submitted = {f.key: i for i, f in enumerate(futures)}, time.perf_counter()
        try:
            for done, future in enumerate(as_completed(futures), 1):
                error = future.exception() if future.status == "error" else None
                finished(where[future.key], None if error else future.result(), error, done,
                         submitted, dashboard)
        finally:
            client.cancel(futures)
    failures.sort(key=lambda f: f.index)
    return _completed(Sweep(tuple(values), tuple(failures), engine.text(),
                            time.perf_counter() - start, name))
