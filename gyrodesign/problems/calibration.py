"""Calibration files (``gyrodesign calibrate FILE``): read, run, and write what the fit found.

The file names a vehicle (a shipped set or file, with ``overrides`` fixed before the fit),
the fields to fit and the modal targets (``analysis.calibration``)::

    kind = "calibration"          # optional: says so beside the problems/ files
    title = "weave and wobble from track tests"
    vehicle = "reference"
    overrides = { "front_tyre.aligning_moment" = "slip_force" }
    stabiliser = "none"        # optional: fit the vehicle so configured (here: no gyroscope)
    starts = 3

    [[field]]
    name = "aerodynamics.pressure_centre.1"    # a file field (file units), as `vehicle show`
    low = 0.4
    high = 1.0
    log = false

    [[target]]
    kind = "critical_speed"       # eigenvalue, damping_ratio, critical_speed, frequency_band,
    mode = "weave"                # stable, unstable; mode as `gyrodesign modes` names it
    speed = [5.0, 10.0]           # a speed, or [LOW, HIGH] m/s
    value = 7.2                   # [re, im] 1/s, a ratio, m/s, [LOW, HIGH] Hz, or a margin 1/s
    tolerance = 0.3
    weight = 1.0                  # optional

Everything is checked before anything is computed.  The results: ``vehicle.toml`` (the
file's vehicle with the fitted values -- with its gyroscope, where ``stabiliser`` fitted it
configured otherwise -- its header comments recording the fit: targets and residuals, the fields
moved and by how much, undetermined combinations, the command), ``calibration.json`` and
``calibration.png`` (each target's largest scaled residual before and after).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis.calibration import KINDS, Calibration, Field, Target, calibrate
from ..errors import ParameterError
from ..files import atomic_write_text, read_toml
from ..stabilisers import with_stabiliser
from ..vehicle.overrides import file_vehicle
from ..validate import check_keys, integer, is_number, number, shown, text
from ..vehicle.io import dump_vehicle

__all__ = ["CalibrationSpec", "calibration_figure", "calibration_files", "fit_calibration",
           "load_calibration", "run_calibration", "summary", "unmet"]

_TOP = {"kind", "title", "vehicle", "overrides", "stabiliser", "starts", "field", "target"}
_FIELD = {"name", "low", "high", "log"}
_TARGET = {"kind", "mode", "speed", "value", "tolerance", "weight"}


@dataclass(frozen=True)
class CalibrationSpec:
    """A calibration file, read and checked."""

    path: Path
    title: str
    vehicle: object              # as the file names it (with overrides)
    fitted: object               # as the targets measure it (``stabiliser``)
    fields: tuple[Field, ...]
    targets: tuple[Target, ...]
    starts: int


def _tables(data: dict, key: str, allowed: set[str], where: str) -> list[dict]:
    items = data.get(key, [])
    if not isinstance(items, list) or not items or not all(isinstance(t, dict) for t in items):
        raise ParameterError(f"{where}{key}: give at least one [[{key}]] table")
    for k, item in enumerate(items):
        check_keys(item, {"": allowed}, f"{where}{key}[{k}].")
    return items


def _field(raw: dict, where: str) -> Field:
    log = raw.get("log", False)
    if not isinstance(log, bool):
        raise ParameterError(f"{where}log = {shown(log)}: must be true or false")
    return Field(text(raw, "name", where), number(raw, "low", where, -1e12, 1e12, ""),
                 number(raw, "high", where, -1e12, 1e12, ""), log)


def _pair_or_number(value, field: str, unit: str):
    if is_number(value):
        return float(value)
    if isinstance(value, list) and len(value) == 2 and all(is_number(v) for v in value):
        return float(value[0]), float(value[1])
    raise ParameterError(f"{field} = {shown(value)}: must be a number or [LOW, HIGH] {unit}")


def _target(raw: dict, where: str) -> Target:
    kind = text(raw, "kind", where)
    if kind not in KINDS:
        raise ParameterError(f"{where}kind = {shown(kind)}: must be one of {', '.join(KINDS)}")
    speed = _pair_or_number(raw.get("speed"), f"{where}speed", "m/s")
    value = _pair_or_number(raw.get("value"), f"{where}value", "")
    if kind == "eigenvalue":
        if not isinstance(value, tuple):
            raise ParameterError(f"{where}value = {shown(raw.get('value'))}: an eigenvalue is "
                                 "[real, imaginary] in 1/s")
        value = complex(*value)
    return Target(kind, text(raw, "mode", where), speed, value,
                  number(raw, "tolerance", where, 1e-12, 1e12, ""),
                  number(raw, "weight", where, 1e-6, 1e6, "", 1.0))


def load_calibration(path: str | Path, vehicle: str | None = None) -> CalibrationSpec:
    """Read and check a calibration file (``vehicle``: a shipped set or file in place of the
    file's, its overrides still applied)."""
    path = Path(path)
    data = read_toml(path, "calibration")
    where = f"{path}: "
    check_keys(data, {"": _TOP}, where)
    if data.get("kind", "calibration") != "calibration":
        raise ParameterError(f"{where}kind = {shown(data['kind'])}: a calibration file has "
                             "kind = 'calibration' (others run with gyrodesign solve or "
                             "synthesise)")
    if vehicle is not None:
        data = {**data, "vehicle": vehicle}
    fields = tuple(_field(raw, f"{where}field[{k}].")
                   for k, raw in enumerate(_tables(data, "field", _FIELD, where)))
    targets = tuple(_target(raw, f"{where}target[{k}].")
                    for k, raw in enumerate(_tables(data, "target", _TARGET, where)))
    base = file_vehicle(data)
    stabiliser = data.get("stabiliser")
    fitted = base if stabiliser is None else with_stabiliser(
        base, text(data, "stabiliser", where))
    return CalibrationSpec(path, text(data, "title", where, path.stem), base, fitted,
                           fields, targets, integer(data, "starts", where, 1, 20, "", 3))


def run_calibration(spec: CalibrationSpec, out: str | Path, command: str = "",
                    progress=lambda text: None) -> Calibration:
    """Fit, then write vehicle.toml, calibration.json and calibration.png into ``out``."""
    from .. import plots   # lazy on purpose: matplotlib only when a figure is drawn

    fit = fit_calibration(spec, progress)
    folder = Path(out)
    for name, content in calibration_files(spec, fit, command).items():
        atomic_write_text(folder / name, content)
    plots.save_figure(calibration_figure(spec, fit), folder / "calibration.png", spec.title)
    return fit


def fit_calibration(spec: CalibrationSpec, progress=lambda text: None) -> Calibration:
    """The fit the file asks for."""
    return calibrate(spec.fitted, spec.fields, spec.targets, starts=spec.starts,
                     progress=progress)


def calibration_files(spec: CalibrationSpec, fit: Calibration, command: str = "",
                      timing: bool = True) -> dict[str, str]:
    """``vehicle.toml`` (its header recording the fit) and ``calibration.json`` (``timing``
    False: no seconds, for study data that must be the same on every run)."""
    record = summary(spec, fit)
    if not timing:
        record["seconds"] = None
    return {"vehicle.toml": _header(spec, fit, command) + dump_vehicle(fit.applied_to(
                spec.vehicle)),
            "calibration.json": json.dumps(record, indent=1) + "\n"}


def calibration_figure(spec: CalibrationSpec, fit: Calibration):
    """Each target's largest scaled residual before and after the fit (log scale)."""
    from .. import plots   # lazy on purpose: matplotlib only when a figure is drawn

    fig, axes = plots.new_axes(1, 1, size=(6.4, 1.2 + 0.35 * len(spec.targets)))
    ax = axes[0, 0]
    worst = [[_worst(r) for r in rs] for rs in (fit.before, fit.after)]
    rows = np.arange(len(spec.targets))
    ax.barh(rows + 0.2, np.maximum(worst[0], 1e-12), 0.4, label="before")
    ax.barh(rows - 0.2, np.maximum(worst[1], 1e-12), 0.4, label="after")
    ax.axvline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xscale("log")
    ax.set_yticks(rows, [t.label() for t in spec.targets], fontsize=7)
    ax.set_xlabel("largest |residual| / tolerance (met left of the dashed line)")
    ax.legend(fontsize=7)
    return fig


def summary(spec: CalibrationSpec, fit: Calibration) -> dict:
    """What the fit found, as ``calibration.json`` holds it."""
    return {
        "title": spec.title, "file": str(spec.path), "success": fit.success,
        "fields": [{"name": f.name, "low": f.low, "high": f.high, "log": f.log,
                    "start": float(a), "fitted": float(b),
                    "interval": None if iv is None else list(iv)}
                   for f, a, b, iv in zip(fit.fields, fit.start, fit.values, fit.intervals)],
        "targets": [{"target": t.label(), "kind": t.kind, "mode": t.mode,
                     "tolerance": t.tolerance, "met": met,
                     "before": np.asarray(a).tolist(), "after": np.asarray(b).tolist()}
                    for t, a, b, met in zip(fit.targets, fit.before, fit.after, fit.met)],
        "singular_values": fit.singular_values.tolist(), "undetermined": fit.undetermined,
        "starts": fit.starts, "solver": fit.message, "evaluations": fit.evaluations,
        "seconds": round(fit.seconds, 2),
    }


def unmet(fit: Calibration) -> list[str]:
    """The targets not met, each with how far off (in tolerances)."""
    return [f"{t.label()} off by {_worst(r):.3g} tolerances"
            for t, r, ok in zip(fit.targets, fit.after, fit.met) if not ok]


def _worst(residuals) -> float:
    """The largest |scaled residual| of a target (0 for none: a range with no sweep point)."""
    return float(np.abs(residuals).max()) if np.size(residuals) else 0.0


def _header(spec: CalibrationSpec, fit: Calibration, command: str) -> str:
    lines = [f"calibrated by gyrodesign from {spec.path.name}: {spec.title}",
             f"command: {command}" if command else "",
             "fields (start -> fitted; interval one tolerance on every target allows):"]
    for f, a, b, iv in zip(fit.fields, fit.start, fit.values, fit.intervals):
        span = "not determined by the targets" if iv is None else f"[{iv[0]:.6g}, {iv[1]:.6g}]"
        lines.append(f"  {f.name}: {a:.6g} -> {b:.6g} ({(b - a) / a * 100 if a else 0:+.1f} %), "
                     f"{span}")
    for direction in fit.undetermined:
        lines.append("  undetermined: " + ", ".join(f"{c:+.3f} {n}" for n, c in direction.items()))
    lines.append("targets (largest |residual| / tolerance, before -> after):")
    for t, a, b, ok in zip(fit.targets, fit.before, fit.after, fit.met):
        lines.append(f"  {t.label()}: {_worst(a):.3g} -> {_worst(b):.3g} "
                     f"({'met' if ok else 'NOT MET'})")
    return "".join(f"# {line}\n" for line in lines if line) + "\n"
