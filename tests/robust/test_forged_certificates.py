"""Forged certificates are refused with the reason (issue 16): a certificate file is a claim
anyone can edit, so ``verify`` recomputes what it can and trusts nothing else.

Each forgery starts from a genuine certificate (Table 2 on the paper-like capsize, proved over
20-40 m/s with braking up to 0.5 m/s^2) and changes what an adversary would: the gains and
the decay rate, the region, the margin, the vehicle, the statement, the form, the LPV
matrices.  ``verify`` must say invalid (exit 1) and why; a file of the wrong structure is
bad input (one line, exit 2).
"""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from gyrodesign.cli import app
from gyrodesign.errors import ParameterError
from gyrodesign.robust.region import Region
from gyrodesign.robust.certificate import certify_schedule
from gyrodesign.robust.verification import parameters_digest, read_certificate, verify_file
from gyrodesign.stabilisers.active import active_vehicle, table2_schedule
from gyrodesign.vehicle.io import save_vehicle, vehicle_to_dict


@pytest.fixture(scope="module")
def genuine(paper_like, tmp_path_factory):
    schedule = table2_schedule(active_vehicle(paper_like))
    cert = certify_schedule(paper_like, schedule, Region((20.0, 40.0), (-0.5, 0.0)), pieces=2)
    assert cert.proved, cert.statement()
    path = cert.save(tmp_path_factory.mktemp("cert") / "genuine.json")
    return json.loads(path.read_text())


def _write(tmp_path, data, name="forged.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def _negated_gains_negative_decay(d):
    d["schedule"]["gains"] = (-np.array(d["schedule"]["gains"])).tolist()
    d["decay_rate_1_s"] = -1000.0


def _widened_region(d):
    d["region"]["speeds_m_s"] = [0.5, 80.0]


def _nan_margin(d):
    d["margin"] = math.nan


def _negative_margin(d):
    d["margin"] = -1e6


def _rewritten_statement(d):
    d["statement"] = d["statement"].replace("20-40 m/s", "0.5-80 m/s")


def _unknown_form(d):
    d["form"] = "trust-me"


def _quadratic_with_many_p(d):   # the quadratic form drops a_x P': its P must be one matrix
    d["form"] = "quadratic"


def _inflated_decay(d):
    d["decay_rate_1_s"] = 50.0


def _jerk_on_another_form(d):
    d["jerk_m_s3"] = 1.0


def _tampered_lpv(d):            # a more stable model than the vehicle's
    A = np.array(d["lpv"]["pieces"]["driving"]["A"])
    A[0, 0] -= 5.0 * np.eye(A.shape[-1])
    d["lpv"]["pieces"]["driving"]["A"] = A.tolist()


def _tampered_digest(d):
    d["vehicle_sha256"] = "0" * 64


def _parameters_swapped_digest_recomputed(d):
    """The reference's own parameters (aligning moment back), digest made to match, the LPV
    matrices of the paper-like vehicle left: the file no longer describes one vehicle."""
    from gyrodesign.vehicle import load_vehicle

    params = vehicle_to_dict(load_vehicle("reference"))
    d["vehicle_parameters"] = json.loads(json.dumps(params))
    d["vehicle_sha256"] = parameters_digest(d["vehicle_parameters"])


def _renamed_vehicle(d):
    d["vehicle"] = "benchmark_bicycle"


def _says_proved_without_p(d):
    d["P"] = None


def _dropped_cell(d):
    for key in ("cells", "scaling"):
        d[key].pop()


FORGERIES = {
    _negated_gains_negative_decay: "decay rate -1000",
    _widened_region: "do not tile 0.5-80 m/s",
    _nan_margin: "margin nan",
    _negative_margin: "margin -1e+06",
    _rewritten_statement: "statement in the file is not what its contents prove",
    _unknown_form: "form 'trust-me'",
    _quadratic_with_many_p: "the P given at the nodes differ",
    _inflated_decay: "coefficient block",
    _jerk_on_another_form: "jerk bound belongs to the jerk-bounded form",
    _tampered_lpv: "LPV matrices in the file are not the vehicle's",
    _tampered_digest: "do not hash to the digest",
    _parameters_swapped_digest_recomputed: "LPV matrices in the file are not the vehicle's",
    _renamed_vehicle: "names vehicle 'benchmark_bicycle'",
    _says_proved_without_p: "no Lyapunov matrices",
    _dropped_cell: "do not tile",
}


def test_the_genuine_certificate_verifies_and_says_what(genuine, tmp_path):
    report = verify_file(_write(tmp_path, genuine))
    assert report.valid and not report.notes
    assert report.statement == genuine["statement"]
    line = report.summary()
    for part in ("valid: proved:", "20-40 m/s", "vehicle 'reference'",
                 genuine["vehicle_sha256"][:12], "parameter-dependent", "decay rate 0",
                 f"{len(genuine['cells'])} cells"):
        assert part in line, part
    # the margin is the threshold the check applies, not evidence: a smaller one claimed
    # changes nothing here, where every block is below -1e-3
    smaller = dict(genuine, margin=1e-300)
    assert verify_file(_write(tmp_path, smaller, "smaller.json")).valid


@pytest.mark.parametrize("forge", list(FORGERIES), ids=lambda f: f.__name__.strip("_"))
def test_a_forged_certificate_is_refused_with_the_reason(genuine, tmp_path, forge):
    data = json.loads(json.dumps(genuine))
    forge(data)
    path = _write(tmp_path, data)
    report = verify_file(path)
    assert not report.valid
    assert any(FORGERIES[forge] in note for note in report.notes), report.notes
    cli = CliRunner().invoke(app, ["verify", str(path)])
    assert cli.exit_code == 1 and cli.stdout.startswith("INVALID"), cli.stdout


def test_the_certificate_belongs_to_its_vehicle_only(genuine, paper_like, tmp_path):
    """The paper-like vehicle keeps the name "reference": by name alone its certificate
    would pass for the reference's, which the same region does not prove."""
    path = _write(tmp_path, genuine)
    own = save_vehicle(paper_like, tmp_path / "paper_like.toml")
    assert verify_file(path, own).valid
    report = verify_file(path, "reference")
    assert not report.valid
    [note] = report.notes
    assert note.startswith("not a certificate of vehicle 'reference'")
    assert "front_tyre.aligning_coefficient" in note and "rear_tyre.aligning_coefficient" in note
    cli = CliRunner().invoke(app, ["verify", str(path), "--vehicle", "reference", "--json"])
    assert cli.exit_code == 1 and json.loads(cli.stdout)["valid"] is False


def _missing_p(d):
    del d["P"]


def _p_all_nan(d):
    d["P"] = np.full(np.shape(d["P"]), math.nan).tolist()


def _old_format(d):
    d["format"] = "gyrodesign certificate 1"


def _ragged_p(d):
    d["P"][0] = [1.0]


def _cells_not_a_list(d):
    d["cells"] = {"a": 1}


def _bool_as_number(d):
    d["margin"] = True


def _unknown_key(d):
    d["trust"] = True


def _region_text(d):
    d["region"]["speeds_m_s"] = "20:40"


def _negative_scaling(d):
    d["scaling"][0][0] = -1.0


def _piece_unknown(d):
    d["cells"][0]["piece"] = "coasting"


MALFORMED = {
    _missing_p: "P: missing", _p_all_nan: "P: must be finite", _old_format: "certify again",
    _ragged_p: "P: must be a rectangular array", _cells_not_a_list: "cells = ",
    _bool_as_number: "margin = true: wrong type", _unknown_key: "trust: unknown key",
    _region_text: "region: speeds_m_s", _negative_scaling: "scaling: must be positive",
    _piece_unknown: "must be driving or braking",
}


@pytest.mark.parametrize("break_", list(MALFORMED), ids=lambda f: f.__name__.strip("_"))
def test_a_malformed_certificate_is_bad_input_in_one_line(genuine, tmp_path, break_):
    data = json.loads(json.dumps(genuine))
    break_(data)
    path = _write(tmp_path, data)
    with pytest.raises(ParameterError, match="certif") as caught:
        read_certificate(path)
    assert MALFORMED[break_] in str(caught.value) and "\n" not in str(caught.value)
    cli = CliRunner().invoke(app, ["verify", str(path)])
    assert cli.exit_code == 2 and isinstance(cli.exception, SystemExit), cli.output
