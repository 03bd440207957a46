"""Certify a gain schedule over a region and a box of uncertain parameters; save and re-check.

``certify_over_box`` builds the exact descriptor form over the box (``box.py``), the closed
loop's cells, and solves the Lyapunov LMIs (``box_lyapunov.py``); when the proof fails it
searches for a counterexample (``box_search.py``) and says which: proved, refuted (a vehicle
of the box and a constant speed at which the loop provably does not decay, its eigenvalue
shown), not proved (no counterexample found), or unknown (the solver did not decide).

The certificate file (format ``FORMAT``) holds the nominal vehicle's parameters and their
digest, the uncertain intervals, the schedule, the cells' spans and balancings and the P
corner matrices.  ``verify_box_fields`` trusts none of it that it can recompute: it checks
the digest, validates the intervals against the vehicle again, rebuilds the form from the
vehicle and the cells from the schedule (they must be the file's, tiling the region and the
box exactly), re-checks every inequality with numpy and regenerates the statement.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..files import read_json
from ..stabilisers.active import GainSchedule, active_vehicle
from ..vehicle import Vehicle, load_vehicle
from ..vehicle.io import vehicle_from_dict, vehicle_to_dict
from .box import BoxCell, BoxForm, box_cells, region_form
from .box_lyapunov import BOX_FORMS, P_OVER_BOX, BoxCertificate, certify_box, verify_box
from .box_search import find_box_counterexample
from .certificate import Attempt, assumptions
from .counterexample import Counterexample
from .lpv import speed_edges
from .lyapunov import Check, Verdict
from .region import Region
from .uncertainty import MAX_UNCERTAIN, Uncertainty, parse_uncertain
from .verification import (Verification, array_field, differences, pair_field,
                           parameters_digest, schedule_field, verify_file as verify_exact_file)

__all__ = ["BOX_FORMAT", "BoxScheduleCertificate", "certify_over_box", "verify_box_fields",
           "verify_file"]

BOX_FORMAT = "gyrodesign box certificate 1"


def _form_of(region: Region) -> str:
    if region.frozen:
        return "frozen-speed"
    return "jerk-bounded" if region.jerk is not None else "parameter-dependent"


@dataclass(frozen=True)
class BoxScheduleCertificate(Attempt):
    """A certificate attempt for one schedule over a region and a box of vehicles."""

    vehicle: Vehicle
    schedule: GainSchedule
    region: Region
    uncertainty: Uncertainty
    pieces: int
    accel_pieces: int
    box_pieces: int
    form: BoxForm
    result: BoxCertificate
    counterexample: Counterexample | None = None
    searched: bool = False

    def assumptions(self) -> str:
        return assumptions(self.vehicle) + ("; the uncertain parameters constant in time"
                                            if len(self.uncertainty) else "")

    def segments(self) -> list[dict]:
        """Per speed cell: proved, failing (its LMI problem not solved) and the margin."""
        r, out = self.result, {}
        worst = r.check.worst or [None] * len(r.cells)
        failing = {r.cells[i].speed_range for i in r.failing}
        for cell, w in zip(r.cells, worst):
            entry = out.setdefault(cell.speed_range, {
                "speeds": list(cell.speed_range), "proved": self.proved, "margin": None,
                "fails_alone": cell.speed_range in failing})
            if w is not None:
                entry["margin"] = -w if entry["margin"] is None else min(entry["margin"], -w)
        return list(out.values())

    def box_text(self) -> str:
        if not len(self.uncertainty):
            return "the vehicle as given"
        return "every vehicle with " + "; ".join(p.text() for p in self.uncertainty.parameters)

    def statement(self) -> str:
        """Proved, refuted (the counterexample), not proved (none found) or unknown."""
        r = self.result
        where = f"{self.region.text()} and {self.box_text()}"
        if self.proved:
            rate = f"exponentially with rate {r.decay:g} 1/s" if r.decay else "asymptotically"
            kind = {"frozen-speed": "affine in speed on each speed cell",
                    "parameter-dependent": "continuous and piecewise affine in speed"}.get(
                r.form, f"continuous and piecewise bilinear in (u, a_x), with |a_x'| <= "
                        f"{r.jerk or 0:g} m/s^3")
            over = ("" if not len(self.uncertainty) else
                    ", multilinear in the uncertain parameters" if r.p_over_box == "multilinear"
                    else ", one for every vehicle of each sub-box")
            function = "x^T Q^-1 x with Q" if r.p_over_box == "dual" else "x^T E^T P E x with P"
            return (f"proved: the closed loop is stable {rate} for {where}, by a Lyapunov "
                    f"function {function} {kind}{over}, checked by numpy on "
                    f"{len(r.cells)} cells")
        why = r.status
        if r.failing:
            spans = list(dict.fromkeys(r.cells[i].speed_range for i in r.failing))
            why += "; failing speed cells: " + ", ".join(f"{a:g}-{b:g} m/s" for a, b in spans[:6])
        if r.check.notes:
            why += "; the re-check refused the answer: " + "; ".join(r.check.notes[:2])
        if self.verdict is Verdict.REFUTED:
            return f"refuted: the loop is not stable for {where}: {self.counterexample.text()} ({why})"
        if self.searched:
            low, high = self.region.acceleration_range
            why += ("; no counterexample found over the speeds and the box" if low <= 0 <= high
                    else "; no counterexample searched: the region holds no constant speed")
        return f"{self.verdict.value} for {where} ({why})"

    def summary(self) -> dict:
        r = self.result
        return {"proved": self.proved, "verdict": self.verdict.value,
                "statement": self.statement(), "uncertain": self.uncertainty.to_dict(),
                "form": r.form, "p_over_box": r.p_over_box, "solver_status": r.status,
                "solve_time_s": r.solve_time_s, "variables": r.variables,
                "lmi_blocks": r.blocks, "cells": len(r.cells),
                "lpv_residual": self.form.residual,
                "counterexample": None if self.counterexample is None else
                self.counterexample.to_dict()}

    def to_dict(self, timing: bool = True) -> dict:
        r = self.result
        parameters = vehicle_to_dict(active_vehicle(self.vehicle))
        return {
            "format": BOX_FORMAT, "vehicle": self.vehicle.name,
            "vehicle_sha256": parameters_digest(parameters), "vehicle_parameters": parameters,
            "uncertain": self.uncertainty.to_dict(), "proved": self.proved,
            "statement": self.statement(),
            "region": {"speeds_m_s": list(self.region.speed_range),
                       "accelerations_m_s2": list(self.region.acceleration_range),
                       "jerk_m_s3": self.region.jerk},
            "form": r.form, "p_over_box": r.p_over_box, "decay_rate_1_s": r.decay,
            "margin": r.margin, "pieces": self.pieces, "acceleration_pieces": self.accel_pieces,
            "box_pieces": self.box_pieces, "solver": r.solver, "solver_status": r.status,
            "solve_time_s": r.solve_time_s if timing else None, "variables": r.variables,
            "lmi_blocks": r.blocks, "speed_edges_m_s": _edges(r.cells),
            "cells": [{"speeds": list(c.speed_range), "accelerations": list(c.acceleration_range),
                       "box": [list(b) for b in c.box], "piece": c.piece,
                       "scale": c.scale.tolist()} for c in r.cells],
            "P": None if r.P is None else np.asarray(r.P).tolist(),
            "verification_notes": list(r.check.notes),
            "counterexample": None if self.counterexample is None else
            self.counterexample.to_dict(),
            "counterexample_searched": self.searched,
            "schedule": self.schedule.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: dict) -> "BoxScheduleCertificate":
        """The certificate back, proved only if ``verify_box_fields`` holds on it."""
        d, notes, cert, form = verify_box_fields(data)
        if cert is None:
            raise ParameterError("box certificate: " + "; ".join(notes))
        vehicle = vehicle_from_dict(d["vehicle_parameters"])
        counter = None
        if isinstance(data.get("counterexample"), dict):
            counter = Counterexample.from_dict(data["counterexample"])
            if not counter.recheck(vehicle, d["schedule"]):
                counter = None
        return cls(vehicle, d["schedule"], d["region"], d["uncertainty"], d["pieces"],
                   d["acceleration_pieces"], d["box_pieces"], form, cert, counter,
                   bool(data.get("counterexample_searched", False)))


def _edges(cells) -> list[float]:
    return sorted({u for c in cells for u in c.speed_range})


def certify_over_box(vehicle, schedule: GainSchedule, region: Region,
                     uncertainty: Uncertainty, *, p_over_box: str = "multilinear",
                     pieces: int = 4, accel_pieces: int = 1, box_pieces: int = 1,
                     decay: float = 0.0, margin: float = 1e-3, solver: str = "CLARABEL",
                     solver_options: dict | None = None, search: bool = True,
                     progress=lambda text: None) -> BoxScheduleCertificate:
    """Try to prove ``schedule`` stabilises every vehicle of the box of ``uncertainty`` over
    ``region``; where it fails, search for a counterexample (module doc).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> paper_like = {"front_tyre.aligning_coefficient": 0.0,     # capsize as the paper's
    ...               "rear_tyre.aligning_coefficient": 0.0}
    >>> bike = gd.with_overrides(gd.load_vehicle("reference"), paper_like)
    >>> box = gd.Uncertainty((gd.parse_uncertain("gyroscope.spin_speed_rpm=5000:30000", bike),))
    >>> cert = gd.certify_over_box(bike, gd.table2_schedule(bike), gd.Region((40.0, 80.0)),
    ...                            box, pieces=2)
    >>> cert.verdict.value, dict(cert.counterexample.parameters)
    ('refuted', {'gyroscope.spin_speed_rpm': 5000.0})
    """
    if not len(uncertainty) and p_over_box != "dual":
        raise ParameterError("certify_over_box: no uncertain parameter (certify_schedule "
                             "certifies the exact vehicle; or p_over_box = 'dual')")
    if len(uncertainty) > MAX_UNCERTAIN:
        raise ParameterError(f"uncertain: {len(uncertainty)} parameters; a certificate takes "
                             f"at most {MAX_UNCERTAIN} (its cells grow as (degree + 1)^k)")
    if p_over_box not in P_OVER_BOX:
        raise ParameterError(f"p_over_box = {p_over_box!r}: must be one of "
                             f"{', '.join(P_OVER_BOX)}")
    if not 1 <= box_pieces <= 4:
        raise ParameterError(f"box_pieces = {box_pieces}: must be from 1 to 4 per parameter")
    if not 1 <= pieces <= 64:
        raise ParameterError(f"pieces = {pieces}: must be from 1 to 64 per set-point interval")
    active = active_vehicle(vehicle)
    progress("the LPV form over the box")
    form = _form(active, uncertainty, region)
    cells = box_cells(form, schedule, region, pieces=pieces, accel_pieces=accel_pieces,
                      box_pieces=box_pieces)
    if search:
        # the search over the whole region first: a fraction of a second where the LMIs take
        # a minute, and a counterexample refutes the region whatever they would say
        found = find_box_counterexample(vehicle, schedule, region, form, (), decay)
        if found is not None:
            result = BoxCertificate(_form_of(region), p_over_box, decay, margin, tuple(cells),
                                    region.jerk, status="not solved (a counterexample found "
                                    "first)", solver=solver)
            return BoxScheduleCertificate(vehicle, schedule, region, uncertainty, pieces,
                                          accel_pieces, box_pieces, form, result,
                                          counterexample=found, searched=True)
    result = certify_box(cells, form=_form_of(region), p_over_box=p_over_box, decay=decay,
                         margin=margin, jerk=region.jerk, solver=solver,
                         solver_options=solver_options, progress=progress)
    cert = BoxScheduleCertificate(vehicle, schedule, region, uncertainty, pieces, accel_pieces,
                                  box_pieces, form, result)
    if cert.proved or not search or result.verdict is Verdict.UNKNOWN:
        return cert
    progress("not proved: searching the speeds and the box for a counterexample")
    spans = [(c.speed_range[0], c.speed_range[1], c.box) for c in
             (result.cells[i] for i in result.failing)]
    found = find_box_counterexample(vehicle, schedule, region, form,
                                    list(dict.fromkeys(spans)), decay)
    return replace(cert, counterexample=found, searched=True)


def _form(active, uncertainty: Uncertainty, region: Region) -> BoxForm:
    """The form for ``region`` (``box.region_form``)."""
    return region_form(active, uncertainty, region, "certify (--accel A)")


# -- the re-check of a file -------------------------------------------------------------------

def verify_box_fields(data: dict, vehicle=None):
    """(typed fields, why the certificate is invalid -- empty if valid --, the certificate on
    the rebuilt cells with its re-check, the form); the certificate is None when the file
    cannot be read as one."""
    try:
        d = _typed_fields(data)
    except ParameterError as exc:
        return None, [str(exc)], None, None
    notes = []
    if parameters_digest(d["vehicle_parameters"]) != d["vehicle_sha256"]:
        notes.append("the vehicle parameters do not hash to the digest stated beside them")
    own = vehicle_from_dict(d["vehicle_parameters"])
    if vehicle is not None:
        given = load_vehicle(vehicle) if isinstance(vehicle, (str, Path)) else vehicle
        differ = differences(vehicle_to_dict(active_vehicle(given)), d["vehicle_parameters"])
        if differ:
            notes.append(f"not a certificate of vehicle '{given.name}': " + ", ".join(differ[:6]))
    try:     # the intervals valid for the vehicle, as on the command line
        Uncertainty(tuple(parse_uncertain(f"{p.field}={p.low!r}:{p.high!r}", own)
                          for p in d["uncertainty"].parameters))
        form = _form(active_vehicle(own), d["uncertainty"], d["region"])
        cells = _rebuilt(form, d)
    except ParameterError as exc:
        return d, notes + [f"the cells cannot be rebuilt: {exc}"], None, None
    listed = [(tuple(c["speeds"]), tuple(c["accelerations"]),
               tuple(tuple(b) for b in c["box"]), c["piece"]) for c in d["cells"]]
    if [(c.speed_range, c.acceleration_range, c.box, c.piece) for c in cells] != listed:
        return d, notes + ["the cells listed are not those the schedule and the model make "
                           "of the region and the box"], None, None
    cert = BoxCertificate(d["form"], d["p_over_box"], d["decay_rate_1_s"], d["margin"],
                          tuple(cells), d["region"].jerk, P=d["P"], status=d["solver_status"],
                          solver=d["solver"], variables=d["variables"], blocks=d["lmi_blocks"],
                          solve_time_s=d["solve_time_s"] or 0.0)
    if d["P"] is not None:
        if d["form"] != _form_of(d["region"]):
            notes.append(f"form {d['form']!r} does not prove this region (it needs "
                         f"{_form_of(d['region'])!r})")
        check = verify_box(cert)
        notes += list(check.notes)
        cert = replace(cert, check=Check(not notes, check.worst, tuple(notes)))
    else:
        notes.append("the certificate has no Lyapunov matrices (nothing was proved)")
    if cert.proved:
        again = BoxScheduleCertificate(own, d["schedule"], d["region"], d["uncertainty"],
                                       d["pieces"], d["acceleration_pieces"], d["box_pieces"],
                                       form, cert)
        if d["statement"] != again.statement():
            notes.append("the statement in the file is not what its contents prove")
            cert = replace(cert, check=Check(False, cert.check.worst, tuple(notes)))
    if not cert.proved and d["proved"]:
        notes.append("the file says proved, and the re-check does not")
    return d, notes, cert, form


def _rebuilt(form: BoxForm, d: dict) -> list[BoxCell]:
    """The cells from the schedule and the form, in the file's edges and balancings."""
    region = d["region"]
    edges = np.asarray(d["speed_edges_m_s"], dtype=float)
    expected = speed_edges(d["schedule"], region.speed_range, 1)
    if edges[0] != region.speed_range[0] or edges[-1] != region.speed_range[1] \
            or np.any(np.diff(edges) <= 0) or not set(expected) <= set(edges):
        raise ParameterError("speed_edges_m_s: must rise from the region's first speed to its "
                             "last and include every set-point inside it")
    scales = [np.asarray(c["scale"], dtype=float) for c in d["cells"]]
    if any(s.shape != (len(form.state_names),) or np.any(s <= 0) for s in scales):
        raise ParameterError("cells: every scale must hold one positive number per state")
    return box_cells(form, d["schedule"], region, edges=edges,
                     accel_pieces=d["acceleration_pieces"], box_pieces=d["box_pieces"],
                     scales=iter(scales))


_KEYS = {"format": str, "vehicle": str, "vehicle_sha256": str, "vehicle_parameters": dict,
         "uncertain": list, "proved": bool, "statement": str, "region": dict, "form": str,
         "p_over_box": str, "decay_rate_1_s": (int, float), "margin": (int, float),
         "pieces": int, "acceleration_pieces": int, "box_pieces": int, "solver": str,
         "solver_status": str, "solve_time_s": (int, float, type(None)), "variables": int,
         "lmi_blocks": int, "speed_edges_m_s": list, "cells": list,
         "P": (list, type(None)), "verification_notes": list,
         "counterexample": (dict, type(None)), "counterexample_searched": bool,
         "schedule": dict}


def _typed_fields(data) -> dict:
    """The file's fields, typed; ``ParameterError`` naming the first wrong one."""
    if not isinstance(data, dict) or data.get("format") != BOX_FORMAT:
        raise ParameterError(f"not a {BOX_FORMAT!r} file")
    unknown = sorted(set(data) - set(_KEYS))
    if unknown:
        raise ParameterError(f"box certificate {unknown[0]}: unknown key")
    for key, kinds in _KEYS.items():
        if key not in data:
            raise ParameterError(f"box certificate {key}: missing")
        value = data[key]
        if not isinstance(value, kinds) or (isinstance(value, bool) and kinds is not bool):
            raise ParameterError(f"box certificate {key}: wrong type")
    d = dict(data)
    region = data["region"]
    if set(region) != {"speeds_m_s", "accelerations_m_s2", "jerk_m_s3"}:
        raise ParameterError("box certificate region: needs speeds_m_s, accelerations_m_s2, "
                             "jerk_m_s3")
    d["region"] = Region(pair_field(region["speeds_m_s"], "region.speeds_m_s"),
                         pair_field(region["accelerations_m_s2"], "region.accelerations_m_s2"),
                         region["jerk_m_s3"])
    d["uncertainty"] = Uncertainty.from_dict(data["uncertain"])
    d["schedule"] = schedule_field(data["schedule"])
    if d["form"] not in BOX_FORMS or d["p_over_box"] not in P_OVER_BOX:
        raise ParameterError(f"box certificate form {d['form']!r} / {d['p_over_box']!r}: "
                             "unknown")
    for c in data["cells"]:
        if not isinstance(c, dict) or set(c) != {"speeds", "accelerations", "box", "piece",
                                                  "scale"}:
            raise ParameterError("box certificate cells: each needs speeds, accelerations, "
                                 "box, piece, scale")
    if not 1 <= d["box_pieces"] <= 4 or not 1 <= d["acceleration_pieces"] <= 16:
        raise ParameterError("box certificate: box_pieces 1-4 and acceleration_pieces 1-16")
    d["P"] = None if data["P"] is None else array_field(data["P"], "P")
    d["decay_rate_1_s"], d["margin"] = float(data["decay_rate_1_s"]), float(data["margin"])
    return d


def verify_file(path: str | Path, vehicle=None) -> Verification:
    """Re-check a certificate file of either kind: over a box of uncertain parameters
    (``verify_box_fields``) or of the exact vehicle (``verification.verify_file``).

    Examples
    --------
    >>> import tempfile, pathlib, gyrodesign as gd
    >>> paper_like = {"front_tyre.aligning_coefficient": 0.0,     # capsize as the paper's
    ...               "rear_tyre.aligning_coefficient": 0.0}
    >>> bike = gd.with_overrides(gd.load_vehicle("reference"), paper_like)
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "cert.json"
    >>> _ = gd.certify_schedule(bike, gd.table2_schedule(bike), gd.Region((20.0, 40.0))).save(path)
    >>> gd.verify_file(path).valid
    True
    """
    data = read_json(Path(path), "certificate")
    if not (isinstance(data, dict) and data.get("format") == BOX_FORMAT):
        return verify_exact_file(path, vehicle)
    d, notes, cert, _ = verify_box_fields(data, vehicle)
    if d is None:
        raise ParameterError(f"certificate '{path}': {notes[0]}")
    region = d["region"]
    valid = cert is not None and cert.proved and not notes
    statement = ""
    if valid:
        statement = BoxScheduleCertificate(
            vehicle_from_dict(d["vehicle_parameters"]), d["schedule"], region,
            d["uncertainty"], d["pieces"], d["acceleration_pieces"], d["box_pieces"], None,
            cert).statement()
    return Verification(valid, statement, d["vehicle"], d["vehicle_sha256"],
                        (region.speed_range, region.acceleration_range),
                        f"{d['form']} over the box ({d['p_over_box']})", d["decay_rate_1_s"],
                        len(d["cells"]), tuple(notes))
