"""The ``sizing`` study kind: trade-off curves of the gyroscope against its limits.

One problem file is solved along a sweep of one quantity (``settings.sweep``):

- a ``min_angular_momentum`` problem against the swing-angle limit (``swing_angle_deg``)
  or the swing-torque limit (``swing_torque``, N m): the smallest I_g Omega that rights
  the vehicle;
- a ``largest_recoverable_roll`` problem against the rotor (``angular_momentum``, N m s,
  scaled by the rotor law of ``optimal/sizing.py``): the largest roll it rights from.

Each optimum is re-simulated and checked against eq. (7), and drawn with two bounds on
the same axes: eq. (7) at the optimum (the impulse the recovery used over sin sigma_max:
no rotor smaller than that could have delivered it) and the rigid-pendulum bound
(``sizing.least_impulse``: no recovery of the pendulum needs less impulse, so no rotor
below it, or no roll beyond it, can work).  With ``settings.lmi_problem`` (a
``lmi_sizing`` problem file) and the swing-angle sweep, the robust LMI sizing of the same
swing-angle limits is drawn too: the two answer different questions (module doc of
``robust/lmi_sizing.py``), and the study's discussion says how.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from .. import plots
from ..errors import ParameterError
from ..files import csv_text
from ..optimal import sizing
from ..problems.ocp import load_problem as load_ocp
from ..problems.ocp import run_problem
from ..problems.synthesis import load_problem as load_synthesis
from ..robust.lmi_sizing import minimum_momentum_lmi
from ..sweeps import Engine, run_sweep
from ..vehicle.rotor import with_scaled_rotor
from .outputs import KindResult, slug

__all__ = ["SWEEPS", "run_sizing"]

# sweep -> (the problem kind it needs, axis label)
SWEEPS = {"swing_angle_deg": ("min_angular_momentum", "swing-angle limit sigma_max (deg)"),
          "swing_torque": ("min_angular_momentum", "swing-torque limit T_max (N m)"),
          "angular_momentum": ("largest_recoverable_roll", "rotor I_g Omega (N m s)")}


def run_sizing(spec, quick: bool, progress, engine: Engine | None = None) -> KindResult:
    """One row per swept value and variant: measurements, a CSV per variant, the figure; the
    optimisations of every value and variant, and the LMI sizing of every value, are the
    tasks of one sweep on ``engine`` (default the study's ``settings.workers``; a task that
    raises ends the study, as a failed solve is reported in its row)."""
    result = KindResult({})
    s = spec.settings
    base = Path(spec.path).parent if spec.path else Path(".")
    path = (base / s["problem"]).resolve()
    values = s["values"]
    if s["lmi_problem"] and s["sweep"] != "swing_angle_deg":
        raise ParameterError(f"{spec.path or spec.name}: settings.lmi_problem: the LMI sizing is "
                             "compared along a swing_angle_deg sweep only")
    if quick and len(values) > 2:   # the ends of the sweep; the mesh as the study says
        values = [values[0], values[-1]]
    where = str(spec.path or spec.name)
    # the LMI sizings first: one per limit, the longest tasks, shared by every variant (the
    # LMI problem names its own vehicle)
    lmi = []
    if s["lmi_problem"]:
        _lmi_problem(base / s["lmi_problem"])     # a wrong file stops the study before any work
        lmi = [("lmi", base / s["lmi_problem"], value, quick) for value in values]
    tasks = lmi + [("ocp", where, path, s, variant.vehicle, value)
                   for variant in spec.variants for value in values]
    engine = engine or Engine.of(default_workers=s["workers"])
    solved = iter(run_sweep(_solve_task, tasks, engine=engine, name="optimisation",
                            fail_fast=True).values)
    lmi_rows = [next(solved) for _ in lmi]
    measurements = {}
    for variant in spec.variants:
        rows = [next(solved) for _ in values]
        for row, lmi_row in zip(rows, lmi_rows):
            row.update(lmi_row)
        measurements[variant.name] = rows
        columns = ["value", "angular_momentum", "initial_roll_deg", "needed", "capacity",
                   "pendulum"] + (["lmi_angular_momentum"] if s["lmi_problem"] else [])
        result.data[f"sizing_{slug(variant.name)}.csv"] = csv_text(
            {k: np.array([row[k] for row in rows], dtype=float) for k in columns})
        progress(variant.name)
    result.measurements = measurements
    result.figures["sizing.png"] = _figure(measurements, s["sweep"])
    return result


def _solve_task(task) -> dict:
    """A sweep's task: one optimisation (``_solve_one``) or one LMI sizing (``_lmi_sizing``)."""
    kind, *arguments = task
    return (_lmi_sizing if kind == "lmi" else _solve_one)(*arguments)


def _solve_one(where: str, path, s, vehicle, value) -> dict:
    sweep, kind = s["sweep"], SWEEPS[s["sweep"]][0]
    limits = {sweep: value} if sweep != "angular_momentum" else None
    if sweep == "angular_momentum":
        vehicle = with_scaled_rotor(vehicle, value)
    pf = load_ocp(path, intervals=s["intervals"], vehicle=vehicle, limits=limits)
    if pf.kind != kind:
        raise ParameterError(f"{where}: settings.problem: a sweep of {sweep} "
                             f"needs a {kind} problem, not {pf.kind}")
    r = run_problem(pf)
    bound = r.checks.get("impulse_bound", {})
    problem = pf.problem
    H = r.design.get("angular_momentum", problem.plant.model.vehicle.gyroscope.angular_momentum)
    roll = r.design.get("initial_roll", problem.initial.get("roll", math.nan))
    if kind == "min_angular_momentum":
        limit = sizing.pendulum_minimum_momentum(roll, pf.swing_limit, pf.swing_rate_limit,
                                                 sizing.pendulum(problem))
    else:
        limit = math.degrees(sizing.pendulum_largest_roll(
            H, pf.swing_limit, pf.swing_rate_limit, sizing.pendulum(problem)))
    return dict(value=value, kind=kind, solved=r.success, message=r.message,
                angular_momentum=H if r.success else math.nan,
                initial_roll_deg=math.degrees(roll) if r.success else math.nan,
                needed=bound.get("needed_N_m_s", math.nan),
                capacity=bound.get("capacity_N_m_s", math.nan),
                swing_limit_deg=math.degrees(pf.swing_limit),
                bound_holds=bool(bound.get("holds", False)),
                replay_holds=bool(r.checks.get("replay", {}).get("holds", False)),
                replay_defect=r.checks.get("replay", {}).get("slow_state_defect", math.nan),
                pendulum=limit)


def _lmi_problem(path):
    spec = load_synthesis(path)
    if spec.kind != "lmi_sizing":
        raise ParameterError(f"{path}: settings.lmi_problem must be an lmi_sizing problem")
    return spec


def _lmi_sizing(path, angle: float, quick: bool) -> dict:
    """The robust LMI minimum I_g Omega of ``path`` at the swing-angle limit ``angle`` (deg);
    quick: bisected to a tolerance four times looser, one larger rotor probed instead of
    three.

    (Each bisection starts from the problem's own interval: starting one from the answer
    at a tighter limit, valid in principle, met the solver's non-monotone verdicts near
    the boundary -- at 90 deg a failure at 4.18 N m s above a verified 3.89 -- and answered
    4.24 instead of 3.89.)"""
    spec = _lmi_problem(path)
    tolerance = min(4 * spec.tolerance, 0.5) if quick else spec.tolerance
    limits = dataclasses.replace(spec.limits, swing_angle=math.radians(angle))
    r = minimum_momentum_lmi(spec.vehicle, spec.region, limits, bounds=spec.momentum_bounds,
                             tolerance=tolerance, nodes=spec.nodes, decay=spec.decay,
                             probes=1 if quick else 3, uncertainty=spec.uncertainty(),
                             box_pieces=spec.box_pieces)
    return dict(lmi_angular_momentum=r.angular_momentum, lmi_found=r.found,
                lmi_infeasible_below=r.infeasible_below, lmi_title=spec.title)


def _figure(measurements, sweep):
    fig, axes = plots.new_axes(1, 1, size=(6.0, 3.8))
    ax = axes[0, 0]
    for k, (name, rows) in enumerate(measurements.items()):
        x = np.array([row["value"] for row in rows])
        pendulum = np.array([row["pendulum"] for row in rows])
        if rows[0]["kind"] == "min_angular_momentum":
            H = np.array([row["angular_momentum"] for row in rows])
            eq7 = np.array([row["needed"] / math.sin(math.radians(row["swing_limit_deg"]))
                            for row in rows])
            ax.plot(x, H, "o-", color=f"C{k}", label=f"{name}: minimum I_g Omega (OCP)")
            ax.plot(x, eq7, "--", color=f"C{k}",
                    label="eq. (7) at the optimum: impulse used / sin(sigma_max)")
            ax.plot(x, pendulum, ":", color=f"C{k}",
                    label="rigid-pendulum bound (least impulse, swing-rate limit)")
            if "lmi_angular_momentum" in rows[0]:
                ax.plot(x, [row["lmi_angular_momentum"] for row in rows], "s-.",
                        color=f"C{k + 3}",
                        label="robust LMI sizing (one linear law over a speed range)")
            ylabel = "I_g Omega (N m s)"
        else:
            ax.plot(x, [row["initial_roll_deg"] for row in rows], "o-", color=f"C{k}",
                    label=f"{name}: largest recoverable roll (OCP)")
            ax.plot(x, pendulum, ":", color=f"C{k}",
                    label="rigid-pendulum bound (eq. (7) with the least impulse)")
            ylabel = "initial roll (deg)"
    plots.label_axes(ax, SWEEPS[sweep][1], ylabel)
    return fig
