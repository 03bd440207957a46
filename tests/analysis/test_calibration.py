"""Calibration to modal targets (issue 17): the exact Jacobian against differences of the
residuals, known parameters recovered from the model's own targets, a pair that enters only
through its product reported as undetermined, and bad input refused before computing."""

import dataclasses

import numpy as np
import pytest

from gyrodesign.analysis import vehicle_modes
from gyrodesign.analysis.calibration import Field, Target, _Problem, calibrate
from gyrodesign.errors import ParameterError

# a geometry-like, a tyre and a rider field; the rider's in log scale
FIELDS = (Field("aerodynamics.pressure_centre.1", 0.3, 1.2),
          Field("front_tyre.cornering_stiffness", 6.0, 14.0),
          Field("rider.lean_stiffness", 100.0, 3000.0, log=True))
TRUE = np.array([0.9, 9.68, 441.8])          # the reference's values


def _own_targets(vehicle):
    """Eigenvalues of the weave, wobble and weave-lean at a few speeds, and the critical speed
    of the capsize near 74 m/s, as the model gives them (tolerances small: exact data)."""
    sweep = vehicle_modes(vehicle, np.array([10.0, 30.0, 60.0, 74.0, 75.0]), refine=True)
    out = []
    for mode in ("weave", "wobble", "weave-lean"):
        m = next(x for x in sweep.modes if x.label == mode)
        for k in (0, 1, 2):
            out.append(Target("eigenvalue", mode, float(sweep.speeds[k]), complex(m.eigenvalues[k]),
                              1e-3))
    return out


def _moved(vehicle, values):
    """``vehicle`` with FIELDS set to ``values``."""
    problem = _Problem(vehicle, FIELDS, _own_targets(vehicle)[:1])
    return problem.vehicle(problem.z(values))


def test_the_jacobian_is_the_derivative_of_the_residuals(reference):
    targets = _own_targets(reference) + [
        Target("damping_ratio", "wobble", 60.0, 0.1, 0.01),
        Target("critical_speed", "capsize", (70.0, 78.0), 74.0, 0.1),
        Target("frequency_band", "weave", (20.0, 40.0), (0.5, 2.5), 0.1),
        Target("stable", "wobble", (40.0, 80.0), 2.0, 0.1)]
    problem = _Problem(reference, FIELDS, targets)
    z = problem.z(TRUE * np.array([1.02, 0.97, 1.1]))
    _, J = problem.evaluate(z)
    for i in range(len(FIELDS)):
        h = 1e-5
        up, down = z.copy(), z.copy()
        up[i] += h
        down[i] -= h
        fd = (np.concatenate(problem.evaluate(up, False)[0])
              - np.concatenate(problem.evaluate(down, False)[0])) / (2 * h)
        np.testing.assert_allclose(J[:, i], fd, rtol=1e-4, atol=1e-6 * np.abs(fd).max(),
                                   err_msg=FIELDS[i].name)
    assert np.abs(J).max() > 0


def test_known_parameters_are_recovered_from_the_models_own_targets(reference):
    targets = _own_targets(reference)
    moved = _moved(reference, TRUE * np.array([0.8, 1.15, 1.6]))
    fit = calibrate(moved, FIELDS, targets, starts=1)
    assert fit.success, [r for r in fit.after]
    np.testing.assert_allclose(fit.values, TRUE, rtol=1e-4)
    assert not fit.undetermined and all(iv is not None for iv in fit.intervals)
    for (lo, hi), value in zip(fit.intervals, fit.values):
        assert lo < value < hi


def test_a_pair_seen_only_through_its_product_is_undetermined(reference):
    """Air density and drag area enter the model only as their product (the drag and its
    load transfer): the fit must say so, not return an arbitrary split."""
    pair = (Field("aerodynamics.drag_area", 0.2, 0.6, log=True),
            Field("aerodynamics.air_density", 0.9, 1.4, log=True))
    targets = [Target("eigenvalue", "wobble", u, complex(lam), 1e-3)
               for u, lam in _wobble(reference, (40.0, 70.0))]
    fit = calibrate(reference, pair, targets, starts=1)
    assert fit.success
    [direction] = fit.undetermined
    assert set(direction) == {f.name for f in pair}
    a, b = direction.values()
    assert a == pytest.approx(-b, rel=1e-6)       # along log(C_D A) - log(rho): the product kept
    assert fit.intervals == [None, None]
    product = np.prod(fit.values)
    assert product == pytest.approx(0.35 * 1.2, rel=1e-6)


def _wobble(vehicle, speeds):
    sweep = vehicle_modes(vehicle, np.array(speeds), refine=False)
    m = next(x for x in sweep.modes if x.label == "wobble")
    return list(zip(speeds, m.eigenvalues))


@pytest.mark.parametrize("fields, targets, message", [
    ((Field("rear_tyre.grip", 0, 1),), [Target("eigenvalue", "weave", 10.0, 1j, 1.0)],
     "'rear_tyre.grip': not a field"),
    ((Field("rider.lean", 0, 1),), [Target("eigenvalue", "weave", 10.0, 1j, 1.0)],
     "not a number of this vehicle"),
    ((Field("rear_frame.mass", 10.0, 5000.0),), [Target("eigenvalue", "weave", 10.0, 1j, 1.0)],
     "bound 5000 is outside the allowed range"),
    ((Field("rider.lean_stiffness", 0.0, 10.0, log=True),),
     [Target("eigenvalue", "weave", 10.0, 1j, 1.0)], "log scale needs LOW > 0"),
    ((Field("rider.lean_stiffness", 10.0, 100.0),),
     [Target("eigenvalue", "shimmy", 10.0, 1j, 1.0)], "mode 'shimmy' is not a mode name"),
    ((Field("rider.lean_stiffness", 10.0, 100.0),),
     [Target("stable", "weave", (40.0, 40.0), 0.0, 1.0)], "speed interval LOW < HIGH"),
    ((Field("rider.lean_stiffness", 10.0, 100.0),), [], "targets: give at least one"),
])
def test_bad_input_is_refused_before_computing(reference, fields, targets, message, monkeypatch):
    import gyrodesign.analysis.calibration as calibration

    def never(*args, **kw):
        raise AssertionError("computed before refusing")
    monkeypatch.setattr(calibration, "vehicle_modes", never)
    with pytest.raises(ParameterError, match=message):
        calibrate(reference, fields, targets)


def test_an_inertia_entry_keeps_its_tensor_symmetric(reference):
    problem = _Problem(reference, (Field("rear_frame.inertia.0.2", -5.0, 5.0),),
                       _own_targets(reference)[:1])
    vehicle = problem.vehicle(np.array([1.5]))
    tensor = np.array(vehicle.rear_frame.inertia)
    assert tensor[0, 2] == tensor[2, 0] == 1.5
    assert dataclasses.replace(vehicle, rear_frame=reference.rear_frame) == reference
