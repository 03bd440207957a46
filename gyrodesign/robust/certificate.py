"""Certify a gain schedule on a vehicle over a speed/acceleration region; export and re-check.

``certify_schedule`` builds the exact LPV form of the active vehicle (``lpv.py``), the
closed loop with the schedule on cells of the region, solves the Lyapunov LMIs
(``lyapunov.py``) and verifies the answer with numpy.  When the whole region is not
proved, every cell is tried alone (its own P at its two ends) so the result names the
cells that fail by themselves; if each passes alone, what fails is joining them with one
continuous P(u), and the result says so.  With a jerk bound (``Region.jerk``) P may depend
on a_x as well (``lyapunov.jerk_blocks``), on ``accel_pieces`` cells across the acceleration
interval.

At constant speed (u' = a_x = 0 throughout) each speed is a time-invariant system of its
own, so P(u) need not be continuous: every speed cell is then certified alone, in
coordinates balanced at its own middle (form "frozen-speed").  One balancing for 0.5-80
m/s left the low-speed cells needing P with eigenvalues from 1 to 1.8e5, beyond what a
first-order solver resolves; balanced per cell they need 1 to 2.5e3.

The JSON certificate holds everything a re-check needs without a solver: the vehicle's
parameters and their digest, the LPV matrices, the schedule, the scaling, the cells, the P
matrices, the margins and what was proved.  ``verification.verify_file`` trusts none of it
that it can recompute.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import ParameterError
from ..results import Result
from ..stabilisers.active import GainSchedule, active_vehicle
from ..vehicle import Vehicle
from ..vehicle.io import vehicle_from_dict, vehicle_to_dict
from .counterexample import Counterexample, find_counterexample
from .lpv import LPVModel, balancing, closed_loop_cells, lpv_form, speed_edges
from .lyapunov import Certificate, Check, Verdict, certify, proved_statement
from .region import Region
from .verification import FORMAT, certificate_fields, checked, parameters_digest, rebuilt_cells

__all__ = ["Attempt", "ScheduleCertificate", "assumptions", "certify_schedule"]

ASKED_FORMS = ("quadratic", "parameter-dependent")   # what a caller chooses between


class Attempt(Result):
    """What a certificate attempt with a ``result`` (its Lyapunov LMIs) and a
    ``counterexample`` (or None) says: proved, refuted (a counterexample), or the result's
    own verdict."""

    @property
    def proved(self) -> bool:
        return self.result.proved

    @property
    def ok(self) -> bool:
        return self.proved

    @property
    def verdict(self) -> Verdict:
        if not self.proved and self.counterexample is not None:
            return Verdict.REFUTED
        return self.result.verdict


@dataclass(frozen=True)
class ScheduleCertificate(Attempt):
    """A certificate attempt for one schedule on one vehicle and region (``ok``: proved;
    ``save`` writes the certificate file, ``load`` reads one and checks its proof again)."""

    vehicle: Vehicle
    schedule: GainSchedule
    region: Region
    pieces: int
    lpv: LPVModel
    scaling: np.ndarray
    result: Certificate
    # (u_a, u_b, a_lo, a_hi) of each cell not proved on its own (diagnosis)
    failing_alone: tuple[tuple[float, float, float, float], ...] = ()
    accel_pieces: int = 1         # cells across the acceleration interval
    # where not proved: a constant speed at which the loop provably does not decay
    counterexample: Counterexample | None = None
    searched: bool = False        # a counterexample was searched for (and found or not)


    @property
    def vehicle_name(self) -> str:
        return self.vehicle.name

    def statement(self) -> str:
        """What was proved, or refuted (with the counterexample), in one sentence."""
        if self.proved:
            return proved_statement(self.result, self.region)
        region = self.region.text()
        why = self.result.status
        if self.failing_alone:
            unique = list(dict.fromkeys(self.failing_alone))
            cells = ", ".join(f"{c[0]:g}-{c[1]:g} m/s x [{c[2]:g}, {c[3]:g}] m/s^2"
                              for c in unique[:6]) + (" ..." if len(unique) > 6 else "")
            why += f"; cells that fail on their own: {cells}"
        elif self.result.P is None and self.result.verdict is not Verdict.UNKNOWN:
            why += ("; every cell passes on its own, but no continuous P joins them"
                    + ("" if self.result.jerk is not None else
                       " (with a_x varying, a jerk bound lets P depend on it: --jerk)"))
        if self.verdict is Verdict.REFUTED:
            return (f"refuted: the loop is not stable for {region}: "
                    f"{self.counterexample.text()} ({why})")
        low, high = self.region.acceleration_range
        if self.searched and low <= 0.0 <= high:
            why += ("; no counterexample found: at no constant speed of the region does the "
                    "loop fail to decay")
        elif self.searched:
            why += ("; no counterexample searched: the region holds no constant speed "
                    "(a_x = 0 outside it), the one kind of history searched")
        return f"not proved for {region} ({why})"

    def segments(self) -> list[dict]:
        """Per speed segment: proved or not and the worst coefficient eigenvalue (margin)."""
        out = {}
        worst = self.result.worst or [None] * len(self.result.cells)
        for cell, w in zip(self.result.cells, worst):
            key = cell.speed_range
            failed = any(c[0] == key[0] and c[1] == key[1] for c in self.failing_alone)
            entry = out.setdefault(key, {"speeds": list(key), "proved": self.proved,
                                         "margin": None, "fails_alone": False})
            entry["fails_alone"] |= failed
            if w is not None:
                entry["margin"] = -w if entry["margin"] is None else min(entry["margin"], -w)
        return list(out.values())

    def assumptions(self) -> str:
        return assumptions(self.vehicle)

    def summary(self) -> dict:
        """The verdict in brief (``gyrodesign certify --json``)."""
        r = self.result
        return {"proved": self.proved, "verdict": self.verdict.value,
                "statement": self.statement(), "assumes": self.assumptions(),
                "lpv_check": None if self.lpv.checked_on is None else
                self.lpv.checked_on.text(),
                "segments": self.segments(), "solver_status": r.status,
                "formulation": r.formulation, "solve_time_s": r.solve_time_s,
                "variables": r.variables, "lmi_blocks": r.blocks}

    def to_dict(self, timing: bool = True) -> dict:
        """The certificate file's content (``timing`` False: no solve time, for study data
        that must be the same on every run)."""
        r = self.result
        # the vehicle as certified: its gimbal actuated (a spring or damper plays no part)
        parameters = vehicle_to_dict(active_vehicle(self.vehicle))
        return {
            "format": FORMAT,
            "vehicle": self.vehicle_name, "vehicle_sha256": parameters_digest(parameters),
            "vehicle_parameters": parameters,
            "proved": self.proved, "statement": self.statement(),
            "region": {"speeds_m_s": list(self.region.speed_range),
                       "accelerations_m_s2": list(self.region.acceleration_range)},
            "form": r.form, "decay_rate_1_s": r.decay, "margin": r.margin,
            "pieces": self.pieces, "acceleration_pieces": self.accel_pieces,
            "solver": r.solver, "solver_status": r.status, "formulation": r.formulation,
            "solve_time_s": r.solve_time_s if timing else None,
            "variables": r.variables, "lmi_blocks": r.blocks,
            "scaling": self.scaling.tolist(),
            "nodes_m_s": r.nodes.tolist(),
            "jerk_m_s3": r.jerk,
            "acceleration_nodes_m_s2": None if r.accel_nodes is None else r.accel_nodes.tolist(),
            "P": None if r.P is None else np.asarray(r.P).tolist(),
            "cells": [{"speeds": list(c.speed_range), "accelerations": list(c.acceleration_range),
                       "piece": c.piece} for c in r.cells],
            "segments": self.segments(), "verification_notes": list(r.notes),
            "worst_per_cell": list(r.worst), "failing_alone": [list(c) for c in self.failing_alone],
            "counterexample": None if self.counterexample is None else
            self.counterexample.to_dict(),
            "counterexample_searched": self.searched,
            "schedule": self.schedule.to_dict(), "lpv": self.lpv.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: dict) -> "ScheduleCertificate":
        """A certificate's content back, trusting nothing that can be recomputed: it is
        proved only if every check of ``verification.verify_file`` holds on it (the cells
        rebuilt from its LPV matrices and schedule, which must be its vehicle's; every
        inequality re-checked).  When the re-check agrees with the file, the file's notes
        of its solve stand; when not, the loaded certificate says why."""
        d = certificate_fields(data)
        region = Region(*d["region"], d["jerk_m_s3"])
        _, problems, rechecked = checked(d)
        if rechecked is None:       # no P to check (or the file fails before): not proved
            cells = tuple(rebuilt_cells(d, d["lpv"], d["schedule"], region))
            check = Check(False, tuple(data.get("worst_per_cell", ())),
                          tuple(data.get("verification_notes", ())) if d["P"] is None
                          else tuple(problems))
        else:                       # the cells and the re-check verify_file made
            cells = rechecked.cells
            check = Check(not problems, rechecked.check.worst,
                          tuple(data.get("verification_notes", ())) if
                          (not problems) == d["proved"] else tuple(problems))
        result = Certificate(d["form"], float(d["decay_rate_1_s"]), float(d["margin"]),
                             d["nodes_m_s"], cells, P=d["P"], status=d["solver_status"],
                             solver=d["solver"], solve_time_s=d.get("solve_time_s") or 0.0,
                             variables=d.get("variables", 0), blocks=d.get("lmi_blocks", 0),
                             check=check, jerk=d["jerk_m_s3"],
                             accel_nodes=d["acceleration_nodes_m_s2"],
                             formulation=d.get("formulation", ""))
        vehicle = vehicle_from_dict(d["vehicle_parameters"])
        counter = _counterexample(data.get("counterexample"))
        if counter is not None and not counter.recheck(vehicle, d["schedule"]):
            counter = None      # the file's counterexample does not hold: not believed
        return cls(vehicle, d["schedule"], region, d["pieces"], d["lpv"], d["scaling"], result,
                   tuple(tuple(c) for c in data.get("failing_alone", ())),
                   d["acceleration_pieces"], counter,
                   bool(data.get("counterexample_searched", False)))


def assumptions(vehicle) -> str:
    """What a proof takes for granted: the loop is the linear one, with the actuator
    unsaturated; the vehicle's actuator limits, if it states any, are not part of it."""
    g = vehicle.gyroscope
    limits = [f"{text} {value:g} {unit}" for text, value, unit in (
        ("|T_sigma| <=", g and g.max_swing_torque, "N m"),
        ("|dT_sigma/dt| <=", g and g.max_swing_torque_rate, "N m/s")) if value]
    return ("the linearised closed loop with the swing torque, its rate and the swing "
            "angle unsaturated" + (f"; the actuator's limits ({', '.join(limits)}) are not "
                                   "part of the proof: a simulation shows what they do"
                                   if limits else ""))


def certify_schedule(vehicle, schedule: GainSchedule, region: Region = Region((0.5, 80.0)), *,
                     form: str = "parameter-dependent", pieces: int = 4, decay: float = 0.0,
                     margin: float = 1e-3, solver: str = "CLARABEL", diagnose: bool = True,
                     refine: int = 0, accel_pieces: int = 1, polish: bool = False,
                     progress=lambda text: None) -> ScheduleCertificate:
    """Try to prove ``schedule`` stabilises ``vehicle`` (active) over ``region`` (with its
    jerk bound, P may depend on a_x too).

    The verdict comes from the LMIs as a feasibility problem; ``polish`` also solves the
    least-conditioned one for a better conditioned P (``lyapunov.certify``).

    With ``refine`` > 0, a region that is not proved is split and tried again, up to that
    many times: the cells that fail on their own are halved in speed, or every cell when
    none does (a finer P(u) may then join them).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> paper_like = {"front_tyre.aligning_coefficient": 0.0,     # capsize as the paper's
    ...               "rear_tyre.aligning_coefficient": 0.0}
    >>> bike = gd.with_overrides(gd.load_vehicle("reference"), paper_like)
    >>> cert = gd.certify_schedule(bike, gd.table2_schedule(bike), gd.Region((20.0, 40.0)))
    >>> cert.proved
    True
    """
    if form not in ASKED_FORMS:
        raise ParameterError(f"form = {form!r}: must be one of {', '.join(ASKED_FORMS)}")
    if not 1 <= pieces <= 64:
        raise ParameterError(f"pieces = {pieces}: must be from 1 to 64 per set-point interval")
    if not (np.isfinite(decay) and decay >= 0 and np.isfinite(margin) and margin > 0):
        raise ParameterError(f"decay = {decay:g} 1/s must be >= 0, margin = {margin:g} > 0")
    if not 0 <= refine <= 6:
        raise ParameterError(f"refine = {refine}: must be from 0 to 6 rounds")
    if not 1 <= accel_pieces <= 16:
        raise ParameterError(f"accel_pieces = {accel_pieces}: must be from 1 to 16 cells")
    if not isinstance(region, Region):
        raise ParameterError(f"region = {region!r}: must be a Region(speed_range, "
                             "acceleration_range, jerk)")
    lpv = lpv_form(active_vehicle(vehicle), region)
    quadratic = form == "quadratic"
    frozen = not quadratic and region.frozen
    jerk = region.jerk
    edges = speed_edges(schedule, region.speed_range, pieces)
    for round_ in range(refine + 1):
        failing = []
        if frozen:
            result, scaling, failing = _certify_frozen(lpv, schedule, edges, decay, margin,
                                                       solver, progress, polish)
        else:
            progress(f"{len(edges) - 1} speed cells: solving")
            # one P needs one balancing; P(u) is carried across differently balanced cells
            one = balancing(lpv, schedule, np.mean(region.speed_range),
                            np.mean(region.acceleration_range)) if quadratic else None
            cells = closed_loop_cells(lpv, schedule, region, edges=edges,
                                      accel_pieces=accel_pieces, scale=one)
            scaling = np.array([c.scale for c in cells])
            result = certify(cells, quadratic=quadratic, decay=decay, margin=margin,
                             solver=solver, jerk=jerk, polish=polish)
        cert = ScheduleCertificate(vehicle, schedule, region, pieces, lpv, scaling, result,
                                   tuple(failing), accel_pieces=accel_pieces)
        if result.proved or not (diagnose or round_ < refine):
            return _with_counterexample(cert, diagnose)
        if not frozen:      # every cell alone (the frozen form tried them so already)
            for k, cell in enumerate(cells):
                progress(f"not proved jointly; cell {k + 1}/{len(cells)} alone: "
                         f"{cell.speed_range[0]:g}-{cell.speed_range[1]:g} m/s")
                alone = certify([cell], quadratic=quadratic, decay=decay, margin=margin,
                                solver=solver, jerk=jerk)
                if not alone.proved:
                    failing.append(cell.speed_range + cell.acceleration_range)
            cert = replace(cert, failing_alone=tuple(failing))
        split = {c[:2] for c in failing}
        if not split and not frozen:
            split = set(zip(edges[:-1], edges[1:]))
        edges = np.unique(np.concatenate([edges, [0.5 * (a + b) for a, b in split]]))
    return _with_counterexample(cert, diagnose)


def _counterexample(raw) -> Counterexample | None:
    """A certificate file's counterexample (None: it has none), or one clear line."""
    if raw is None:
        return None
    try:
        found = Counterexample.from_dict(raw)
    except (KeyError, TypeError, ValueError):
        raise ParameterError("counterexample: must hold the numbers speed, acceleration, "
                             "decay, residual and eigenvalue [real, imaginary]") from None
    if not all(np.isfinite([found.speed, found.acceleration, found.decay, found.residual,
                            found.eigenvalue.real, found.eigenvalue.imag])):
        raise ParameterError("counterexample: its numbers must be finite")
    return found


def _with_counterexample(cert: ScheduleCertificate, search: bool) -> ScheduleCertificate:
    """``cert``, when not proved and ``search``, with the counterexample searched over its
    cells that fail on their own (``counterexample.find_counterexample``)."""
    if cert.proved or not search:
        return cert
    found = find_counterexample(cert.vehicle, cert.schedule, cert.region, cert.failing_alone,
                                cert.result.decay)
    return replace(cert, counterexample=found, searched=True)


def _certify_frozen(lpv, schedule, edges, decay, margin, solver, progress, polish=False):
    """Every speed cell alone in its own balanced coordinates (u' = 0, module doc): one
    Certificate of form "frozen-speed" with P per cell (cells, 2, n, n) and the balancings
    per cell, and the cells not proved."""
    parts, count = [], len(edges) - 1
    for k, (ua, ub) in enumerate(zip(edges[:-1], edges[1:])):
        progress(f"speed cell {k + 1}/{count}: {ua:g}-{ub:g} m/s")
        cells = closed_loop_cells(lpv, schedule, Region((ua, ub)), edges=np.array([ua, ub]))
        parts.append(certify(cells, decay=decay, margin=margin, solver=solver, polish=polish))
    cells = tuple(c for p in parts for c in p.cells)
    cert = Certificate(
        "frozen-speed", decay, margin, np.asarray(edges, float), cells, solver=solver,
        P=np.array([p.P for p in parts for _ in p.cells])
        if all(p.P is not None for p in parts) else None,
        status="; ".join(dict.fromkeys(p.status for p in parts)),
        formulation=", ".join(dict.fromkeys(p.formulation for p in parts)),
        solve_time_s=sum(p.solve_time_s for p in parts),
        variables=sum(p.variables for p in parts), blocks=sum(p.blocks for p in parts),
        check=Check(all(p.proved for p in parts),
                    tuple(w for p in parts for w in (p.worst or [np.inf] * len(p.cells))),
                    tuple(note for p in parts for note in p.notes)))
    failing = [c.speed_range + c.acceleration_range for p in parts if not p.proved
               for c in p.cells]
    return cert, np.array([c.scale for c in cert.cells]), failing
