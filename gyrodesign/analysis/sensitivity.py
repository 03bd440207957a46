"""Exact sensitivities of eigenvalues and critical speeds to the vehicle's parameters.

The linear model is the pencil E(p) x' = A(u, a_x, p) x of the paper's eq. (18), derived
symbolically (``model.linearise.descriptor_function``), so its parameter Jacobians are exact
too: one CasADi Function gives E, A, dE/dp, dA/dp, dE/du and dA/du at a speed.  For a simple
eigenvalue lambda with right and left eigenvectors v, w (A v = lambda E v, w^H A = lambda w^H E)

    d lambda / d p = w^H (dA/dp - lambda dE/dp) v / (w^H E v)

(first-order perturbation of a generalised eigenproblem; e.g. Lancaster, "On eigenvalues of
matrices dependent on a parameter", Numer. Math. 6, 1964), and likewise d lambda / d u.  A
critical speed u*(p) is where a mode's real part vanishes, Re lambda(u*, p) = 0, so by the
implicit-function theorem

    d u* / d p = -(d Re lambda / d p) / (d Re lambda / d u)   at u*.

Parameters are the model's parameter vector p (``model.parameters.flatten``: SI units,
dotted names such as ``front_tyre.cornering_stiffness``, ``steering.caster`` in radians,
``front_frame.inertia.2.2`` in vehicle axes).  This is what a calibration to measured modes
differentiates (issue 17); ``tests/analysis/test_sensitivity.py`` checks it against central
finite differences for parameters of every kind.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from ..errors import ParameterError
from ..model import vehicle_model
from ..model.linearise import descriptor_function

__all__ = ["CriticalSpeedSensitivity", "EigenSensitivity", "critical_speed_sensitivity",
           "eigen_sensitivity"]


@functools.lru_cache(maxsize=None)
def _jacobians(derivation, in_parameters: bool) -> ca.Function:
    """(speed, acceleration, p) -> E, A, dvec(E)/du, dvec(A)/du and, ``in_parameters``,
    dvec(E)/dp, dvec(A)/dp (a Newton step on a critical speed needs only the first four, a
    tenth of the work)."""
    fn, _ = descriptor_function(derivation)
    u, a = ca.SX.sym("u"), ca.SX.sym("a")
    p = ca.SX.sym("p", fn.size1_in(2))
    E, A, _ = fn(u, a, p)
    vE, vA = ca.vec(E), ca.vec(A)
    outputs = [E, A, ca.jacobian(vE, u), ca.jacobian(vA, u)]
    if in_parameters:
        outputs += [ca.jacobian(vE, p), ca.jacobian(vA, p)]
    return ca.Function("descriptor_sensitivities", [u, a, p], outputs, {"cse": True})


@dataclass(frozen=True)
class EigenSensitivity:
    """Eigenvalues at one speed and their derivatives: ``d_parameters[i, j]`` is
    d lambda_i / d p_j (units of lambda per unit of the parameter), ``d_speed[i]`` is
    d lambda_i / d u (1/s per m/s)."""

    speed: float
    acceleration: float
    eigenvalues: np.ndarray            # (k,)
    parameters: tuple[str, ...]
    d_parameters: np.ndarray           # (k, len(parameters))
    d_speed: np.ndarray                # (k,)

    def nearest(self, target: complex) -> int:
        """Index of the eigenvalue nearest ``target``."""
        return int(np.argmin(np.abs(self.eigenvalues - target)))


def _indices(model, parameters) -> list[int]:
    names = model.derivation.parameter_names
    if parameters is None:
        return list(range(len(names)))
    missing = [p for p in parameters if p not in names]
    if missing:
        raise ParameterError(f"parameter {missing[0]!r}: not a parameter of this vehicle's "
                             f"model (e.g. {', '.join(names[:3])}, ...)")
    return [names.index(p) for p in parameters]


def _balanced_eig(M: np.ndarray):
    """Right eigenvectors (columns), eigenvalues and left eigenvectors (rows y_i^H, y_i^H M =
    lambda_i y_i^H) of M, computed on M balanced by a diagonal similarity: the states span
    newtons to radians, and unbalanced the eigenvectors lost digits (relative errors of 1e-6
    in the sensitivities of the fast tyre modes)."""
    _, (scale, _) = scipy.linalg.matrix_balance(M, permute=False, separate=True)
    balanced = M * scale[None, :] / scale[:, None]                   # D^-1 M D
    lam, left, right = scipy.linalg.eig(balanced, left=True, right=True)
    v = right * scale[:, None]
    yh = left.conj().T / scale[None, :]
    return v, lam, yh


def eigen_sensitivity(vehicle, speed: float, acceleration: float = 0.0,
                      parameters=None) -> EigenSensitivity:
    """Every eigenvalue of ``vehicle`` (as configured: its stabiliser is part of it) at
    ``speed`` and its exact derivatives with respect to ``parameters`` (names of p; default
    all) and to speed (module doc).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> bike = gd.load_vehicle("reference")
    >>> s = gd.eigen_sensitivity(bike, 30.0, parameters=["steering.caster"])
    >>> s.d_parameters.shape == (len(s.eigenvalues), 1)
    True
    """
    model = vehicle_model(vehicle)
    idx = _indices(model, parameters)
    E, A, dEu, dAu, *dp = (np.array(m) for m in _jacobians(model.derivation, bool(idx))(
        speed, acceleration, model.p))
    k = E.shape[0]
    v, lam, yh = _balanced_eig(np.linalg.solve(E, A))
    # d vec(M) / d p_j is column j (column-major vec): reshape to (n_p, k, k)
    dE, dA = (np.zeros((0, k, k)),) * 2 if not idx else \
        (m[:, idx].T.reshape(len(idx), k, k).transpose(0, 2, 1) for m in dp)
    dEu, dAu = (m.reshape(k, k).T for m in (dEu, dAu))
    # the pencil's left eigenvectors: w^H E = y^H with y those of E^-1 A, so w^H E v = y^H v
    wh = np.linalg.solve(E.T, yh.T).T                        # rows: w_i^H
    norm = np.einsum("ik,ki->i", yh, v)
    d_p = (np.einsum("ik,jkl,li->ij", wh, dA, v)
           - lam[:, None] * np.einsum("ik,jkl,li->ij", wh, dE, v)) / norm[:, None]
    d_u = (np.einsum("ik,kl,li->i", wh, dAu, v) - lam * np.einsum("ik,kl,li->i", wh, dEu, v)) \
        / norm
    names = model.derivation.parameter_names
    return EigenSensitivity(float(speed), float(acceleration), lam,
                            tuple(names[i] for i in idx), d_p, d_u)


@dataclass(frozen=True)
class CriticalSpeedSensitivity:
    """A critical speed u* (refined: Re lambda(u*) = 0 to round-off), the eigenvalue there,
    and d u*/d p per parameter name (m/s per unit of the parameter)."""

    speed: float
    eigenvalue: complex
    d_parameters: dict


def critical_speed_sensitivity(vehicle, critical_speed: float, near: complex,
                               acceleration: float = 0.0, parameters=None,
                               iterations: int = 8) -> CriticalSpeedSensitivity:
    """d u*/d p of the critical speed near ``critical_speed`` where the eigenvalue nearest
    ``near`` (e.g. 2j pi f for an oscillation of f Hz, 0 for a real root) crosses the
    imaginary axis, by the implicit-function theorem (module doc).  u* is first refined by
    Newton's method on Re lambda(u) with the exact d lambda/du: at a speed only near u* a
    real root's sensitivity to an inertia, which acts through lambda dE/dp, is not zero.

    Examples
    --------
    >>> import gyrodesign as gd
    >>> original = gd.with_stabiliser(gd.load_vehicle("reference"), "none")
    >>> sweep = gd.vehicle_modes(original, [3.0, 4.0, 5.0, 6.0, 7.0])
    >>> mode = next(m for m in sweep.modes if m.critical_speeds)       # the weave's
    >>> u, lam = mode.critical_speeds[0], mode.eigenvalues[2]             # lam at 5 m/s
    >>> c = gd.critical_speed_sensitivity(original, u, 1j * abs(lam.imag),
    ...                                   parameters=["steering.caster"])
    >>> bool(abs(c.speed - u) < 1e-3), sorted(c.d_parameters)
    (True, ['steering.caster'])
    """
    speed, target = float(critical_speed), near
    for _ in range(iterations):        # the parameters' derivatives only once u* is found
        s = eigen_sensitivity(vehicle, speed, acceleration, [])
        i = s.nearest(target)
        lam, slope = s.eigenvalues[i], s.d_speed[i].real
        if slope == 0 or not np.isfinite(slope):
            break
        step = -lam.real / slope
        if abs(step) > 1.0:          # Newton would leave the neighbourhood of the crossing
            break
        speed, target = speed + step, lam + step * s.d_speed[i]
        if abs(step) <= 1e-12 * max(speed, 1.0):
            break
    s = eigen_sensitivity(vehicle, speed, acceleration, parameters)
    i = s.nearest(target)
    lam, slope = s.eigenvalues[i], s.d_speed[i].real
    if abs(lam.real) > 1e-9 * max(1.0, abs(lam)) or slope == 0:
        raise ParameterError(f"critical_speed = {critical_speed:g} m/s: the eigenvalue nearest "
                             f"{near} does not cross the imaginary axis there (it is "
                             f"{lam:.4g} at {speed:.6g} m/s)")
    return CriticalSpeedSensitivity(speed, complex(lam),
                                    dict(zip(s.parameters, -s.d_parameters[i].real / slope)))
