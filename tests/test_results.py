"""The result protocol (``gyrodesign.results``): every result the public API returns is
immutable, says whether it succeeded with one property ``ok``, and comes back from its file
as it went in; a certificate's proof is checked again on loading, never read."""

import dataclasses
import json
import math

import pytest

import gyrodesign as gd
from gyrodesign.errors import ParameterError
from gyrodesign.optimal import Collocation, standstill_recovery
from gyrodesign.optimal.result import OCPResult
from gyrodesign.results import Result, plain
from gyrodesign.robust.certificate import ScheduleCertificate
from gyrodesign.robust.synthesis import Limits, Synthesis
from gyrodesign.simulation import tune_rider
from gyrodesign.simulation.integrate import SimulationResult

PAPER_LIKE = {"front_tyre.aligning_coefficient": 0.0, "rear_tyre.aligning_coefficient": 0.0}


@pytest.fixture(scope="module")
def results():
    """One of each, as cheap as the library makes them: (result, its domain success word)."""
    bike = gd.load_vehicle("reference")
    paper_like = gd.with_overrides(bike, PAPER_LIKE)
    run = gd.simulate(bike, gd.cornering(speed=15.0, roll_deg=10.0, duration=0.5),
                      tune_rider(bike, 15.0), samples_per_second=40)
    ocp = gd.solve(standstill_recovery(bike, roll=math.radians(5.0)), Collocation(20, 3))
    cert = gd.certify_schedule(paper_like, gd.table2_schedule(paper_like),
                               gd.Region((20.0, 40.0), (-0.5, 0.0)), pieces=1)
    tight = Limits(math.radians(1.0), 5.0, math.radians(5.0))
    failed = gd.synthesise(paper_like, gd.Region((20.0, 40.0)), nodes=2, limits=tight,
                           diagnose=True)
    return {"simulation": (run, "completed"), "ocp": (ocp, "success"),
            "certificate": (cert, "proved"), "synthesis": (failed, "feasible")}


CASES = ["simulation", "ocp", "certificate", "synthesis"]
TYPES = {"simulation": SimulationResult, "ocp": OCPResult, "certificate": ScheduleCertificate,
         "synthesis": Synthesis}


@pytest.mark.parametrize("case", CASES)
def test_a_result_is_immutable_and_has_one_success_property(results, case):
    result, word = results[case]
    assert isinstance(result, Result) and dataclasses.is_dataclass(result)
    assert result.ok is bool(getattr(result, word))
    field = dataclasses.fields(result)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(result, field, None)


@pytest.mark.parametrize("case", CASES)
def test_a_saved_result_loads_back_as_it_was(results, case, tmp_path):
    result, _ = results[case]
    path = result.save(tmp_path / f"{case}.json")
    text = path.read_text()
    json.loads(text)                                  # a JSON file
    back = TYPES[case].load(path)
    assert type(back) is type(result) and back.ok == result.ok
    assert back.to_dict() == result.to_dict()          # floats survive JSON exactly
    assert back.save(tmp_path / "again.json").read_text() == text


def test_the_synthesis_witnesses_load_back_as_syntheses(results, tmp_path):
    failed, _ = results["synthesis"]
    assert not failed.ok and any(w is not None for w in failed.witnesses)   # the diagnosis
    back = Synthesis.load(failed.save(tmp_path / "s.json"))
    assert [w is None or w.ok for w in back.witnesses] == \
        [w is None or w.ok for w in failed.witnesses]
    assert back.verdict == failed.verdict and back.limits == failed.limits


@pytest.mark.parametrize("case", CASES)
def test_a_file_that_is_not_such_a_result_is_one_line_naming_it(results, case, tmp_path):
    path = tmp_path / "other.json"
    path.write_text(json.dumps({"speeds": [1.0]}))
    with pytest.raises(ParameterError, match=str(path)):
        TYPES[case].load(path)
    path.write_text("[1, 2]")
    with pytest.raises(ParameterError, match=str(path)):
        TYPES[case].load(path)


def test_a_loaded_certificate_is_proved_only_if_its_proof_checks_again(results, tmp_path):
    cert, _ = results["certificate"]
    data = cert.to_dict()
    data["P"][0][0][0] *= -1.0                         # one entry of one P: no longer >= I
    path = tmp_path / "forged.json"
    path.write_text(json.dumps(data))
    forged = ScheduleCertificate.load(path)
    assert not forged.ok and forged.result.notes
    assert any("P" in note for note in forged.result.notes), forged.result.notes
    assert forged.to_dict()["proved"] is False          # and its file says so now


def test_plain_makes_json_of_what_results_hold():
    import numpy as np

    value = {"a": np.array([1.0, np.nan]), "b": (np.float64(2.5), np.int64(3)),
             "c": Limits(swing_angle=0.5, initial_roll=0.1), "d": math.inf,
             "e": gd.Region((1.0, 2.0))}
    out = plain(value)
    assert json.loads(json.dumps(out, allow_nan=False)) == out     # strict JSON
    assert out["a"] == [1.0, "nan"] and out["b"] == [2.5, 3] and out["d"] == "inf"
    assert out["c"]["swing_angle"] == 0.5 and out["e"]["speed_range"] == [1.0, 2.0]
