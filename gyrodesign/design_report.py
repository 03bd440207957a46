"""A design report for one's own vehicle (``gyrodesign report design``, issue 19, item 1).

Where ``report paper`` reproduces the paper on its motorcycle, this designs stabilisers for the
vehicle a user gives, over the speed range the user gives, and says how well they work:

1. **open loop**: the vehicle's modes and critical speeds without a gyroscope (and as given,
   if its file has one);
2. **passive** (``--stabiliser passive`` or ``both``): a design map of I_g Omega x k_s with the
   chosen unit marked, and the chosen unit's root loci against the original;
3. **active** (``active`` or ``both``): an LQR schedule of the paper's cost structure (Table 2's
   weights) at set-points chosen for the speed range, its root loci, its Lyapunov certificate
   over the range at constant speed (or its counterexample, ``robust.counterexample``), and
   non-linear manoeuvres within the actuator's limits
   (recovery from a roll at the lowest speed; braking to a stop);
4. **sizing**: the smallest I_g Omega that rights the vehicle at standstill, by trajectory
   optimisation against several swing-angle limits and the swing-torque limit, beside the robust
   LMI sizing over the upper part of the speed range.

How the numbers are chosen (each a stated rule, printed in the report):

- A vehicle without a ``[gyroscope]`` gets a **starting unit**: the reference's unit, moved to
  the rear frame's centre of mass and resized by the rotor law (``vehicle.rotor``) in
  proportion to the gravitational roll moment m g h (what the gyroscope must balance), so a
  bicycle is not given a motorcycle's rotor.
- The **passive unit** keeps the rotor; on a grid of I_g Omega (0.25 to 2 times the unit's,
  through the spin speed) and k_s (0.25 to 4 times a stiffness scaled from the reference's by
  I_g Omega; k_s = 0 is free precession, which diverges, Fig. 5b), each with the critical
  damper c_s = 2 sqrt(k_s I_d) (eq. 16), and with no real root diverging faster than
  ``REAL_ROOT_MAX`` (the capsize a rider controls is slower), it takes the least
  I_g Omega at which some k_s gives every oscillatory mode a damping ratio of at least
  ``DAMPING_TARGET`` over the passive band, and there the k_s that damps most; if no point
  reaches it, the best-damped point.  The passive band is the top seven-eighths of the speed
  range (10-80 m/s for 0.5-80 m/s, the paper's range for the passive unit: at walking pace no
  passive stabiliser holds a vehicle up, paper sec. 4).
- The **active set-points** are gyrodesign's dense set-points (``stabilisers.active.DENSE``)
  inside the range, plus its two ends with weights interpolated in log q, log r.
- A vehicle whose tyres stand in for rolling constraints (relaxation length below
  ``RELAXATION_MIN``, as the benchmark bicycle's) gets the linear sections only: the
  integrator cannot follow such tyres, so manoeuvres and the trajectory-optimised sizing are
  left out, and the report says so.
- The **swing-torque limit** is the vehicle's ``max_swing_torque`` if its file gives one, else
  the reference's 150 N m scaled with m g h.

The studies are written as ordinary study and problem files (``DIR/design/``) on the designed
vehicle (``DIR/design/<name>_designed.toml``) and run by ``report.run_report``: each can be
re-run with ``gyrodesign study run``, a failing one is its section, and the report is
written atomically as the paper's is.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomlkit

from .analysis.design_map import oscillatory, spectrum, worst_damping
from .analysis.modes import vehicle_modes
from .analysis.summary import summarise
from .errors import ParameterError
from .files import atomic_write_text
from .report import Heading, Report, run_report
from .stabilisers.active import DENSE
from .stabilisers.passive import critical_damping, with_stabiliser
from .studies import shipped_file
from .validate import shown
from .vehicle import load_vehicle
from .vehicle.io import save_vehicle, vehicle_source
from .vehicle.parameters import SPIN_SPEED_MAX, Vehicle
from .vehicle.rotor import with_scaled_rotor

__all__ = ["DAMPING_TARGET", "REAL_ROOT_MAX", "RELAXATION_MIN", "STABILISER_CHOICES",
           "DesignPlan", "PassiveChoice", "parse_speed_range", "plan_design",
           "run_design_report", "with_starting_unit"]

STABILISER_CHOICES = ("passive", "active", "both")
# The least damping ratio of the oscillatory modes the passive choice aims for: the shipped
# reference design (100 N m s, 160 N m/rad) reaches 0.064 over 10-80 m/s.
DAMPING_TARGET = 0.05
SPEED_LIMITS = (0.1, 200.0)     # m/s: the modes studies' own range
_MOMENTUM_FACTORS = (0.25, 0.375, 0.5, 0.625, 0.75, 0.875, 1.0, 1.25, 1.5, 1.75, 2.0)
_STIFFNESS_FACTORS = tuple(np.linspace(0.25, 4.0, 16))
_TORQUE_REFERENCE = 150.0       # N m on the reference (problems/min_angular_momentum.toml)
# A real root diverging slower than this (1/s; doubling time above 1.4 s) is the capsize a
# rider controls; a faster one disqualifies a passive design.
REAL_ROOT_MAX = 0.5
RELAXATION_MIN = 1e-3           # m: below, tyres stand in for rolling constraints


def parse_speed_range(text: str) -> tuple[float, float]:
    """``"LOW:HIGH"`` in m/s, LOW from 0.1 and HIGH to 200 m/s, HIGH at least LOW + 1."""
    parts = str(text).split(":")
    try:
        low, high = (float(p) for p in parts)
    except ValueError:
        raise ParameterError(f"speeds = {shown(text)}: must be LOW:HIGH in m/s, e.g. 0.5:80"
                             ) from None
    lo, hi = SPEED_LIMITS
    if not (math.isfinite(low) and math.isfinite(high) and lo <= low and high <= hi
            and high >= low + 1.0):
        raise ParameterError(f"speeds = {shown(text)}: LOW and HIGH (m/s) must lie in "
                             f"[{lo:g}, {hi:g}] with HIGH at least LOW + 1")
    return low, high


@dataclass(frozen=True)
class PassiveChoice:
    """The passive unit the report chose (``module docstring``) and how well it damps."""

    angular_momentum: float      # N m s
    swing_stiffness: float       # N m/rad
    swing_damping: float         # N m s/rad (critical for k_s, eq. 16)
    least_damping: float         # least damping ratio of the oscillatory modes over the band
    band: tuple[float, float]    # m/s
    reached: bool                # the least damping reaches DAMPING_TARGET
    bare_damping: float          # the same measure without a gyroscope
    stiffness_scale: float       # N m/rad: the k_s the grid's factors multiply


@dataclass(frozen=True)
class DesignPlan:
    """What the design report will run: the designed vehicle and the choices behind it."""

    vehicle: Vehicle             # the user's, with the chosen (or starting) unit
    given: Vehicle               # the user's as read
    speed_range: tuple[float, float]
    stabiliser: str
    passive: PassiveChoice | None
    setpoints: tuple             # (u, q, r) of the active schedule
    swing_torque_limit: float    # N m
    added_unit: bool             # the vehicle had no [gyroscope]: a starting unit was added
    critical: dict               # open loop: mode -> critical speeds (m/s)

    @property
    def linear_only(self) -> bool:
        """Tyres so stiff (relaxation length below ``RELAXATION_MIN``) that they stand in for
        rolling constraints, as the benchmark bicycle's do: the integrator cannot follow them,
        so the non-linear sections (manoeuvres, trajectory-optimised sizing) are left out."""
        return min(self.given.rear_tyre.relaxation_length,
                   self.given.front_tyre.relaxation_length) < RELAXATION_MIN

    @property
    def studies(self) -> int:
        """How many studies the report runs."""
        return len(_studies(self))

    def notes(self) -> list[str]:
        """The choices, in sentences (the report's first section shows them)."""
        g = self.vehicle.gyroscope
        lines = []
        if self.added_unit:
            lines.append(f"{self.given.name} has no [gyroscope]: a starting unit was added (the "
                         f"reference's, resized by the rotor law to I_g Omega = "
                         f"{g.angular_momentum:.3g} N m s in proportion to m g h, "
                         f"{g.mass:.3g} kg at the rear frame's centre of mass).")
        if self.passive:
            p = self.passive
            lines.append(
                f"Passive unit chosen: I_g Omega = {p.angular_momentum:.4g} N m s, "
                f"k_s = {p.swing_stiffness:.4g} N m/rad, c_s = {p.swing_damping:.4g} N m s/rad "
                f"(critical); least damping ratio {p.least_damping:.3f} over "
                f"{p.band[0]:g}-{p.band[1]:g} m/s "
                + (f"(target {DAMPING_TARGET})" if p.reached else
                   f"(no grid point reaches the target {DAMPING_TARGET}: the best one)")
                + f"; without a gyroscope {p.bare_damping:.3f}"
                + (" -- on this vehicle the passive unit does not improve on none."
                   if p.bare_damping >= p.least_damping else "."))
        if self.linear_only:
            lines.append(f"The tyres' relaxation lengths (below {RELAXATION_MIN * 1e3:g} mm) "
                         "stand in for rolling constraints: too stiff for the non-linear "
                         "simulation and the trajectory optimisation, so this report keeps to "
                         "the linear analyses (give tyres of realistic relaxation length for "
                         "the manoeuvres and the sizing).")
        if self.stabiliser in ("active", "both"):
            lines.append("Active set-points (m/s): " + ", ".join(
                f"{u:g}" for u, _, _ in self.setpoints)
                + f"; swing-torque limit {self.swing_torque_limit:.4g} N m"
                + (" (the vehicle file's)." if g.max_swing_torque else
                   " (the reference's 150 N m scaled with m g h)."))
        return lines


def _gravity_moment(vehicle: Vehicle) -> float:
    """m g h of the whole vehicle about the ground line (N m per rad of roll)."""
    return vehicle.total_mass * vehicle.gravity * summarise(vehicle).centre_of_mass[1]


def with_starting_unit(vehicle: Vehicle) -> Vehicle:
    """``vehicle`` with the reference's gyroscope at its rear frame's centre of mass, resized
    by the rotor law in proportion to m g h (module docstring); the swing spring scaled the
    same way and the damper critical."""
    reference = load_vehicle("reference")
    unit = dataclasses.replace(reference.gyroscope, position=vehicle.rear_frame.position,
                               max_swing_torque=None, max_swing_torque_rate=None)
    scale = _gravity_moment(vehicle) / _gravity_moment(reference)
    sized = with_scaled_rotor(dataclasses.replace(vehicle, gyroscope=unit),
                              unit.angular_momentum * scale)
    g = sized.gyroscope
    stiffness = reference.gyroscope.swing_stiffness * scale
    return dataclasses.replace(sized, gyroscope=dataclasses.replace(
        g, swing_stiffness=stiffness, swing_damping=critical_damping(stiffness,
                                                                      g.diametral_inertia)))


def _momentum_max(gyroscope) -> float:
    """The largest I_g Omega of this rotor (N m s): at the largest spin speed a file allows."""
    return 0.999 * gyroscope.spin_inertia * SPIN_SPEED_MAX   # (a margin for the round-off
                                                              # of the study file's numbers)


def _with_passive(vehicle: Vehicle, momentum: float, stiffness: float) -> Vehicle:
    g = vehicle.gyroscope
    return dataclasses.replace(vehicle, gyroscope=dataclasses.replace(
        g, mounting="swinging", spin_speed=momentum / g.spin_inertia, swing_stiffness=stiffness,
        swing_damping=critical_damping(stiffness, g.diametral_inertia)))


def passive_band(speed_range: tuple[float, float]) -> tuple[float, float]:
    """The top seven-eighths of the speed range (module docstring)."""
    low, high = speed_range
    return max(low, high / 8.0), high


def _passive_merit(vehicle: Vehicle, speeds) -> float:
    """The least damping ratio of the oscillatory modes over ``speeds``, or -1 when a real
    root diverges faster than ``REAL_ROOT_MAX`` (which the oscillatory measure does not see:
    a gimbal too soft lets the rotor precess away)."""
    ev = spectrum(vehicle, speeds)
    real = ev[~oscillatory(ev)]
    if real.size and real.real.max() > REAL_ROOT_MAX:
        return -1.0
    return worst_damping(vehicle, speeds, ev=ev)[0]


def choose_passive(vehicle: Vehicle, speed_range: tuple[float, float],
                   points: int = 24) -> PassiveChoice:
    """The passive unit by the rule of the module docstring, on ``points`` speeds."""
    band = passive_band(speed_range)
    speeds = np.linspace(*band, points)
    g = vehicle.gyroscope
    momentum0 = g.angular_momentum
    reference = load_vehicle("reference").gyroscope
    stiffness0 = reference.swing_stiffness * momentum0 / reference.angular_momentum
    best = None
    for H in (f * momentum0 for f in _MOMENTUM_FACTORS if f * momentum0 <= _momentum_max(g)):
        zeta, H_best, k_best = max(
            (_passive_merit(_with_passive(vehicle, H, k), speeds), H, k)
            for k in (f * stiffness0 for f in _STIFFNESS_FACTORS))
        if zeta >= DAMPING_TARGET:
            best = (zeta, H_best, k_best, True)
            break
        if best is None or zeta > best[0]:
            best = (zeta, H_best, k_best, False)
    zeta, H, k, reached = best
    bare = worst_damping(with_stabiliser(vehicle, "none"), speeds)[0]
    return PassiveChoice(H, k, critical_damping(k, g.diametral_inertia), zeta, band, reached,
                         bare, stiffness0)


def active_setpoints(speed_range: tuple[float, float]) -> tuple:
    """The dense set-points inside the range and at its ends (module docstring)."""
    low, high = speed_range
    u = np.array([p[0] for p in DENSE])
    log_q, log_r = (np.log10([p[i] for p in DENSE]) for i in (1, 2))
    inside = [p for p in DENSE if low < p[0] < high]
    ends = [(s, float(10 ** np.interp(s, u, log_q)), float(10 ** np.interp(s, u, log_r)))
            for s in (low, high)]
    extra = [(float(s), 1e6, 1.0) for s in np.arange(90.0, high, 10.0)]   # beyond DENSE's 80
    return tuple(sorted([ends[0], *inside, *extra, ends[1]]))


def plan_design(source: str, speed_range: tuple[float, float] = (0.5, 80.0),
                stabiliser: str = "both") -> DesignPlan:
    """Read the vehicle (a shipped name or a TOML file), check the options and make the
    report's choices (``design_choices``)."""
    if stabiliser not in STABILISER_CHOICES:
        raise ParameterError(f"stabiliser = {shown(stabiliser)}: must be one of "
                             f"{', '.join(STABILISER_CHOICES)}")
    return design_choices(load_vehicle(source), speed_range, stabiliser)


def design_choices(given: Vehicle, speed_range: tuple[float, float],
                   stabiliser: str) -> DesignPlan:
    """The report's choices for a validated vehicle and options (the computation:
    ``plan_design`` checks its input first)."""
    vehicle = given if given.gyroscope is not None else with_starting_unit(given)
    passive = None
    if stabiliser in ("passive", "both"):
        passive = choose_passive(vehicle, speed_range)
        vehicle = _with_passive(vehicle, passive.angular_momentum, passive.swing_stiffness)
    g = vehicle.gyroscope
    torque = g.max_swing_torque or (_TORQUE_REFERENCE * _gravity_moment(given)
                                    / _gravity_moment(load_vehicle("reference")))
    sweep = vehicle_modes(with_stabiliser(given, "none"),
                          np.linspace(speed_range[0], speed_range[1], 160))
    critical = {m.label: tuple(m.critical_speeds) for m in sweep.modes if m.critical_speeds}
    return DesignPlan(vehicle, given, speed_range, stabiliser, passive,
                      active_setpoints(speed_range), float(torque), given.gyroscope is None,
                      critical)


# -- the study and problem files -----------------------------------------------------------------

def _range_text(low: float, high: float, points: int) -> str:
    return f"{low:g}:{high:g}:{points}"


def _study(title, description, kind, settings, variants, checks=()) -> dict:
    return {"title": title, "description": description, "kind": kind,
            "vehicle": "../vehicle.toml", "settings": settings, "variants": list(variants),
            "checks": list(checks)}


def _studies(plan: DesignPlan) -> dict[str, dict]:
    """The report's studies, by file name (the number orders the sections)."""
    studies = {"1_open_loop": _open_loop_study(plan)}
    if plan.passive:
        studies.update(_passive_studies(plan))
    if plan.stabiliser in ("active", "both"):
        studies.update(_active_studies(plan))
    if not plan.linear_only:
        studies["8_sizing"] = _sizing_study(plan)
    return studies


def _open_loop_study(plan: DesignPlan) -> dict:
    name = plan.given.name
    low, high = plan.speed_range
    critical = "; ".join(f"{m} {', '.join(f'{u:.2f}' for u in s)} m/s"
                         for m, s in plan.critical.items()) or "none in the range"
    open_variants = [{"name": "original (no gyroscope)", "stabiliser": "none"}]
    if not plan.added_unit:
        h = plan.given.gyroscope
        open_variants.append({
            "name": "as given", "stabiliser": "fixed" if h.mounting == "fixed" else "passive",
            "overrides": {"gyroscope.angular_momentum": h.angular_momentum,
                          "gyroscope.swing_stiffness": h.swing_stiffness,
                          "gyroscope.swing_damping": h.swing_damping}})
    return _study(
        f"{name}: modes and critical speeds, open loop",
        " ".join(plan.notes()) + f"\n\nCritical speeds without a gyroscope (m/s): {critical}.",
        "modes", {"speeds": _range_text(low, high, 200)}, open_variants)
def _passive_studies(plan: DesignPlan) -> dict[str, dict]:
    name, p, g = plan.given.name, plan.passive, plan.vehicle.gyroscope
    low, high = plan.speed_range
    band = f"{p.band[0]:g}-{p.band[1]:g} m/s"
    studies = {"2_passive_map": _study(
        f"{name}: design map of the passive unit (I_g Omega x k_s)",
        f"Least damping ratio of the oscillatory modes over {band} with the chosen damper "
        f"c_s = {p.swing_damping:.4g} N m s/rad; the star is the chosen unit.  The swing "
        "stiffness starts where the choice's grid does: a softer gimbal lets the rotor "
        "precess away in a real root this map, of the oscillations, does not show.",
        "design_map",
        {"speeds": _range_text(*p.band, 36),
         "x": {"field": "gyroscope.angular_momentum",
               "range": _range_text(0.0, min(2.0 * p.angular_momentum,
                                             _momentum_max(g)), 21)},
         "y": {"field": "gyroscope.swing_stiffness",
               "range": _range_text(_STIFFNESS_FACTORS[0] * p.stiffness_scale,
                                    max(2.0 * p.swing_stiffness,
                                        2.0 * p.stiffness_scale), 21)}},
        [{"name": "passive", "stabiliser": "passive"}],
        [{"claim": f"the chosen passive unit damps every oscillation over {band}",
          "type": "map_point", "variant": "passive", "x": p.angular_momentum,
          "y": p.swing_stiffness}])}
    studies["3_passive_loci"] = _study(
        f"{name}: root loci with the chosen passive unit",
        f"I_g Omega = {p.angular_momentum:.4g} N m s, k_s = {p.swing_stiffness:.4g} N m/rad, "
        f"c_s = {p.swing_damping:.4g} N m s/rad, against the original.",
        "modes", {"speeds": _range_text(low, high, 200)},
        [{"name": "original", "stabiliser": "none"},
         {"name": "passive", "stabiliser": "passive"}],
        [{"claim": f"the passive unit keeps weave and wobble stable over {band}",
          "type": "stable", "variant": "passive", "modes": ["weave", "wobble"],
          "speeds": list(p.band)}])
    return studies


def _active_studies(plan: DesignPlan) -> dict[str, dict]:
    name = plan.given.name
    low, high = plan.speed_range
    span = f"{low:g}-{high:g} m/s"
    studies = {}
    schedule = {"setpoints": [list(s) for s in plan.setpoints]}
    active = [{"name": "active", "stabiliser": "active", "schedule": schedule}]
    points = ", ".join(f"{u:g}" for u, _, _ in plan.setpoints)
    studies["4_active_loci"] = _study(
        f"{name}: root loci with the active LQR schedule",
        f"LQR of the paper's cost structure at set-points {points} m/s (gyrodesign's dense "
        "set-points in the range), interpolated linearly in speed, on the full model.  The "
        "stability checks hold at the speeds of the grid; the certificate's counterexample "
        "search looks between them.",
        "modes", {"speeds": _range_text(low, high, 200)},
        [{"name": "original", "stabiliser": "none"}, *active],
        [{"claim": f"the active schedule stabilises every mode over {span}",
          "type": "stable", "variant": "active", "margin": 0.01},
         {"claim": "... or everywhere but within 2.5 m/s of a torque-free steady turn",
          "type": "stable_except_steady_turns", "variant": "active", "window": 2.5,
          "paper": f"stable {span}"}])
    studies["5_active_certificate"] = _study(
        f"{name}: Lyapunov certificate of the active schedule at constant speed",
        f"P(u) piecewise affine in speed over {span} at a_x = 0, re-checked with numpy.",
        "certificate", {"speeds": f"{low:g}:{high:g}", "accelerations": "0"}, active,
        [{"claim": f"the schedule is proved stable over {span} at constant speed",
          "type": "certified", "variant": "active"}])
    if plan.linear_only:
        return studies
    limited = [{**active[0], "overrides": {"gyroscope.max_swing_torque":
                                           plan.swing_torque_limit}}]
    studies["6_active_recovery"] = _study(
        f"{name}: recovery from a 2 deg roll at {low:g} m/s, active, within "
        f"{plan.swing_torque_limit:.4g} N m",
        "Non-linear simulation, hands off the bars; the actuator saturates at the "
        "swing-torque limit.", "manoeuvre",
        {"manoeuvre": "standstill_recovery", "speed": low, "initial_roll_deg": 2.0,
         "duration": 5.0, "rider": "none"}, limited,
        [{"claim": f"the active unit rights the vehicle from 2 deg at {low:g} m/s",
          "type": "final", "variant": "active", "quantity": "roll", "paper": 0.0,
          "tolerance": 0.1, "degrees": True, "unit": "deg"}])
    start = round(min(high, 20.0), 3)
    studies["7_active_braking"] = _study(
        f"{name}: braking to a stop from {start:g} m/s at 4 m/s^2, active",
        "Non-linear simulation from a 1 deg roll, hands off the bars, within the "
        "swing-torque limit.", "manoeuvre",
        {"manoeuvre": "braking", "speed": start, "deceleration": 4.0,
         "initial_roll_deg": 1.0, "rider": "none"}, limited,
        [{"claim": "the active unit brings the vehicle to rest upright", "type": "final",
          "variant": "active", "quantity": "roll", "paper": 0.0, "tolerance": 0.5,
          "degrees": True, "unit": "deg"}])
    return studies


def _sizing_study(plan: DesignPlan) -> dict:
    name = plan.given.name
    return _study(
        f"{name}: minimum I_g Omega against the swing-angle limit",
        f"The smallest rotor (rotor law at constant rim speed) that rights {name} from 5 deg at "
        f"standstill within 3 s, swing torque at most {plan.swing_torque_limit:.4g} N m, for "
        f"several swing-angle limits (trajectory optimisation, re-simulated, against eq. 7); "
        f"beside it the robust LMI sizing over the upper half of the speed range.",
        "sizing", {"problem": "problems/min_angular_momentum.toml", "sweep": "swing_angle_deg",
                   "values": [45.0, 90.0], "intervals": 40,
                   "lmi_problem": "problems/lmi_min_angular_momentum.toml"},
        [{"name": "single gyroscope"}],
        [{"claim": "every minimum I_g Omega is solved, re-simulated and within the eq. (7) "
                   "impulse bound", "type": "sizing_bound", "variant": "single gyroscope"},
         {"claim": "robust LMI gains exist (verified) at every swing-angle limit",
          "type": "sizing_lmi", "variant": "single gyroscope", "paper": "verified gains"}])


_PROBLEM_TITLES = {
    "min_angular_momentum": "Minimum I_g Omega that rights {name} from 5 deg at standstill",
    "lmi_min_angular_momentum": "Smallest I_g Omega for which robust gains exist for {name}"}


def _problems(plan: DesignPlan, vehicle: str) -> dict[str, tomlkit.TOMLDocument]:
    """The sizing studies' problems: the shipped ones on the designed vehicle (``vehicle``, an
    absolute path: a problem's vehicle is read from the working folder), with its damper, its
    swing-torque limit and (LMI) the upper half of its speed range."""
    g = plan.vehicle.gyroscope
    low, high = plan.speed_range
    out = {}
    for stem in ("min_angular_momentum", "lmi_min_angular_momentum"):
        doc = tomlkit.parse(Path(shipped_file(stem, "problems")).read_text(encoding="utf-8"))
        doc["title"] = _PROBLEM_TITLES[stem].format(name=plan.vehicle.name)
        doc["vehicle"] = vehicle
        doc.pop("overrides", None)
        doc["limits"]["swing_torque"] = round(plan.swing_torque_limit, 6)
        if "gyroscope" in doc:
            doc["gyroscope"]["swing_damping"] = round(max(g.swing_damping, 1e-3), 6)
        if "region" in doc:
            doc["region"]["speeds"] = f"{max(low, high / 2.0):g}:{high:g}"
        out[f"{stem}.toml"] = doc
    return out


def write_design(plan: DesignPlan, folder: str | Path) -> list[Path]:
    """The designed vehicle, the problems and the study files under ``folder``; the studies'
    paths, in section order."""
    folder = Path(folder)
    vehicle = save_vehicle(plan.vehicle, folder / "vehicle.toml")
    for name, doc in _problems(plan, vehicle_source(vehicle)).items():
        atomic_write_text(folder / "studies" / "problems" / name, tomlkit.dumps(doc))
    studies = _studies(plan)
    for stale in (folder / "studies").glob("*.toml"):     # an earlier run's other sections
        if stale.stem not in studies:
            stale.unlink()
    paths = []
    for name, study in studies.items():
        paths.append(atomic_write_text(folder / "studies" / f"{name}.toml",
                                       tomlkit.dumps(study)))
    return paths


def run_design_report(plan: DesignPlan, out: str | Path, *, quick: bool = False,
                      workers: int = 2, progress=lambda name: None) -> Report:
    """Write ``plan``'s files under ``out/design/`` and run them into the report (module
    docstring)."""
    paths = write_design(plan, Path(out) / "design")
    low, high = plan.speed_range
    heading = Heading(title=f"Design report: {plan.given.name}",
                      intro=f"{plan.given.description}; speeds {low:g}-{high:g} m/s; "
                            f"stabiliser: {plan.stabiliser}.",
                      expected="target", sections=("", "The design, section by section"),
                      checks="design targets")
    return run_report(out, paths, quick=quick, workers=workers, progress=progress,
                      vehicle=str(Path(out).resolve() / "design" / "vehicle.toml"),
                      heading=heading)
