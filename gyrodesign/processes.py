"""Child processes that keep to one core each.

OpenBLAS starts a thread per core in every process: two workers on two cores would run four
threads (the quick report 137 -> 130 s of work with one each), and the OCPs' interval maps
(``optimal/nlp.py``) would leave no core free.  A process spawned inside ``one_thread_each``
starts with one BLAS thread and one interval-map thread, unless the caller set a limit.
"""

from __future__ import annotations

import contextlib
import os

__all__ = ["THREAD_LIMITS", "environment", "one_thread_each"]

THREAD_LIMITS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                 "GYRODESIGN_THREADS")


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


def one_thread_each():
    """Processes spawned inside start with one thread each (module doc), unless the caller
    set a limit; the parent's environment is restored after."""
    return environment({k: os.environ.get(k, "1") for k in THREAD_LIMITS})
