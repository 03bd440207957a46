"""The analyses a study can run, their settings, data files and figures.

Each kind validates its ``[settings]`` (unknown keys and bad values fail before
any computation) and runs on the study's variants, returning a
:class:`KindResult`: the measurements that checks read, CSV/JSON data files and
figures.  ``quick`` lowers the resolution (for CI), never the method.
"""

from __future__ import annotations

import inspect
import json
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .. import plots
from ..analysis import vehicle_modes
from ..analysis.calibration import field_value
from ..analysis.cornering import steer_torque_per_roll
from ..analysis.design_map import design_map
from ..analysis.eig import stacked_eigvals
from ..analysis.frequency import frequency_response
from ..errors import ParameterError
from ..files import csv_text
from ..model import LATERAL_INPUTS, linearise, vehicle_model
from ..ranges import parse_interval, parse_range
from ..robust.box_certificate import certify_over_box
from ..robust.certificate import certify_schedule
from ..robust.region import Region
from ..robust.box_lyapunov import P_OVER_BOX
from ..robust.uncertainty import MAX_UNCERTAIN, Uncertainty, parse_uncertain
from ..simulation import (RiderGains, simulate, tune_rider)
from ..sweeps import MAX_WORKERS, Engine
from ..stabilisers.active import closed_loop
from ..stabilisers.observer import design_observer, observer_closed_loop
from ..validate import is_number, number_array, real, shown, whole
from ..vehicle.io import file_fields, vehicle_to_dict
from ..vehicle.overrides import with_overrides
from .calibration import run_calibration_study
from .lean_in import run_lean_in
from .monte_carlo import manoeuvre_of, monte_carlo_steps, run_monte_carlo_study
from .outputs import KindResult, netcdf_bytes, slug
from .sizing import run_sizing

__all__ = ["KINDS", "KindResult", "validate_settings", "validate_on_vehicle", "run_kind",
           "progress_steps"]

QUICK_POINTS = 60


def _range(text, key, where, unit="m/s", minimum=0.0, maximum=200.0):
    return parse_range(text, field=f"{where}: settings.{key}", unit=unit, minimum=minimum,
                       maximum=maximum)


def _number(value, key, where, lo, hi, unit):
    return real(value, f"{where}: settings.{key}", unit, lo, hi)


def _whole(value, key, where, lo, hi, unit):
    return whole(value, f"{where}: settings.{key}", unit, lo, hi)


def _workers(value, key, where):
    """Sweep workers: "auto" (one local process per core), 0 (in this process) or a count."""
    return None if value == "auto" else _whole(value, key, where, 0, MAX_WORKERS, "processes")


def _choice(value, key, where, choices):
    if value not in choices:
        raise ParameterError(f"{where}: settings.{key} = {shown(value)}: must be one of "
                             f"{', '.join(choices)}")
    return value


def _path(value, key, where):
    """A file path (relative to the study), a string: a number is no path."""
    if not isinstance(value, str):
        raise ParameterError(f"{where}: settings.{key} = {shown(value)}: must be a file path")
    return value


def _number_list(value, key, where, lo, hi, unit, what):
    """A non-empty list of numbers within [lo, hi] (bools and NaN are not numbers)."""
    values = number_array(value, f"{where}: settings.{key}", unit, lo, hi) \
        if isinstance(value, list) else None
    if values is None or values.ndim != 1 or not values.size:
        raise ParameterError(f"{where}: settings.{key} = {shown(value)}: must be a list of "
                             f"{what} from {lo:g} to {hi:g} {unit}")
    return values.tolist()


def _speeds_list(value, key, where):
    return _number_list(value, key, where, 0.0, 200.0, "m/s", "speeds")


# A design map's axes: a row (one task) of 1000 points at 200 speeds is about 6 s on one core,
# and the grid at most a million points (about 100 min on one core, the scale of a cluster)
MAP_AXIS_POINTS, MAP_POINTS = 1000, 1_000_000


def _axis(value, key, where):
    if not (isinstance(value, dict) and set(value) == {"field", "range"}
            and isinstance(value["field"], str)):
        raise ParameterError(f"{where}: settings.{key} = {shown(value)}: must be "
                             "{ field = \"<dotted vehicle field>\", range = \"START:STOP:N\" }")
    grid = parse_range(value["range"], field=f"{where}: settings.{key}.range", unit="",
                       minimum=-1e9, maximum=1e9, most=MAP_AXIS_POINTS)
    return value["field"], grid


def _interval(value, key, where, unit, lo, hi):
    return parse_interval(value, f"{where}: settings.{key}", unit, lo, hi)


def _accelerations(value, key, where):
    return _number_list(value, key, where, -20.0, 20.0, "m/s^2", "accelerations")


def _uncertain_list(value, key, where):
    if not isinstance(value, list) or not all(isinstance(x, str) and "=" in x for x in value):
        raise ParameterError(f"{where}: settings.{key} = {shown(value)}: must be a list of "
                             "\"FIELD=LOW:HIGH\" texts (or FIELD=-20%:+20%)")
    return list(value)


# certify_schedule's defaults, which a certificate study's settings take (one place for each)
_CERTIFY = {name: p.default
            for name, p in inspect.signature(certify_schedule).parameters.items()}

# a manoeuvre's settings (the manoeuvre kind's, and a Monte-Carlo study's for each sample)
_MANOEUVRE: dict[str, tuple[Any, Callable]] = {
    "manoeuvre": ("cornering", lambda v, k, w: _choice(v, k, w, ("cornering", "braking",
                                                                 "standstill_recovery"))),
    "speed": (15.0, lambda v, k, w: _number(v, k, w, 0.0, 80, "m/s")),
    "roll_deg": (40.0, lambda v, k, w: _number(v, k, w, -60, 60, "deg")),
    "duration": (5.0, lambda v, k, w: _number(v, k, w, 0.5, 60, "s")),
    "deceleration": (4.0, lambda v, k, w: _number(v, k, w, 0.1, 12, "m/s^2")),
    "initial_roll_deg": (1.0, lambda v, k, w: _number(v, k, w, -60, 60, "deg")),
    "rider": ("tuned", lambda v, k, w: _choice(v, k, w, ("tuned", "none"))),
    "samples_per_second": (100, lambda v, k, w: _whole(v, k, w, 10, 2000, "1/s")),
}

# name -> (default, validator(value, key, where) -> value)
_SCHEMAS: dict[str, dict[str, tuple[Any, Callable]]] = {
    "modes": {
        "speeds": ("0.5:80:200", lambda v, k, w: (v, _range(v, k, w))),
        "acceleration": (0.0, lambda v, k, w: _number(v, k, w, -20, 20, "m/s^2")),
    },
    "frequency_response": {
        "input": ("steer_torque", lambda v, k, w: _choice(v, k, w, LATERAL_INPUTS)),
        "output": ("roll", lambda v, k, w: _choice(v, k, w, ("roll", "steer", "yaw_rate",
                                                             "roll_rate", "swing", "lean"))),
        "speeds": ([15.0, 45.0], _speeds_list),
        "frequencies_hz": ("0.01:20:300", lambda v, k, w: (v, _range(v, k, w, "Hz", 0.0, 1000.0))),
        "acceleration": (0.0, lambda v, k, w: _number(v, k, w, -20, 20, "m/s^2")),
    },
    "cornering": {
        "speeds": ("2:80:80", lambda v, k, w: (v, _range(v, k, w))),
    },
    "design_map": {
        "speeds": ("10:80:36", lambda v, k, w: (v, _range(v, k, w))),
        "x": ({"field": "gyroscope.angular_momentum", "range": "0:200:21"}, _axis),
        "y": ({"field": "gyroscope.swing_stiffness", "range": "0:1000:21"}, _axis),
        "z": (None, lambda v, k, w: None if v is None else _axis(v, k, w)),   # a third field
        "modes": ("oscillatory", lambda v, k, w: _choice(v, k, w, ("oscillatory", "all"))),
        "workers": ("auto", _workers),
    },
    "manoeuvre": _MANOEUVRE,
    "observer": {
        "speeds": ("0.5:80:400", lambda v, k, w: (v, _range(v, k, w))),
        "accelerations": ([0.0, -4.0], lambda v, k, w: _accelerations(v, k, w)),
    },
    "certificate": {     # defaults: certify_schedule's own
        "speeds": ("0.5:80", lambda v, k, w: _interval(v, k, w, "m/s", 0.0, 200.0)),
        "accelerations": ("0", lambda v, k, w: _interval(v, k, w, "m/s^2", -20.0, 20.0)),
        "form": (_CERTIFY["form"], lambda v, k, w: _choice(v, k, w, ("parameter-dependent",
                                                                      "quadratic"))),
        "pieces": (_CERTIFY["pieces"], lambda v, k, w: _whole(v, k, w, 1, 64, "cells")),
        "decay": (_CERTIFY["decay"], lambda v, k, w: _number(v, k, w, 0.0, 100.0, "1/s")),
        # a jerk bound |a_x'| <= jerk lets P depend on a_x (0: no bound, P(u) only)
        "jerk": (0.0, lambda v, k, w: _number(v, k, w, 0.0, 1000.0, "m/s^3")),
        "accel_pieces": (_CERTIFY["accel_pieces"],
                         lambda v, k, w: _whole(v, k, w, 1, 16, "cells")),
        "solver": (_CERTIFY["solver"],
                   lambda v, k, w: _choice(str(v).upper(), k, w, ("CLARABEL", "SCS"))),
        # uncertain vehicle fields, "FIELD=LOW:HIGH" or "FIELD=-20%:+20%" (each checked
        # against every variant's vehicle before anything is computed: spec.py)
        "uncertain": ([], _uncertain_list),
        "p_over_box": ("multilinear", lambda v, k, w: _choice(v, k, w, P_OVER_BOX)),
        "box_pieces": (1, lambda v, k, w: _whole(v, k, w, 1, 4, "cells")),
    },
    "monte_carlo": {     # the box sampled, a manoeuvre per sample (monte_carlo.py)
        "uncertain": ([], _uncertain_list),
        "samples": (256, lambda v, k, w: _whole(v, k, w, 1, 4096, "samples")),
        "sampler": ("sobol", lambda v, k, w: _choice(v, k, w, ("sobol", "latin_hypercube"))),
        "seed": (0, lambda v, k, w: _whole(v, k, w, 0, 2 ** 31 - 1, "")),
        # local processes (the outcome does not depend on them)
        "workers": ("auto", _workers),
        **{key: _MANOEUVRE[key] for key in _MANOEUVRE},
    },
    "sizing": {
        "problem": ("../problems/min_angular_momentum.toml", _path),
        "sweep": ("swing_angle_deg", lambda v, k, w: _choice(v, k, w, ("swing_angle_deg",
                                                                      "swing_torque",
                                                                      "angular_momentum"))),
        # each value is validated by the problem file's own rules when it is loaded
        "values": ([30.0, 45.0, 60.0, 90.0],
                   lambda v, k, w: [_number(x, k, w, 1e-3, 1e5, "")
                                    for x in (v if isinstance(v, list) else [v])]),
        "intervals": (30, lambda v, k, w: _whole(v, k, w, 5, 2000, "intervals")),
        "lmi_problem": ("", _path),
        "workers": ("auto", _workers),
    },
    "lean_in": {
        "problem": ("../problems/optimal_lean_in.toml", _path),
        "intervals": (40, lambda v, k, w: _whole(v, k, w, 5, 2000, "intervals")),
        "workers": ("auto", _workers),
    },
    "calibration": {
        "problem": ("", _path),
    },
    "gyroscopic_torque": {
        "swing_rate": (1.0, lambda v, k, w: _number(v, k, w, 1e-6, 1e3, "rad/s")),
        "points": (91, lambda v, k, w: _whole(v, k, w, 3, 10000, "points")),
    },
}
KINDS = tuple(_SCHEMAS)


def validate_settings(kind: str, raw: Any, where: str,
                      overridden: frozenset[str] = frozenset()) -> dict[str, Any]:
    """Settings of ``kind`` with defaults filled in; one clear line on the first error, which
    names ``--set`` for a key in ``overridden`` (given on the command line, not the file)."""
    if not isinstance(raw, dict):
        raise ParameterError(f"{where}: settings: must be a table")

    def source(key):
        return "--set" if key in overridden else where
    schema = _SCHEMAS[kind]
    unknown = sorted(set(raw) - set(schema))
    if unknown:
        raise ParameterError(f"{source(unknown[0])}: settings.{unknown[0]}: unknown setting for "
                             f"kind '{kind}' (allowed: {', '.join(schema)})")
    return {key: check(raw.get(key, default), key, source(key))
            for key, (default, check) in schema.items()}


def _grid(setting, quick: bool) -> np.ndarray:
    text, grid = setting
    if quick and grid.size > QUICK_POINTS:
        return np.linspace(grid[0], grid[-1], QUICK_POINTS)
    return grid


def _linear(variant, speeds, acceleration):
    """The variant's linear model: closed loop when it has an active stabiliser."""
    lin = linearise(vehicle_model(variant.vehicle), speeds, acceleration)
    return closed_loop(lin, variant.schedule) if variant.schedule is not None else lin


# -- modes ------------------------------------------------------------------------------------

def _run_modes(spec, quick: bool, progress) -> KindResult:
    speeds = _grid(spec.settings["speeds"], quick)
    accel = spec.settings["acceleration"]
    sweeps = {}
    for variant in spec.variants:
        sweeps[variant.name] = vehicle_modes(variant.vehicle, speeds, accel,
                                             schedule=variant.schedule)
        progress(variant.name)
    result = KindResult(sweeps)
    for name, sweep in sweeps.items():
        result.data[f"modes_{slug(name)}.csv"] = sweep.to_csv()
    result.data["modes.json"] = json.dumps({n: s.to_dict() for n, s in sweeps.items()}, indent=1)
    fig, axes = plots.new_axes(1, 1, size=(7.0, 5.0))
    for k, (name, sweep) in enumerate(sweeps.items()):
        style = plots.variant_style(k)
        plots.root_locus(sweep, ax=axes[0, 0], label=spec.legend(name), colour=style["color"],
                         style=style["linestyle"], annotate=k == 0)
    plots.marker_legend(axes[0, 0])
    axes[0, 0].set_ylim(bottom=0)
    plots.legend_below(fig)
    result.figures["root_locus.png"] = fig
    result.figures["mode_properties.png"] = _mode_properties(spec, sweeps)
    return result


def _mode_properties(spec, sweeps):
    """Real part, frequency and damping ratio against speed: one colour per mode name and one
    line style per variant in every panel, a legend of the two below the axes (a legend of
    every mode of every variant ran to forty entries over the data)."""
    fig, grid = plots.new_axes(3, 1, size=(7.0, 2.6))
    names = list(dict.fromkeys(m.label for s in sweeps.values() for m in s.modes
                               if not m.label.startswith("tyre")))
    colour = {n: f"C{i % 10}" for i, n in enumerate(names)}
    for k, sweep in enumerate(sweeps.values()):
        style = plots.variant_style(k)["linestyle"]
        for mode in sweep.modes:
            if mode.label in colour:
                for ax, y in zip(grid[:, 0], (mode.eigenvalues.real, mode.frequency_hz,
                                               mode.damping_ratio)):
                    ax.plot(sweep.speeds, y, linestyle=style, color=colour[mode.label])
    for n in names:
        grid[0, 0].plot([], [], color=colour[n], label=n)
    for k, name in enumerate(sweeps):
        grid[0, 0].plot([], [], color="0.3", linestyle=plots.variant_style(k)["linestyle"],
                        label=spec.legend(name))
    for ax, ylabel in zip(grid[:, 0], ("real part (1/s)", "frequency (Hz)", "damping ratio")):
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.axhline(0, color="0.4", lw=0.8)
    grid[2, 0].set_xlabel("speed (m/s)")
    plots.legend_below(fig)
    return fig


# -- output feedback (observer) ---------------------------------------------------------------

@dataclass(frozen=True)
class LoopMargins:
    """Per speed and acceleration: largest real part and least damping ratio of the oscillatory
    roots, with full-state feedback and with the Kalman observer in the loop."""

    speeds: np.ndarray
    accelerations: tuple[float, ...]
    full_real: np.ndarray          # (n_a, n_u)
    full_damping: np.ndarray
    observer_real: np.ndarray
    observer_damping: np.ndarray


def _margins(lin) -> tuple[np.ndarray, np.ndarray]:
    ev = stacked_eigvals(lin.standard_form()[0])
    live = np.abs(ev) > 1e-6                      # a free swing angle is neutral, not unstable
    real = np.where(live, ev.real, -np.inf).max(axis=1)
    oscillatory = live & (np.abs(ev.imag) > 2 * np.pi * 0.05)
    zeta = np.where(oscillatory, -ev.real / np.maximum(np.abs(ev), 1e-300), np.inf).min(axis=1)
    return real, zeta


def _run_observer(spec, quick: bool, progress) -> KindResult:
    speeds = _grid(spec.settings["speeds"], quick)
    accels = tuple(spec.settings["accelerations"])
    margins = {}
    for variant in spec.variants:
        if variant.schedule is None:
            raise ParameterError(f"{spec.path or spec.name}: variant '{variant.name}': the "
                                 "observer kind needs stabiliser = 'active'")
        observer = design_observer(variant.vehicle, variant.schedule)
        model = vehicle_model(variant.vehicle)
        rows = []
        for a_x in accels:
            lin = linearise(model, speeds, a_x)
            rows.append(_margins(closed_loop(lin, variant.schedule))
                        + _margins(observer_closed_loop(lin, variant.schedule, observer)))
        fr, fz, orl, oz = (np.array(x) for x in zip(*rows))
        margins[variant.name] = LoopMargins(speeds, accels, fr, fz, orl, oz)
        progress(variant.name)
    result = KindResult(margins)
    for name, m in margins.items():
        cols = {"speed_m_s": m.speeds}
        for i, a_x in enumerate(m.accelerations):
            tag = f"a{a_x:+g}"
            cols.update({f"full_state_max_real_{tag}": m.full_real[i],
                         f"full_state_least_damping_{tag}": m.full_damping[i],
                         f"observer_max_real_{tag}": m.observer_real[i],
                         f"observer_least_damping_{tag}": m.observer_damping[i]})
        result.data[f"observer_{slug(name)}.csv"] = csv_text(cols)
    fig, axes = plots.new_axes(2, len(accels), size=(5.0, 3.0))
    for i, a_x in enumerate(accels):
        for k, (name, m) in enumerate(margins.items()):
            for row, (full, obs) in enumerate(((m.full_real, m.observer_real),
                                               (m.full_damping, m.observer_damping))):
                ax = axes[row, i]
                ax.plot(m.speeds, full[i], "-", color=f"C{k}", label=f"{name}, full state")
                ax.plot(m.speeds, obs[i], "--", color=f"C{k}", label=f"{name}, observer")
        axes[0, i].axhline(0, color="0.4", lw=0.8)
        axes[0, i].set_title(f"a_x = {a_x:g} m/s^2", fontsize=9)
        plots.label_axes(axes[0, i], "speed (m/s)", "largest real part (1/s)")
        plots.label_axes(axes[1, i], "speed (m/s)", "least damping ratio", legend=False)
    result.figures["observer.png"] = fig
    return result


# -- robust certificates ----------------------------------------------------------------------

def _run_certificate(spec, quick: bool, progress) -> KindResult:
    s = spec.settings
    # No quick variant: fewer cells could change the verdict, not only the resolution.
    for variant in spec.variants:
        if variant.schedule is None:
            raise ParameterError(f"{spec.path or spec.name}: variant '{variant.name}': the "
                                 "certificate kind needs stabiliser = 'active'")
    region = Region(s["speeds"], s["accelerations"], s["jerk"] or None)
    # every box validated against its vehicle before anything is solved
    boxes = {v.name: Uncertainty(tuple(parse_uncertain(x, v.vehicle) for x in s["uncertain"]))
             for v in spec.variants}
    certs = {}
    for variant in spec.variants:
        if len(boxes[variant.name]) or s["p_over_box"] == "dual":
            certs[variant.name] = certify_over_box(
                variant.vehicle, variant.schedule, region, boxes[variant.name],
                p_over_box=s["p_over_box"], pieces=s["pieces"], decay=s["decay"],
                accel_pieces=s["accel_pieces"], box_pieces=s["box_pieces"], solver=s["solver"])
        else:
            certs[variant.name] = certify_schedule(variant.vehicle, variant.schedule, region,
                                                   form=s["form"], pieces=s["pieces"],
                                                   decay=s["decay"],
                                                   accel_pieces=s["accel_pieces"],
                                                   solver=s["solver"])
        progress(variant.name)
    result = KindResult(certs)
    for name, cert in certs.items():
        result.data[f"certificate_{slug(name)}.json"] = json.dumps(cert.to_dict(timing=False),
                                                                  indent=1)
    fig, axes = plots.new_axes(1, 1, size=(7.0, 3.2))
    ax = axes[0, 0]
    for k, (name, cert) in enumerate(certs.items()):
        segs = cert.segments()
        for seg in segs:
            lo, hi = seg["speeds"]
            colour = "C2" if seg["proved"] else ("C3" if seg["fails_alone"] else "C1")
            ax.plot([lo, hi], [k, k], "-", color=colour, lw=8, solid_capstyle="butt")
        ax.text(segs[-1]["speeds"][1], k, f"  {cert.verdict.value}",
                va="center", fontsize=8)
        if cert.counterexample is not None:
            ax.plot([cert.counterexample.speed], [k], "x", color="k", ms=9, mew=2,
                    label="counterexample: the loop does not decay at this constant speed")
    ax.set_yticks(range(len(certs)), list(certs), fontsize=8)
    ax.set_xlabel("speed (m/s)")
    ax.set_title("green: proved; orange: not proved jointly; red: cell fails on its own",
                 fontsize=8)
    ax.grid(True, axis="x", alpha=0.3)
    plots.legend_below(fig)
    result.figures["certificate.png"] = fig
    return result


# -- frequency responses ----------------------------------------------------------------------

def _run_frequency(spec, quick: bool, progress) -> KindResult:
    s = spec.settings
    text, freqs = s["frequencies_hz"]
    lo = max(freqs[0], 1e-3)
    count = min(freqs.size, QUICK_POINTS) if quick else freqs.size
    freqs = np.logspace(np.log10(lo), np.log10(freqs[-1]), count)
    responses = {}
    for variant in spec.variants:
        lin = _linear(variant, s["speeds"], s["acceleration"])
        responses[variant.name] = frequency_response(lin, s["input"], s["output"], freqs)
        progress(variant.name)
    result = KindResult(responses)
    for name, fr in responses.items():
        result.data[f"frf_{slug(name)}.csv"] = fr.to_csv()
    n = len(s["speeds"])
    fig, axes = plots.new_axes(1, n, size=(5.0, 4.0))
    for i, speed in enumerate(s["speeds"]):
        ax = axes[0, i]
        for k, (name, fr) in enumerate(responses.items()):
            plots.bode_magnitude(freqs, fr.magnitude[i], ax=ax, label=spec.legend(name),
                                 style=("-", "--", ":", "-.")[k % 4])
        ax.set_title(f"{s['input']} -> {s['output']}, {speed:g} m/s", fontsize=9)
    result.figures["frequency_response.png"] = fig
    return result


# -- steady cornering -------------------------------------------------------------------------

def _run_cornering(spec, quick: bool, progress) -> KindResult:
    speeds = _grid(spec.settings["speeds"], quick)
    ratios = {}
    for variant in spec.variants:
        ratios[variant.name] = steer_torque_per_roll(_linear(variant, speeds, 0.0))
        progress(variant.name)
    result = KindResult(ratios)
    for name, r in ratios.items():
        result.data[f"cornering_{slug(name)}.csv"] = r.to_csv()
    fig, axes = plots.new_axes()
    ax = axes[0, 0]
    for k, (name, r) in enumerate(ratios.items()):
        ax.plot(r.speeds, r.torque_per_roll * np.pi / 180, ("-", "--", ":", "-.")[k % 4],
                label=spec.legend(name))
    plots.label_axes(ax, "speed (m/s)", "steer torque / roll angle (N m/deg)")
    result.figures["cornering.png"] = fig
    return result


# -- gyroscopic torque on a clamped chassis (Fig. 1b) ----------------------------------------

def _run_gyroscopic_torque(spec, quick: bool, progress) -> KindResult:
    rate = spec.settings["swing_rate"]
    count = min(spec.settings["points"], QUICK_POINTS) if quick else spec.settings["points"]
    swing = np.linspace(0.0, np.pi / 2, count)
    curves = {}
    for variant in spec.variants:
        v = variant.vehicle
        if v.gyroscope is None or v.gyroscope.mounting != "swinging":
            raise ParameterError(f"variant '{variant.name}': gyroscopic_torque needs a swinging "
                                 "gyroscope (stabiliser free or passive)")
        model = vehicle_model(v)
        torque = np.empty((count, 3))
        for i, sg in enumerate(swing):
            x = model.zero_state(0.0)
            x[model.index("swing")] = sg
            x[model.index("swing_rate")] = rate
            torque[i] = model.outputs(x, np.zeros(4))["gyroscopic_torque"]
        curves[variant.name] = dict(swing=swing, torque=torque, rate=rate,
                                    angular_momentum=v.gyroscope.angular_momentum)
        progress(variant.name)
    result = KindResult(curves)
    fig, axes = plots.new_axes()
    ax = axes[0, 0]
    for name, c in curves.items():
        H = c["angular_momentum"] * c["rate"]
        result.data[f"gyroscopic_torque_{slug(name)}.csv"] = csv_text(
            {"swing_rad": c["swing"], "G_x_N_m": c["torque"][:, 0], "G_y_N_m": c["torque"][:, 1],
             "G_z_N_m": c["torque"][:, 2]})
        ax.plot(np.degrees(c["swing"]), c["torque"][:, 0] / H, label=f"G_x / (I_g Omega dsigma/dt), {name}")
        ax.plot(np.degrees(c["swing"]), c["torque"][:, 1] / H, "--", label=f"G_y / (I_g Omega dsigma/dt), {name}")
    plots.label_axes(ax, "swing angle sigma (deg)", "normalised gyroscopic torque")
    result.figures["gyroscopic_torque.png"] = fig
    return result


# -- design map (beyond the paper) ------------------------------------------------------------

def _run_design_map(spec, quick: bool, progress, engine: Engine | None = None) -> KindResult:
    s = spec.settings
    speeds = _grid(s["speeds"], quick)
    (x_field, x), (y_field, y) = s["x"], s["y"]
    z_field, z = s["z"] or (None, None)
    if quick:
        x, y = np.linspace(x[0], x[-1], min(x.size, 7)), np.linspace(y[0], y[-1], min(y.size, 7))
        z = None if z is None else np.linspace(z[0], z[-1], min(z.size, 3))
    base = spec.variants[0].vehicle

    def vehicle(xv, yv, zv=None):
        return with_overrides(base, {x_field: xv, y_field: yv,
                                     **({} if zv is None else {z_field: zv})})
    result_map = design_map(vehicle, x_field, x, y_field, y, speeds,
                            oscillatory_only=s["modes"] == "oscillatory", progress=progress,
                            engine=engine or Engine.of(default_workers=s["workers"]),
                            z_field=z_field, z=z)
    result = KindResult({spec.variants[0].name: result_map},
                        failures=tuple(f.text() for f in result_map.failures))
    result.data["design_map.csv"] = result_map.to_csv()
    result.data["design_map.nc"] = netcdf_bytes(result_map.to_dataset())
    chosen = (_field_number(base, x_field), _field_number(base, y_field))
    layers = [None] if z is None else \
        sorted({int(round(k)) for k in np.linspace(0, z.size - 1, min(z.size, 4))})
    fig, axes = plots.new_axes(1, len(layers), size=(7.0 if z is None else 4.2, 5.2))
    for ax, k in zip(axes[0], layers):
        plots.design_map(result_map if k is None else result_map.at_z(k), ax=ax, chosen=chosen)
        if k is not None:
            ax.set_title(f"{z_field} = {z[k]:g}", fontsize=9)
    result.figures["design_map.png"] = fig
    return result


def _field_number(vehicle, name: str) -> float:
    """A design map axis's value on ``vehicle`` (file units; I_g Omega in N m s)."""
    if name == "gyroscope.angular_momentum":
        return vehicle.gyroscope.angular_momentum
    return field_value(vehicle, name)


def validate_on_vehicle(kind: str, settings: dict, vehicle, where: str) -> None:
    """The settings that name vehicle fields checked on a variant's vehicle when the study is
    read (every variant's, ``spec.py``): the box of a certificate or a Monte Carlo, a design
    map's axes (``_validate_map_axes``)."""
    if kind in ("certificate", "monte_carlo"):
        try:
            box = Uncertainty(tuple(parse_uncertain(x, vehicle) for x in settings["uncertain"]))
        except ParameterError as exc:
            raise ParameterError(f"{where}: settings.{exc}") from None  # "uncertain FIELD…"
        if kind == "monte_carlo" and not len(box):
            raise ParameterError(f"{where}: settings.uncertain: a Monte-Carlo study needs at "
                                 "least one uncertain field")
        if kind == "certificate" and len(box) > MAX_UNCERTAIN:
            raise ParameterError(f"{where}: settings.uncertain: {len(box)} fields; a "
                                 f"certificate takes at most {MAX_UNCERTAIN}")
    if kind == "design_map":
        _validate_map_axes(settings, vehicle, where)


def _validate_map_axes(settings: dict, vehicle, where: str) -> None:
    """Three distinct fields (x, y and z if given), the grid within MAP_POINTS, and both
    ends of each axis valid values on ``vehicle`` (an invalid end failed halfway through the
    map; the same field twice gave a map with one axis)."""
    axes = {key: settings[key] for key in ("x", "y", "z") if settings.get(key) is not None}
    seen = {}
    for key, (field_name, _) in axes.items():
        if field_name in seen:
            raise ParameterError(f"{where}: settings.{key}.field = {shown(field_name)}: the "
                                 f"same field as settings.{seen[field_name]}; a map needs a "
                                 "different field on each axis")
        seen[field_name] = key
    points = int(np.prod([grid.size for _, grid in axes.values()]))
    if points > MAP_POINTS:
        raise ParameterError(f"{where}: settings: {points} design points "
                             f"({' x '.join(str(g.size) for _, g in axes.values())}); "
                             f"a design map takes at most {MAP_POINTS}")
    fields = file_fields(vehicle_to_dict(vehicle))
    for key, (field_name, grid) in axes.items():
        if field_name in fields and not is_number(fields[field_name]):   # text, a table, ...
            raise ParameterError(f"{where}: settings.{key}.field = {shown(field_name)}: not a "
                                 f"number of the vehicle (it is {shown(fields[field_name])}); "
                                 "an axis varies a number")
        for value in (grid[0], grid[-1]):
            try:
                with_overrides(vehicle, {field_name: float(value)})
            except ParameterError as exc:
                raise ParameterError(f"{where}: settings.{key}: {exc}") from None


def progress_steps(spec, quick: bool = False) -> int:
    """How many times ``run_kind`` calls its progress callback."""
    if spec.kind == "design_map":
        return spec.settings["y"][1].size
    if spec.kind == "monte_carlo":
        return len(spec.variants) * monte_carlo_steps(spec.settings["samples"], quick)
    return len(spec.variants)


# -- non-linear manoeuvre (Figs. 8, 13) ---------------------------------------------------------

def _run_manoeuvre(spec, quick: bool, progress) -> KindResult:
    s = spec.settings
    man = manoeuvre_of(s)
    rate = min(s["samples_per_second"], 50) if quick else s["samples_per_second"]
    runs = {}
    for variant in spec.variants:
        # The rider adapts to each vehicle: gains tuned on its own closed loop (a rider tuned
        # for the original motorcycle makes the actively stabilised one unstable).
        rider = (tune_rider(variant.vehicle, man.speed, variant.schedule)
                 if s["rider"] == "tuned" else RiderGains(0.0, 0.0, float("nan")))
        runs[variant.name] = simulate(variant.vehicle, man, rider, variant.schedule,
                                      samples_per_second=rate)
        progress(variant.name)
    result = KindResult(runs)
    for name, run in runs.items():
        result.data[f"simulation_{slug(name)}.csv"] = run.to_csv()
    summary = {name: {"stopped_by": r.stopped_by, "rider_kp": r.settings["rider"].proportional,
                      "rider_kd": r.settings["rider"].derivative,
                      "peak_roll_deg": float(np.degrees(r.peak("roll"))),
                      "peak_steer_torque_N_m": r.peak("steer_torque"),
                      "peak_swing_deg": float(np.degrees(r.peak("swing"))) if "swing" in r.states
                      else None, "peak_swing_torque_N_m": r.peak("swing_torque"),
                      "peak_swing_power_W": r.peak("swing_power"),
                      "final_roll_deg": float(np.degrees(r.states["roll"][-1])),
                      "final_speed_m_s": float(r.states["speed"][-1]),
                      "end_time_s": float(r.time[-1]),
                      **({"actuator": r.settings["actuator"],
                          "time_at_limits_s": r.time_at_limits()}
                         if any(v is not None for v in r.settings["actuator"].values()) else {})}
               for name, r in runs.items()}
    result.data["simulation.json"] = json.dumps(summary, indent=1)
    third = ("speed", "speed (m/s)", 1.0) if man.deceleration else \
        ("steer", "steer angle (deg)", 180 / np.pi)
    # the gimbal's torque: the actuator's (active) or the spring's and damper's (passive)
    panels = [(lambda r: np.degrees(r.states["roll"]), "roll (deg)"),
              (lambda r: r.inputs["steer_torque"], "steer torque (N m)"),
              (lambda r: third[2] * r.states[third[0]], third[1]),
              (lambda r: np.degrees(r.states["swing"]), "swing angle (deg)"),
              (lambda r: r.outputs["gimbal_torque"], "gimbal torque (N m)"),
              (lambda r: r.outputs["gimbal_torque"] * r.states["swing_rate"],
               "gimbal power (W)")]
    fig, axes = plots.new_axes(3, 2, size=(6.0, 2.6))
    for ax, (value, ylabel) in zip(axes.ravel(), panels):
        for k, (name, r) in enumerate(runs.items()):
            if ylabel.startswith(("swing", "gimbal")) and "swing" not in r.states:
                continue
            style = plots.variant_style(k)
            ax.plot(r.time, value(r), label=spec.legend(name), **style)
            if not r.completed:         # where the run stopped, and why (the legend)
                ax.plot(r.time[-1], value(r)[-1], "x", color=style["color"], ms=8, mew=2,
                        label=f"{spec.legend(name)}: {r.stopped_by}")
        plots.label_axes(ax, "time (s)", ylabel, legend=False)
    plots.legend_below(fig)
    result.figures["manoeuvre.png"] = fig
    return result


# -- trajectory optimisation: ``sizing.py``, ``lean_in.py`` ---------------------------------

# -- calibration: ``calibration.py`` -------------------------------------------------------

def _run_calibration(spec, quick: bool, progress) -> KindResult:
    # no quick variant: a fit with fewer starts or looser tolerances is another fit
    return run_calibration_study(spec, progress)


_RUNNERS = {"design_map": _run_design_map, "manoeuvre": _run_manoeuvre, "modes": _run_modes,
            "frequency_response": _run_frequency, "observer": _run_observer,
            "certificate": _run_certificate,
            "cornering": _run_cornering, "gyroscopic_torque": _run_gyroscopic_torque,
            "sizing": run_sizing, "lean_in": run_lean_in, "calibration": _run_calibration,
            "monte_carlo": run_monte_carlo_study}


_SWEEPING = ("design_map", "monte_carlo", "sizing", "lean_in")   # the kinds on the sweep engine


def run_kind(spec, quick: bool = False, progress=lambda name: None,
             engine: Engine | None = None) -> KindResult:
    """Run the study's analysis on every variant (a sweep on ``engine``, default the
    study's ``settings.workers``)."""
    if spec.kind in _SWEEPING:
        return _RUNNERS[spec.kind](spec, quick, progress, engine=engine)
    return _RUNNERS[spec.kind](spec, quick, progress)
