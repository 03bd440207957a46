"""Calibrate a vehicle to modal targets: fit named fields to critical speeds, frequencies,
damping and stability over speed, with exact sensitivities and an identifiability report.

Fitting a vehicle model to measured modes (weave and wobble frequencies and damping from
track tests, critical speeds) is routine in vehicle dynamics.  Here:

- **fields** (``Field``) are vehicle-file entries in file units (``rider.lean_stiffness``,
  ``aerodynamics.pressure_centre.1``, ``steering.caster_deg``; tensor entries by index, kept
  symmetric), each with bounds inside its allowed range, optionally fitted in log scale;
- **targets** (``Target``) are residuals scaled by a tolerance: a mode's eigenvalue or
  damping ratio at a speed, its critical speed, its frequency inside a band over a speed
  range, its real part below (``stable``) or above (``unstable``) a margin over a speed
  range (one-sided: zero when met); a critical speed whose mode does not cross in its
  interval yet is measured by the real part at the target speed (``_no_crossing``);
- the **Jacobian** is exact: d lambda / d p from ``sensitivity.eigen_sensitivity`` and
  d u* / d p from ``sensitivity.critical_speed_sensitivity`` (implicit-function theorem), by
  the chain rule through d p / d field, the map from file fields to the model's parameter
  vector (``model.parameters.flatten``: linear except where a caster rotates the front
  inertia from steering axes; taken by central differences of that map, not of the model);
- the fit is scipy's bounded trust-region least squares (``trf``) from a few starts, with a
  weak pull (``STAY``: a move across a field's whole box costs 1 % of a tolerance) towards
  the file's values: where the targets leave a direction undetermined, or are one-sided and
  met, the fields stay as read instead of wandering to wherever a start happened to end;
- the **identifiability report** is the singular value decomposition of the Jacobian of
  the scaled targets in the unit box of the fields: a direction the targets do not see
  (singular value below ``IDENTIFIABLE`` of the largest) is named as an undetermined
  combination of fields (its direction in the fields' fit scale: a change of log C_D A
  against one of log rho, say), and every field with a share in one has no interval; the
  others get the linearised interval one tolerance on every target allows.

Modes are named as ``analysis.modes`` names them, on one sweep over ``SWEEP`` and every
target speed, so a target says "weave" as ``gyrodesign modes`` prints it.
"""

from __future__ import annotations

import copy
import math
import re
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..model.parameters import flatten
from ..vehicle.io import vehicle_from_dict, vehicle_to_dict
from .modes import vehicle_modes
from .sensitivity import critical_speed_sensitivity, eigen_sensitivity

__all__ = ["Calibration", "Field", "Target", "calibrate", "field_value", "target_values"]

KINDS = ("eigenvalue", "damping_ratio", "critical_speed", "frequency_band", "stable",
         "unstable")
MODE = re.compile(r"(capsize|weave|weave-lean|wobble|swing|tyre|other)(-\d+)?")
SWEEP = np.linspace(0.5, 80.0, 80)     # m/s: the sweep that names the modes
IDENTIFIABLE = 1e-6                    # singular value ratio below which a direction is unseen
CROSSING_SCALE = 0.1                   # 1/s: a missing crossing's real part, in residual units
STAY = 1e-2                            # the weight of staying at the file's values, per box width
_FIELD_STEP = 1e-6                     # relative step of d p / d field (a smooth, mostly linear map)
# the file fields the parameter map is not linear in (parameters.flatten)
_NONLINEAR = {"steering.caster_deg", "gyroscope.swing_spring_scale"}


@dataclass(frozen=True)
class Field:
    """A vehicle-file field to fit (file units), within [low, high]; ``log``: fitted in
    log scale (then low > 0)."""

    name: str
    low: float
    high: float
    log: bool = False


@dataclass(frozen=True)
class Target:
    """One modal target (module doc).  ``speed`` is a speed (m/s) for eigenvalue and
    damping_ratio, a search interval (low, high) for critical_speed, the interval the claim
    covers for the others; ``value`` is a complex eigenvalue (1/s), a damping ratio, a speed
    (m/s), a band (low, high) in Hz, or the margin (1/s) for stable/unstable; residuals are
    divided by ``tolerance`` (in the value's unit)."""

    kind: str
    mode: str
    speed: float | tuple[float, float]
    value: complex | float | tuple[float, float]
    tolerance: float
    weight: float = 1.0

    def label(self) -> str:
        where = (f"{self.speed:g} m/s" if np.isscalar(self.speed)
                 else f"{self.speed[0]:g}-{self.speed[1]:g} m/s")
        return f"{self.mode} {self.kind.replace('_', ' ')} at {where}"


@dataclass
class Calibration:
    """A fit and what it rests on."""

    vehicle: object                            # the fitted Vehicle
    fields: tuple[Field, ...]
    start: np.ndarray                          # field values before (file units)
    values: np.ndarray                         # and after
    targets: tuple[Target, ...]
    before: list[np.ndarray]                   # scaled residuals per target, before and after
    after: list[np.ndarray]
    singular_values: np.ndarray
    undetermined: list[dict] = field(default_factory=list)     # field -> share of a direction
    intervals: list[tuple[float, float] | None] = field(default_factory=list)
    starts: int = 1
    message: str = ""
    evaluations: int = 0
    seconds: float = 0.0

    @property
    def met(self) -> list[bool]:
        """Per target: every scaled residual within one tolerance."""
        return [bool(np.all(np.abs(r) <= 1.0 + 1e-9)) for r in self.after]

    @property
    def success(self) -> bool:
        return all(self.met)

    def applied_to(self, vehicle):
        """``vehicle`` with the fitted field values (e.g. the full vehicle, where the fit ran
        on it without its gyroscope)."""
        return _with(vehicle_to_dict(vehicle), self.fields, self.values)


# -- validation (before any computation) -----------------------------------------------------

def _walk(data, parts, name: str):
    """The node at ``parts`` of a vehicle dict (tables by key, lists by index)."""
    node = data
    for key in parts:
        if isinstance(node, list) and key.isdigit() and int(key) < len(node):
            node = node[int(key)]
        elif isinstance(node, dict) and key in node:
            node = node[key]
        else:
            raise ParameterError(f"field {name!r}: not a field of this vehicle")
    return node


def _value(data: dict, name: str) -> float:
    """The number at file field ``name`` (``rider.lean_stiffness``, ``rider.position.1``)."""
    value = _walk(data, name.split("."), name)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"field {name!r}: not a number of this vehicle (it is "
                             f"{type(value).__name__})")
    return float(value)


def field_value(vehicle, name: str) -> float:
    """The number at file field ``name`` of ``vehicle`` (as a calibration's ``[[field]]``
    names it)."""
    return _value(vehicle_to_dict(vehicle), name)


def _with(data: dict, fields, values):
    """The vehicle of ``data`` with the fields set, validated (an inertia entry sets its
    mirror too: a tensor stays symmetric)."""
    out = copy.deepcopy(data)
    for f, v in zip(fields, values):
        _value(out, f.name)
        parts = f.name.split(".")
        _walk(out, parts[:-1], f.name)[int(parts[-1]) if parts[-1].isdigit() else parts[-1]] \
            = float(v)
        if len(parts) > 2 and parts[-2].isdigit() and parts[-1].isdigit():
            grid = _walk(out, parts[:-2], f.name)
            if all(isinstance(row, list) for row in grid):         # a tensor, not a position
                grid[int(parts[-1])][int(parts[-2])] = float(v)
    return vehicle_from_dict(out)


def _check(vehicle, fields, targets) -> dict:
    data = vehicle_to_dict(vehicle)
    names = [f.name for f in fields]
    if not fields or len(set(names)) != len(names):
        raise ParameterError("fields: give at least one, each once")
    for f in fields:
        _value(data, f.name)
        if not (math.isfinite(f.low) and math.isfinite(f.high) and f.low < f.high):
            raise ParameterError(f"field {f.name!r}: bounds [{f.low:g}, {f.high:g}]: need "
                                 "finite LOW < HIGH")
        if f.log and f.low <= 0:
            raise ParameterError(f"field {f.name!r}: log scale needs LOW > 0 (got {f.low:g})")
        for bound in (f.low, f.high):                 # inside the field's allowed range
            try:
                _with(data, [f], [bound])
            except ParameterError as exc:
                raise ParameterError(f"field {f.name!r}: bound {bound:g} is outside the "
                                     f"allowed range ({exc})") from None
    if not targets:
        raise ParameterError("targets: give at least one")
    for t in targets:
        _check_target(t)
    return data


def _check_target(t: Target) -> None:
    where = f"target {t.label() if t.kind in KINDS else t.kind!r}"
    if t.kind not in KINDS:
        raise ParameterError(f"{where}: kind must be one of {', '.join(KINDS)}")
    if not MODE.fullmatch(t.mode):
        raise ParameterError(f"{where}: mode {t.mode!r} is not a mode name (capsize, weave, "
                             "weave-lean, wobble, swing, tyre, other, optionally -N)")
    if not (math.isfinite(t.tolerance) and t.tolerance > 0 and math.isfinite(t.weight)
            and t.weight > 0):
        raise ParameterError(f"{where}: tolerance and weight must be finite and > 0")
    single = t.kind in ("eigenvalue", "damping_ratio")
    speeds = np.atleast_1d(np.asarray(t.speed, dtype=float))
    if speeds.size != (1 if single else 2) or not np.all(np.isfinite(speeds)) \
            or np.any(speeds <= 0) or speeds.max() > SWEEP[-1] \
            or (not single and speeds[0] >= speeds[1]):
        shape = "a speed" if single else "a speed interval LOW < HIGH"
        raise ParameterError(f"{where}: speed must be {shape} in (0, {SWEEP[-1]:g}] m/s")
    if t.kind == "frequency_band":
        band = np.asarray(t.value, dtype=float)
        if band.shape != (2,) or not band[0] < band[1] or band[0] < 0:
            raise ParameterError(f"{where}: value must be a band [LOW, HIGH] Hz, 0 <= LOW < HIGH")


# -- residuals and their Jacobian -----------------------------------------------------------

def _sweep(vehicle, targets):
    speeds = [SWEEP]
    for t in targets:
        speeds.append(np.atleast_1d(np.asarray(t.speed, dtype=float)))
    grid = np.unique(np.concatenate(speeds))
    return vehicle_modes(vehicle, grid, refine=False)


def _mode(sweep, t: Target):
    for m in sweep.modes:
        if m.label == t.mode:
            return m
    names = ", ".join(m.label for m in sweep.modes)
    raise _Missing(f"{t.label()}: the vehicle has no mode {t.mode!r} (it has {names})")


class _Missing(ParameterError):
    """A target's mode or crossing is not there for the present values."""


def _own(mode, sweep, k: int, t: Target) -> complex:
    """``mode``'s eigenvalue at sweep point ``k``, where it must be a mode of its own (not
    the conjugate of another track's eigenvalue: NaN, ``analysis.modes``)."""
    lam = mode.eigenvalues[k]
    if np.isnan(lam):
        raise _Missing(f"{t.label()}: at {sweep.speeds[k]:g} m/s {mode.label!r} is not a mode "
                       "of its own (its eigenvalue there is another mode's conjugate)")
    return lam


def _residual(vehicle, sweep, t: Target, names, jacobian: bool):
    """Scaled residuals of one target and (``jacobian``) their derivatives in the model's
    parameters ``names``."""
    mode = _mode(sweep, t)
    scale = t.weight / t.tolerance
    if t.kind in ("eigenvalue", "damping_ratio"):
        k = int(np.argmin(np.abs(sweep.speeds - t.speed)))
        lam = _own(mode, sweep, k, t)
        s = eigen_sensitivity(vehicle, t.speed, parameters=names) if jacobian else None
        d = s.d_parameters[s.nearest(lam)] if jacobian else None
        if s is not None:
            lam = s.eigenvalues[s.nearest(lam)]
        if t.kind == "eigenvalue":
            value = complex(t.value)
            r = np.array([lam.real - value.real, abs(lam.imag) - abs(value.imag)]) * scale
            J = None if d is None else np.vstack([d.real, np.sign(lam.imag or 1.0) * d.imag]) \
                * scale
            return r, J
        zeta = -lam.real / abs(lam)
        r = np.array([zeta - float(t.value)]) * scale
        if d is None:
            return r, None
        # d zeta = -(d Re |lam| - Re d|lam|) / |lam|^2, d|lam| = Re(conj(lam) d lam) / |lam|
        dabs = (np.conj(lam) * d).real / abs(lam)
        return r, (-(d.real * abs(lam) - lam.real * dabs) / abs(lam) ** 2)[None, :] * scale
    if t.kind == "critical_speed":
        lo, hi = t.speed
        found = [u for u in mode.critical_speeds if lo <= u <= hi]
        if not found:
            return _no_crossing(vehicle, sweep, mode, t, names, jacobian)
        u = min(found, key=lambda x: abs(x - float(t.value)))
        near = _own(mode, sweep, int(np.argmin(np.abs(sweep.speeds - u))), t)
        c = critical_speed_sensitivity(vehicle, u, 1j * near.imag, parameters=names)
        r = np.array([c.speed - float(t.value)]) * scale
        return r, (np.array([[c.d_parameters[n] for n in names]]) * scale if jacobian else None)
    # over a speed range: one residual per sweep point inside it
    lo, hi = t.speed
    inside = np.nonzero((sweep.speeds >= lo) & (sweep.speeds <= hi))[0]
    rs, Js = [], []
    for k in inside:
        lam = _own(mode, sweep, k, t)
        if t.kind == "frequency_band":
            f = abs(lam.imag) / (2 * np.pi)
            band = np.asarray(t.value, dtype=float)
            miss = f - np.clip(f, *band)
            grad = np.sign(lam.imag) / (2 * np.pi)
            part = "imag"
        else:
            sign = 1.0 if t.kind == "stable" else -1.0    # stable: Re lam <= -margin
            miss = max(0.0, sign * lam.real + float(t.value))
            grad, part = sign, "real"
        rs.append(miss * scale)
        if jacobian:
            if miss == 0.0:
                Js.append(np.zeros(len(names)))
                continue
            s = eigen_sensitivity(vehicle, sweep.speeds[k], parameters=names)
            d = s.d_parameters[s.nearest(lam)]
            Js.append(grad * getattr(d, part) * scale)
    return np.array(rs), (np.array(Js).reshape(len(rs), len(names)) if jacobian else None)


def _no_crossing(vehicle, sweep, mode, t: Target, names, jacobian: bool):
    """A critical-speed target whose mode does not cross in its interval (yet): the residual
    1 + |Re lambda| / CROSSING_SCALE at the sweep speed nearest the target speed, so it is
    never met (> 1) and its gradient drives the real part there to zero, where the crossing
    then appears."""
    k = int(np.argmin(np.abs(sweep.speeds - float(t.value))))
    lam = _own(mode, sweep, k, t)
    r = np.array([t.weight * (1.0 + abs(lam.real) / CROSSING_SCALE)])
    if not jacobian:
        return r, None
    s = eigen_sensitivity(vehicle, sweep.speeds[k], parameters=names)
    d = s.d_parameters[s.nearest(lam)].real
    return r, (t.weight * np.sign(lam.real) * d / CROSSING_SCALE)[None, :]


def target_values(vehicle, targets) -> list[np.ndarray]:
    """The scaled residuals of each target for ``vehicle`` (what a fit drives to within 1)."""
    sweep = _sweep(vehicle, targets)
    return [_residual(vehicle, sweep, t, [], False)[0] for t in targets]


# -- the fit -----------------------------------------------------------------------------------

class _Problem:
    """The least-squares problem in z (log or plain field values), with its exact Jacobian."""

    def __init__(self, vehicle, fields, targets):
        self.data = _check(vehicle, fields, targets)
        self.fields, self.targets = tuple(fields), tuple(targets)
        self.names = list(flatten(vehicle))
        self.log = np.array([f.log for f in fields])
        self.nonlinear = any(f.name in _NONLINEAR for f in fields)
        self._dp_dq = None
        self.evaluations = 0
        self._last = None         # (z as bytes, evaluate(z)): evaluate_once

    def values(self, z):
        return np.where(self.log, np.exp(z), z)

    def z(self, values):
        return np.where(self.log, np.log(np.maximum(values, 1e-300)), values)

    def vehicle(self, z):
        return _with(self.data, self.fields, self.values(z))

    def parameter_jacobian(self, z) -> np.ndarray:
        """d p / d z (len(p), len(fields)): d p / d q by central differences of the
        field-to-parameter map (module doc), once if the map is linear in the fields (it is
        unless one is the caster, which rotates the front inertia, or the spring scale,
        which enters as 1 / sigma_0^2), times d q / d z."""
        q = self.values(z)
        if self._dp_dq is None or self.nonlinear:
            cols = []
            for i in range(len(self.fields)):
                h = _FIELD_STEP * max(abs(q[i]), 1e-3)
                up, down = q.copy(), q.copy()
                up[i] += h
                down[i] -= h
                pu = np.fromiter(flatten(_with(self.data, self.fields, up)).values(), float)
                pd = np.fromiter(flatten(_with(self.data, self.fields, down)).values(), float)
                cols.append((pu - pd) / (2 * h))
            self._dp_dq = np.array(cols).T
        return self._dp_dq * np.where(self.log, q, 1.0)[None, :]

    def evaluate_once(self, z):
        """``evaluate(z)`` with its Jacobian, remembered for the last point asked."""
        key = np.asarray(z, dtype=float).tobytes()
        if self._last is None or self._last[0] != key:
            self._last = (key, self.evaluate(z))
        return self._last[1]

    def evaluate(self, z, jacobian=True):
        self.evaluations += 1
        vehicle = self.vehicle(z)
        sweep = _sweep(vehicle, self.targets)
        dp = self.parameter_jacobian(z) if jacobian else None
        # the parameters the fields move (none asked for when only the residuals are)
        used = [] if dp is None else [j for j in range(len(self.names)) if np.any(dp[j] != 0)]
        names = [self.names[j] for j in used]
        parts, jacs = [], []
        for t in self.targets:
            r, J = _residual(vehicle, sweep, t, names, jacobian)
            parts.append(r)
            if jacobian:
                jacs.append(J @ dp[used])
        return parts, (np.vstack(jacs) if jacobian else None)


def calibrate(vehicle, fields, targets, *, starts: int = 3, seed: int = 0,
              jacobian: str = "exact", progress=lambda text: None) -> Calibration:
    """Fit ``fields`` of ``vehicle`` to ``targets`` (module doc); bad input raises
    ``ParameterError`` before anything is computed.  ``jacobian = "2-point"`` lets scipy
    take finite differences instead (the benchmark's alternative).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> from gyrodesign.analysis.calibration import Field, Target
    >>> bike = gd.with_stabiliser(gd.load_vehicle("reference"), "none")
    >>> wobble = Target("frequency_band", "wobble", (40.0, 60.0), (7.0, 10.0), 0.1)
    >>> height = Field("aerodynamics.pressure_centre.1", 0.4, 1.0)
    >>> fit = gd.calibrate(bike, [height], [wobble], starts=1)
    >>> fit.success
    True
    """
    if jacobian not in ("exact", "2-point"):
        raise ParameterError(f"jacobian = {jacobian!r}: must be exact or 2-point")
    clock = time.perf_counter()
    problem = _Problem(vehicle, fields, targets)
    low = problem.z(np.array([f.low for f in fields]))
    high = problem.z(np.array([f.high for f in fields]))
    start = np.array([_value(problem.data, f.name) for f in fields])
    before, _ = problem.evaluate(problem.z(start), jacobian=False)
    rng = np.random.default_rng(seed)
    guesses = [np.clip(problem.z(start), low, high)]
    guesses += [rng.uniform(low, high) for _ in range(max(starts, 1) - 1)]
    import scipy.optimize   # lazy on purpose: 0.5 s of every study's start, for this fit

    best, message = None, ""
    # exact: the residuals with their Jacobian in one evaluation (the critical speeds'
    # Newton steps compute the eigenvector sensitivities either way), kept for the jac call
    # scipy makes at the same point after an accepted step
    evaluate = problem.evaluate_once if jacobian == "exact" else \
        (lambda z: problem.evaluate(z, False))
    for k, z0 in enumerate(guesses):
        progress(f"start {k + 1}/{len(guesses)}")
        try:
            # the targets, and (weakly) staying at the file's values (module doc)
            stay = STAY / (high - low)
            z_file = guesses[0]
            fit = scipy.optimize.least_squares(
                lambda z: np.concatenate([*evaluate(z)[0], stay * (z - z_file)]),
                z0, jac=(lambda z: np.vstack([evaluate(z)[1], np.diag(stay)]))
                if jacobian == "exact" else jacobian,
                bounds=(low, high), method="trf", x_scale="jac", xtol=1e-10, ftol=1e-10,
                gtol=1e-10, max_nfev=100)
        except _Missing as exc:             # this start loses a mode on the way
            message = str(exc)
            continue
        if best is None or fit.cost < best.cost:
            best = fit
    if best is None:
        raise ParameterError(f"calibration: no start could be fitted ({message})")
    z = best.x
    after, J = problem.evaluate(z)
    report = _identifiability(J, high - low, problem)
    return Calibration(problem.vehicle(z), problem.fields, start, problem.values(z),
                       problem.targets, before, after, report["singular_values"],
                       report["undetermined"], _intervals(report, z, problem),
                       len(guesses), best.message, problem.evaluations,
                       time.perf_counter() - clock)


def _identifiability(J, width, problem) -> dict:
    """The SVD of the scaled targets' Jacobian in the unit box of the fields (module doc)."""
    unit = J * width[None, :]
    _, s, vt = np.linalg.svd(unit, full_matrices=True)
    s = np.concatenate([s, np.zeros(len(width) - len(s))])
    seen = s > IDENTIFIABLE * max(s.max(), 1e-300)
    undetermined = []
    for i in np.nonzero(~seen)[0]:     # in the fields' own fit scale (log or plain)
        along = vt[i] * width
        along /= np.linalg.norm(along)
        undetermined.append({f.name: float(c) for f, c in zip(problem.fields, along)
                             if abs(c) > 1e-3})
    return {"singular_values": s, "vt": vt, "seen": seen, "undetermined": undetermined,
            "width": width}


def _intervals(report, z, problem) -> list:
    """Per field: the linearised interval one tolerance on every target allows, or None
    when the field has a share in an undetermined direction."""
    s, vt, seen, width = report["singular_values"], report["vt"], report["seen"], report["width"]
    out = []
    for i in range(len(z)):
        if any(abs(vt[k, i]) > 1e-3 for k in np.nonzero(~seen)[0]):
            out.append(None)
            continue
        half = width[i] * math.sqrt(sum((vt[k, i] / s[k]) ** 2 for k in np.nonzero(seen)[0]))
        ends = (z[i] - half, z[i] + half)
        out.append(tuple(float(math.exp(e) if problem.log[i] else e) for e in ends))
    return out
