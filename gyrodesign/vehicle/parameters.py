"""Vehicle parameters: frozen dataclasses in SI units (paper Table 1).

Axes follow the paper and SAE: x forward, y to the right, z down, origin at
the rear contact point of the upright vehicle.  Positions in the files are
given as ``[b, h]``: distance ahead of the rear contact point and height
above the ground (both in m), because the vehicle is laterally symmetric.
Inertia tensors are full 3x3 matrices about the body's centre of mass in
those axes (kg m^2), products of inertia included (I_xz matters, paper eq. 20).

Every field carries its unit, its allowed range and, where the file uses a
non-SI unit (degrees, rpm), the file key and the scale to SI.  ``io.py`` reads
these specifications to validate files; nothing else needs to know them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = [
    "RigidBody",
    "FrontFrame",
    "Wheel",
    "Tyre",
    "Steering",
    "Aerodynamics",
    "Braking",
    "Rider",
    "Gyroscope",
    "Vehicle",
    "Position",
    "Tensor",
]

# Physical upper bounds of each family of fields (SI), generous for any single-track vehicle
# from a bicycle to a heavy touring motorcycle with its gyroscope: a value beyond them is a
# typing error (1e300 kg), which would otherwise give 1e150 Hz modes without a word.
MASS_MAX = 2000.0                          # kg, every body and unit
LENGTH_MAX = 10.0                          # m, positions (|b|, |h|), wheelbase, lengths
RADIUS_MAX = 2.0                           # m, wheel and tyre cross-section radii
INERTIA_MAX = 1e4                          # kg m^2, every moment and tensor entry
STIFFNESS_MAX = 1e6                        # N m/rad, every spring
DAMPING_MAX = 1e5                          # N m s/rad, every damper
TYRE_STIFFNESS_MAX = 1e6   # 1/rad, normalised cornering and camber stiffness (the benchmark
                           # bicycle's near-rigid tyres are 1e5; real ones 5-30)
TYRE_MOMENT_MAX = 10.0                     # m/rad, normalised aligning and twisting moments
# the readings of the tyres' aligning moment (model/tyres.py, yaw_moment)
ALIGNING_MOMENTS = ("total_force", "slip_force")
SPIN_SPEED_MAX = 100_000 * 2 * math.pi / 60  # rad/s (100 000 rpm)

Position = tuple[float, float]
Tensor = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


def quantity(
    unit: str,
    doc: str,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    key: str | None = None,
    scale: float = 1.0,
    optional: bool = False,
    choices: tuple[str, ...] | None = None,
    default=None,
):
    """A dataclass field with its unit, range and file key (see ``io.py``); ``optional``:
    a file may leave it out, and it is then ``default``."""
    meta = dict(unit=unit, doc=doc, gt=gt, ge=ge, lt=lt, le=le, key=key, scale=scale,
                optional=optional, choices=choices)
    if optional:
        return field(default=default, metadata=meta)
    return field(metadata=meta)


@dataclass(frozen=True)
class RigidBody:
    """A rigid body of the vehicle: mass, centre of mass and inertia tensor."""

    mass: float = quantity("kg", "mass", gt=0.0, le=MASS_MAX)
    position: Position = quantity("m", "centre of mass [b, h]: ahead of rear contact, above ground",
                                  ge=-LENGTH_MAX, le=LENGTH_MAX)
    inertia: Tensor = quantity("kg m^2", "inertia tensor about the centre of mass, body axes",
                               le=INERTIA_MAX)


@dataclass(frozen=True)
class FrontFrame:
    """Front chassis (fork, handlebars; the front wheel's mass when the wheel is spin-only).

    ``inertia_axes = "steering"`` means the tensor is given in axes aligned with
    the steering axis (z along the axis, x perpendicular to it, forward), as in
    the paper's I_fzz of eq. (20); ``"body"`` means the vehicle axes.
    """

    mass: float = quantity("kg", "mass", gt=0.0, le=MASS_MAX)
    position: Position = quantity("m", "centre of mass [b, h]: ahead of rear contact, above ground",
                                  ge=-LENGTH_MAX, le=LENGTH_MAX)
    inertia: Tensor = quantity("kg m^2", "inertia tensor about the centre of mass", le=INERTIA_MAX)
    inertia_axes: str = quantity("", "axes of the inertia tensor", choices=("body", "steering"))


@dataclass(frozen=True)
class Wheel:
    """A wheel spinning at u/R about its axle.

    A wheel with ``mass = 0`` and ``diametral_inertia = 0`` is *spin-only*: its
    mass and diametral inertia are already inside the frame that carries it
    (as in Table 1), so only the spin inertia i_y is added.
    """

    radius: float = quantity("m", "rolling radius R (crown radius)", gt=0.0, le=RADIUS_MAX)
    spin_inertia: float = quantity("kg m^2", "spin (axial) inertia i_y", ge=0.0, le=INERTIA_MAX)
    mass: float = quantity("kg", "mass (0: included in the frame)", ge=0.0, le=MASS_MAX)
    diametral_inertia: float = quantity("kg m^2", "diametral inertia i_x (0: in the frame)",
                                        ge=0.0, le=INERTIA_MAX)


@dataclass(frozen=True)
class Tyre:
    """Toroidal tyre with magic-formula lateral force and first-order relaxation.

    The lateral force is ``Y = N D sin(C atan(B s - E (B s - atan(B s))))`` of a
    transient equivalent slip ``s`` that obeys ``sigma ds/dt = -V_sy + |V_x| (k s_phi - s)``
    with ``k = C_phi / C_lambda``; ``B = C_lambda / (C D)`` so that the slope at the
    origin equals the cornering stiffness of Table 1 (see ``model/tyres.py``).
    """

    crown_radius: float = quantity("m", "cross-section radius rho (0: knife edge)", ge=0.0,
                                   le=RADIUS_MAX)
    relaxation_length: float = quantity("m", "relaxation length sigma", gt=0.0, le=LENGTH_MAX)
    cornering_stiffness: float = quantity("1/rad", "normalised cornering stiffness C_lambda",
                                          gt=0.0, le=TYRE_STIFFNESS_MAX)
    camber_stiffness: float = quantity("1/rad", "normalised camber stiffness C_phi", ge=0.0,
                                       le=TYRE_STIFFNESS_MAX)
    aligning_coefficient: float = quantity(
        "m/rad", "normalised aligning stiffness C_a (pneumatic trail C_a/C_lambda)", ge=0.0,
        le=TYRE_MOMENT_MAX)
    twisting_coefficient: float = quantity(
        "m/rad", "normalised twisting (camber yaw) moment C_t (Table 1 'overturning')", ge=0.0,
        le=TYRE_MOMENT_MAX)
    peak_factor: float = quantity("", "magic-formula peak factor D (peak mu)", gt=0.0, le=3.0)
    shape_factor: float = quantity("", "magic-formula shape factor C", gt=0.0, lt=2.0)
    curvature_factor: float = quantity("", "magic-formula curvature factor E", ge=-10.0, le=1.0)
    aligning_moment: str = quantity(
        "", "what the pneumatic trail acts on: the whole relaxed lateral force, camber thrust "
        "included (total_force), or its slip-generated part only (slip_force)",
        choices=ALIGNING_MOMENTS, optional=True, default="total_force")


@dataclass(frozen=True)
class Steering:
    """Steering geometry and damper; the trail is derived from radius, caster and offset."""

    wheelbase: float = quantity("m", "wheelbase w", gt=0.0, le=LENGTH_MAX)
    caster: float = quantity("rad", "caster angle epsilon", ge=0.0, lt=math.radians(60.0),
                             key="caster_deg", scale=math.pi / 180.0)
    fork_offset: float = quantity("m", "fork offset d (front wheel centre ahead of the steering axis)",
                                  gt=-0.5, lt=0.5)
    damping: float = quantity("N m s/rad", "steering damper c_delta", ge=0.0, le=DAMPING_MAX)
    normal_trail: float | None = quantity(
        "m", "stated mechanical (normal) trail a_n, checked against the derived one",
        gt=-0.5, lt=0.5, optional=True)


@dataclass(frozen=True)
class Aerodynamics:
    """Aerodynamic drag F_D = 1/2 rho C_D A u^2 at the centre of pressure."""

    drag_area: float = quantity("m^2", "drag area C_D A", ge=0.0, le=10.0)
    pressure_centre: Position = quantity("m", "centre of pressure [b, h]", ge=-LENGTH_MAX,
                                         le=LENGTH_MAX)
    air_density: float = quantity("kg/m^3", "air density", gt=0.0, lt=2.0)


@dataclass(frozen=True)
class Braking:
    """How the longitudinal force is shared between the wheels."""

    front_fraction: float = quantity("", "share of a braking force taken by the front wheel",
                                     ge=0.0, le=1.0)


@dataclass(frozen=True)
class Rider:
    """Rider upper body leaning by theta about a horizontal (x) axis on the rear frame.

    The lower body is part of the rear frame.  The pivot lies ``pivot_distance``
    (paper rho_ur) below the upper body's centre of mass.  With ``lean = "locked"``
    the upper body is rigidly part of the rear frame and theta is not a state.
    """

    lean: str = quantity("", "upper-body lean", choices=("free", "locked"))
    mass: float = quantity("kg", "upper body mass m_ur", gt=0.0, le=MASS_MAX)
    position: Position = quantity("m", "upper body centre of mass [b_s, h_s]", ge=-LENGTH_MAX,
                                  le=LENGTH_MAX)
    inertia: Tensor = quantity("kg m^2", "upper body inertia about its centre of mass",
                               le=INERTIA_MAX)
    pivot_distance: float = quantity("m", "lean pivot below the centre of mass rho_ur", ge=0.0,
                                     le=LENGTH_MAX)
    lean_stiffness: float = quantity("N m/rad", "lean spring k_theta", ge=0.0, le=STIFFNESS_MAX)
    lean_damping: float = quantity("N m s/rad", "lean damper c_theta", ge=0.0, le=DAMPING_MAX)


@dataclass(frozen=True)
class Gyroscope:
    """Gyroscope unit on the rear frame (paper section 2).

    Rotors spin about the gimbal's y axis (the wheels' axle direction, same sense
    as the wheels when forward) at a constant spin speed held by a motor.  The
    gimbal swings by sigma about the axis ``(sin alpha, 0, cos alpha)`` of the rear
    frame: alpha = 0 is the yaw axis (roll torque), alpha = 90 deg the roll axis.
    ``layout = "twin"`` is two rotors of half the inertia each, counter-rotating
    and counter-swinging (i_1 = 1, i_2 = -1 in eq. 15b).  ``mounting = "fixed"``
    clamps the gimbal (sigma = 0, no swing state).  The unit's mass is a point
    mass on the rear frame; inertias are totals for the unit.
    """

    mounting: str = quantity("", "gimbal mounting", choices=("fixed", "swinging"))
    layout: str = quantity("", "rotor layout", choices=("single", "twin"))
    swing_axis_angle: float = quantity("rad", "swing-axis angle alpha from the yaw axis",
                                       ge=-math.pi / 2, le=math.pi / 2,
                                       key="swing_axis_angle_deg", scale=math.pi / 180.0)
    spin_inertia: float = quantity("kg m^2", "total axial inertia I_g", gt=0.0, le=INERTIA_MAX)
    diametral_inertia: float = quantity("kg m^2", "total diametral inertia I_d", gt=0.0,
                                        le=INERTIA_MAX)
    spin_speed: float = quantity("rad/s", "rotor spin speed Omega", ge=0.0, le=SPIN_SPEED_MAX,
                                 key="spin_speed_rpm", scale=2.0 * math.pi / 60.0)
    mass: float = quantity("kg", "unit mass m_g (rotors and gimbal)", ge=0.0, le=MASS_MAX)
    position: Position = quantity("m", "unit centre of mass [b_g, h_g]", ge=-LENGTH_MAX,
                                  le=LENGTH_MAX)
    swing_stiffness: float = quantity("N m/rad", "swing spring k_s", ge=0.0, le=STIFFNESS_MAX)
    swing_damping: float = quantity("N m s/rad", "swing damper c_s", ge=0.0, le=DAMPING_MAX)
    swing_spring_scale: float | None = quantity(
        "rad", "non-linear spring scale sigma_0 in T_s = k_s (1 + sigma^2/sigma_0^2) sigma",
        gt=0.0, le=2 * math.pi, optional=True)
    # The actuator of an active unit (simulation of the active loop; the linear analyses,
    # certificates and syntheses assume it unsaturated and say so).  None: no limit.
    max_swing_torque: float | None = quantity(
        "N m", "actuator torque limit |T_sigma| <= T_max", gt=0.0, le=1e5, optional=True)
    max_swing_torque_rate: float | None = quantity(
        "N m/s", "actuator torque rate limit |dT_sigma/dt| <= R", gt=0.0, le=1e7,
        optional=True)
    actuator_time_constant: float | None = quantity(
        "s", "time constant tau of the rate-limited actuator, T' = (T_cmd - T) / tau "
        "(default 2 ms)", gt=0.0, le=1.0, optional=True)
    # A soft end-stop (simulation): beyond |sigma| = sigma_e a rubber stop pushes back,
    # T_e = -k_e (|sigma| - sigma_e) sign(sigma) - c_e sigma'
    end_stop: float | None = quantity("rad", "swing angle sigma_e where the soft end-stop "
                                      "engages", gt=0.0, lt=math.pi, key="end_stop_deg",
                                      scale=math.pi / 180.0, optional=True)
    end_stop_stiffness: float | None = quantity("N m/rad", "end-stop stiffness k_e (none: 0)",
                                                ge=0.0, le=STIFFNESS_MAX, optional=True)
    end_stop_damping: float | None = quantity("N m s/rad", "end-stop damping c_e (none: 0)",
                                              ge=0.0, le=DAMPING_MAX, optional=True)

    @property
    def angular_momentum(self) -> float:
        """I_g Omega (N m s), the stabiliser's figure of merit (paper section 2)."""
        return self.spin_inertia * self.spin_speed


@dataclass(frozen=True)
class Vehicle:
    """A single-track vehicle with optional rider upper body and gyroscope unit."""

    name: str
    description: str
    source: str
    gravity: float = quantity("m/s^2", "gravitational acceleration g", gt=0.0, lt=30.0)
    rear_frame: RigidBody = field(metadata=dict(doc="rear chassis (with the rider's lower body)"))
    front_frame: FrontFrame = field(metadata=dict(doc="front chassis"))
    rear_wheel: Wheel = field(metadata=dict(doc="rear wheel"))
    front_wheel: Wheel = field(metadata=dict(doc="front wheel"))
    rear_tyre: Tyre = field(metadata=dict(doc="rear tyre"))
    front_tyre: Tyre = field(metadata=dict(doc="front tyre"))
    steering: Steering = field(metadata=dict(doc="steering geometry"))
    aerodynamics: Aerodynamics = field(metadata=dict(doc="aerodynamic drag"))
    braking: Braking = field(metadata=dict(doc="braking split"))
    rider: Rider | None = field(default=None, metadata=dict(doc="rider upper body", optional=True))
    gyroscope: Gyroscope | None = field(default=None, metadata=dict(doc="gyroscope unit",
                                                                     optional=True))

    @property
    def total_mass(self) -> float:
        """The whole mass m (kg): frames, wheels, rider's upper body and gyroscope unit (the
        rider's lower body is in the rear frame's)."""
        parts = (self.rear_frame, self.front_frame, self.rear_wheel, self.front_wheel,
                 self.rider, self.gyroscope)
        return float(sum(part.mass for part in parts if part is not None))

    @property
    def configuration(self) -> tuple[str, ...]:
        """The structural key of the model: what changes its states, not its numbers."""
        rider = "no-rider" if self.rider is None else f"rider-{self.rider.lean}"
        if self.gyroscope is None:
            gyro = "no-gyroscope"
        else:
            gyro = f"gyroscope-{self.gyroscope.mounting}-{self.gyroscope.layout}"
        return (rider, gyro)
