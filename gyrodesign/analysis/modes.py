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
* ``capsize``: real, slow (|lambda| < 15 1/s) and dominated by roll, the slowest such root
  at its speed (with a passive gyroscope a second, faster one coexists);
* ``castering``: real and dominated by steer (the front assembly trailing its contact,
  Meijaard et al. 2007);
* anything else is ``other``.

A track is named by the rules' majority over the speeds where it is a mode of its own.  A
complex pair is one mode: its lower member is the conjugate of another track's eigenvalue,
and a track's eigenvalues are NaN where it is that (in JSON, null); a track that is only
ever that is dropped.  Where two real roots meet and become a pair, the tracker hands the
upper member to either; it goes to the better-named track (a named mode before a tyre mode
before "other"), so that capsize does not vanish where it pairs with another's real root.
The names capsize, weave, wobble, weave-lean, swing and castering go to one track at most,
by the assignment that keeps the most votes (a scooter's weave, above 4.5 Hz at speed,
votes "wobble" there, but the wobble proper holds that name at more speeds), and only to a
track whose own speeds give it at a third of them; a tyre mode is named by the tyre whose
slip carries more of it (``tyre-rear``, ``tyre-front``); repeated tyre and other names are
numbered.

Critical speeds are where a tracked mode's real part changes sign between
grid points, refined by Brent's method on the same mode (re-linearised,
matched by eigenvector) to 1e-4 m/s.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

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
# the names one mode at most may have (``_assigned``); tyre modes and "other" are numbered
UNIQUE = ("capsize", "weave", "wobble", "weave-lean", "swing", "castering")
UNIQUE_MIN_SHARE = 1 / 3
MAX_TRACKING_STEP = 0.5   # m/s (``_bridged``)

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
            # null where the track is the conjugate of another mode's eigenvalue
            "modes": {m.label: {"real": _nullable(m.eigenvalues.real),
                                "imag": _nullable(m.eigenvalues.imag)} for m in self.modes},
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


def _nullable(values: np.ndarray) -> list:
    """A list for JSON with None (null) for NaN."""
    return [None if np.isnan(x) else float(x) for x in values]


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
    oscillatory = _oscillating(lam)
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
    ]
    # capsize: the slowest of the real, roll-led roots no rule above has named (a neutral
    # free swing, lambda = 0, is the swing's)
    named = np.any([cond for _, cond in rules], axis=0)
    rules += [
        ("capsize", _slowest(lam, ~named & ~oscillatory & (np.abs(lam) < CAPSIZE_MAX_RATE)
                             & (rest["roll"] >= largest))),
        ("castering", ~oscillatory & (rest["steer"] >= largest)),
    ]
    return np.select([cond for _, cond in rules], [name for name, _ in rules], "other")


def _slowest(lam: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """Of the ``candidates`` at each speed (the last axis: the modes), only the one of
    smallest |lambda|: with a passive gyroscope two roll-led real roots coexist, and the
    capsize is the slow one."""
    if lam.ndim == 0:
        return candidates
    size = np.where(candidates, np.abs(lam), np.inf)
    first = np.argmin(size, axis=-1)
    out = np.zeros_like(candidates)
    np.put_along_axis(out, first[..., None], True, axis=-1)
    return out & candidates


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
    # Tracked on a grid no coarser than MAX_TRACKING_STEP, so that names stay with their
    # eigenvalues however coarse the grid asked for (``at``: its points in it).
    grid, at = _bridged(speeds)
    lin = linear_at(grid)
    vals, vecs = _eig(lin)
    coords = mode_coordinates(lin, vals, vecs, wheelbase)
    vals, coords = track_modes(vals, coords)
    # Name the tracks, give each complex pair's upper member to the better-named track of
    # the two, and name them again on the result (``_owned_pairs``).
    named = _named_tracks(vals, coords)[1]
    rank = {j: (2, -UNIQUE.index(label)) if label in UNIQUE else
            (1 if label.startswith("tyre") else 0, 0) for j, label in named.items()}
    vals, coords = _owned_pairs(vals, coords, rank)
    mirror, named = _named_tracks(vals, coords)
    share = shares(coords)
    # A track that is somewhere a mode of its own is kept; where it is the lower member of
    # a complex pair (the conjugate of another track's eigenvalue) it is not a mode, and its
    # eigenvalues there are NaN (module doc).
    modes = []
    for j in sorted(named):
        track = np.where(mirror[:, j], np.nan + 1j * np.nan, vals[:, j])
        crit = _critical_speeds(linear_at, grid, track, coords[:, :, j], wheelbase, refine)
        if np.all(np.isnan(track[at])) and not crit:
            continue       # a mode of its own only between the speeds asked for
        part = {c: float(v[~mirror[:, j], j].mean()) for c, v in share.items()}
        modes.append(Mode(named[j], track[at], crit, part))
    modes.sort(key=lambda m: _ORDER.get(m.label.split("-")[0], 9))
    return ModeSweep(lin.vehicle_name, speeds, lin.acceleration, tuple(modes), vals[at])


def _bridged(speeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``speeds`` with points inserted where two are more than MAX_TRACKING_STEP apart, and
    the indices of ``speeds`` in the result.  On a 3 m/s grid two real roots that have just
    split from a pair (the reference at 3 m/s) were matched the wrong way round."""
    parts = np.maximum(np.ceil(np.diff(speeds) / MAX_TRACKING_STEP), 1).astype(int)
    if speeds.size < 2 or parts.max() == 1:
        return speeds, np.arange(speeds.size)
    grid = np.concatenate([np.linspace(a, b, k + 1)[:-1]
                           for a, b, k in zip(speeds[:-1], speeds[1:], parts)] + [speeds[-1:]])
    grid[np.concatenate([[0], np.cumsum(parts)])] = speeds     # the asked speeds exactly
    return grid, np.concatenate([[0], np.cumsum(parts)])


_ORDER = {"capsize": 0, "weave": 1, "wobble": 2, "swing": 3, "castering": 4, "tyre": 5, "other": 6}


def _oscillating(vals: np.ndarray) -> np.ndarray:
    return np.abs(vals.imag) > _REAL_TOLERANCE * np.maximum(1.0, np.abs(vals))


def _mirrors(vals: np.ndarray) -> np.ndarray:
    """(n, k): the lower member of a complex pair, whose upper conjugate is another track's
    (the spectrum of a real matrix holds both)."""
    return _oscillating(vals) & (vals.imag < 0)


def _named_tracks(vals: np.ndarray, coords: np.ndarray) -> tuple[np.ndarray, dict[int, str]]:
    """(the mirror mask, {track: name} of every track that is a mode of its own somewhere):
    the rules of ``classify`` at every speed, tallied over the speeds where the track is its
    own mode, names assigned by ``_assigned`` and numbered by ``_unique_labels``."""
    mirror = _mirrors(vals)
    labels = classify(vals, shares(coords))
    tallies = {}
    for j in np.nonzero((~mirror).any(axis=0))[0]:
        names, counts = np.unique(labels[~mirror[:, j], j], return_counts=True)
        tallies[int(j)] = {str(k): int(c) for k, c in zip(names, counts)}
    return mirror, _unique_labels(_tyre_names(_assigned(tallies), coords, mirror))


def _owned_pairs(vals: np.ndarray, coords: np.ndarray, rank: dict[int, tuple[int, int]]):
    """Give the upper member of each complex pair to the track of higher ``rank`` (a named
    mode, in the order of ``UNIQUE``, before a tyre mode before "other"; then the one that is
    a mode of its own at more speeds).  Where two real roots meet and become a pair, which
    track the tracker hands the upper member is arbitrary (their eigenvectors coincide
    there): without this a mode such as capsize would vanish, as the lower member, where it
    pairs with another's real root."""
    own = (~_mirrors(vals)).sum(axis=0)
    score = {j: (*rank.get(j, (-1, 0)), int(own[j])) for j in range(vals.shape[1])}
    vals, coords = vals.copy(), coords.copy()
    for i, j in zip(*np.nonzero(_mirrors(vals))):
        partner = int(np.argmin(np.abs(vals[i] - np.conj(vals[i, j]))))
        if partner != j and score[j] > score[partner]:
            vals[i, [j, partner]] = vals[i, [partner, j]]
            coords[i, :, [j, partner]] = coords[i, :, [partner, j]]
    return vals, coords


def _assigned(tallies: dict[int, dict]) -> dict[int, tuple[str, int]]:
    """Each track's name and the speeds that vote for it: a name of ``UNIQUE`` goes to one
    track at most, the assignment that keeps the most votes (``linear_sum_assignment``), so
    that where two tracks both look like the wobble at some speeds (a scooter's weave rises
    above 4.5 Hz), the one that is the wobble at more speeds is, and the other takes the name
    its own speeds give next -- if they give it at a third of them at least
    (``UNIQUE_MIN_SHARE``).  A track left without one is named by its repeatable votes
    (tyre) or "other"."""
    tracks = list(tallies)
    generic = []
    for j in tracks:
        counts = {k: int(v) for k, v in tallies[j].items() if k not in UNIQUE}
        best = max(counts, key=counts.get) if counts else "other"
        generic.append((best, counts.get(best, 0)))
    forbidden = 10 * (1 + max((int(c) for t in tallies.values() for c in t.values()), default=0))
    cost = np.full((len(tracks), len(UNIQUE) + len(tracks)), 0.0)
    for r, j in enumerate(tracks):
        least = max(1, UNIQUE_MIN_SHARE * sum(int(c) for c in tallies[j].values()))
        cost[r, :len(UNIQUE)] = [-tallies[j][k] if tallies[j].get(k, 0) >= least else forbidden
                                 for k in UNIQUE]
        cost[r, len(UNIQUE):] = -generic[r][1]
    # weave-lean is the branch the weave splits into (paper sec. 4): a track's weave-lean
    # votes count for the weave as well, so that where another track holds weave-lean at
    # more speeds, the weave that turns lean-led at speed (a scooter's) is still the weave
    w = UNIQUE.index("weave")
    for r, j in enumerate(tracks):
        family = tallies[j].get("weave", 0) + tallies[j].get("weave-lean", 0)
        least = max(1, UNIQUE_MIN_SHARE * sum(int(c) for c in tallies[j].values()))
        if tallies[j].get("weave", 0) and family >= least:
            cost[r, w] = -family
    # lazy on purpose: scipy.optimize is half a second of every import of gyrodesign.analysis,
    # which a design map's worker pays for eigenvalues alone
    from scipy.optimize import linear_sum_assignment

    rows, cols = linear_sum_assignment(cost)
    return {tracks[r]: ((UNIQUE[c], int(tallies[tracks[r]].get(UNIQUE[c], 0)))
                        if c < len(UNIQUE) else generic[r]) for r, c in zip(rows, cols)}


def _tyre_names(votes: dict[int, tuple[str, int]], coords, mirror) -> dict[int, tuple[str, int]]:
    """A tyre mode named by the tyre whose slip carries more of it: tyre-rear, tyre-front."""
    rear, front = (COORDINATES.index(c) for c in ("rear_tyre", "front_tyre"))
    out = dict(votes)
    for j, (label, count) in votes.items():
        if label == "tyre":
            own = ~mirror[:, j]
            energy = np.abs(coords[own][:, [rear, front], j]) ** 2
            share_rear = (energy[:, 0] / np.maximum(energy.sum(axis=1), 1e-300)).mean()
            out[j] = ("tyre-rear" if share_rear >= 0.5 else "tyre-front", count)
    return out


def _unique_labels(best: dict[int, tuple[str, int]]) -> dict[int, str]:
    """Majority label per track; repeated labels numbered by how clearly they hold."""
    out: dict[int, str] = {}
    for label in sorted({lab for lab, _ in best.values()}):
        tracks = sorted((j for j in best if best[j][0] == label), key=lambda j: -best[j][1])
        for rank, j in enumerate(tracks):
            out[j] = label if rank == 0 else f"{label}-{rank + 1}"
    return out


def _critical_speeds(linear_at, speeds, track, coords, wheelbase, refine) -> tuple[float, ...]:
    from scipy.optimize import brentq   # lazy on purpose: as in _assigned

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
