"""``gyrodesign calibrate FILE``: the fitted vehicle, its record of the fit, and the exit
codes (0 every target met, 1 not, naming the targets)."""

import json

import numpy as np
import tomli_w
from typer.testing import CliRunner

from gyrodesign.analysis import vehicle_modes
from gyrodesign.cli import app
from gyrodesign.vehicle import load_vehicle

FILE = {
    "title": "capsize critical speed", "vehicle": "reference", "starts": 1,
    "field": [{"name": "aerodynamics.pressure_centre.1", "low": 0.3, "high": 1.2}],
    "target": [{"kind": "critical_speed", "mode": "capsize", "speed": [70.0, 78.0],
                "value": 74.0, "tolerance": 0.05}],
}


def _run(tmp_path, data, *options):
    path = tmp_path / "calibration.toml"
    path.write_text(tomli_w.dumps(data))
    out = tmp_path / "out"
    return CliRunner().invoke(app, ["calibrate", str(path), "--out", str(out), *options]), out


def test_a_met_calibration_writes_the_fitted_vehicle_and_its_record(tmp_path):
    result, out = _run(tmp_path, FILE)
    assert result.exit_code == 0, result.output
    assert "1 of 1 targets met" in result.stdout
    fitted = load_vehicle(out / "vehicle.toml")         # the header comments are TOML comments
    header = (out / "vehicle.toml").read_text().split("\n\n")[0]
    assert "aerodynamics.pressure_centre.1: 0.9 ->" in header and "(met)" in header
    assert f"command: gyrodesign calibrate {tmp_path / 'calibration.toml'} --out {out}" in header
    record = json.loads((out / "calibration.json").read_text())
    assert record["success"] and record["fields"][0]["fitted"] == \
        fitted.aerodynamics.pressure_centre[1]
    assert (out / "calibration.png").read_bytes().startswith(b"\x89PNG")
    # checked independently: the fitted vehicle's capsize crosses where the target says
    # (named on the sweep the calibration names modes on, refined by Brent's method)
    sweep = vehicle_modes(fitted, np.linspace(0.5, 80.0, 80))
    crossing = next(u for m in sweep.modes if m.label == "capsize"
                    for u in m.critical_speeds if 70.0 <= u <= 78.0)
    assert abs(crossing - 74.0) <= 0.05


def test_an_unmet_target_is_named_and_exits_1(tmp_path):
    data = dict(FILE, target=FILE["target"] + [
        {"kind": "damping_ratio", "mode": "wobble", "speed": 60.0, "value": 0.1,
         "tolerance": 0.005}])
    result, out = _run(tmp_path, data, "--json")
    assert result.exit_code == 1
    record = json.loads(result.stdout)
    assert [t["met"] for t in record["targets"]] == [True, False]
    text, _ = _run(tmp_path, data)
    assert "not met: wobble damping ratio at 60 m/s off by" in text.stdout
