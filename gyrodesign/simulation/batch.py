"""Many vehicles through one manoeuvre, each run summed up: the task of a Monte-Carlo sweep
(``studies/monte_carlo.py``).

It lives here, below the studies, because a sweep's worker imports the module of its task
function: ``gyrodesign.studies`` brings matplotlib and scipy.stats with it (2.3 s of a
worker's start, paid by every worker at once), this module only the simulator (0.4 s).
"""

from __future__ import annotations

import numpy as np

from .integrate import simulate

__all__ = ["run_samples", "run_summary"]


def run_summary(vehicle, manoeuvre, rider, schedule, rate: int) -> dict:
    """One run of ``manoeuvre`` at ``rate`` samples per second: why it stopped, the peak roll,
    swing angle (NaN without a swing) and swing torque, and when it ended."""
    run = simulate(vehicle, manoeuvre, rider, schedule, samples_per_second=rate)
    return {"stop": run.stop.value, "stopped_by": run.stopped_by,
            "peak_roll_deg": float(np.degrees(run.peak("roll"))),
            "peak_swing_deg": float(np.degrees(run.peak("swing"))) if "swing" in run.states
            else float("nan"),
            "peak_swing_torque_N_m": run.peak("swing_torque"),
            "end_time_s": float(run.time[-1])}


def run_samples(task) -> list[dict]:
    """A worker's task: the samples ``(index, values, vehicle)`` of one chunk, run in turn,
    each row the sample's index, its values and ``run_summary``."""
    samples, manoeuvre, rider, schedule, rate = task
    return [{"sample": index, **values, **run_summary(vehicle, manoeuvre, rider, schedule, rate)}
            for index, values, vehicle in samples]
