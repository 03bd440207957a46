"""The compiled path (``simulate(..., compiled=True)``: CVODES and the outputs both on C code
compiled from the same SX graphs) gives the interpreted path's run: the same states and the
same outputs, passive and active.  Skipped, with the reason, where no C compiler exists."""

import shutil

import numpy as np
import pytest

import gyrodesign as gd
from gyrodesign.simulation import cornering, simulate, standstill_recovery, tune_rider
from gyrodesign.simulation.rider import RiderGains

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None,
                                reason="no C compiler for CasADi's jit")


def _same(a, b):
    assert a.stop is b.stop and np.array_equal(a.time, b.time)
    for table in ("states", "inputs", "outputs"):
        for key, x in getattr(a, table).items():
            y = getattr(b, table)[key]
            scale = 1.0 + np.max(np.abs(x))
            assert np.max(np.abs(x - y)) <= 1e-9 * scale, (table, key)


@pytest.mark.slow
def test_a_compiled_passive_cornering_run_is_the_interpreted_one():
    bike = gd.with_stabiliser(gd.load_vehicle("reference"), "passive")
    manoeuvre, rider = cornering(15.0, 30.0, 3.0), tune_rider(bike, 15.0)
    _same(simulate(bike, manoeuvre, rider), simulate(bike, manoeuvre, rider, compiled=True))


@pytest.mark.slow
def test_a_compiled_active_recovery_is_the_interpreted_one():
    bike = gd.with_stabiliser(gd.load_vehicle("reference"), "active")
    schedule = gd.table2_schedule(bike)
    manoeuvre = standstill_recovery(0.5, 2.0, 2.0)
    hands_off = RiderGains(0.0, 0.0, float("nan"))
    _same(simulate(bike, manoeuvre, hands_off, schedule),
          simulate(bike, manoeuvre, hands_off, schedule, compiled=True))
