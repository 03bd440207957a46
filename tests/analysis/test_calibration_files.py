"""The shipped identifiability calibrations (issue 17, item 5): problems/calibration_synthetic.toml
(targets the model itself makes) and problems/calibration_noisy.toml (the same with noise)."""

from pathlib import Path

import numpy as np
import pytest

from gyrodesign.analysis.calibration import _sweep, calibrate
from gyrodesign.problems.calibration import load_calibration
from gyrodesign.vehicle import load_vehicle

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
TRUE = np.array([0.9, 9.68, 441.8])          # the reference's values of the three fields


def _fit(name):
    spec = load_calibration(PROBLEMS / f"{name}.toml")
    return spec, calibrate(spec.fitted, spec.fields, spec.targets, starts=spec.starts)


def test_the_synthetic_targets_are_the_models_own_and_the_fit_finds_the_reference():
    spec = load_calibration(PROBLEMS / "calibration_synthetic.toml")
    reference = load_vehicle("reference")
    sweep = _sweep(reference, spec.targets)
    for t in spec.targets:
        mode = next(m for m in sweep.modes if m.label == t.mode)
        lam = mode.eigenvalues[int(np.argmin(np.abs(sweep.speeds - t.speed)))]
        assert complex(lam.real, abs(lam.imag)) == pytest.approx(t.value, rel=1e-9, abs=1e-9)
    assert not np.allclose([0.7, 11.0, 700.0], TRUE)            # the start is elsewhere
    _, fit = _fit("calibration_synthetic")
    assert fit.success and not fit.undetermined
    np.testing.assert_allclose(fit.values, TRUE, rtol=1e-4)


def test_with_noise_every_target_is_met_and_each_interval_holds_the_truth():
    _, fit = _fit("calibration_noisy")
    assert fit.success and not fit.undetermined
    for (lo, hi), value, truth in zip(fit.intervals, fit.values, TRUE):
        assert lo < value < hi and lo < truth < hi
        assert hi - lo < 0.05 * truth           # the targets do pin each field down
