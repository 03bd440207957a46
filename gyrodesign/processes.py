"""Child processes that keep to one core each, and the threads a process may use.

OpenBLAS starts a thread per core in every process: two workers on two cores would run four
threads (the quick report 137 -> 130 s of work with one each), and the OCPs' interval maps
(``optimal/nlp.py``) would leave no core free.  A process spawned inside ``one_thread_each``
starts with one BLAS thread and one interval-map thread, unless the caller set a limit.
"""

from __future__ import annotations

import contextlib
import os
import pickle

from .errors import ParameterError

__all__ = ["THREADS_VARIABLE", "THREAD_LIMITS", "call_pickled", "environment",
           "environment_restored", "free_threads", "one_thread_each"]

THREADS_VARIABLE = "GYRODESIGN_THREADS"

THREAD_LIMITS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                 THREADS_VARIABLE)


@contextlib.contextmanager
def environment(values: dict[str, str]):
    """The environment variables ``values`` set inside (for this process and those it
    spawns); the earlier environment is restored after."""
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@contextlib.contextmanager
def environment_restored():
    """Whatever is set, changed or removed in this process's environment inside is undone
    after.  Dask's nannies write their workers' variables into the environment of the process
    that starts them (PYTHONHASHSEED, DASK_LOGGING__DISTRIBUTED, __DASK_PARENT_PID): without
    this a command, or a notebook, kept them after its sweep, and its later children (a
    cluster of the user's own, whose logs were then silenced) inherited them."""
    saved = dict(os.environ)
    try:
        yield
    finally:
        for k in set(os.environ) - set(saved):
            del os.environ[k]
        os.environ.update({k: v for k, v in saved.items() if os.environ.get(k) != v})


def one_thread_each():
    """Processes spawned inside start with one thread each (module doc), unless the caller
    set a limit; the parent's environment is restored after."""
    return environment({k: os.environ.get(k, "1") for k in THREAD_LIMITS})


def free_threads(most: int = 2) -> int:
    """Threads for work that runs side by side in this process (the OCPs' interval maps, the
    LMI problems of a certificate over a box, the eigenvalues of a stack): ``GYRODESIGN_THREADS``
    if set (the sweep engine's and the report's workers set 1), else the cores free now -- the
    cores less the one-minute load average beyond our own process -- at most ``most``.
    Measured on 2 cores, the standstill OCP at 200 intervals (warm, best of 3): two threads
    1.80 s against one 2.30 s on an idle machine, but 2.86 s against 2.72 s with the other
    core busy."""
    asked = os.environ.get(THREADS_VARIABLE)
    if asked is not None:
        if not asked.strip().isdigit() or not 1 <= int(asked) <= 64:
            raise ParameterError(f"{THREADS_VARIABLE} = {asked!r}: must be a whole number of "
                                 "threads from 1 to 64")
        return int(asked)
    cores = os.cpu_count() or 1
    others = max(0.0, os.getloadavg()[0] - 1.0) if hasattr(os, "getloadavg") else 0.0
    return max(1, min(most, cores, round(cores - others)))


def call_pickled(payload: bytes):
    """``fn(arg)`` of a cloudpickled ``(fn, arg)``: how a process pool of the standard library,
    which pickles a function by its name, runs a closure (the bench's plain-process side of
    the sweep engine; cloudpickle's output is read by ``pickle`` itself)."""
    fn, arg = pickle.loads(payload)
    return fn(arg)
