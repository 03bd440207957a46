"""The ``lean_in`` study kind: the minimum-time lean-in of each variant (the handling cost
of a stabiliser, ``optimal/cornering.py``), with the trajectories drawn side by side; each
variant is a task of the sweep engine (``sweeps.run_sweep``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import plots
from ..files import csv_text
from ..problems.ocp import load_problem, run_problem
from ..sweeps import Engine, run_sweep
from .outputs import KindResult, slug

__all__ = ["run_lean_in"]


def run_lean_in(spec, quick: bool, progress, engine: Engine | None = None) -> KindResult:
    """Each variant's minimum time bracket and its trajectory; the variants are the tasks of
    one sweep on ``engine`` (default the study's ``settings.workers``)."""
    result = KindResult({})
    s = spec.settings
    base = Path(spec.path).parent if spec.path else Path(".")
    # quick: the same mesh, a looser bracket (the minimum time to 5 % instead of 1 %)
    tolerance = 0.05 if quick else 0.01
    tasks = [((base / s["problem"]).resolve(), s["intervals"], variant.vehicle, tolerance)
             for variant in spec.variants]
    engine = engine or Engine.of(default_workers=s["workers"])
    solved = run_sweep(_lean_in, tasks, engine=engine, name="lean-in", fail_fast=True)
    measurements = {}
    for variant, m in zip(spec.variants, solved.values):
        measurements[variant.name] = m
        if m["solved"]:
            result.data[f"lean_in_{slug(variant.name)}.csv"] = csv_text(m["trajectory"])
        progress(variant.name)
    result.measurements = measurements
    result.figures["lean_in.png"] = _figure(measurements)
    return result


def _lean_in(task) -> dict:
    """A sweep's task: one variant's bracket, its checks and its trajectory (plain arrays:
    a task's result travels between processes)."""
    path, intervals, vehicle, tolerance = task
    pf = load_problem(path, intervals=intervals, vehicle=vehicle)
    r = run_problem(pf, tolerance=tolerance)
    bracket = r.checks.get("minimum_time", {})
    trajectory = {}
    if r.success:
        trajectory = {"time_s": r.time, "roll_deg": np.degrees(r.states["roll"]),
                      "steer_deg": np.degrees(r.states["steer"]),
                      "steer_torque_N_m": np.append(r.controls["steer_torque"], np.nan)}
        if "swing" in r.states:
            trajectory["swing_deg"] = np.degrees(r.states["swing"])
    return dict(solved=r.success, message=r.message, lower=bracket.get("lower_s", math.nan),
                upper=bracket.get("upper_s", math.nan),
                replay_holds=bool(r.checks.get("replay", {}).get("holds", False)),
                peak_steer_torque=r.peak("steer_torque"), trajectory=trajectory,
                target_roll_deg=pf.problem.settings["target_roll_deg"])


def _figure(measurements):
    fig, axes = plots.new_axes(3, 1, size=(6.0, 2.4))
    for k, (name, m) in enumerate(measurements.items()):
        if not m["solved"]:
            continue
        t = m["trajectory"]
        label = f"{name} ({m['upper']:.3f} s)"
        axes[0, 0].plot(t["time_s"], t["roll_deg"], color=f"C{k}", label=label)
        axes[1, 0].step(t["time_s"][:-1], t["steer_torque_N_m"][:-1], where="post",
                        color=f"C{k}")
        if "swing_deg" in t:
            axes[2, 0].plot(t["time_s"], t["swing_deg"], color=f"C{k}", label=name)
    plots.label_axes(axes[0, 0], "", "roll (deg)")
    plots.label_axes(axes[1, 0], "", "steer torque (N m)", legend=False)
    plots.label_axes(axes[2, 0], "time (s)", "swing angle (deg)",
                     legend=bool(axes[2, 0].get_lines()))
    return fig
