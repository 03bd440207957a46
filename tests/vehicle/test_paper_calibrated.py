"""The shipped ``paper_calibrated`` set (issue 17): made by problems/paper_calibrated.toml, it
meets that file's targets, and differs from the reference only in what the file moves."""

from pathlib import Path

import numpy as np

from gyrodesign.analysis.calibration import target_values
from gyrodesign.problems.calibration import load_calibration
from gyrodesign.vehicle import load_vehicle
from gyrodesign.vehicle.io import vehicle_to_dict

CALIBRATION = Path(__file__).resolve().parents[2] / "problems" / "paper_calibrated.toml"


def _flat(tree, prefix=""):
    if isinstance(tree, dict):
        return {k: v for key, sub in tree.items() for k, v in _flat(sub, f"{prefix}{key}.").items()}
    if isinstance(tree, list):
        return {k: v for i, sub in enumerate(tree) for k, v in _flat(sub, f"{prefix}{i}.").items()}
    return {prefix.rstrip("."): tree}


def test_it_meets_its_calibrations_targets():
    spec = load_calibration(CALIBRATION, vehicle="paper_calibrated")
    # the file's overrides only restate what the shipped set already holds
    assert vehicle_to_dict(spec.vehicle) == vehicle_to_dict(load_vehicle("paper_calibrated"))
    for target, residual in zip(spec.targets, target_values(spec.fitted, spec.targets)):
        assert np.all(np.abs(residual) <= 1.0), target.label()


def test_only_the_open_values_moved():
    spec = load_calibration(CALIBRATION)
    moved = {k for k, (a, b) in _pairs(load_vehicle("reference"), load_vehicle("paper_calibrated"))
             if a != b}
    fitted = {f.name for f in spec.fields}
    readings = {"name", "description", "front_tyre.aligning_moment", "rear_tyre.aligning_moment"}
    assert moved <= fitted | readings and fitted <= moved


def _pairs(a, b):
    fa, fb = _flat(vehicle_to_dict(a)), _flat(vehicle_to_dict(b))
    assert set(fa) == set(fb)
    return [(k, (fa[k], fb[k])) for k in fa]
