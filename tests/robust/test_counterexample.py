"""Counterexamples (issue 20, item 3, for the speed x acceleration region): a certificate that
is not proved says whether the loop is provably unstable somewhere in the region (refuted, with
the constant speed and the eigenvalue) or not.  The counterexample's eigenvalue is checked here
against numpy's eig of the closed loop built afresh, and a certificate file's counterexample is
believed only if it recomputes."""

import dataclasses
import json

import numpy as np
import pytest

from gyrodesign.errors import ParameterError
from gyrodesign.model import linearise, vehicle_model
from gyrodesign.robust.certificate import ScheduleCertificate, certify_schedule
from gyrodesign.robust.counterexample import find_counterexample
from gyrodesign.robust.lyapunov import Verdict
from gyrodesign.robust.region import Region
from gyrodesign.stabilisers.active import active_vehicle, closed_loop, table2_schedule


def _eigenvalues(vehicle, schedule, speed):
    """The closed loop's eigenvalues at ``speed``, a_x = 0, from the linearisation."""
    lin = closed_loop(linearise(vehicle_model(active_vehicle(vehicle)), [speed]), schedule)
    return np.linalg.eigvals(np.linalg.solve(lin.E[0], lin.A[0]))


@pytest.fixture(scope="module")
def as_read(reference):
    """Table 2 on the reference as read: frozen-time unstable from 35 to 74 m/s (Fig. 9's
    study), so no certificate of 20-60 m/s can exist."""
    return reference, table2_schedule(active_vehicle(reference))


def test_an_unstable_loop_is_refuted_at_a_speed_where_it_diverges(as_read):
    vehicle, schedule = as_read
    cert = certify_schedule(vehicle, schedule, Region((20.0, 60.0)), pieces=2)
    assert not cert.proved and cert.verdict is Verdict.REFUTED
    ce = cert.counterexample
    assert 20.0 <= ce.speed <= 60.0 and ce.acceleration == 0.0
    fresh = _eigenvalues(vehicle, schedule, ce.speed)
    assert np.min(np.abs(fresh - ce.eigenvalue)) < 1e-8 * (1 + abs(ce.eigenvalue))
    assert ce.eigenvalue.real == pytest.approx(fresh.real.max(), abs=1e-9)
    assert ce.eigenvalue.real > 0
    # the search maximised it: no speed of a fine grid of the region is worse by much
    worst = max(_eigenvalues(vehicle, schedule, u).real.max() for u in np.linspace(20, 60, 81))
    assert ce.eigenvalue.real >= worst - 1e-6
    assert cert.statement().startswith("refuted: the loop is not stable for")
    assert f"{ce.speed:.6g} m/s" in cert.statement()
    assert cert.summary()["verdict"] == "refuted"


def test_a_proved_region_has_no_counterexample(paper_like):
    schedule = table2_schedule(active_vehicle(paper_like))
    cert = certify_schedule(paper_like, schedule, Region((20.0, 40.0)))
    assert cert.proved and cert.verdict is Verdict.PROVED and cert.counterexample is None


def test_a_loop_that_decays_slower_than_asked_is_refuted_at_that_rate(paper_like):
    """Stable, but not at 10 1/s: the slowest mode decays slower (-10 < Re lambda < 0)."""
    schedule = table2_schedule(active_vehicle(paper_like))
    ce = find_counterexample(paper_like, schedule, Region((20.0, 40.0)), decay=10.0)
    assert ce is not None and -10.0 < ce.eigenvalue.real < 0.0
    assert find_counterexample(paper_like, schedule, Region((20.0, 40.0))) is None


def test_a_region_without_a_constant_speed_gets_no_counterexample(as_read):
    vehicle, schedule = as_read
    region = Region((20.0, 60.0), (-1.0, -0.5))
    assert find_counterexample(vehicle, schedule, region) is None
    cert = certify_schedule(vehicle, schedule, region, pieces=2)
    assert not cert.proved and cert.verdict is Verdict.NOT_PROVED
    assert "no counterexample searched: the region holds no constant speed" in cert.statement()


def test_a_files_counterexample_is_believed_only_if_it_recomputes(as_read, tmp_path):
    vehicle, schedule = as_read
    cert = certify_schedule(vehicle, schedule, Region((20.0, 60.0)), pieces=2)
    path = cert.save(tmp_path / "cert.json")
    again = ScheduleCertificate.load(path)
    assert again.verdict is Verdict.REFUTED and again.counterexample == cert.counterexample
    data = json.loads(path.read_text())
    data["counterexample"]["speed"] = 25.0        # where the loop is stable
    assert _eigenvalues(vehicle, schedule, 25.0).real.max() < 0
    path.write_text(json.dumps(data))
    assert ScheduleCertificate.load(path).verdict is Verdict.NOT_PROVED
    data["counterexample"] = {"speed": "fast"}
    path.write_text(json.dumps(data))
    with pytest.raises(ParameterError, match="counterexample: must hold the numbers"):
        ScheduleCertificate.load(path)
    data["counterexample"] = dataclasses.asdict(cert.counterexample) | {
        "eigenvalue": [float("nan"), 0.0]}
    path.write_text(json.dumps(data))
    with pytest.raises(ParameterError):
        ScheduleCertificate.load(path)
