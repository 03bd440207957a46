"""Exact eigenvalue and critical-speed sensitivities against central finite differences of the
model itself (issue 17's acceptance: relative 1e-6, five parameters of different kinds)."""

import numpy as np
import pytest
from scipy.optimize import brentq

from gyrodesign.analysis import vehicle_modes
from gyrodesign.analysis.sensitivity import critical_speed_sensitivity, eigen_sensitivity
from gyrodesign.errors import ParameterError
from gyrodesign.model import vehicle_model
from gyrodesign.model.linearise import descriptor_function

# geometry, inertia, tyre, rider, gyroscope, aerodynamics
PARAMETERS = ("steering.caster", "front_frame.inertia.2.2", "front_tyre.cornering_stiffness",
              "rider.lean_stiffness", "gyroscope.spin_speed", "aerodynamics.pressure_centre.1")


def _eigenvalues(model, speed, p, accel=0.0):
    """Eigenvalues of E^-1 A (LAPACK's QZ on the pencil itself was biased by 3e-6 relative in
    the differences of the fast tyre modes, as 40-digit mpmath showed; the standard form is
    not)."""
    E, A, _ = (np.array(m) for m in descriptor_function(model.derivation)[0](speed, accel, p))
    return np.linalg.eigvals(np.linalg.solve(E, A))


def _perturbed(model, name, step):
    p = model.p.copy()
    p[model.derivation.parameter_names.index(name)] += step
    return p


def _step(model, name, relative=1e-2):
    value = model.p[model.derivation.parameter_names.index(name)]
    return relative * max(abs(value), 1e-2)


def _central(f, h):
    """Fourth-order central difference of f at 0 (truncation ~h^4, so that round-off, not
    the stencil, limits the comparison)."""
    return (8 * (f(h) - f(-h)) - (f(2 * h) - f(-2 * h))) / (12 * h)


def _matched(values, targets):
    return np.array([values[np.argmin(abs(values - t))] for t in targets])


@pytest.mark.parametrize("speed, accel", [(30.0, 0.0), (12.0, -3.0)])
def test_eigenvalue_sensitivities_equal_central_differences(reference, speed, accel):
    model = vehicle_model(reference)
    s = eigen_sensitivity(reference, speed, accel, PARAMETERS)
    assert s.d_parameters.shape == (len(s.eigenvalues), len(PARAMETERS))
    for j, name in enumerate(PARAMETERS):
        h = _step(model, name)
        fd = _central(lambda d: _matched(_eigenvalues(model, speed, _perturbed(model, name, d),
                                                      accel), s.eigenvalues), h)
        scale = np.maximum(abs(fd), 1e-8 * abs(s.eigenvalues) / h)
        assert np.all(abs(fd - s.d_parameters[:, j]) <= 1e-6 * scale + 1e-9), name
    # and with respect to speed
    fd = _central(lambda d: _matched(_eigenvalues(model, speed + d, model.p, accel),
                                     s.eigenvalues), 1e-3)
    assert np.all(abs(fd - s.d_speed) <= 1e-6 * np.maximum(abs(fd), 1e-3))


CROSSINGS = [   # vehicle fixture, a speed interval holding the crossing, oscillatory or real
    ("original", (60.0, 80.0), True),         # the weave at 73 m/s, 4.4 Hz
    ("original", (60.0, 80.0), False),        # the capsize at 75 m/s
    ("reference", (4.0, 6.0), True),          # at 5.2 m/s, 0.2 Hz, with the gyroscope
]


@pytest.mark.parametrize("fixture, interval, oscillatory", CROSSINGS,
                         ids=["original-weave", "original-capsize", "reference-slow"])
def test_critical_speed_sensitivity_equals_the_moved_crossing(fixture, interval, oscillatory,
                                                              request):
    """Move each parameter by +-h, find the crossing again (Brent on the real part of the
    eigenvalue that crossed), and compare the central difference with the implicit-function
    theorem."""
    vehicle = request.getfixturevalue(fixture)
    sweep = vehicle_modes(vehicle, np.linspace(*interval, 41))
    crossings = [(u, 1j * 2 * np.pi * np.interp(u, sweep.speeds, m.frequency_hz))
                 for m in sweep.modes for u in m.critical_speeds]
    guess, near = next((u, f) for u, f in crossings if (abs(f) > 0.1) == oscillatory)
    names = [p for p in PARAMETERS if vehicle.gyroscope or not p.startswith("gyroscope")]
    exact = critical_speed_sensitivity(vehicle, guess, near, parameters=names)
    assert abs(exact.speed - guess) < 1e-3 and abs(exact.eigenvalue.real) < 1e-9
    model = vehicle_model(vehicle)

    def crossing(p):
        def real_part(u):
            lam = _eigenvalues(model, u, p)
            return lam[np.argmin(abs(lam - exact.eigenvalue))].real
        return brentq(real_part, exact.speed - 0.2, exact.speed + 0.2, xtol=1e-14, rtol=1e-15)

    assert abs(crossing(model.p) - exact.speed) < 1e-9
    for name in names:
        h = _step(model, name, 1e-4)
        fd = _central(lambda d: crossing(_perturbed(model, name, d)), h)
        assert abs(fd - exact.d_parameters[name]) <= 1e-6 * abs(fd) + 1e-10 / h, \
            (name, fd, exact.d_parameters[name])


def test_unknown_parameter_and_a_speed_that_is_not_critical(reference):
    with pytest.raises(ParameterError, match="'rear_tyre.grip': not a parameter"):
        eigen_sensitivity(reference, 10.0, parameters=["rear_tyre.grip"])
    with pytest.raises(ParameterError, match="does not cross the imaginary axis"):
        critical_speed_sensitivity(reference, 30.0, 2j * np.pi * 8.0)
