"""What the design explorer shows, computed without the browser: its settings, validated as
the command line validates them, and the views they give.

A ``Settings`` is a vehicle (shipped or uploaded), its stabiliser and gain schedule, vehicle
fields changed from the explorer's controls (dotted file keys in file units, exactly as
``gyrodesign modes --set`` takes them), the speed range, the acceleration and the frequency
response's input and speed.  ``view`` turns it into the numbers the page draws: the tracked,
labelled modes over speed (``analysis.vehicle_modes``, what ``gyrodesign modes`` computes),
their critical speeds, a frequency response to roll, the point on the design map, the
command line that reproduces the view and the vehicle file that goes with it.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import shlex
from dataclasses import dataclass, field

import numpy as np

from ..analysis import vehicle_modes
from ..analysis.design_map import design_map
from ..analysis.frequency import frequency_response
from ..errors import ParameterError
from ..model import linearise, vehicle_model
from ..ranges import parse_range
from ..stabilisers import STABILISERS, critical_damping, with_stabiliser
from ..stabilisers.active import NAMED_SETPOINTS, closed_loop, resolve_schedule
from ..studies.spec import parse_setting
from ..validate import real, shown
from ..vehicle.io import dump_vehicle, field_unit
from ..vehicle.overrides import with_overrides
from ..vehicle.parameters import Vehicle

__all__ = ["CONTROLS", "Control", "Settings", "View", "view", "passive_map"]


@dataclass(frozen=True)
class Control:
    """A numeric control: the vehicle field it sets (file units), its label, and the slider's
    span as multiples of the vehicle's own value (typed values may go anywhere the field
    allows: the vehicle's validation decides)."""

    field: str
    label: str
    span: tuple[float, float]
    absolute: tuple[float, float] | None = None     # a fixed span instead (angles)

    @property
    def unit(self) -> str:
        return "N m s" if self.field == "gyroscope.angular_momentum" else field_unit(self.field)


CONTROLS = {
    "angular_momentum": Control("gyroscope.angular_momentum", "angular momentum I_g Omega",
                                (0.0, 3.0)),
    "swing_stiffness": Control("gyroscope.swing_stiffness", "swing stiffness k_s", (0.0, 4.0)),
    "swing_damping": Control("gyroscope.swing_damping", "swing damping c_s", (0.0, 4.0)),
    "swing_axis_angle": Control("gyroscope.swing_axis_angle_deg", "swing-axis angle alpha",
                                (0.0, 0.0), absolute=(-90.0, 90.0)),
    "swing_spring_scale": Control("gyroscope.swing_spring_scale", "non-linear spring scale "
                                  "sigma_0 (no effect on the linear views)", (0.0, 4.0),
                                  absolute=(0.05, 2.0)),
}
FRF_INPUTS = ("steer_torque", "swing_torque", "lean_torque")
FRF_FREQUENCIES = np.geomspace(0.05, 20.0, 160)           # Hz


def field_value(vehicle: Vehicle, dotted: str) -> float | None:
    """The vehicle's value of a control's field, in file units (None: not set)."""
    gyro = vehicle.gyroscope
    if gyro is None:
        return None
    name = dotted.split(".", 1)[1]
    if name == "angular_momentum":
        return gyro.angular_momentum
    if name == "swing_axis_angle_deg":
        return math.degrees(gyro.swing_axis_angle)
    return getattr(gyro, name)


@dataclass(frozen=True)
class Settings:
    """One view's settings; ``source`` names the vehicle in the command line."""

    vehicle: Vehicle
    source: str
    stabiliser: str = "passive"
    schedule: str = "table2"
    overrides: tuple[tuple[str, object], ...] = ()
    speeds: str = "0.5:80:200"
    acceleration: float = 0.0
    frf_input: str = "steer_torque"
    frf_speed: float = 20.0

    def changed(self, name: str, text: str) -> "Settings":
        """These settings with control ``name`` set from the text typed or chosen; the same
        one-line ``ParameterError`` as the command line for a value it would refuse."""
        text = str(text).strip()
        if name in CONTROLS:
            dotted = CONTROLS[name].field
            _, value = parse_setting(f"{dotted}={text}")
            kept = tuple((k, v) for k, v in self.overrides if k != dotted)
            new = dataclasses.replace(self, overrides=kept + ((dotted, value),))
        elif name == "layout":
            kept = tuple((k, v) for k, v in self.overrides if k != "gyroscope.layout")
            new = dataclasses.replace(self, overrides=kept + (("gyroscope.layout", text),))
        elif name == "stabiliser":
            if text not in STABILISERS:
                raise ParameterError(f"stabiliser = {shown(text)}: must be one of "
                                     f"{', '.join(STABILISERS)}")
            new = dataclasses.replace(self, stabiliser=text)
        elif name == "schedule":
            if text not in NAMED_SETPOINTS:
                raise ParameterError(f"schedule = {shown(text)}: must be one of "
                                     f"{', '.join(NAMED_SETPOINTS)}")
            new = dataclasses.replace(self, schedule=text)
        elif name == "speeds":
            parse_range(text)
            new = dataclasses.replace(self, speeds=text)
        elif name == "acceleration":
            new = dataclasses.replace(self, acceleration=real(_number(text, name), "accel",
                                                              "m/s^2", -20.0, 20.0))
        elif name == "frf_speed":
            new = dataclasses.replace(self, frf_speed=real(_number(text, name), "frf speed",
                                                           "m/s", 0.0, 200.0))
        elif name == "frf_input":
            if text not in FRF_INPUTS:
                raise ParameterError(f"input = {shown(text)}: must be one of "
                                     f"{', '.join(FRF_INPUTS)}")
            new = dataclasses.replace(self, frf_input=text)
        else:
            raise ParameterError(f"{shown(name)}: not a control of the explorer")
        new.configured()                                      # validated now, or refused
        return new

    def critically_damped(self) -> "Settings":
        """The swing damper set to critical for the current spring (eq. 16)."""
        gyro = self.base().gyroscope
        if gyro is None:
            raise ParameterError("critical damping: the vehicle has no [gyroscope] table")
        c = critical_damping(gyro.swing_stiffness, gyro.diametral_inertia)
        return self.changed("swing_damping", repr(float(c)))

    def base(self) -> Vehicle:
        """The vehicle with the controls' fields set (before its stabiliser)."""
        return self._built[0]

    def configured(self):
        """(the vehicle with its stabiliser, its gain schedule or None)."""
        return self._built[1:]

    @functools.cached_property
    def _built(self):
        """(base, configured vehicle, gains), built once per settings: validating the
        overrides and designing an active schedule took a quarter of a view's time, and
        a change asks for them four times."""
        base = (with_overrides(self.vehicle, dict(self.overrides)) if self.overrides
                else self.vehicle)
        vehicle = with_stabiliser(base, self.stabiliser)
        gains = (resolve_schedule(vehicle, self.schedule) if self.stabiliser == "active"
                 else None)
        return base, vehicle, gains

    def command(self) -> str:
        """The ``gyrodesign modes`` line that computes this view."""
        words = ["gyrodesign", "modes", "--vehicle", self.source, "--stabiliser",
                 self.stabiliser]
        if self.stabiliser == "active":
            words += ["--schedule", self.schedule]
        words += ["--speeds", self.speeds, "--accel", f"{self.acceleration:g}"]
        for dotted, value in self.overrides:
            words += ["--set", f"{dotted}={value!r}" if isinstance(value, float)
                      else f"{dotted}={value}"]
        return " ".join(shlex.quote(w) for w in words)


def _number(text: str, name: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ParameterError(f"{name} = {shown(text)}: must be a number") from None


@dataclass(frozen=True)
class View:
    """The numbers of one view (SI units; eigenvalues in 1/s, frequencies in Hz)."""

    speeds: np.ndarray
    modes: dict[str, np.ndarray]        # per label: complex eigenvalues over speed
    critical: dict[str, tuple[float, ...]]
    frf_frequencies: np.ndarray
    frf_magnitude_db: np.ndarray        # roll per unit input, dB (rad per N m)
    point: tuple[float | None, float | None]   # (I_g Omega, k_s) on the design map
    command: str
    toml: str
    stable_speeds: int = 0
    notes: list[str] = field(default_factory=list)


def view(settings: Settings) -> View:
    """Everything the page draws for ``settings``."""
    vehicle, gains = settings.configured()
    grid = parse_range(settings.speeds)
    sweep = vehicle_modes(vehicle, grid, settings.acceleration, schedule=gains)
    lin = linearise(vehicle_model(vehicle), [settings.frf_speed], settings.acceleration)
    notes = []
    if settings.frf_input not in lin.input_names or (
            settings.frf_input == "swing_torque" and vehicle.gyroscope is None):
        notes.append(f"no {settings.frf_input.replace('_', ' ')} on this configuration")
        magnitude = np.full(FRF_FREQUENCIES.size, np.nan)
    else:
        if gains is not None:
            lin = closed_loop(lin, gains)
        frf = frequency_response(lin, settings.frf_input, "roll", FRF_FREQUENCIES)
        magnitude = 20.0 * np.log10(np.maximum(np.abs(frf.response[0]), 1e-300))
    gyro = settings.base().gyroscope
    point = (None, None) if gyro is None else (gyro.angular_momentum, gyro.swing_stiffness)
    return View(sweep.speeds, {m.label: m.eigenvalues for m in sweep.modes},
                {m.label: tuple(m.critical_speeds) for m in sweep.modes}, FRF_FREQUENCIES,
                magnitude, point, settings.command(), dump_vehicle(vehicle),
                int(sweep.is_stable().sum()), notes)


def passive_map(vehicle: Vehicle, points: int = 12, speeds=np.linspace(10.0, 80.0, 36)):
    """The design map the page marks the current point on: least damping ratio over
    10-80 m/s on I_g Omega (0.25-2 x the vehicle's) x k_s (0.25-4 x), passive, the
    vehicle's own damper; None for a vehicle without a gyroscope."""
    gyro = vehicle.gyroscope
    if gyro is None:
        return None
    x = np.linspace(0.25, 2.0, points) * gyro.angular_momentum
    y = np.linspace(0.25, 4.0, points) * max(gyro.swing_stiffness, 1.0)
    passive = with_stabiliser(vehicle, "passive")

    def make(h, k):
        return with_overrides(passive, {"gyroscope.angular_momentum": float(h),
                                        "gyroscope.swing_stiffness": float(k)})
    return design_map(make, "gyroscope.angular_momentum", x, "gyroscope.swing_stiffness", y,
                      speeds)
