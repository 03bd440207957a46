"""The model describes other single-track vehicles: the Meijaard et al. (2007) benchmark bicycle.

Reference: J. P. Meijaard, J. M. Papadopoulos, A. Ruina, A. L. Schwab, "Linearized
dynamics equations for the balance and steer of a bicycle: a benchmark and
review", Proc. R. Soc. A 463 (2007) 1955-1982: the published coefficient matrices
(eq. 5.4, 14 digits) and critical speeds (Table 2).  The benchmark is the Whipple
model with rolling constraints; ours has knife-edge tyres (rho = 0) with
cornering stiffness 1e5 per unit load and relaxation length 1e-5 m, which
approach those constraints with an error of order 1/C_lambda: the tolerances
below (1e-4 relative on eigenvalues, 2e-4 m/s on the weave speed, 1e-6 m/s on
capsize) are that compliance, measured to converge tenfold when C_lambda does.
The vehicle exercises what the motorcycle does not: separate wheel bodies with
mass and diametral inertia, full inertia tensors with I_xz, no rider, no gyroscope.
"""

import numpy as np
import pytest
from scipy.optimize import brentq

from gyrodesign.model import linearise, vehicle_model
from gyrodesign.vehicle import load_vehicle

G = 9.81
M = np.array([[80.81722, 2.31941332208709], [2.31941332208709, 0.29784188199686]])
C1 = np.array([[0.0, 33.86641391492494], [-0.85035641456978, 1.68540397397560]])
K0 = np.array([[-80.95, -2.59951685249872], [-2.59951685249872, -0.80329488458618]])
K2 = np.array([[0.0, 76.59734589573222], [0.0, 2.65431523794604]])
WEAVE_SPEED, CAPSIZE_SPEED = 4.29238253634111, 6.02426201538837


def benchmark_eigenvalues(v):
    a = np.block([[np.zeros((2, 2)), np.eye(2)],
                  [-np.linalg.solve(M, G * K0 + v ** 2 * K2), -np.linalg.solve(M, v * C1)]])
    return np.sort_complex(np.linalg.eigvals(a))


@pytest.fixture(scope="module")
def bicycle():
    return vehicle_model(load_vehicle("benchmark_bicycle"))


def slow_eigenvalues(model, speeds):
    """Eigenvalues below 50 rad/s: the tyre modes of the near-rigid tyres are far faster."""
    a, _ = linearise(model, speeds).standard_form()
    out = []
    for ev in np.linalg.eigvals(a):
        out.append(np.sort_complex(ev[np.abs(ev) < 50.0]))
    return out


@pytest.mark.parametrize("speed", [1.0, 3.0, 4.5, 5.0, 6.0, 8.0, 10.0])
def test_eigenvalues_match_the_benchmark(bicycle, speed):
    ours = slow_eigenvalues(bicycle, [speed])[0]
    ref = benchmark_eigenvalues(speed)
    assert ours.size == 4
    np.testing.assert_allclose(ours, ref, rtol=1e-4, atol=1e-4)


def test_weave_and_capsize_speeds_match_the_benchmark(bicycle):
    def max_real(speed, oscillatory):
        ev = slow_eigenvalues(bicycle, [speed])[0]
        pick = np.abs(ev.imag) > 1e-6 if oscillatory else np.abs(ev.imag) <= 1e-6
        return ev[pick].real.max()

    weave = brentq(lambda v: max_real(v, True), 3.5, 5.0, xtol=1e-10)
    capsize = brentq(lambda v: max_real(v, False), 5.5, 6.5, xtol=1e-10)
    assert weave == pytest.approx(WEAVE_SPEED, abs=2e-4)
    assert capsize == pytest.approx(CAPSIZE_SPEED, abs=1e-6)
