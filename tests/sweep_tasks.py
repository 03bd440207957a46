"""Tasks for the sweep engine's tests: importable by a Dask worker started from the
repository's root (``tests`` is a package there)."""

import time


def slow_square(x: int) -> int:
    """x^2 after a tenth of a second (long enough to kill a worker mid-sweep); 13 raises."""
    if x == 13:
        raise ValueError("thirteen is refused")
    time.sleep(0.1)
    return x * x


def environment_variable(name: str):
    """The worker's value of the environment variable ``name`` (None if unset)."""
    import os
    return os.environ.get(name)


def distributed_log_level(_=None) -> int:
    """The level of the worker's ``distributed`` logger (what Dask's logs need to show)."""
    import logging
    return logging.getLogger("distributed").getEffectiveLevel()
