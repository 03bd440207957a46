"""Eigen sweeps: labels and critical speeds on a vehicle with published answers, and the CLI contract."""

import json
import subprocess
import sys

import numpy as np
import pytest

from gyrodesign.analysis import vehicle_modes
from gyrodesign.vehicle import load_vehicle

from tests.model.test_other_vehicles import CAPSIZE_SPEED, WEAVE_SPEED


@pytest.fixture(scope="module")
def bicycle_sweep():
    return vehicle_modes(load_vehicle("benchmark_bicycle"), np.linspace(0.5, 10.0, 96))


def test_benchmark_bicycle_modes_are_named_and_critical_speeds_refined(bicycle_sweep):
    """Meijaard et al. (2007) Table 2; tolerance: tyre compliance, see test_other_vehicles."""
    assert {"weave", "capsize"} <= set(bicycle_sweep.labels)
    assert "wobble" not in bicycle_sweep.labels  # rigid tyres: nothing for a wobble to act on
    (weave,) = bicycle_sweep["weave"].critical_speeds
    (capsize,) = bicycle_sweep["capsize"].critical_speeds
    assert weave == pytest.approx(WEAVE_SPEED, abs=2e-4)
    assert capsize == pytest.approx(CAPSIZE_SPEED, abs=1e-4)
    stable = bicycle_sweep.is_stable()
    inside = (bicycle_sweep.speeds > weave) & (bicycle_sweep.speeds < capsize)
    np.testing.assert_array_equal(stable, inside)


def test_tracks_are_continuous_through_the_weave_lean_veering(original):
    """The weave and the rider-lean mode exchange character near 15-20 m/s (paper sec. 4);
    tracks must still move smoothly on a 0.4 m/s grid (except at the square-root branch
    point where a real pair turns complex)."""
    sweep = vehicle_modes(original, np.linspace(0.5, 80.0, 200))
    assert {"capsize", "weave", "weave-lean", "wobble"} <= set(sweep.labels)
    for label in ("weave", "weave-lean", "wobble"):
        ev = sweep[label].eigenvalues
        real = np.abs(ev.imag) < 1e-9
        branch = np.nonzero(real[:-1] != real[1:])[0]
        steps = np.arange(ev.size - 1)
        smooth = np.all(np.abs(steps[:, None] - branch[None, :]) > 5, axis=1)
        jumps = np.abs(np.diff(ev))[smooth]
        assert jumps.max() < 0.1 * np.abs(ev).max(), label  # a swap jumps by the gap between modes
    wobble_hz = sweep["wobble"].frequency_hz[sweep.speeds > 20]
    assert 6.0 < wobble_hz.min() and wobble_hz.max() < 10.0


def test_modes_cli_json_contract(tmp_path):
    result = subprocess.run([sys.executable, "-m", "gyrodesign", "modes", "--json",
                             "--speeds", "2:60:30", "--stabiliser", "passive",
                             "--out", str(tmp_path)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert json.loads((tmp_path / "modes.json").read_text()) == data       # --out: the same
    assert len((tmp_path / "modes.csv").read_text().splitlines()) == 1 + 30
    assert (tmp_path / "modes.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data["speeds"]) == 30
    for label, mode in data["modes"].items():
        assert len(mode["real"]) == len(mode["imag"]) == 30
        assert label in data["critical_speeds"]
    # each critical speed is where that mode's real part changes sign
    speeds = np.array(data["speeds"])
    for label, crits in data["critical_speeds"].items():
        re = np.array(data["modes"][label]["real"])
        for c in crits:
            i = np.searchsorted(speeds, c)
            assert np.sign(re[i - 1]) != np.sign(re[i])


@pytest.mark.parametrize("args, message", [
    (["--speeds", "5:1:10"], "need 0 <= START < STOP"),
    (["--speeds", "a:b:c"], "must be START:STOP:N"),
    (["--stabiliser", "magic"], "must be one of none, fixed, free, passive"),
    (["--vehicle", "nope"], "no such file and not a shipped set"),
])
def test_modes_cli_bad_input(args, message):
    result = subprocess.run([sys.executable, "-m", "gyrodesign", "modes", *args],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert message in result.stderr and "Traceback" not in result.stderr
