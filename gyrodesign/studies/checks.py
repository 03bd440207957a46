"""Checks: a study's claims, each evaluated on its results as met / not met with our number.

A check is ``type`` plus parameters; every type is a function below whose
keyword arguments are its parameters (validated against the signature before
any computation).  Each returns a :class:`CheckResult` with the paper's value,
ours, whether the claim holds, and a note saying how ours was measured.
"""

from __future__ import annotations

import inspect
import types
import typing
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..analysis import vehicle_modes
from ..analysis.design_map import worst_damping
from ..analysis.steady_turn import steady_turn_speeds
from ..errors import ParameterError
from ..stabilisers import critical_damping as _critical_damping
from ..validate import is_number, shown
from ..vehicle.overrides import with_overrides

__all__ = ["CheckResult", "CheckSpec", "CHECKS", "validate_check", "evaluate"]

# A check's parameters are validated against its annotations: ``float`` a finite number (not a
# bool), ``str``, ``bool``, ``list[str]`` names, ``Speeds`` a [LOW, HIGH] pair of speeds,
# ``Literal[...]`` one of the words.
Speeds = tuple[float, float]
# The unit a parameter's message names (the others are ratios, counts or the claim's own unit).
_UNITS = {"speed": "m/s", "speeds": "m/s", "window": "m/s", "except_steady_turns": "m/s",
          "low_hz": "Hz", "high_hz": "Hz", "frequency_hz": "Hz", "paper_hz": "Hz",
          "acceleration": "m/s^2", "margin": "1/s"}


@dataclass(frozen=True)
class CheckSpec:
    """A claim to check: its text, its type and the type's parameters."""

    claim: str
    type: str
    params: dict[str, Any]


@dataclass(frozen=True)
class CheckResult:
    """One claim's verdict."""

    claim: str
    paper: str
    ours: str
    met: bool
    note: str = ""


class _Context:
    """What a check may read: the study, its measurements per variant."""

    def __init__(self, spec, measurements):
        self.spec = spec
        self.measurements = measurements

    def sweep(self, variant: str):
        return self.measurements[variant]

    def mode(self, variant: str, label: str):
        sweep = self.sweep(variant)
        if label not in sweep.labels:
            return None, f"no mode labelled '{label}' in '{variant}' (modes: {', '.join(sweep.labels)})"
        return sweep[label], ""


def _window(sweep, speeds):
    lo, hi = (speeds if speeds is not None else (sweep.speeds[0], sweep.speeds[-1]))
    return (sweep.speeds >= lo - 1e-9) & (sweep.speeds <= hi + 1e-9), lo, hi


def _missing(claim, paper, note):
    return CheckResult(claim, paper, "n/a", False, note)


# -- check types: keyword arguments are the parameters a study gives ---------------------------

def critical_speed(ctx, claim, *, variant: str, modes: list[str], paper: float,
                   tolerance: float = 0.2,
                   direction: Literal["destabilising", "stabilising", "any"] = "any"):
    """Speed where one of ``modes`` changes the sign of its real part, within ``tolerance``
    (relative) of ``paper``; the closest such speed counts.

    A name covers its numbered and rider-lean branches (``weave`` covers ``weave-lean``,
    ``weave-2``...): the weave and its rider-lean branch exchange character as speed rises.  ``direction``: ``destabilising`` (becomes
    unstable as speed rises), ``stabilising``, ``any``.
    """
    paper_text = f"{paper:g} m/s"
    sweep = ctx.sweep(variant)
    candidates, listed = [], []
    family = [m for m in sweep.modes
              if any(m.label == name or m.label.startswith(name + "-") for name in modes)]
    if not family:
        return _missing(claim, paper_text, f"no mode labelled {', '.join(modes)} in '{variant}' "
                                           f"(modes: {', '.join(sweep.labels)})")
    for m in family:
        label = m.label
        for c in m.critical_speeds:
            i = int(np.searchsorted(sweep.speeds, c)) - 1
            before = m.eigenvalues.real[:max(i, 0) + 1]
            kind = "destabilising" if before[~np.isnan(before)][-1:].sum() < 0 else "stabilising"
            listed.append(f"{label} {c:.2f} ({kind})")
            if direction in ("any", kind):
                candidates.append((c, kind, label))
    if not candidates:
        return CheckResult(claim, paper_text, "none", False,
                           f"no {direction} critical speed of {', '.join(modes)} in '{variant}' "
                           f"(all: {'; '.join(listed) or 'none'})")
    c, kind, label = min(candidates, key=lambda ck: abs(ck[0] - paper))
    err = (c - paper) / paper
    return CheckResult(claim, paper_text, f"{c:.2f} m/s", abs(err) <= tolerance,
                       f"{label}, {kind}; {err:+.1%} from the paper (allowed ±{tolerance:.0%})")


def frequency_band(ctx, claim, *, variant: str, mode: str, low_hz: float, high_hz: float,
                   speeds: Speeds | None = None, tolerance: float = 0.0):
    """``mode``'s frequency over ``speeds`` lies in [low_hz, high_hz] (widened by ``tolerance``)."""
    m, why = ctx.mode(variant, mode)
    paper_text = f"{low_hz:g}-{high_hz:g} Hz"
    if m is None:
        return _missing(claim, paper_text, why)
    mask, lo, hi = _window(ctx.sweep(variant), speeds)
    f = m.frequency_hz[mask]
    f = f[f > 0]
    if f.size == 0:
        return CheckResult(claim, paper_text, "not oscillatory", False, f"{lo:g}-{hi:g} m/s")
    ok = f.min() >= low_hz * (1 - tolerance) and f.max() <= high_hz * (1 + tolerance)
    return CheckResult(claim, paper_text, f"{f.min():.2f}-{f.max():.2f} Hz", bool(ok),
                       f"over {lo:g}-{hi:g} m/s" + (f", ±{tolerance:.0%}" if tolerance else ""))


def stable(ctx, claim, *, variant: str, modes: list[str] | None = None,
           speeds: Speeds | None = None, margin: float = 0.0, exclude: list[str] | None = None):
    """The named modes (default: every mode but those in ``exclude``, e.g. the slow capsize)
    have real parts below ``-margin`` over ``speeds``.

    Structurally neutral eigenvalues (|lambda| < 1e-6, e.g. a free swing angle) are not
    counted.  The note names the speed intervals and modes where the claim fails.
    """
    sweep = ctx.sweep(variant)
    mask, lo, hi = _window(sweep, speeds)
    excluded = tuple(exclude or ())
    picked = [m for m in sweep.modes if not m.label.startswith(excluded)] if modes is None else []
    for label in modes or ():
        m, why = ctx.mode(variant, label)
        if m is None:
            return _missing(claim, "stable", why)
        picked.append(m)
    def real_parts(eigenvalues):  # neutral eigenvalues do not count
        return np.where(np.abs(eigenvalues) > 1e-6, eigenvalues.real, -np.inf)

    real = np.array([real_parts(m.eigenvalues) for m in picked])[:, mask]
    # Every eigenvalue for "all modes": tracks keep one of each complex pair, and a real root
    # can sit on a track that is mostly the lower half of a pair.
    everything = (real_parts(sweep.all_eigenvalues[mask]).T if modes is None and not excluded
                  else real)
    worst = float(everything.max())
    what = ("all modes" + (f" but {', '.join(excluded)}" if excluded else "")
            if modes is None else ", ".join(modes))
    note = f"{what} of '{variant}' over {lo:g}-{hi:g} m/s"
    if margin:
        note += f", required decay rate {margin:g} 1/s"
    if worst >= -margin:
        v = sweep.speeds[mask]
        bad = everything.max(axis=0) >= -margin
        culprits = sorted({picked[i].label
                           for i in np.nonzero((real >= -margin).any(axis=1))[0]})
        note += (f"; fails at {_intervals(v, bad)} m/s "
                 f"({', '.join(culprits) or 'a root on an unnamed track'})")
    return CheckResult(claim, "stable", f"max real part {worst:+.2g} 1/s", bool(worst < -margin),
                       note)


def stable_except_steady_turns(ctx, claim, *, variant: str, window: float = 5.0,
                               paper: str = "stable 0.5-80 m/s"):
    """Every root of ``variant`` is stable except within ``window`` m/s of a speed where the
    clamped-gyroscope vehicle has a torque-free steady turn, where no swing-torque feedback
    can stabilise (analysis/steady_turn.py).  The note names those speeds and the unstable
    intervals."""
    sweep = ctx.sweep(variant)
    vehicle = ctx.spec.variant(variant).vehicle
    turns = np.array(steady_turn_speeds(vehicle, sweep.speeds, sweep.acceleration))
    real = np.where(np.abs(sweep.all_eigenvalues) > 1e-6, sweep.all_eigenvalues.real, -np.inf)
    bad = real.max(axis=1) >= 0.0
    near = (np.abs(sweep.speeds[:, None] - turns[None, :]) <= window).any(axis=1) \
        if turns.size else np.zeros_like(bad)
    turns_text = ", ".join(f"{u:.2f}" for u in turns) or "none"
    note = (f"'{variant}' at a_x = {sweep.acceleration:g} m/s^2: torque-free steady turns of the "
            f"clamped-gyroscope vehicle at {turns_text} m/s")
    note += f"; unstable at {_intervals(sweep.speeds, bad)} m/s" if bad.any() else "; stable"
    far = bad & ~near
    ours = ("unstable only within " if not far.any() else "also unstable away from them, at ") + \
        (_intervals(sweep.speeds, far) if far.any() else f"{window:g} m/s of them")
    return CheckResult(claim, paper, ours if bad.any() else "stable", not far.any(), note)


def _intervals(speeds: np.ndarray, flags: np.ndarray) -> str:
    """'4.4-7.5, 60-62' for the runs of True in ``flags``."""
    runs, start = [], None
    for i, f in enumerate(flags):
        if f and start is None:
            start = i
        if start is not None and (not f or i == flags.size - 1):
            end = i if f else i - 1
            runs.append(f"{speeds[start]:.3g}-{speeds[end]:.3g}")
            start = None
    return ", ".join(runs)


def unstable(ctx, claim, *, variant: str, modes: list[str] | None = None,
             speeds: Speeds | None = None, exclude: list[str] | None = None):
    """Some named mode (default: any mode but ``exclude``) has a positive real part in ``speeds``."""
    res = stable(ctx, claim, variant=variant, modes=modes, speeds=speeds, margin=0.0,
                 exclude=exclude)
    if res.ours == "n/a":
        return CheckResult(claim, "unstable", res.ours, False, res.note)
    return CheckResult(claim, "unstable", res.ours, not res.met, res.note)


def frequency_at(ctx, claim, *, variant: str, mode: str, speed: float, paper_hz: float,
                 tolerance: float = 0.2):
    """``mode``'s frequency at ``speed`` within ``tolerance`` (relative) of ``paper_hz``."""
    m, why = ctx.mode(variant, mode)
    paper_text = f"{paper_hz:g} Hz ({2 * np.pi * paper_hz:.1f} rad/s)"
    if m is None:
        return _missing(claim, paper_text, why)
    sweep = ctx.sweep(variant)
    f = float(np.interp(speed, sweep.speeds, m.frequency_hz))
    err = (f - paper_hz) / paper_hz
    return CheckResult(claim, paper_text, f"{f:.2f} Hz ({2 * np.pi * f:.1f} rad/s)",
                       abs(err) <= tolerance, f"at {speed:g} m/s; {err:+.1%} (allowed ±{tolerance:.0%})")


def same_eigenvalues(ctx, claim, *, variant: str, other: str, tolerance: float = 0.01):
    """Every eigenvalue of ``variant`` matches one of ``other`` at every speed (relative)."""
    from scipy.optimize import linear_sum_assignment   # lazy on purpose: 0.5 s of a study's start

    a, b = ctx.sweep(variant).all_eigenvalues, ctx.sweep(other).all_eigenvalues
    worst = 0.0
    for ea, eb in zip(a, b):
        cost = np.abs(ea[:, None] - eb[None, :])
        r, c = linear_sum_assignment(cost)
        scale = np.maximum(np.abs(ea[r]), 1.0)
        slow = np.abs(ea[r]) < 100  # the paper's axes; fast tyre modes are not in its figures
        worst = max(worst, float((cost[r, c] / scale)[slow].max()))
    return CheckResult(claim, "same", f"largest relative difference {worst:.2e}",
                       worst <= tolerance, f"'{variant}' against '{other}', eigenvalues below "
                       f"100 rad/s, allowed {tolerance:g}")


def modes_present(ctx, claim, *, variant: str, modes: list[str]):
    """The sweep of ``variant`` has modes with each of these labels."""
    labels = ctx.sweep(variant).labels
    missing = [m for m in modes if m not in labels]
    return CheckResult(claim, ", ".join(modes), ", ".join(labels), not missing,
                       f"missing: {', '.join(missing)}" if missing else "")


def critical_damping(ctx, claim, *, variant: str, paper: float, tolerance: float = 0.01):
    """c_s = 2 sqrt(k_s I_d) of the variant's gyroscope against the paper's value."""
    g = ctx.spec.variant(variant).vehicle.gyroscope
    value = _critical_damping(g.swing_stiffness, g.diametral_inertia)
    err = (value - paper) / paper
    return CheckResult(claim, f"{paper:g} N m s/rad", f"{value:.3f} N m s/rad", abs(err) <= tolerance,
                       f"2 sqrt(k_s I_d) with k_s = {g.swing_stiffness:g} N m/rad, "
                       f"I_d = {g.diametral_inertia:g} kg m^2; the file's c_s = {g.swing_damping:g}")


def damping_similar(ctx, claim, *, variant: str, other: str, mode: str, speed: float,
                    tolerance: float = 0.25):
    """``mode``'s damping ratio at ``speed`` in ``variant`` within ``tolerance`` of ``other``'s."""
    ma, why_a = ctx.mode(variant, mode)
    mb, why_b = ctx.mode(other, mode)
    if ma is None or mb is None:
        return _missing(claim, "similar", why_a or why_b)
    za = float(np.interp(speed, ctx.sweep(variant).speeds, ma.damping_ratio))
    zb = float(np.interp(speed, ctx.sweep(other).speeds, mb.damping_ratio))
    rel = abs(za - zb) / max(abs(zb), 1e-9)
    return CheckResult(claim, "similar", f"zeta {za:.3f} vs {zb:.3f}", rel <= tolerance,
                       f"{mode} at {speed:g} m/s, '{variant}' vs '{other}', allowed ±{tolerance:.0%}")


def less_damped(ctx, claim, *, variant: str, other: str, mode: str, speeds: Speeds | None = None):
    """``mode`` is less damped in ``variant`` than in ``other`` (least damping ratio over speeds)."""
    ma, why_a = ctx.mode(variant, mode)
    mb, why_b = ctx.mode(other, mode)
    if ma is None or mb is None:
        return _missing(claim, "less damped", why_a or why_b)
    mask, lo, hi = _window(ctx.sweep(variant), speeds)
    za, zb = np.nanmin(ma.damping_ratio[mask]), np.nanmin(mb.damping_ratio[mask])
    return CheckResult(claim, "less damped", f"least zeta {za:.3f} vs {zb:.3f}", bool(za < zb),
                       f"{mode} over {lo:g}-{hi:g} m/s, '{variant}' vs '{other}'")


def parameter_threshold(ctx, claim, *, variant: str, field: str, low: float, high: float,
                        speeds: Speeds, paper: float, tolerance: float = 0.25,
                        modes: list[str] | None = None):
    """The value of vehicle ``field`` in [low, high] where ``modes`` (or all) stop being stable.

    Bisection on the field: at each trial value the variant is re-analysed on
    ``speeds`` (a START, STOP pair, 40 points) and declared stable if every named
    mode has a negative real part there.  Needs stable at ``low`` and unstable at
    ``high`` (or the reverse).
    """
    base = ctx.spec.variant(variant).vehicle
    grid = np.linspace(speeds[0], speeds[1], 40)

    def is_stable(value):
        sweep = vehicle_modes(with_overrides(base, {field: float(value)}), grid, refine=False)
        picked = [m for m in sweep.modes if modes is None or m.label in modes]
        return max(np.nanmax(m.eigenvalues.real) for m in picked) < 0

    s_lo, s_hi = is_stable(low), is_stable(high)
    paper_text = f"{paper:g}"
    if s_lo == s_hi:
        return CheckResult(claim, paper_text, "no threshold in range", False,
                           f"{field}: {'stable' if s_lo else 'unstable'} at both {low:g} and {high:g}")
    a, b = low, high
    for _ in range(30):
        mid = 0.5 * (a + b)
        if is_stable(mid) == s_lo:
            a = mid
        else:
            b = mid
        if b - a < 1e-3 * max(abs(paper), 1.0):
            break
    value = 0.5 * (a + b)
    err = (value - paper) / paper
    return CheckResult(claim, paper_text, f"{value:.1f}", abs(err) <= tolerance,
                       f"{field} where {', '.join(modes) if modes else 'all modes'} over "
                       f"{speeds[0]:g}-{speeds[1]:g} m/s turn {'un' if s_lo else ''}stable; "
                       f"{err:+.1%} (allowed ±{tolerance:.0%})")


def impulse(ctx, claim, *, variant: str, tolerance: float = 1e-6):
    """eq. (7): the roll impulse of a swing 0 -> pi/2 equals I_g Omega (from the torque curve)."""
    c = ctx.measurements[variant]
    gx = c["torque"][:, 0] / c["rate"]  # dt = dsigma / rate: impulse = int G_x dsigma / rate
    value = float(np.trapezoid(gx, c["swing"]))
    H = c["angular_momentum"]
    err = (value - H) / H
    return CheckResult(claim, f"{H:.2f} N m s (I_g Omega)", f"{value:.4f} N m s",
                       abs(err) <= tolerance, f"trapezoidal integral of G_x over sigma, "
                       f"{c['swing'].size} points; {err:+.1e}")


def gain_ratio(ctx, claim, *, variant: str, other: str, speed: float, frequency_hz: float,
               low: float, high: float, paper: str = ""):
    """|G| of ``variant`` over |G| of ``other`` at ``speed`` and ``frequency_hz`` in [low, high]."""
    fa, fb = ctx.measurements[variant], ctx.measurements[other]
    i = int(np.argmin(np.abs(fa.speeds - speed)))
    ratio = float(np.interp(np.log(frequency_hz), np.log(fa.frequencies_hz), fa.magnitude[i])
                  / np.interp(np.log(frequency_hz), np.log(fb.frequencies_hz), fb.magnitude[i]))
    return CheckResult(claim, paper or f"{low:g} to {high:g}", f"{ratio:.3f}",
                       bool(low <= ratio <= high),
                       f"|G| '{variant}' / '{other}' at {frequency_hz:g} Hz, {fa.speeds[i]:g} m/s; "
                       f"allowed {low:g} to {high:g}")


def gain_slope(ctx, claim, *, variant: str, speed: float, low_hz: float, high_hz: float,
               low: float, high: float, paper: str = ""):
    """Slope of |G| in dB per decade between two frequencies, within [low, high]."""
    fr = ctx.measurements[variant]
    i = int(np.argmin(np.abs(fr.speeds - speed)))
    logf = np.log10(fr.frequencies_hz)
    db = 20 * np.log10(fr.magnitude[i])
    g1, g2 = np.interp(np.log10([low_hz, high_hz]), logf, db)
    slope = float((g2 - g1) / (np.log10(high_hz) - np.log10(low_hz)))
    return CheckResult(claim, paper or f"{low:g} to {high:g} dB/decade", f"{slope:.1f} dB/decade",
                       bool(low <= slope <= high),
                       f"'{variant}' at {fr.speeds[i]:g} m/s between {low_hz:g} and {high_hz:g} Hz")


def speed_insensitive(ctx, claim, *, variant: str, frequency_hz: float, tolerance: float = 0.1,
                      paper: str = "insensitive"):
    """|G| at ``frequency_hz`` changes by at most ``tolerance`` (relative) across the speeds."""
    fr = ctx.measurements[variant]
    mags = np.array([np.interp(np.log(frequency_hz), np.log(fr.frequencies_hz), m)
                     for m in fr.magnitude])
    spread = float(mags.max() / mags.min() - 1.0)
    return CheckResult(claim, paper, f"{spread:.1%} spread", spread <= tolerance,
                       f"'{variant}' at {frequency_hz:g} Hz over "
                       f"{', '.join(f'{u:g}' for u in fr.speeds)} m/s; allowed {tolerance:.0%}")


def cornering_ratio(ctx, claim, *, variant: str, other: str, speeds: Speeds, low: float,
                    high: float, paper: str = ""):
    """Steady-cornering steer torque of ``variant`` over ``other``'s, within [low, high] on ``speeds``."""
    a, b = ctx.measurements[variant], ctx.measurements[other]
    mask = (a.speeds >= speeds[0]) & (a.speeds <= speeds[1])
    ratio = a.torque_per_roll[mask] / b.torque_per_roll[mask]
    ok = bool(np.all((ratio >= low) & (ratio <= high)))
    return CheckResult(claim, paper or f"{low:g} to {high:g}",
                       f"{np.nanmin(ratio):.3f} to {np.nanmax(ratio):.3f}", ok,
                       f"'{variant}' / '{other}' over {speeds[0]:g}-{speeds[1]:g} m/s")


def minimum_speed(ctx, claim, *, variant: str, low: float, high: float, paper: str = ""):
    """The speed of least steady-cornering steer torque (where positive) lies in [low, high]."""
    r = ctx.measurements[variant]
    valid = r.torque_per_roll > 0
    if not valid.any():
        return CheckResult(claim, paper, "no positive ratio", False, "")
    i = int(np.argmin(np.where(valid, r.torque_per_roll, np.inf)))
    at = float(r.speeds[i])
    return CheckResult(claim, paper or f"{low:g}-{high:g} m/s", f"{at:.1f} m/s "
                       f"({r.torque_per_roll[i] * np.pi / 180:.2f} N m/deg)",
                       bool(low <= at <= high), f"rising on both sides within "
                       f"{r.speeds[0]:g}-{r.speeds[-1]:g} m/s" if 0 < i < r.speeds.size - 1
                       else "minimum at the end of the range")


def map_point(ctx, claim, *, variant: str, x: float, y: float, z: float | None = None,
              paper: str = "stable"):
    """At the design point (x, y[, z]) of a map every counted mode is damped (computed, not
    read off; ``z`` for a map of three fields)."""
    m = ctx.measurements[variant]
    if (z is None) != (m.z_field is None):
        return _missing(claim, paper, "a map of three fields needs z, one of two has none")
    fields = {m.x_field: x, m.y_field: y, **({} if z is None else {m.z_field: z})}
    vehicle = with_overrides(ctx.spec.variant(variant).vehicle, fields)
    zeta, real = worst_damping(vehicle, m.speeds, m.modes == "oscillatory")
    return CheckResult(claim, paper, f"least zeta {zeta:+.3f}, max real part {real:+.3f} 1/s",
                       bool(real < 0), ", ".join(f"{k} = {v:g}" for k, v in fields.items())
                       + f", {m.modes} modes over {m.speeds[0]:g}-{m.speeds[-1]:g} m/s")


def peak(ctx, claim, *, variant: str, quantity: str, paper: float, tolerance: float = 0.2,
         degrees: bool = False, unit: str = ""):
    """The peak |value| of a simulated state, input or output within ``tolerance`` of ``paper``."""
    run = ctx.measurements[variant]
    try:
        value = run.peak(quantity)
    except KeyError:
        return _missing(claim, f"{paper:g} {unit}", f"'{variant}' has no '{quantity}'")
    if degrees:
        value = float(np.degrees(value))
    err = (value - paper) / paper
    return CheckResult(claim, f"{paper:g} {unit}".strip(), f"{value:.3g} {unit}".strip(),
                       abs(err) <= tolerance, f"{err:+.0%} (allowed ±{tolerance:.0%}); run "
                       f"{run.stopped_by} at {run.time[-1]:.2f} s; rider k_p = "
                       f"{run.settings['rider'].proportional:.0f} N m/rad, k_d = "
                       f"{run.settings['rider'].derivative:.0f} N m s/rad")


def final(ctx, claim, *, variant: str, quantity: str, paper: float, tolerance: float,
          degrees: bool = False, unit: str = ""):
    """A simulated state or input at the end of the manoeuvre within ``tolerance`` (absolute,
    in the reported unit) of ``paper``; a run stopped by an event fails with the event."""
    run = ctx.measurements[variant]
    series = {**run.states, **run.inputs}
    if quantity not in series:
        return _missing(claim, f"{paper:g} {unit}", f"no quantity '{quantity}' in '{variant}'")
    value = float(series[quantity][-1]) * (180.0 / np.pi if degrees else 1.0)
    completed = run.completed
    note = (f"{quantity} at t = {run.time[-1]:.2f} s, final speed {run.states['speed'][-1]:.2f} "
            f"m/s; {run.stopped_by}")
    return CheckResult(claim, f"{paper:g} {unit}", f"{value:.3g} {unit}",
                       completed and abs(value - paper) <= tolerance, note)


def observer_stable(ctx, claim, *, variant: str, acceleration: float, speeds: Speeds | None = None,
                    except_steady_turns: float = 0.0, paper: str = "stable"):
    """With the Kalman observer in the loop every root is stable over ``speeds`` at
    ``acceleration`` (except within ``except_steady_turns`` m/s of a torque-free steady turn,
    where no feedback can stabilise); ours also gives the least damping ratio of the
    oscillatory roots with the observer against full-state feedback (the loss)."""
    m = ctx.measurements[variant]
    if acceleration not in m.accelerations:
        return _missing(claim, paper, f"acceleration {acceleration:g} m/s^2 not in the study "
                                      f"settings ({', '.join(f'{a:g}' for a in m.accelerations)})")
    i = m.accelerations.index(acceleration)
    lo, hi = speeds if speeds is not None else (m.speeds[0], m.speeds[-1])
    window = (m.speeds >= lo - 1e-9) & (m.speeds <= hi + 1e-9)
    if except_steady_turns > 0:
        turns = np.array(steady_turn_speeds(ctx.spec.variant(variant).vehicle, m.speeds,
                                            acceleration))
        if turns.size:
            window &= np.abs(m.speeds[:, None] - turns[None, :]).min(axis=1) > except_steady_turns
    worst, full = float(m.observer_real[i][window].max()), float(m.full_real[i][window].max())
    z_obs, z_full = float(m.observer_damping[i][window].min()), float(m.full_damping[i][window].min())
    bad = window & (m.observer_real[i] >= 0)
    note = (f"'{variant}' at a_x = {acceleration:g} m/s^2 over {lo:g}-{hi:g} m/s"
            + (f" but within {except_steady_turns:g} m/s of torque-free steady turns"
               if except_steady_turns > 0 else "")
            + f"; full state: max real part {full:+.2g} 1/s, least damping ratio {z_full:.3f}"
            + (f"; observer loop unstable at {_intervals(m.speeds, bad)} m/s" if bad.any() else ""))
    return CheckResult(claim, paper, f"max real part {worst:+.2g} 1/s, least damping ratio "
                                     f"{z_obs:.3f} (full state {z_full:.3f})", worst < 0, note)


def certified(ctx, claim, *, variant: str, expect: bool = True, paper: str = "stable",
              verdict: str = ""):
    """The Lyapunov certificate of ``variant`` is proved (``expect = false``: the claim is that
    it is not, e.g. a region the closed loop cannot hold; ``verdict``: the claim is that
    verdict, "refuted" for a counterexample); ours is its verdict (proved, not proved,
    refuted: a counterexample found, unknown), the note its statement."""
    cert = ctx.measurements[variant]
    r = cert.result
    ours = cert.verdict.value + (   # no timing: data
        f" ({r.variables} variables, {r.blocks} LMI blocks, {r.solver})" if r.variables
        else " (by a counterexample, before any LMI)")
    met = cert.verdict.value == verdict if verdict else cert.proved == expect
    return CheckResult(claim, paper, ours, met, cert.statement())


def monte_carlo_rate(ctx, claim, *, variant: str, outcome: str, at_most: float,
                     paper: str = "beyond the paper"):
    """The share of ``variant``'s Monte-Carlo samples whose run ended by ``outcome`` ("fell",
    "swing_stop", "tyre_saturated", "not_completed") is at most ``at_most`` (0 to 1)."""
    mc = ctx.measurements[variant]
    rate = mc.rate(outcome)
    worst = [r for r in mc.rows if (r["stop"] != "completed" if outcome == "not_completed"
                                    else r["stop"] == outcome)][:3]
    note = "; ".join(f"sample {r['sample']}: " + ", ".join(
        f"{p.field} = {r[p.field]:.4g}" for p in mc.uncertainty.parameters)
        + f" ({r['stopped_by']})" for r in worst)
    return CheckResult(claim, paper, f"{rate:.1%} of {len(mc.rows)} samples ({mc.sampler}, "
                                     f"seed {mc.seed})", rate <= at_most, note)


def _sized(row) -> str:
    """One sizing row as 'value: answer'."""
    if row["kind"] == "min_angular_momentum":
        return f"{row['value']:g}: {row['angular_momentum']:.1f} N m s"
    return f"{row['value']:g}: {row['initial_roll_deg']:.2f} deg"


def sizing_bound(ctx, claim, *, variant: str, paper: str = "eq. (7)"):
    """Every sizing of ``variant`` solved, re-simulated within its bound and within eq. (7):
    the roll impulse the recovery needed fits in I_g Omega sin(sigma_max)."""
    rows = ctx.measurements[variant]
    failed = [f"{r['value']:g}: {r['message']}" for r in rows if not r["solved"]]
    failed += [f"{r['value']:g}: re-simulation off the plan (roll or swing by "
               f"{r['replay_defect']:.3g} of scale)" for r in rows
               if r["solved"] and not r["replay_holds"]]
    ours = "; ".join(f"{_sized(r)} (needed {r['needed']:.1f} of {r['capacity']:.1f} N m s)"
                     for r in rows)
    met = not failed and all(r["bound_holds"] for r in rows)
    return CheckResult(claim, paper, ours, met, "; ".join(failed))


def sizing_trend(ctx, claim, *, variant: str,
                 trend: Literal["decreasing", "increasing", "non-increasing"],
                 paper: str = "not addressed"):
    """The answer (minimum I_g Omega, or largest roll) moves the stated way along the sweep:
    ``trend`` is "decreasing", "increasing" or "non-increasing" (1 % counts as level)."""
    rows = sorted(ctx.measurements[variant], key=lambda r: r["value"])
    key = "angular_momentum" if rows[0]["kind"] == "min_angular_momentum" else "initial_roll_deg"
    y = [r[key] for r in rows]
    steps = list(zip(y, y[1:]))
    met = {"decreasing": all(b < a for a, b in steps),
           "increasing": all(b > a for a, b in steps),
           "non-increasing": all(b <= a * 1.01 for a, b in steps)}[trend]
    return CheckResult(claim, paper, ", ".join(_sized(r) for r in rows), met)


def sizing_pendulum(ctx, claim, *, variant: str, paper: str = "not addressed"):
    """Every optimum is on the feasible side of the rigid-pendulum bound (a minimum I_g Omega
    above it, a largest roll below it): the OCP cannot beat a more capable vehicle."""
    rows = ctx.measurements[variant]
    minimum = rows[0]["kind"] == "min_angular_momentum"
    ok = [r["solved"] and (r["angular_momentum"] >= r["pendulum"] if minimum
                           else r["initial_roll_deg"] <= r["pendulum"]) for r in rows]
    unit = "N m s" if minimum else "deg"
    ours = "; ".join(f"{_sized(r)} (pendulum bound {r['pendulum']:.1f} {unit})" for r in rows)
    return CheckResult(claim, paper, ours, all(ok))


def sizing_lmi(ctx, claim, *, variant: str, paper: str = "not addressed"):
    """The robust LMI sizing found verified gains at every swept swing-angle limit; ours lists
    both answers side by side (they answer different questions: see the discussion)."""
    rows = ctx.measurements[variant]
    if "lmi_found" not in rows[0]:
        return CheckResult(claim, paper, "no settings.lmi_problem", False)
    ours = "; ".join(f"{r['value']:g} deg: LMI {r['lmi_angular_momentum']:.1f}, OCP "
                     f"{r['angular_momentum']:.1f} N m s" for r in rows)
    note = "; ".join(f"{r['value']:g} deg: no verified gains for I_g Omega below "
                     f"{r['lmi_infeasible_below']:.4g} N m s" for r in rows if not r["lmi_found"])
    return CheckResult(claim, paper, ours, all(r["lmi_found"] for r in rows), note)


def lean_in_cost(ctx, claim, *, variant: str, other: str, at_least: float = 1.0,
                 paper: str = "not addressed"):
    """``variant`` needs at least ``at_least`` times ``other``'s minimum lean-in time; both
    solved and re-simulated on plan.  Ours: each bracket and the ratio of their upper ends."""
    a, b = ctx.measurements[variant], ctx.measurements[other]
    failed = [f"{n}: {m['message']}" for n, m in ((variant, a), (other, b)) if not m["solved"]]
    failed += [f"{n}: re-simulation off the plan" for n, m in ((variant, a), (other, b))
               if m["solved"] and not m["replay_holds"]]
    ratio = a["upper"] / b["upper"]
    ours = (f"{variant} {a['lower']:.3f}-{a['upper']:.3f} s, {other} {b['lower']:.3f}-"
            f"{b['upper']:.3f} s to {a['target_roll_deg']:g} deg: {ratio:.2f} x")
    return CheckResult(claim, paper, ours, not failed and ratio >= at_least, "; ".join(failed))


def calibration_met(ctx, claim, *, variant: str, paper: str = "every target met"):
    """Every target of the study's calibration met after the fit (within its tolerance)."""
    m = ctx.measurements[variant]
    missed = [t for t, ok in zip(m["targets"], m["met"]) if not ok]
    ours = f"{sum(m['met'])} of {len(m['met'])} met"
    return CheckResult(claim, paper, ours, not missed, "not met: " + "; ".join(missed)
                       if missed else "")


def calibration_recovered(ctx, claim, *, variant: str, tolerance: float = 1e-4,
                          paper: str = "the truth's values"):
    """Every fitted field within ``tolerance`` (relative) of ``variant``'s value: the fit
    finds the vehicle whose targets it was given."""
    m = ctx.measurements[variant]
    errors = [abs(v - t) / abs(t) if t else abs(v) for v, t in zip(m["values"], m["truth"])]
    ours = "; ".join(f"{name}: {s:.6g} -> {v:.6g} (truth {t:.6g}, {e:.1e})" for name, s, v, t, e
                     in zip(m["fields"], m["start"], m["values"], m["truth"], errors))
    return CheckResult(claim, paper, ours, max(errors) <= tolerance,
                       f"largest relative error {max(errors):.1e} (allowed {tolerance:g})")


def calibration_intervals(ctx, claim, *, variant: str,
                          paper: str = "each interval holds the truth"):
    """Every fitted field determined by the targets, its interval (what one tolerance on
    every target allows) holding ``variant``'s value."""
    m = ctx.measurements[variant]
    rows, met = [], True
    for name, v, iv, t in zip(m["fields"], m["values"], m["intervals"], m["truth"]):
        if iv is None:
            rows.append(f"{name}: undetermined (truth {t:.6g})")
            met = False
            continue
        holds = iv[0] <= t <= iv[1]
        met &= holds
        rows.append(f"{name}: {iv[0]:.6g}-{iv[1]:.6g} {'holds' if holds else 'misses'} "
                    f"{t:.6g}")
    return CheckResult(claim, paper, "; ".join(rows), met,
                       f"{m['undetermined']} undetermined combinations")


def not_evaluated(ctx, claim, *, paper: str, reason: str):
    """A claim this study cannot evaluate yet: always reported as not met, with the reason."""
    return CheckResult(claim, paper, "not evaluated", False, reason)


CHECKS = {f.__name__: f for f in (critical_speed, frequency_band, stable, unstable, frequency_at,
                                   same_eigenvalues, modes_present, critical_damping,
                                   damping_similar, less_damped, parameter_threshold, impulse,
                                   gain_ratio, gain_slope, speed_insensitive, cornering_ratio,
                                   minimum_speed, map_point, peak, final, stable_except_steady_turns,
                                   observer_stable, certified, monte_carlo_rate, sizing_bound,
                                   sizing_trend, sizing_pendulum, sizing_lmi, lean_in_cost,
                                   calibration_met, calibration_recovered,
                                   calibration_intervals, not_evaluated)}
# The kind of study whose measurements a check reads (None: any kind).
_NEEDS_KIND = {**{c: "modes" for c in ("critical_speed", "frequency_band", "stable", "unstable",
                                        "frequency_at", "same_eigenvalues", "modes_present",
                                        "damping_similar", "less_damped", "parameter_threshold",
                                        "stable_except_steady_turns")},
               "impulse": "gyroscopic_torque", "gain_ratio": "frequency_response",
               "gain_slope": "frequency_response", "speed_insensitive": "frequency_response",
               "cornering_ratio": "cornering", "minimum_speed": "cornering",
               "map_point": "design_map", "peak": "manoeuvre", "final": "manoeuvre",
               "observer_stable": "observer", "certified": "certificate",
               "monte_carlo_rate": "monte_carlo",
               **{c: "sizing" for c in ("sizing_bound", "sizing_trend", "sizing_pendulum",
                                         "sizing_lmi")}, "lean_in_cost": "lean_in",
               **{c: "calibration" for c in ("calibration_met", "calibration_recovered",
                                              "calibration_intervals")}}


# check parameters with a closed set of values
_CHOICES = {"verdict": ("proved", "not proved", "refuted", "unknown"),
            "outcome": ("fell", "swing_stop", "tyre_saturated", "not_completed")}


def validate_check(raw: Any, where: str, variants: list[str], kind: str,
                   vehicles: dict | None = None) -> CheckSpec:
    """A check entry of a study, validated against its type's signature (``vehicles``: the
    variants' vehicles by name, for the checks that change a vehicle field)."""
    if not isinstance(raw, dict):
        raise ParameterError(f"{where}: must be a table")
    claim, ctype = raw.get("claim"), raw.get("type")
    if not isinstance(claim, str):
        raise ParameterError(f"{where}: claim: missing or not a string")
    if not isinstance(ctype, str) or ctype not in CHECKS:
        raise ParameterError(f"{where}: type = {shown(ctype)}: unknown check (allowed: "
                             f"{', '.join(CHECKS)})")
    needs = _NEEDS_KIND.get(ctype)
    if needs is not None and kind != needs:
        raise ParameterError(f"{where}: type = {shown(ctype)} needs a study of kind '{needs}', "
                             f"not '{kind}'")
    params = {k: v for k, v in raw.items() if k not in ("claim", "type")}
    sig = inspect.signature(CHECKS[ctype])
    allowed = [p for p in sig.parameters if p not in ("ctx", "claim")]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ParameterError(f"{where}: {unknown[0]}: unknown parameter of check '{ctype}' "
                             f"(allowed: {', '.join(allowed)})")
    missing = [p for p in allowed if sig.parameters[p].default is inspect.Parameter.empty
               and p not in params]
    if missing:
        raise ParameterError(f"{where}: {missing[0]}: missing parameter of check '{ctype}'")
    hints = typing.get_type_hints(CHECKS[ctype])
    for key, value in params.items():
        _check_type(value, hints[key], f"{where}: {key}", _UNITS.get(key, ""))
    for key, choices in _CHOICES.items():
        if key in params and params[key] not in choices:
            raise ParameterError(f"{where}: {key} = {shown(params[key])}: must be one of "
                                 f"{', '.join(repr(c) for c in choices)}")
    for key in ("variant", "other"):
        if key in params and params[key] not in variants:
            raise ParameterError(f"{where}: {key} = {shown(params[key])}: no such variant "
                                 f"(variants: {', '.join(variants)})")
    if "field" in params and vehicles is not None:
        _check_field(params, vehicles[params["variant"]], where)
    return CheckSpec(claim, ctype, params)


def _check_type(value, hint, field: str, unit: str) -> None:
    """``value`` of a check parameter as its annotation says (see ``Speeds`` above), so that
    a string where a number belongs fails when the study is read, not halfway through it."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):   # X | None
        hint = next(a for a in typing.get_args(hint) if a is not type(None))
    units = f" {unit}" if unit else ""
    if hint is float:
        ok, need = is_number(value), "a number"
    elif hint == Speeds:
        ok = (isinstance(value, list) and len(value) == 2 and all(map(is_number, value))
              and 0 <= value[0] <= value[1])
        need = "[LOW, HIGH], two speeds with 0 <= LOW <= HIGH"
    elif typing.get_origin(hint) is Literal:
        ok, need = value in typing.get_args(hint), f"one of {', '.join(typing.get_args(hint))}"
    elif typing.get_origin(hint) is list:
        ok = isinstance(value, list) and all(isinstance(v, str) for v in value)
        need = "a list of names"
    else:   # str, bool
        ok, need = isinstance(value, hint), f"a {'string' if hint is str else 'true or false'}"
    if not ok:
        raise ParameterError(f"{field} = {shown(value)}{units}: must be {need}")


def _check_field(params: dict, vehicle, where: str) -> None:
    """A parameter_threshold's vehicle ``field`` known and its ends valid on the variant."""
    for end in ("low", "high"):
        try:
            with_overrides(vehicle, {params["field"]: params[end]})
        except ParameterError as exc:
            raise ParameterError(f"{where}: {end}: {exc}") from None


def evaluate(spec, measurements) -> list[CheckResult]:
    """Every check of ``spec`` on the study's measurements."""
    ctx = _Context(spec, measurements)
    return [CHECKS[c.type](ctx, c.claim, **c.params) for c in spec.checks]
