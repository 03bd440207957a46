"""Re-check a certificate file, trusting nothing in it that can be recomputed.

A certificate file (``ScheduleCertificate.save``) is a claim: these gains stabilise this
vehicle over this region, and here is the Lyapunov function that proves it.  Anyone can
edit the JSON, so ``verify_file``:

1. reads it strictly (``read_certificate``): the format, every key known and of its type,
   every array finite and of the shape its form needs; anything else is refused with one
   line (``ParameterError``: exit 2 on the command line);
2. checks the terms of the claim: a known form, a decay rate >= 0 and a margin > 0 (both
   finite), a jerk bound exactly for the jerk-bounded form, one P for the quadratic form,
   and cells that tile the stated region exactly;
3. ties it to its vehicle: the parameters in the file (the vehicle as certified, its gimbal
   actuated) hash to the digest stated beside them, the LPV matrices rebuilt from those
   parameters by the shared model are the ones in the file, and with ``vehicle`` given the
   parameters are that vehicle's with its gimbal actuated (the fields that differ are named);
4. rebuilds every cell's Bernstein coefficients from the LPV matrices and the schedule and
   re-checks every inequality with numpy (``lyapunov.verify``);
5. regenerates the statement from what it checked: a file whose stated statement says
   anything else is refused.

Each failure of 2-5 is a reason the certificate is invalid (exit 1), and the result says
what was verified: vehicle, digest, region, form, decay rate and cells.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..files import read_json
from ..stabilisers.active import GainSchedule, active_vehicle
from ..vehicle import load_vehicle
from ..vehicle.io import differing_fields, file_fields, vehicle_from_dict, vehicle_to_dict
from .lpv import LPVModel, checked_on_region, closed_loop_cells, lpv_form
from .lyapunov import FORMS, Certificate, proved_statement, verify
from .region import Region

__all__ = ["FORMAT", "Verification", "array_field", "certificate_fields", "differences",
           "pair_field", "parameters_digest", "schedule_field",
           "read_certificate", "verify_file"]

FORMAT = "gyrodesign certificate 2"
LPV_TOLERANCE = 1e-9     # relative: the rebuilt LPV matrices against the file's (residual ~1e-15)

# key: (types, required); the informational keys (segments, solver, timing) are read, not used
_NUMBER = (int, float)
_KEYS = {
    "format": (str, True), "vehicle": (str, True), "vehicle_sha256": (str, True),
    "vehicle_parameters": (dict, True), "proved": (bool, True), "statement": (str, True),
    "region": (dict, True), "form": (str, True), "decay_rate_1_s": (_NUMBER, True),
    "margin": (_NUMBER, True), "pieces": (int, True), "acceleration_pieces": (int, True),
    "solver": (str, True), "solver_status": (str, True),
    "solve_time_s": ((*_NUMBER, type(None)), False), "variables": (int, False),
    "lmi_blocks": (int, False), "scaling": (list, True), "nodes_m_s": (list, True),
    "jerk_m_s3": ((*_NUMBER, type(None)), True),
    "acceleration_nodes_m_s2": ((list, type(None)), True), "P": ((list, type(None)), True),
    "cells": (list, True), "segments": (list, False), "verification_notes": (list, False),
    "failing_alone": (list, False), "worst_per_cell": (list, False),
    "formulation": (str, False),
    # re-checked from the model when a certificate is loaded (certificate.from_dict)
    "counterexample": ((dict, type(None)), False), "counterexample_searched": (bool, False),
    "schedule": (dict, True), "lpv": (dict, True),
}


def parameters_digest(parameters: dict) -> str:
    """SHA-256 of a vehicle's parameters (file form) as canonical JSON: the certificate's
    fingerprint of its vehicle."""
    text = json.dumps(parameters, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Verification:
    """What ``verify_file`` checked and found."""

    valid: bool
    statement: str                 # regenerated from the checked contents, never read
    vehicle: str
    digest: str
    region: tuple[tuple[float, float], tuple[float, float]]
    form: str
    decay: float
    cells: int
    notes: tuple[str, ...] = ()

    def summary(self) -> str:
        """One line: the verdict and what it covers."""
        what = (f"vehicle '{self.vehicle}' (parameters sha256 {self.digest[:12]}, LPV form "
                f"rebuilt from them), form {self.form}, decay rate {self.decay:g} 1/s, "
                f"{self.cells} cells")
        if self.valid:
            return f"valid: {self.statement}; {what}"
        return f"INVALID ({what}): " + "; ".join(self.notes)

    def to_dict(self) -> dict:
        (u0, u1), (a0, a1) = self.region
        return {"valid": self.valid, "statement": self.statement, "vehicle": self.vehicle,
                "vehicle_sha256": self.digest, "speeds_m_s": [u0, u1],
                "accelerations_m_s2": [a0, a1], "form": self.form,
                "decay_rate_1_s": self.decay, "cells": self.cells, "notes": list(self.notes)}


# -- the strict reader ---------------------------------------------------------------------

def _bad(where: str, text: str) -> ParameterError:
    return ParameterError(f"certificate {where}: {text}" if where else f"certificate: {text}")


def _typed(data: dict, spec: dict, where: str) -> None:
    unknown = sorted(set(data) - set(spec))
    if unknown:
        raise _bad(where, f"{unknown[0]}: unknown key")
    for key, (kinds, required) in spec.items():
        if key not in data:
            if required:
                raise _bad(where, f"{key}: missing")
            continue
        value = data[key]
        # bool is an int in Python: only "proved" may be one
        if not isinstance(value, kinds) or (isinstance(value, bool) and kinds is not bool):
            raise _bad(where, f"{key} = {_short(value)}: wrong type")


def _short(value) -> str:
    text = json.dumps(value)
    return text if len(text) <= 40 else text[:37] + "..."


def array_field(value, where: str, ndim: int | None = None) -> np.ndarray:
    """A finite float array (of ``ndim`` dimensions if given), or a one-line refusal."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise _bad(where, "must be a rectangular array of numbers") from None
    if ndim is not None and array.ndim != ndim:
        raise _bad(where, f"has {array.ndim} dimensions: must have {ndim}")
    if not np.all(np.isfinite(array)):
        raise _bad(where, "must be finite numbers (no NaN or infinity)")
    return array


def pair_field(value, where: str) -> tuple[float, float]:
    pair = array_field(value, where, 1)
    if pair.size != 2:
        raise _bad(where, "must be [LOW, HIGH]")
    return float(pair[0]), float(pair[1])


def _lpv(data) -> LPVModel:
    if not isinstance(data, dict) or set(data) != {"state_names", "input_names", "B", "force",
                                                   "residual", "pieces"}:
        raise _bad("lpv", "must hold state_names, input_names, B, force, residual and pieces")
    names, inputs = data["state_names"], data["input_names"]
    if not all(isinstance(x, list) and all(isinstance(s, str) for s in x)
               for x in (names, inputs)):
        raise _bad("lpv", "state_names and input_names must be lists of names")
    n = len(names)
    pieces = data["pieces"]
    if not isinstance(pieces, dict) or set(pieces) != {"driving", "braking"}:
        raise _bad("lpv.pieces", "must be the pieces driving and braking")
    arrays = {}
    for piece, terms in pieces.items():
        if not isinstance(terms, dict) or set(terms) != {"A", "T"}:
            raise _bad(f"lpv.pieces.{piece}", "must hold A and T")
        A, T = (array_field(terms[k], f"lpv.pieces.{piece}.{k}", 4) for k in ("A", "T"))
        if A.shape[2:] != (n, n) or T.shape[2:] != (n, n):
            raise _bad(f"lpv.pieces.{piece}", f"A and T must be polynomials of {n}x{n} matrices")
        arrays[piece] = (A, T)
    B = array_field(data["B"], "lpv.B", 2)
    if B.shape != (n, len(inputs)):
        raise _bad("lpv.B", f"shape {B.shape}: must be ({n}, {len(inputs)})")
    residual = data["residual"]
    if not isinstance(residual, _NUMBER) or isinstance(residual, bool):
        raise _bad("lpv.residual", "must be a number")
    return LPVModel(tuple(names), arrays, B, array_field(data["force"], "lpv.force", 2),
                    tuple(inputs), float(residual))


def schedule_field(data) -> GainSchedule:
    if not isinstance(data, dict):
        raise _bad("schedule", "must be a table")
    try:
        weights = data.get("weights") or []
        return GainSchedule(tuple(array_field(data["speeds"], "schedule.speeds", 1)),
                            array_field(data["gains"], "schedule.gains"),
                            tuple(map(tuple, array_field(weights, "schedule.weights").tolist())),
                            str(data.get("source", "")),
                            tuple(array_field(data.get("accelerations", [0.0]),
                                         "schedule.accelerations", 1)))
    except KeyError as exc:
        raise _bad("schedule", f"{exc.args[0]}: missing") from None


def _cells(listed) -> list[tuple]:
    out = []
    for k, cell in enumerate(listed):
        where = f"cells[{k}]"
        if not isinstance(cell, dict) or set(cell) != {"speeds", "accelerations", "piece"}:
            raise _bad(where, "must hold speeds, accelerations and piece")
        if cell["piece"] not in ("driving", "braking"):
            raise _bad(f"{where}.piece", f"{_short(cell['piece'])}: must be driving or braking")
        out.append((pair_field(cell["speeds"], f"{where}.speeds"),
                    pair_field(cell["accelerations"], f"{where}.accelerations"), cell["piece"]))
    if not out:
        raise _bad("cells", "no cells")
    return out


def read_certificate(path: str | Path) -> dict:
    """The certificate file's contents, typed and shaped (``certificate_fields``)."""
    return certificate_fields(read_json(path, "certificate"), f"certificate '{path}'")


def certificate_fields(data, what: str = "certificate") -> dict:
    """A certificate's content (``ScheduleCertificate.to_dict``) typed and shaped: numpy
    arrays, an ``LPVModel``, a ``GainSchedule``, cells as tuples; or ``ParameterError``
    naming what is wrong."""
    if not isinstance(data, dict) or not isinstance(data.get("format"), str) \
            or not data["format"].startswith("gyrodesign certificate"):
        raise ParameterError(f"{what}: not a gyrodesign certificate")
    if data["format"] != FORMAT:
        raise ParameterError(f"{what}: format {data['format']!r} (this gyrodesign "
                             f"reads {FORMAT!r}, which carries the vehicle's parameters): "
                             "certify again")
    _typed(data, _KEYS, "")
    _typed(data["region"], {"speeds_m_s": (list, True), "accelerations_m_s2": (list, True)},
           "region")
    out = dict(data)
    out["region"] = (pair_field(data["region"]["speeds_m_s"], "region.speeds_m_s"),
                     pair_field(data["region"]["accelerations_m_s2"], "region.accelerations_m_s2"))
    out["lpv"] = _lpv(data["lpv"])
    out["schedule"] = schedule_field(data["schedule"])
    out["cells"] = _cells(data["cells"])
    out["nodes_m_s"] = array_field(data["nodes_m_s"], "nodes_m_s", 1)
    out["scaling"] = array_field(data["scaling"], "scaling", 2)
    if np.any(out["scaling"] <= 0):
        raise _bad("scaling", "must be positive (a diagonal change of coordinates)")
    if not 1 <= data["acceleration_pieces"] <= 16:
        raise _bad("acceleration_pieces", f"= {data['acceleration_pieces']}: must be 1 to 16")
    if data["P"] is not None:
        out["P"] = array_field(data["P"], "P")
    if data["acceleration_nodes_m_s2"] is not None:
        out["acceleration_nodes_m_s2"] = array_field(data["acceleration_nodes_m_s2"],
                                                "acceleration_nodes_m_s2", 1)
    return out


# -- the checks ----------------------------------------------------------------------------

def tiling_problem(cells, speed_range, acceleration_range) -> str | None:
    """None if ``cells`` ((speeds), (accelerations), piece) tile speed_range x acceleration_range
    exactly: speed intervals contiguous from u_min to u_max, and on each of them acceleration
    intervals contiguous from a_min to a_max; else what is wrong."""
    by_speed: dict = {}
    for s, a, _ in cells:
        by_speed.setdefault(s, set()).add(a)
    intervals = sorted(by_speed)
    ends = [speed_range[0]] + [u for iv in intervals for u in iv] + [speed_range[1]]
    # [u_min, a, b, b, c, ..., z, u_max]: every consecutive pair must meet
    if any(x != y for x, y in zip(ends[::2], ends[1::2])) \
            or any(lo >= hi for lo, hi in intervals):
        return (f"the cells' speed intervals do not tile {speed_range[0]:g}-{speed_range[1]:g} m/s "
                f"exactly (they are {', '.join(f'{lo:g}-{hi:g}' for lo, hi in intervals)})")
    a_min, a_max = acceleration_range
    for iv in intervals:
        accels = sorted(by_speed[iv])
        if a_min == a_max:
            fine = accels == [(a_min, a_max)]
        else:
            a_ends = [a_min] + [x for ac in accels for x in ac] + [a_max]
            fine = all(x == y for x, y in zip(a_ends[::2], a_ends[1::2])) \
                and all(lo < hi for lo, hi in accels)
        if not fine:
            return (f"on {iv[0]:g}-{iv[1]:g} m/s the cells do not tile a_x in "
                    f"[{a_min:g}, {a_max:g}] m/s^2 exactly")
    return None


def _terms_problems(d: dict) -> list[str]:
    """The claim's own terms: form, decay, margin, jerk and the shape of P for the form."""
    notes = []
    form, decay, margin, jerk = d["form"], d["decay_rate_1_s"], d["margin"], d["jerk_m_s3"]
    if form not in FORMS:
        return [f"form {form!r} is not one gyrodesign knows ({', '.join(FORMS)})"]
    if not (math.isfinite(decay) and decay >= 0):
        notes.append(f"decay rate {decay:g} 1/s: a proof needs a finite rate >= 0")
    if not (math.isfinite(margin) and margin > 0):
        notes.append(f"margin {margin:g}: a proof needs a finite margin > 0")
    if (form == "jerk-bounded") != (jerk is not None):
        notes.append("a jerk bound belongs to the jerk-bounded form, and only to it")
    elif jerk is not None and not (math.isfinite(jerk) and jerk >= 0):
        notes.append(f"jerk bound {jerk:g} m/s^3: must be finite and >= 0")
    (u0, u1), (a0, a1) = d["region"]
    if not (0 < u0 < u1 and a0 <= a1):
        notes.append(f"region {u0:g}-{u1:g} m/s x [{a0:g}, {a1:g}] m/s^2: needs 0 < u_min < "
                     "u_max and a_min <= a_max")
    if form == "frozen-speed" and (a0, a1) != (0.0, 0.0):
        notes.append("the frozen-speed form proves constant speeds only (a_x = 0)")
    if form == "jerk-bounded" and a0 == a1:
        notes.append("the jerk-bounded form needs an acceleration interval")
    return notes


def _expected_P_shape(d: dict, n: int) -> tuple:
    nodes = d["nodes_m_s"].size
    if d["form"] == "frozen-speed":
        return (len(d["cells"]), 2, n, n)
    if d["form"] == "jerk-bounded":
        accel = d["acceleration_nodes_m_s2"]
        return (nodes, 0 if accel is None else accel.size, n, n)
    return (nodes, n, n)


def _vehicle_problems(d: dict, vehicle) -> list[str]:
    """The vehicle parameters against their digest, the file's LPV matrices against those
    rebuilt from the parameters, and (``vehicle`` given) the parameters against it."""
    params = d["vehicle_parameters"]
    notes = []
    if parameters_digest(params) != d["vehicle_sha256"]:
        notes.append("the vehicle parameters do not hash to the digest stated beside them")
    own = vehicle_from_dict(params)
    if own.name != d["vehicle"]:
        notes.append(f"the certificate names vehicle {d['vehicle']!r} but its parameters are "
                     f"{own.name!r}'s")
    rebuilt, stored = lpv_form(active_vehicle(own)), d["lpv"]
    try:        # the form exact on the region it speaks of (with a margin)
        checked_on_region(active_vehicle(own), rebuilt, Region(*d["region"]))
    except ParameterError as exc:
        notes.append(f"the vehicle's LPV form does not hold on the certificate's region: {exc}")
    worst = _lpv_difference(rebuilt, stored)
    if worst > LPV_TOLERANCE:
        notes.append(f"the LPV matrices in the file are not the vehicle's (rebuilt from its "
                     f"parameters they differ by {worst:.2g}, relative)")
    if vehicle is not None:
        given = load_vehicle(vehicle) if isinstance(vehicle, (str, Path)) else vehicle
        differ = differences(vehicle_to_dict(active_vehicle(given)), params)
        if differ:
            notes.append(f"not a certificate of vehicle '{given.name}': "
                         + ", ".join(differ[:6]) + (" ..." if len(differ) > 6 else ""))
    return notes


def _lpv_difference(a: LPVModel, b: LPVModel) -> float:
    if a.state_names != b.state_names or a.input_names != b.input_names:
        return math.inf
    pairs = [(a.B, b.B), (a.force, b.force)]
    for piece in ("driving", "braking"):
        pairs += list(zip(a.pieces[piece], b.pieces[piece]))
    worst = 0.0
    for x, y in pairs:
        if x.shape != y.shape:
            return math.inf
        worst = max(worst, float(np.abs(x - y).max() / max(np.abs(x).max(), 1e-300)))
    return worst


def differences(mine: dict, theirs: dict) -> list[str]:
    """The dotted fields where two vehicles' parameters differ, each with both values."""
    mine = json.loads(json.dumps(mine))           # tuples as lists, like the file's
    a, b = file_fields(mine), file_fields(theirs)
    return [f"{key}: file {_short(a.get(key))}, certificate {_short(b.get(key))}"
            for key in differing_fields(mine, theirs)]


def rebuilt_cells(d: dict, lpv: LPVModel, schedule, region: Region):
    """The cells as the schedule and the LPV matrices make them, in the file's balancing."""
    intervals = list(dict.fromkeys(c[0] for c in d["cells"]))
    scales = {}
    for cell, row in zip(d["cells"], d["scaling"]):
        scales.setdefault(cell[0], row)
    if d["form"] == "frozen-speed":
        return [cell for iv in intervals
                for cell in closed_loop_cells(lpv, schedule, Region(iv),
                                              edges=np.array(iv), scale=scales[iv])]
    return closed_loop_cells(lpv, schedule, region, edges=d["nodes_m_s"],
                             scale=np.array([scales[iv] for iv in intervals]),
                             accel_pieces=d["acceleration_pieces"])


def verify_file(path: str | Path, vehicle=None) -> Verification:
    """Re-check a certificate file (module doc); ``vehicle`` (a ``Vehicle``, a shipped set
    name or a file): also confirm the certificate is that vehicle's.  (``gd.verify_file``
    reads this kind and the box certificates: ``box_certificate.verify_file``.)"""
    d = read_certificate(path)
    statement, notes, _ = checked(d, vehicle)
    return Verification(not notes, statement, d["vehicle"], d["vehicle_sha256"], d["region"],
                        d["form"], float(d["decay_rate_1_s"]), len(d["cells"]), tuple(notes))


def checked(d: dict, vehicle=None) -> tuple[str, list[str], Certificate | None]:
    """Every check of the module doc on the fields ``d`` (``certificate_fields``): (the
    statement regenerated from the checked contents, or "", why the certificate is not
    valid -- empty if it is --, and, if it got so far, the certificate on the rebuilt cells
    with the re-check of its inequalities as its ``check``)."""
    lpv, schedule, (speeds, accels) = d["lpv"], d["schedule"], d["region"]
    n = len(lpv.state_names)
    notes = _terms_problems(d)
    if d["form"] not in FORMS:
        return "", notes, None
    notes += _vehicle_problems(d, vehicle)
    tiling = tiling_problem(d["cells"], speeds, accels)
    if tiling:
        notes.append(tiling)
    nodes = np.unique([u for cell in d["cells"] for u in cell[0]])
    if not tiling and not np.array_equal(nodes, d["nodes_m_s"]):
        notes.append("the speed nodes of P are not the cells' edges")
    if len(d["scaling"]) != len(d["cells"]) or d["scaling"].shape[1] != n:
        notes.append(f"scaling: one row of {n} per cell needed")
    if d["P"] is None:
        notes.append("the certificate has no Lyapunov matrices (nothing was proved)")
    elif d["P"].shape != _expected_P_shape(d, n):
        notes.append(f"P has shape {d['P'].shape}: form {d['form']} on these cells needs "
                     f"{_expected_P_shape(d, n)}")
    if notes:
        return "", notes, None
    try:
        region = Region(speeds, accels)
        cells = rebuilt_cells(d, lpv, schedule, region)
    except ParameterError as exc:
        return "", [f"the cells cannot be rebuilt from the schedule: {exc}"], None
    if [(c.speed_range, c.acceleration_range, c.piece) for c in cells] != d["cells"]:
        return "", ["the cells listed are not those the schedule and the model make of the "
                    "region (set-points, acceleration cells or polynomial pieces)"], None
    cert = Certificate(d["form"], float(d["decay_rate_1_s"]), float(d["margin"]), nodes,
                       tuple(cells), P=d["P"], jerk=d["jerk_m_s3"],
                       accel_nodes=d["acceleration_nodes_m_s2"])
    check = verify(cert)
    cert = replace(cert, check=check)
    notes += check.notes
    statement = proved_statement(cert, region)
    if check.ok and d["statement"] != statement:
        notes.append("the statement in the file is not what its contents prove "
                     f"(they prove: {statement})")
    if check.ok and not d["proved"]:
        notes.append("the inequalities hold although the file says not proved")
    return statement, notes, cert
