"""The compiled path (CVODES and the outputs both on C code compiled from the same SX graphs,
``native``) gives the interpreted path's run to the last bit: the same states, inputs and
outputs, passive and active; the default call finds a configuration's compiled code in the
cache, and ``compiled=True`` without a way to compile is refused.  Skipped, with the reason,
where no C compiler exists."""

import numpy as np
import pytest

import gyrodesign as gd
from gyrodesign import native
from gyrodesign.errors import ParameterError
from gyrodesign.simulation import cornering, simulate, standstill_recovery, tune_rider
from gyrodesign.simulation.integrate import forget_compiled
from gyrodesign.simulation.rider import RiderGains

needs_compiler = pytest.mark.skipif(native.compiler() is None, reason="no C compiler")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A cache of its own; the working folder is left as it was (CasADi writes an
    integrator's DAE source there: ``native._remove_working_copies``)."""
    (tmp_path / "work").mkdir()
    monkeypatch.chdir(tmp_path / "work")
    monkeypatch.setenv(native.CACHE_VARIABLE, str(tmp_path / "cache"))
    monkeypatch.setenv(native.MODE_VARIABLE, "auto")
    forget_compiled()
    yield tmp_path / "cache"
    forget_compiled()
    assert not list((tmp_path / "work").iterdir())


def _same(a, b):
    assert a.stop is b.stop and np.array_equal(a.time, b.time)
    for table in ("states", "inputs", "outputs"):
        for key, x in getattr(a, table).items():
            assert np.array_equal(x, getattr(b, table)[key]), (table, key)


@needs_compiler
@pytest.mark.slow
def test_a_compiled_passive_cornering_run_is_the_interpreted_one(cache):
    bike = gd.with_stabiliser(gd.load_vehicle("reference"), "passive")
    manoeuvre, rider = cornering(15.0, 30.0, 3.0), tune_rider(bike, 15.0)
    interpreted = simulate(bike, manoeuvre, rider, compiled=False)
    _same(interpreted, simulate(bike, manoeuvre, rider, compiled=True))
    forget_compiled()                  # as a new process: the default call loads the cache
    saved = sorted(cache.rglob("*"))
    loads = native._load.cache_info().hits + native._load.cache_info().misses
    run = simulate(bike, manoeuvre, rider)
    # its integrator and its outputs, from the cache; nothing built
    assert native._load.cache_info().hits + native._load.cache_info().misses == loads + 2
    assert sorted(cache.rglob("*")) == saved
    _same(interpreted, run)


@needs_compiler
@pytest.mark.slow
def test_a_compiled_active_recovery_is_the_interpreted_one(cache):
    bike = gd.with_stabiliser(gd.load_vehicle("reference"), "active")
    schedule = gd.table2_schedule(bike)
    manoeuvre = standstill_recovery(0.5, 2.0, 2.0)
    hands_off = RiderGains(0.0, 0.0, float("nan"))
    _same(simulate(bike, manoeuvre, hands_off, schedule, compiled=False),
          simulate(bike, manoeuvre, hands_off, schedule, compiled=True))


def test_compiled_true_without_a_way_to_compile_is_refused(monkeypatch):
    monkeypatch.setenv(native.MODE_VARIABLE, "never")
    forget_compiled()
    bike = gd.with_stabiliser(gd.load_vehicle("reference"), "passive")
    with pytest.raises(ParameterError, match="compiled=True: no C compiler, "
                                             "GYRODESIGN_COMPILE=never"):
        simulate(bike, cornering(15.0, 10.0, 0.2), tune_rider(bike, 15.0), compiled=True)
