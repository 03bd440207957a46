"""Eigenvalue sweeps over speed: tracked and labelled modes, critical speeds (paper sec. 4, Figs. 5-6).

One batched linearisation and one batched ``numpy.linalg.eig`` give every
eigenvalue on the speed grid; ``tracking.track_modes`` follows each mode by
eigenvector similarity.  Modes are labelled by the physical rules of
:func:`classify`, applied at every speed and decided by majority over the sweep:

* modes are followed on coordinates, not raw states: lateral displacement
  y = v / lambda (over the wheelbase), yaw psi = w_psi / lambda, roll, steer,
  swing (weighted, below), lean, and tyre slips Y / (N C_lambda); the shares that name a mode use
  the shape coordinates only (roll, steer, swing, lean, tyre slips), since a
  slow mode's path coordinates grow without bound as lambda -> 0;
* ``tyre``: the tyre slips carry most of the mode;
* ``swing``: the gyroscope swing, weighted by sqrt(I_d / I_roll) so that it
  counts by the kinetic energy it carries, has most of it; the vehicle modes
  below are named on the shares without the swing;
* ``weave-lean``: rider lean carries much of it and it is slower than 4.5 Hz (the
  rider-lean branch the weave splits into, paper sec. 4);
* ``wobble``: oscillatory between 4.5 and 15 Hz, more steer than roll, and the
  tyre slips carry at least 20 % (the front assembly oscillating against the
  front tyre's lateral compliance: a vehicle on rigid tyres has no wobble);
* ``weave``: any other oscillation up to 15 Hz (the track's majority decides
  where it is real at walking pace);
* ``capsize``: real, slow (|lambda| < 15 1/s) and dominated by roll;
* anything else is ``other``.

Critical speeds are where a tracked mode's real part changes sign between
grid points, refined by Brent's method on the same mode (re-linearised,
matched by eigenvector) to 1e-4 m/s.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import brentq

from ..files import csv_text
from ..model import linearise, vehicle_model
from ..model.linearise import LinearModel
from ..stabilisers.active import closed_loop
from .eig import stacked_eig
from .tracking import modal_assurance, track_modes

__all__ = ["Mode", "ModeSweep", "eigen_sweep", "classify", "mode_coordinates", "shares",
           "vehicle_modes"]

WEAVE_WOBBLE_BOUNDARY_HZ = 4.5
WOBBLE_MAX_HZ = 15.0
CAPSIZE_MAX_RATE = 15.0   # 1/s
WOBBLE_MIN_TYRE_SHARE = 0.2
CRITICAL_SPEED_TOLERANCE = 1e-4  # m/s
_REAL_TOLERANCE = 1e-9

COORDINATES = ("lateral", "yaw", "roll", "steer", "swing", "lean", "rear_tyre", "front_tyre")
# Path coordinates say where the vehicle goes, not what shape the mode has: they are used to
# follow modes but left out of the shares that name them.
_SHAPE = ("roll", "steer", "swing", "lean", "rear_tyre", "front_tyre")


@dataclass(frozen=True)
class Mode:
    """One tracked mode: its eigenvalue at every sweep speed and its critical speeds."""

    label: str
    eigenvalues: np.ndarray
    critical_speeds: tuple[float, ...]
    participation: dict[str, float]

    @property
    def frequency_hz(self) -> np.ndarray:
        return np.abs(self.eigenvalues.imag) / (2 * np.pi)

    @property
    def damping_ratio(self) -> np.ndarray:
        return -self.eigenvalues.real / np.maximum(np.abs(self.eigenvalues), 1e-300)


@dataclass(frozen=True)
class ModeSweep:
    """Tracked modes of a linear model over a speed grid."""

    vehicle_name: str
    speeds: np.ndarray
    acceleration: float
    modes: tuple[Mode, ...]
    all_eigenvalues: np.ndarray = field(repr=False)

    def __getitem__(self, label: str) -> Mode:
        for m in self.modes:
            if m.label == label:
                return m
        raise KeyError(f"no mode '{label}' (modes: {', '.join(m.label for m in self.modes)})")

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(m.label for m in self.modes)

    def is_stable(self) -> np.ndarray:
        """Per speed: every eigenvalue has a negative real part (beyond round-off)."""
        return self.all_eigenvalues.real.max(axis=1) < _REAL_TOLERANCE

    def to_dict(self) -> dict:
        """The ``gyrodesign modes --json`` contract, plus provenance."""
        return {
            "vehicle": self.vehicle_name,
            "acceleration": self.acceleration,
            "speeds": self.speeds.tolist(),
            "modes": {m.label: {"real": m.eigenvalues.real.tolist(),
                                "imag": m.eigenvalues.imag.tolist()} for m in self.modes},
            "critical_speeds": {m.label: list(m.critical_speeds) for m in self.modes},
            "method": "batched exact linearisation, numpy.linalg.eig, eigenvector-MAC "
                      "assignment tracking, Brent refinement to 1e-4 m/s",
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    def to_csv(self) -> str:
        """One row per speed: real, imaginary, frequency (Hz), damping ratio of every mode."""
        cols = {"speed_m_per_s": self.speeds}
        for m in self.modes:
            cols.update({f"{m.label}_real": m.eigenvalues.real, f"{m.label}_imag": m.eigenvalues.imag,
                         f"{m.label}_hz": m.frequency_hz, f"{m.label}_zeta": m.damping_ratio})
        return csv_text(cols)


def mode_coordinates(lin: LinearModel, eigenvalues: np.ndarray, eigenvectors: np.ndarray,
                     wheelbase: float) -> np.ndarray:
    """Eigenvectors (n, k, modes) in the coordinates of ``COORDINATES``: (n, 8, modes)."""
    names = {n: i for i, n in enumerate(lin.state_names)}
    lam = eigenvalues
    nonzero = np.abs(lam) > 1e-9
    safe = np.where(nonzero, lam, 1.0)

    def integrated(name):
        return np.where(nonzero, eigenvectors[:, names[name]] / safe, 0.0)

    def get(name):
        return eigenvectors[:, names[name]] if name in names else np.zeros_like(lam)

    A, E = lin.A, lin.E
    # The swing is weighted by sqrt(I_d / I_roll): a gyroscope swings through far larger angles
    # than the chassis rolls in every mode it joins, so a mode counts as a swing mode only when
    # the gyroscope's motion, not the chassis', carries its kinetic energy.
    if "swing" in names:
        s, r = names["swing_rate"], names["roll_rate"]
        swing = np.sqrt(E[:, s, s] / E[:, r, r])[:, None] * get("swing")
    else:
        swing = np.zeros_like(lam)
    tyres = []
    for force in ("rear_lateral_force", "front_lateral_force"):
        stiffness = np.abs(A[:, names[force], names["lateral_velocity"]])  # a(5,1) = -N C_lambda
        tyres.append(eigenvectors[:, names[force]] / np.maximum(stiffness, 1e-300)[:, None])
    return np.stack([integrated("lateral_velocity") / wheelbase, integrated("yaw_rate"),
                     get("roll"), get("steer"), swing, get("lean"), *tyres], axis=1)


def shares(coords: np.ndarray) -> dict[str, np.ndarray]:
    """Share of each shape coordinate in each mode (tyre slips summed as ``tyres``)."""
    energy = np.abs(coords[..., [COORDINATES.index(c) for c in _SHAPE], :]) ** 2
    total = np.maximum(energy.sum(axis=-2), 1e-300)
    out = {c: energy[..., i, :] / total for i, c in enumerate(_SHAPE)}
    out["tyres"] = out.pop("rear_tyre") + out.pop("front_tyre")
    return out


def classify(eigenvalues: np.ndarray, share: dict[str, np.ndarray]) -> np.ndarray:
    """The physical rules that name a mode (module docstring), for arrays of eigenvalues."""
    lam = np.asarray(eigenvalues)
    hz = np.abs(lam.imag) / (2 * np.pi)
    oscillatory = np.abs(lam.imag) > _REAL_TOLERANCE * np.maximum(1.0, np.abs(lam))
    rest_total = np.maximum(1.0 - share["swing"], 1e-300)
    rest = {k: v / rest_total for k, v in share.items() if k != "swing"}
    largest = np.max(np.stack(list(rest.values())), axis=0)
    rules = [
        ("tyre", share["tyres"] > 0.5),
        ("swing", share["swing"] > 0.5),
        ("weave-lean", (rest["lean"] > 0.4) & (hz < WEAVE_WOBBLE_BOUNDARY_HZ)),
        ("wobble", oscillatory & (hz >= WEAVE_WOBBLE_BOUNDARY_HZ) & (hz <= WOBBLE_MAX_HZ)
         & (rest["steer"] >= rest["roll"]) & (rest["tyres"] >= WOBBLE_MIN_TYRE_SHARE)),
        ("weave", oscillatory & (hz <= WOBBLE_MAX_HZ)),
        ("capsize", ~oscillatory & (np.abs(lam) < CAPSIZE_MAX_RATE) & (rest["roll"] >= largest)),
    ]
    return np.select([cond for _, cond in rules], [name for name, _ in rules], "other")


def _eig(lin: LinearModel) -> tuple[np.ndarray, np.ndarray]:
    a, _ = lin.standard_form()
    return stacked_eig(a)


def eigen_sweep(linear_at: Callable[[np.ndarray], LinearModel], speeds, wheelbase: float,
                refine: bool = True) -> ModeSweep:
    """Tracked, labelled modes of ``linear_at(speeds)`` with refined critical speeds
    (``speeds`` one speed or an increasing grid).

    ``linear_at`` maps an array of speeds to a :class:`LinearModel` (open or
    closed loop); it is called once for the grid and a few times per critical
    speed during refinement.
    """
    speeds = np.asarray(speeds, dtype=float)
    speeds = np.atleast_1d(speeds)         # one speed: its modes, named, with no crossing
    if speeds.ndim != 1 or speeds.size < 1 or np.any(np.diff(speeds) <= 0):
        raise ValueError("speeds must be a speed or an increasing sequence of speeds (m/s)")
    lin = linear_at(speeds)
    vals, vecs = _eig(lin)
    coords = mode_coordinates(lin, vals, vecs, wheelbase)
    vals, coords = track_modes(vals, coords)
    share = shares(coords)
    labels = classify(vals, share)  # (n, k)

    oscillating = np.abs(vals.imag) > _REAL_TOLERANCE * np.maximum(1.0, np.abs(vals))
    upper = np.sum(np.where(oscillating, np.sign(vals.imag), 0.0), axis=0) >= 0
    keep = list(np.nonzero(upper)[0])
    # Drop the lower half of a complex pair only where it is the mirror image of a kept track
    # at every speed; a track that is a distinct real root somewhere stays (else an unstable
    # real root could vanish from the named modes).
    for j in np.nonzero(~upper)[0]:
        mismatch = np.abs(vals[:, [j]] - np.conj(vals[:, keep])).max(axis=0)
        if mismatch.min() > 1e-6 * (1.0 + np.abs(vals[:, j]).max()):
            keep.append(j)
    keep = np.array(sorted(keep))
    votes = {}
    for j in keep:
        names, counts = np.unique(labels[:, j], return_counts=True)
        votes[j] = (str(names[np.argmax(counts)]), int(counts.max()))
    named = _unique_labels(votes)

    modes = []
    for j in keep:
        crit = _critical_speeds(linear_at, speeds, vals[:, j], coords[:, :, j], wheelbase, refine)
        part = {c: float(v[:, j].mean()) for c, v in share.items()}
        modes.append(Mode(named[j], vals[:, j].copy(), crit, part))
    modes.sort(key=lambda m: _ORDER.get(m.label.split("-")[0], 9))
    return ModeSweep(lin.vehicle_name, speeds, lin.acceleration, tuple(modes), vals)


_ORDER = {"capsize": 0, "weave": 1, "wobble": 2, "swing": 3, "tyre": 5, "other": 6}


def _unique_labels(best: dict[int, tuple[str, int]]) -> dict[int, str]:
    """Majority label per track; repeated labels numbered by how clearly they hold."""
    out: dict[int, str] = {}
    for label in sorted({lab for lab, _ in best.values()}):
        tracks = sorted((j for j in best if best[j][0] == label), key=lambda j: -best[j][1])
        for rank, j in enumerate(tracks):
            out[j] = label if rank == 0 else f"{label}-{rank + 1}"
    return out


def _critical_speeds(linear_at, speeds, track, coords, wheelbase, refine) -> tuple[float, ...]:
    re = track.real
    if np.all(np.abs(track) < 1e-9):
        return ()
    out = []
    for i in np.nonzero((re[:-1] > _REAL_TOLERANCE) & (re[1:] < -_REAL_TOLERANCE)
                        | (re[:-1] < -_REAL_TOLERANCE) & (re[1:] > _REAL_TOLERANCE))[0]:
        a, b = speeds[i], speeds[i + 1]
        if not refine:
            out.append(float(a - re[i] * (b - a) / (re[i + 1] - re[i])))
            continue

        def real_part(u, i=i):
            t = (u - a) / (b - a)
            target = (1 - t) * track[i] + t * track[i + 1]
            ref = coords[i] if t < 0.5 else coords[i + 1]
            lin = linear_at(np.array([u]))
            vals, vecs = _eig(lin)
            c = mode_coordinates(lin, vals, vecs, wheelbase)[0]
            mac = modal_assurance(ref[:, None], c)[0]
            cost = (1 - mac) + 0.5 * np.abs(vals[0] - target) / (np.abs(target) + np.abs(vals[0]) + 1)
            return vals[0][np.argmin(cost)].real

        fa, fb = real_part(a), real_part(b)
        if np.sign(fa) == np.sign(fb):  # the matched root disagrees with the grid: keep the grid's
            out.append(float(a - re[i] * (b - a) / (re[i + 1] - re[i])))
            continue
        out.append(float(brentq(real_part, a, b, xtol=CRITICAL_SPEED_TOLERANCE / 10)))
    return tuple(out)


def vehicle_modes(vehicle, speeds, acceleration: float = 0.0, refine: bool = True,
                  schedule=None) -> ModeSweep:
    """Modes of a vehicle over ``speeds`` (m/s) at ``acceleration`` (m/s^2).

    With a gain ``schedule`` (``stabilisers.active.GainSchedule``) the swing torque loop is
    closed: T_sigma = -K(u) x.

    Examples
    --------
    >>> import gyrodesign as gd
    >>> original = gd.with_stabiliser(gd.load_vehicle("reference"), "none")
    >>> sweep = gd.vehicle_modes(original, 30.0)        # one speed, or an increasing grid
    >>> wobble = next(m for m in sweep.modes if m.label == "wobble")
    >>> round(float(wobble.frequency_hz[0]), 1)
    7.9
    """
    model = vehicle_model(vehicle)
    if schedule is None:
        def linear_at(s):
            return linearise(model, s, acceleration)
    else:
        def linear_at(s):
            return closed_loop(linearise(model, s, acceleration), schedule)
    return eigen_sweep(linear_at, speeds, vehicle.steering.wheelbase, refine=refine)
