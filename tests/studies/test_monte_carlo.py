"""Monte-Carlo validation over a box (issue 20, item 5): the samples reproduce from the seed,
the outcome does not depend on the number of worker processes, and what is counted is what
the runs did (each sample's vehicle re-simulated alone)."""

import numpy as np
import pytest

from gyrodesign.errors import ParameterError
from gyrodesign.robust.uncertainty import Uncertainty, parse_uncertain
from gyrodesign.simulation import RiderGains, simulate, standstill_recovery
from gyrodesign.stabilisers.active import active_vehicle, named_schedule
from gyrodesign.studies.monte_carlo import box_samples, run_monte_carlo
from gyrodesign.studies.outputs import netcdf_bytes
from gyrodesign.sweeps import Engine


@pytest.mark.parametrize("sampler", ["sobol", "latin_hypercube"])
def test_samples_fill_the_box_and_reproduce_from_the_seed(sampler):
    a, b = box_samples(3, 64, sampler, 7), box_samples(3, 64, sampler, 7)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (64, 3) and a.min() >= 0 and a.max() <= 1
    assert not np.array_equal(a, box_samples(3, 64, sampler, 8))
    # every one of 8 strata of each coordinate holds 8 of the 64 points (both designs are
    # balanced in one dimension)
    for column in a.T:
        assert np.all(np.bincount((column * 8).astype(int), minlength=8) == 8)


def test_a_bad_sampler_is_refused():
    with pytest.raises(ParameterError, match="sampler = 'halton'"):
        box_samples(2, 4, "halton", 0)


@pytest.fixture(scope="module")
def setting(paper_like):
    """Standstill recovery from 1 deg with the rotor's spin anywhere from 1000 to 30000 rpm:
    the swing reaches its stop for some samples and not for others."""
    bike = active_vehicle(paper_like)
    box = Uncertainty((parse_uncertain("gyroscope.spin_speed_rpm=1000:30000", bike),
                       parse_uncertain("rear_tyre.cornering_stiffness=-20%:+20%", bike)))
    return bike, named_schedule(bike, "dense"), box, standstill_recovery(0.0, 1.0, 3.0), \
        RiderGains(0.0, 0.0, float("nan"))


def test_the_outcome_does_not_depend_on_the_workers(setting):
    bike, schedule, box, man, rider = setting
    here, two = (run_monte_carlo(bike, schedule, box, man, rider, samples=6,
                                 engine=Engine(n), samples_per_second=50) for n in (0, 2))
    assert here.rows == two.rows and not two.failures
    assert [r["sample"] for r in two.rows] == list(range(6))
    assert netcdf_bytes(here.to_dataset()) == netcdf_bytes(two.to_dataset())


def test_each_row_is_what_its_vehicle_does_alone(setting):
    bike, schedule, box, man, rider = setting
    mc = run_monte_carlo(bike, schedule, box, man, rider, samples=8, samples_per_second=50)
    assert {r["stop"] for r in mc.rows} == {"completed", "swing_stop"}
    points = box_samples(2, 8, "sobol", 0)
    for row, rho in zip(mc.rows, points):
        alone = simulate(box.vehicle_at(bike, rho), man, rider, schedule, samples_per_second=50)
        assert row["stop"] == alone.stop.value
        assert row["peak_swing_deg"] == pytest.approx(np.degrees(alone.peak("swing")), rel=1e-12)
        assert row["gyroscope.spin_speed_rpm"] == pytest.approx(box.parameters[0].at(rho[0]))
    rates = {o: mc.rate(o) for o in ("fell", "swing_stop", "not_completed")}
    assert rates["not_completed"] == pytest.approx(
        np.mean([r["stop"] != "completed" for r in mc.rows]))
    assert rates["fell"] + rates["swing_stop"] <= rates["not_completed"] + 1e-12
    summary = mc.summary()
    assert rates["swing_stop"] == sum(r["stop"] == "swing_stop" for r in mc.rows) / 8
    assert summary["samples"] == 8 and summary["peak_swing_deg_percentiles"]["100"] == \
        pytest.approx(max(r["peak_swing_deg"] for r in mc.rows))
