"""The ``lean_in`` study kind: the minimum-time lean-in of each variant (the handling cost
of a stabiliser, ``optimal/cornering.py``), with the trajectories drawn side by side."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import plots
from ..files import csv_text
from ..problems.ocp import load_problem, run_problem
from .outputs import KindResult, slug

__all__ = ["run_lean_in"]


def run_lean_in(spec, quick: bool, progress) -> KindResult:
    """Each variant's minimum time bracket and its trajectory."""
    result = KindResult({})
    s = spec.settings
    base = Path(spec.path).parent if spec.path else Path(".")
    # quick: the same mesh, a looser bracket (the minimum time to 5 % instead of 1 %)
    tolerance = 0.05 if quick else 0.01
    measurements = {}
    for variant in spec.variants:
        pf = load_problem((base / s["problem"]).resolve(), intervals=s["intervals"],
                          vehicle=variant.vehicle)
        r = run_problem(pf, tolerance=tolerance)
        bracket = r.checks.get("minimum_time", {})
        measurements[variant.name] = dict(
            solved=r.success, message=r.message, lower=bracket.get("lower_s", math.nan),
            upper=bracket.get("upper_s", math.nan),
            replay_holds=bool(r.checks.get("replay", {}).get("holds", False)),
            peak_steer_torque=r.peak("steer_torque"), result=r,
            target_roll_deg=pf.problem.settings["target_roll_deg"])
        if r.success:
            cols = {"time_s": r.time, "roll_deg": np.degrees(r.states["roll"]),
                    "steer_deg": np.degrees(r.states["steer"]),
                    "steer_torque_N_m": np.append(r.controls["steer_torque"], np.nan)}
            if "swing" in r.states:
                cols["swing_deg"] = np.degrees(r.states["swing"])
            result.data[f"lean_in_{slug(variant.name)}.csv"] = csv_text(cols)
        progress(variant.name)
    result.measurements = measurements
    result.figures["lean_in.png"] = _figure(measurements)
    return result


def _figure(measurements):
    fig, axes = plots.new_axes(3, 1, size=(6.0, 2.4))
    for k, (name, m) in enumerate(measurements.items()):
        if not m["solved"]:
            continue
        r = m["result"]
        label = f"{name} ({m['upper']:.3f} s)"
        axes[0, 0].plot(r.time, np.degrees(r.states["roll"]), color=f"C{k}", label=label)
        axes[1, 0].step(r.time[:-1], r.controls["steer_torque"], where="post", color=f"C{k}")
        if "swing" in r.states:
            axes[2, 0].plot(r.time, np.degrees(r.states["swing"]), color=f"C{k}", label=name)
    plots.label_axes(axes[0, 0], "", "roll (deg)")
    plots.label_axes(axes[1, 0], "", "steer torque (N m)", legend=False)
    plots.label_axes(axes[2, 0], "time (s)", "swing angle (deg)",
                     legend=bool(axes[2, 0].get_lines()))
    return fig
