"""Synthesis problem files (``problems/*.toml`` with ``kind = "synthesis"``), validated.

``kind = "lmi_sizing"`` is the same problem with a [sizing] table: the smallest I_g Omega for
which it is feasible (``robust/lmi_sizing.py``, run by ``gyrodesign solve``):

    [sizing]
    angular_momentum = [5.0, 400.0]             # N m s, the bisection's interval
    tolerance = 0.02                            # relative
    [passive]                                   # optional: a passive unit, springs searched
    stiffness = [10.0, 2000.0]                  # N m/rad, log-spaced
    points = 8
    damping_ratio = 1.0                         # of critical, 2 sqrt(k_s I_d)

    kind = "synthesis"
    vehicle = "reference"                       # shipped name or TOML file
    overrides = { "gyroscope.layout" = "twin" } # optional, dotted vehicle fields
    [region]
    speeds = "5:60"                             # m/s
    accelerations = "0"                         # m/s^2, LOW:HIGH or one value (u' = a_x)
    [limits]                                    # optional
    swing_angle_deg = 20.0
    swing_torque = 100.0                        # N m
    initial_roll_deg = 2.0
    disturbance = "steer_torque"                # optional, with its bound on the swing:
    disturbance_to_swing = 0.05                 # |sigma| <= this x ||w||_2, rad/(N m s^0.5)
    [design]                                    # optional
    nodes = 5                                   # speeds of Q(u), Y(u)
    gains = "smallest"                          # or "any" (a feasibility problem)
    decay = 0.0                                 # 1/s
    pieces = 2                                  # certificate cells per node interval
    box_pieces = 1                              # with uncertain: cells along each field

With a top-level ``uncertain = ["rider.scaled_mass=21.875:52.5",
"rear_tyre.cornering_stiffness=-20%:+20%"]`` (at most four fields, each FIELD=LOW:HIGH in
its file unit or relative to the vehicle's value) the gains must hold for every vehicle of
that box (``robust/box_synthesis.py``), the sizing's smallest I_g Omega too, and
``gyrodesign synthesise`` certifies them over the box.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import ParameterError
from ..files import atomic_write_text, read_toml
from ..ranges import parse_interval
from ..optimal.sizing import impulse_capacity
from ..robust.box_certificate import BoxScheduleCertificate, certify_over_box
from ..robust.certificate import ScheduleCertificate, certify_schedule
from ..robust.region import Region
from ..robust.lmi_sizing import LMISizing, PassiveSearch, minimum_momentum_lmi
from ..robust.synthesis import Limits, Synthesis, synthesise
from ..robust.uncertainty import MAX_UNCERTAIN, Uncertainty, parse_uncertain
from ..validate import check_keys, integer, number, positive_interval, shown, text
from ..vehicle.io import vehicle_source
from ..vehicle.overrides import file_vehicle

__all__ = ["SizingRun", "SynthesisProblem", "SynthesisRun", "load_problem", "run_lmi_sizing",
           "run_synthesis"]

_KEYS = {"": {"kind", "vehicle", "overrides", "region", "limits", "design", "title", "sizing",
             "passive", "uncertain"},
         "sizing": {"angular_momentum", "tolerance"},
         "passive": {"stiffness", "points", "damping_ratio"},
         "region": {"speeds", "accelerations"},
         "limits": {"swing_angle_deg", "swing_torque", "initial_roll_deg", "disturbance",
                    "disturbance_to_swing"},
         "design": {"nodes", "decay", "pieces", "gains", "box_pieces"}}


@dataclass(frozen=True)
class SynthesisProblem:
    path: Path
    title: str
    vehicle: object
    region: Region
    limits: Limits
    nodes: int
    decay: float
    pieces: int
    kind: str = "synthesis"
    momentum_bounds: tuple[float, float] = (5.0, 400.0)   # N m s, lmi_sizing only
    tolerance: float = 0.02                                # relative, lmi_sizing only
    passive: object = None        # lmi_sizing of a passive unit: ``lmi_sizing.PassiveSearch``
    smallest_gains: bool = True   # minimise the gains' size (False: any gains, feasibility)
    uncertain: tuple[str, ...] = ()   # FIELD=LOW:HIGH specs, relative ones to the vehicle
    box_pieces: int = 1

    def uncertainty(self, vehicle=None) -> Uncertainty | None:
        """The box of ``uncertain`` read against ``vehicle`` (default the problem's: a
        relative interval is of that vehicle's value), or None without one."""
        if not self.uncertain:
            return None
        vehicle = self.vehicle if vehicle is None else vehicle
        return Uncertainty(tuple(parse_uncertain(x, vehicle) for x in self.uncertain))


def load_problem(path: str | Path, base_vehicle: str | None = None) -> SynthesisProblem:
    """Read and validate a synthesis problem, with ``base_vehicle`` (a shipped set or file)
    in place of its ``vehicle`` (its overrides still applied); one line on the first error."""
    path = Path(path)
    data = read_toml(path, "problem")
    if base_vehicle:
        data["vehicle"] = vehicle_source(base_vehicle)
    where = f"{path}: "
    kind = data.get("kind")     # first: another kind of file has other keys
    if kind not in ("synthesis", "lmi_sizing"):
        raise ParameterError(f"{where}kind = {shown(kind)}: must be 'synthesis' or 'lmi_sizing'")
    check_keys(data, _KEYS, where)
    title = text(data, "title", where, path.stem)
    for table in ("sizing", "passive"):
        if table in data and kind != "lmi_sizing":
            raise ParameterError(f"{where}[{table}]: only for kind = 'lmi_sizing'")
    sizing = data.get("sizing", {})
    bounds = positive_interval(sizing, "angular_momentum", f"{where}sizing.", "N m s", [5.0, 400.0])
    tolerance = number(sizing, "tolerance", f"{where}sizing.", 1e-4, 0.5, "", 0.02)
    region, limits, design = (data.get(k, {}) for k in ("region", "limits", "design"))
    if "speeds" not in region:
        raise ParameterError(f"{where}region.speeds: missing (LOW:HIGH in m/s)")
    speeds = parse_interval(region["speeds"], f"{where}region.speeds", "m/s", 0.0, 200.0)
    if not 0 < speeds[0] < speeds[1]:
        raise ParameterError(f"{where}region.speeds = {shown(region['speeds'])}: need "
                             "0 < LOW < HIGH")
    accels = parse_interval(region.get("accelerations", "0"), f"{where}region.accelerations",
                            "m/s^2", -20.0, 20.0)
    region = Region(speeds, accels)
    angle = number(limits, "swing_angle_deg", f"{where}limits.", 0.1, 90.0, "deg")
    roll = number(limits, "initial_roll_deg", f"{where}limits.", 0.0, 60.0, "deg", 0.0)
    try:
        disturbance = limits.get("disturbance")
        if disturbance is not None and not isinstance(disturbance, str):
            raise ParameterError(f"limits.disturbance = {shown(disturbance)}: must be an input "
                                 "name such as 'steer_torque'")
        lim = Limits(None if angle is None else math.radians(angle),
                     number(limits, "swing_torque", f"{where}limits.", 1e-3, 1e5, "N m"),
                     math.radians(roll), disturbance,
                     number(limits, "disturbance_to_swing", f"{where}limits.", 1e-6, 10.0,
                            "rad/(N m s^0.5)"))
        vehicle = file_vehicle(data)
    except ParameterError as exc:
        raise ParameterError(f"{where}{exc}") from None
    uncertain = _uncertain(data, vehicle, kind, where)
    return SynthesisProblem(path, title, vehicle, region, lim,
                            integer(design, "nodes", f"{where}design.", 2, 65, "nodes", 5),
                            number(design, "decay", f"{where}design.", 0.0, 100.0, "1/s", 0.0),
                            integer(design, "pieces", f"{where}design.", 1, 16, "cells", 2),
                            kind, bounds, tolerance, _passive(data.get("passive"), where),
                            _gains(design, where), uncertain,
                            integer(design, "box_pieces", f"{where}design.", 1, 4, "cells", 1))


def _uncertain(data, vehicle, kind: str, where: str) -> tuple[str, ...]:
    """The ``uncertain`` specs, each parsed against the problem's vehicle (so a bad one is
    named before any solve)."""
    specs = data.get("uncertain", [])
    if not isinstance(specs, list) or not all(isinstance(x, str) for x in specs):
        raise ParameterError(f"{where}uncertain = {shown(specs)}: must be a list of "
                             "'FIELD=LOW:HIGH' texts")
    try:
        box = Uncertainty(tuple(parse_uncertain(x, vehicle) for x in specs))
    except ParameterError as exc:
        raise ParameterError(f"{where}{exc}") from None     # exc names the field
    if len(box) > MAX_UNCERTAIN:
        raise ParameterError(f"{where}uncertain: {len(box)} fields; a synthesis over a box "
                             f"takes at most {MAX_UNCERTAIN}")
    if kind == "lmi_sizing" and any(p.field.startswith("gyroscope.") for p in box.parameters):
        raise ParameterError(f"{where}uncertain: a gyroscope field cannot be uncertain in a "
                             "sizing (the sizing chooses the rotor)")
    if "disturbance" in data.get("limits", {}) and len(box):
        raise ParameterError(f"{where}limits.disturbance: not with uncertain fields (the "
                             "disturbance's column moves with the box)")
    return tuple(specs)


def _gains(design, where) -> bool:
    gains = design.get("gains", "smallest")
    if gains not in ("smallest", "any"):
        raise ParameterError(f"{where}design.gains = {shown(gains)}: must be 'smallest' or 'any'")
    return gains == "smallest"


def _passive(table, where):
    """The springs a passive unit's sizing tries, or None (active gains synthesised)."""
    if table is None:
        return None
    try:
        return PassiveSearch(
            positive_interval(table, "stiffness", f"{where}passive.", "N m/rad", [10.0, 2000.0]),
            integer(table, "points", f"{where}passive.", 1, 64, "springs", 8),
            number(table, "damping_ratio", f"{where}passive.", 0.0, 10.0, "", 1.0))
    except ParameterError as exc:
        raise ParameterError(f"{where}{exc}") from None


@dataclass(frozen=True)
class SynthesisRun:
    """A synthesis problem run: the LMI synthesis and, when it found gains, their
    certificate on the full model (``gyrodesign synthesise``)."""

    problem: SynthesisProblem
    synthesis: Synthesis
    certificate: ScheduleCertificate | BoxScheduleCertificate | None

    @property
    def ok(self) -> bool:
        """Gains found and certified over the whole region."""
        return self.certificate is not None and self.certificate.proved

    def to_dict(self) -> dict:
        syn, cert, lim = self.synthesis, self.certificate, self.problem.limits
        return {"feasible": syn.feasible, "synthesis_status": syn.status,
                "verdict": syn.verdict, "binding": syn.binding,
                "relaxations": list(syn.relaxations), "diagnosis_time_s": syn.diagnosis_time_s,
                "synthesis_check": list(syn.notes) or "every inequality re-checks",
                "solve_time_s": syn.solve_time_s, "variables": syn.variables,
                "lmi_blocks": syn.blocks, "certified": self.ok,
                "certificate": None if cert is None else cert.statement(),
                "limits": {"swing_angle_deg": None if lim.swing_angle is None
                           else math.degrees(lim.swing_angle),
                           "swing_torque_N_m": lim.swing_torque,
                           "initial_roll_deg": math.degrees(lim.initial_roll),
                           "disturbance": lim.disturbance,
                           "disturbance_to_swing_rad_per_N_m_s05": lim.disturbance_to_swing}}


def run_synthesis(spec: SynthesisProblem, folder: str | Path,
                  progress=lambda text: None) -> SynthesisRun:
    """Synthesise the gains on the design model; when feasible, write ``schedule.json``,
    certify the gains on the full model (one refinement round) and write
    ``certificate.json`` into ``folder``."""
    folder = Path(folder)
    box = spec.uncertainty()
    syn = synthesise(spec.vehicle, spec.region, nodes=spec.nodes,
                     decay=spec.decay, limits=spec.limits, feasibility=not spec.smallest_gains,
                     diagnose=True, uncertainty=box, box_pieces=spec.box_pieces)
    cert = None
    if syn.feasible:
        syn.schedule.save(folder / "schedule.json")
        if box is None:
            progress("certifying the gains on the full model")
            cert = certify_schedule(spec.vehicle, syn.schedule, spec.region,
                                    pieces=spec.pieces, decay=spec.decay, refine=1)
        else:
            cert = _certified_over_box(spec, syn.schedule, box, progress)
        cert.save(folder / "certificate.json")
    return SynthesisRun(spec, syn, cert)


def _certified_over_box(spec: SynthesisProblem, schedule, box: Uncertainty, progress):
    """The gains over the box on the full model: in the dual form first (x^T Q^-1 x with one
    Q for the box, the synthesis's own Lyapunov function), then with P multilinear in the box
    where that is not proved and no counterexample refutes it."""
    cert = None
    for p_over_box in ("dual", "multilinear"):
        progress(f"certifying the gains on the full model over the box (P {p_over_box})")
        cert = certify_over_box(spec.vehicle, schedule, spec.region, box, pieces=spec.pieces,
                                box_pieces=spec.box_pieces, decay=spec.decay,
                                p_over_box=p_over_box, progress=progress)
        if cert.proved or cert.counterexample is not None:
            break
    return cert


@dataclass(frozen=True)
class SizingRun:
    """An lmi_sizing problem run: the bisection over robust syntheses, and its wall time."""

    problem: SynthesisProblem
    sizing: LMISizing
    seconds: float

    def to_dict(self) -> dict:
        """``result.json``: the same top-level keys as an OCP sizing's where they apply."""
        result, sigma = self.sizing, self.problem.limits.swing_angle
        H = result.angular_momentum
        return {
            "status": "solved" if result.found else "infeasible in the interval",
            "success": result.found, "objective": H, "angular_momentum": H,
            "infeasible_below": result.infeasible_below, "tolerance": result.tolerance,
            "not_feasible_above": list(result.not_feasible_above),
            **({"swing_stiffness": result.spring[0], "swing_damping": result.spring[1]}
               if result.spring else {}),
            "max_violation": None, "verified": result.found,
            "solve_time_s": self.seconds,
            "trials": [{"angular_momentum": h, "feasible": ok, "solver": st}
                       for h, ok, st in result.trials],
            "impulse_bound": {
                "capacity_N_m_s": (impulse_capacity(H, sigma) if result.found and sigma
                                   else None),
                "statement": "eq. (7) bounds a trajectory's roll impulse; the LMI sizing has "
                             "no single trajectory, so only the capacity I_g Omega "
                             "sin(sigma_max) is reported"},
        }


def run_lmi_sizing(spec: SynthesisProblem, folder: str | Path,
                   progress=lambda text: None) -> SizingRun:
    """Bisect I_g Omega (one LMI synthesis per trial); write ``result.json`` and, when
    found, the answer's ``schedule.json`` into ``folder``."""
    folder = Path(folder)
    start = time.perf_counter()
    result = minimum_momentum_lmi(
        spec.vehicle, spec.region, spec.limits,
        bounds=spec.momentum_bounds, tolerance=spec.tolerance, nodes=spec.nodes,
        decay=spec.decay, passive=spec.passive, uncertainty=spec.uncertainty(),
        box_pieces=spec.box_pieces, progress=progress)
    run = SizingRun(spec, result, time.perf_counter() - start)
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_text(folder / "result.json", json.dumps(run.to_dict(), indent=1) + "\n")
    if result.found:
        result.synthesis.schedule.save(folder / "schedule.json")
    return run
