"""The motorcycle with rider lean and gyroscopes, derived symbolically (paper sections 2-3).

Coordinates and speeds (Kane's method, ``multibody.py``):

    q  = (X, Y, psi, phi, delta[, theta][, sigma])
    nu = (u, v, omega_psi, omega_phi, omega_delta[, omega_theta][, omega_sigma])

(X, Y) is the rear contact point on the ground, (u, v) its velocity in the
yaw frame (the paper's u and v), psi yaw, phi roll, delta steer, theta rider
lean, sigma gyroscope swing.  Each tyre adds a transient slip state
(``tyres.py``).  The rear frame rolls on its toroidal tyre: its pose is yaw
then roll with no pitch, and the rear wheel centre sits at height
rho_r + (R_r - rho_r) cos(phi), so the rear contact is exact.  Like the paper
(no suspension) pitch and heave are not modelled: the normal loads are the
quasi-static pitch balance

    N_f = (m g b_G - h_G (X_r + X_f - F_D) - h_A F_D) / w,     N_r = m g - N_f,

and N_f acts at the front contact point (the rear vertical reaction is that of
the rear contact constraint).  Gravity acts at every centre of mass, so the
roll stiffness contains m g h - rho_r N_r - rho_f N_f as in a(3,7).

Wheels spin at u/R about their axles (in -y: forward rolling in SAE axes).
Gyroscope rotors spin at a prescribed Omega relative to their gimbals, about
the gimbal's -y (single, and rotor 1 of a twin) or +y (rotor 2 of a twin); the
gimbals swing by +sigma (and -sigma for rotor 2) about (sin alpha, 0, cos alpha)
of the rear frame.  The rider's upper body leans by theta about a rear-frame x
axis through a pivot rho_ur below its centre of mass.

Inputs w = (T_delta, T_sigma, T_theta, F_x): steer torque, swing torque (on the
swing coordinate, shared by a twin), rider lean torque, and the longitudinal
force, driving on the rear wheel, or braking with ``braking.front_fraction`` on
the front.  Longitudinal forces act on the tread along the tyres' forward axes, with
the drive or brake torque reacted by the wheel's carrier (``tyres.py``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca

from ..vehicle import geometry
from . import tyres
from .kinematics import E_X, E_Y, E_Z, axis_angle, rot_x, rot_z, vec3
from .multibody import Body, Multibody
from .parameters import SymbolicParameters

__all__ = ["Derivation", "derive", "INPUT_NAMES"]

INPUT_NAMES = ("steer_torque", "swing_torque", "lean_torque", "longitudinal_force")


@dataclass(frozen=True)
class Derivation:
    """The symbolic model of one configuration, as CasADi Functions of (x, w, p).

    ``residual(x, xdot, w, p)`` is the implicit form r = 0 whose Jacobians give the
    descriptor matrices; ``state_derivative(x, w, p)`` the explicit x' = f(x, w, p);
    ``outputs(x, w, p)`` named outputs (see ``OUTPUT_NAMES`` of the function).
    """

    configuration: tuple[str, ...]
    parameter_names: tuple[str, ...]
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    residual: ca.Function
    state_derivative: ca.Function
    outputs: ca.Function
    mass_matrix: ca.Function
    normal_loads: ca.Function


@functools.lru_cache(maxsize=None)
def derive(configuration: tuple[str, ...], parameter_names: tuple[str, ...]) -> Derivation:
    """Derive the model for a configuration (cached: derivation runs once per process).

    The sections run in a fixed order, each adding its bodies and loads to the
    ``Multibody``: that order fixes the CasADi graph, and with it every number downstream
    to the last bit (the study data a report compares byte for byte), so keep it.
    """
    structure = _Structure.of(configuration)
    P = SymbolicParameters(list(parameter_names))
    coords = _coordinates(structure)
    rear = _rear_frame(P, coords)
    front = _steering(P, coords, rear)
    masses, gyro_torque_terms = _bodies(P, structure, coords, rear, front)
    potential = _gravity(coords.system, P["gravity"])
    inputs = _inputs(P)
    drag, h_A = _aerodynamic_drag(P, coords, rear)
    N_r, N_f = _normal_loads(P, masses, inputs, drag, h_A)
    tyre = _tyres(P, coords, rear, front, inputs, N_r, N_f)
    potential = _joints(P, structure, coords, inputs, potential)
    eq = _equations(P, coords, tyre, inputs.w)
    outputs = _outputs(P, structure, coords, eq, inputs, tyre, drag, potential,
                       gyro_torque_terms)
    normal_fn = ca.Function("normal_loads", [eq.x, inputs.w, P.vector], [ca.vertcat(N_r, N_f)],
                            ["x", "w", "p"], ["N"])
    state_names = coords.names_q + coords.names_nu + ("rear_slip", "front_slip")
    return Derivation(configuration, tuple(parameter_names), state_names, INPUT_NAMES,
                      eq.residual, eq.state_derivative, outputs, eq.mass_matrix, normal_fn)


# -- the shared symbols ------------------------------------------------------------------------

@dataclass(frozen=True)
class _Structure:
    """What a configuration (rider_mode, gyro_mode) puts into the model."""

    has_rider: bool
    lean_free: bool     # theta is a coordinate
    has_gyro: bool
    swinging: bool      # sigma is a coordinate
    twin: bool

    @classmethod
    def of(cls, configuration: tuple[str, ...]) -> _Structure:
        rider_mode, gyro_mode = configuration
        return cls(has_rider=rider_mode != "no-rider", lean_free=rider_mode == "rider-free",
                   has_gyro=gyro_mode != "no-gyroscope",
                   swinging=gyro_mode.startswith("gyroscope-swinging"),
                   twin=gyro_mode.endswith("-twin"))


@dataclass(frozen=True)
class _Coordinates:
    """q, nu, the kinematic relation q' = K(q) nu, and the ``Multibody`` collecting the loads.

    ``theta`` (rider lean) and ``sigma`` (gyroscope swing) are 0 where they are not
    coordinates.
    """

    names_q: tuple[str, ...]
    names_nu: tuple[str, ...]
    q: ca.SX
    nu: ca.SX
    qdot: ca.SX
    iq: dict[str, int]
    inu: dict[str, int]
    theta: ca.SX | int
    sigma: ca.SX | int
    system: Multibody

    @property
    def X(self) -> ca.SX:
        return self.q[0]

    @property
    def Y(self) -> ca.SX:
        return self.q[1]

    @property
    def psi(self) -> ca.SX:
        return self.q[2]

    @property
    def phi(self) -> ca.SX:
        return self.q[3]

    @property
    def delta(self) -> ca.SX:
        return self.q[4]

    @property
    def u(self) -> ca.SX:
        return self.nu[0]


@dataclass(frozen=True)
class _RearFrame:
    """The rear frame: rotation ``R`` (yaw then roll), ``origin``, ``omega`` (ground axes).

    ``origin`` is the frame point at the rear contact when upright: (X, Y, 0) at phi = 0.
    """

    R: ca.SX
    origin: ca.SX
    omega: ca.SX

    def point(self, b, h) -> ca.SX:
        """The rear-frame point at (b, h) of the upright vehicle (b forward, h up)."""
        return self.origin + self.R @ vec3(b, 0, -h)


@dataclass(frozen=True)
class _FrontFrame:
    """The front frame: turned by delta (``R_steer``) about the steering axis of the rear frame.

    ``axis_point`` is where the steering axis meets the ground (upright, rear-frame axes).
    """

    rear: _RearFrame
    axis_point: ca.SX
    R_steer: ca.SX
    R: ca.SX
    omega: ca.SX

    def point(self, b, h) -> ca.SX:
        """The front-frame point at (b, h) of the upright vehicle (b forward, h up)."""
        rear, a = self.rear, self.axis_point
        return rear.origin + rear.R @ (a + self.R_steer @ (vec3(b, 0, -h) - a))


@dataclass(frozen=True)
class _Inputs:
    """w = (T_delta, T_sigma, T_theta, F_x), and F_x split into the tyres' X_r and X_f."""

    w: ca.SX
    T_delta: ca.SX
    T_sigma: ca.SX
    T_theta: ca.SX
    F_x: ca.SX
    X_r: ca.SX
    X_f: ca.SX


@dataclass(frozen=True)
class _Tyres:
    """Slip states s, the relaxations sigma s' = (...) with their lengths sigma, outputs."""

    s: ca.SX
    relaxations: list
    relaxation_lengths: list
    out: dict[str, dict]


@dataclass(frozen=True)
class _Equations:
    """x = (q, nu, s), the implicit and explicit Functions, and the MX symbols of the latter."""

    x: ca.SX
    residual: ca.Function
    mass_matrix: ca.Function
    state_derivative: ca.Function
    xm: ca.MX
    wm: ca.MX
    pm: ca.MX
    nudot_mx: ca.MX


# -- coordinates, speeds, kinematics -----------------------------------------------------------

def _coordinates(structure: _Structure) -> _Coordinates:
    """q = (X, Y, psi, phi, delta[, theta][, sigma]), nu = (u, v, omega_psi, ...) and q'."""
    names_q = ["X", "Y", "yaw", "roll", "steer"]
    names_nu = ["speed", "lateral_velocity", "yaw_rate", "roll_rate", "steer_rate"]
    if structure.lean_free:
        names_q.append("lean")
        names_nu.append("lean_rate")
    if structure.swinging:
        names_q.append("swing")
        names_nu.append("swing_rate")
    q = ca.SX.sym("q", len(names_q))
    nu = ca.SX.sym("nu", len(names_nu))
    iq = {n: i for i, n in enumerate(names_q)}
    inu = {n: i for i, n in enumerate(names_nu)}
    psi, u, v = q[2], nu[0], nu[1]
    # (X, Y)' is the yaw-frame velocity (u, v) in ground axes
    qdot = ca.vertcat(u * ca.cos(psi) - v * ca.sin(psi), u * ca.sin(psi) + v * ca.cos(psi),
                      nu[2:])
    return _Coordinates(tuple(names_q), tuple(names_nu), q, nu, qdot, iq, inu,
                        theta=q[iq["lean"]] if structure.lean_free else 0,
                        sigma=q[iq["swing"]] if structure.swinging else 0,
                        system=Multibody(q, qdot=qdot, nu=nu))


# -- rear frame pose: yaw, roll, rear tyre on the ground ---------------------------------------

def _rear_frame(P: SymbolicParameters, c: _Coordinates) -> _RearFrame:
    """Yaw psi then roll phi, no pitch; the rear tyre's crown (radius rho_r) on the ground."""
    R_rear = rot_z(c.psi) @ rot_x(c.phi)
    rho_r = P["rear_tyre.crown_radius"]
    origin = vec3(c.X, c.Y, 0) + rho_r * (R_rear @ E_Z - E_Z)
    omega_rear = c.nu[2] * E_Z + c.nu[3] * (rot_z(c.psi) @ E_X)
    return _RearFrame(R_rear, origin, omega_rear)


# -- steering: front frame rotates by delta about the steering axis ----------------------------

def _steering(P: SymbolicParameters, c: _Coordinates, rear: _RearFrame) -> _FrontFrame:
    """The steering axis (sin eps, 0, cos eps) at caster eps, through the ground-trail point."""
    eps, w_base = P["steering.caster"], P["steering.wheelbase"]
    R_f_radius = P["front_wheel.radius"]
    x_axis = geometry.steering_axis_ground_point(w_base, R_f_radius, eps, P["steering.fork_offset"])
    axis_point = vec3(x_axis, 0, 0)
    steer_axis = vec3(ca.sin(eps), 0, ca.cos(eps))
    R_steer = axis_angle(steer_axis, c.delta)
    R_front = rear.R @ R_steer
    omega_front = rear.omega + c.nu[4] * (rear.R @ steer_axis)
    return _FrontFrame(rear, axis_point, R_steer, R_front, omega_front)


# -- bodies ------------------------------------------------------------------------------------

def _bodies(P: SymbolicParameters, structure: _Structure, c: _Coordinates, rear: _RearFrame,
            front: _FrontFrame) -> tuple[list, list]:
    """Add the bodies: frames, wheels, rider upper body, gyroscope unit, in that order.

    Returns ``masses``, (m, b, h) of the bodies in the pitch balance, and the rotors'
    gyroscopic torques (paper eq. 3).
    """
    masses = []  # (mass, b, h) in the upright configuration, for the pitch balance
    _add_frames_and_wheels(P, c, rear, front, masses)
    if structure.has_rider:
        _add_rider(P, structure, c, rear, masses)
    gyro_torque_terms = []
    if structure.has_gyro:
        gyro_torque_terms = _add_gyroscope(P, structure, c, rear, masses)
    return masses, gyro_torque_terms


def _add_frame_body(system: Multibody, masses: list, frame, name, mass, b, h, inertia,
                    omega=None) -> None:
    """A body carried by ``frame`` with its centre of mass at (b, h) of the upright vehicle."""
    omega = frame.omega if omega is None else omega
    system.add_body(Body(name, mass, frame.point(b, h), frame.R, omega, inertia))
    masses.append((mass, b, h))


def _add_frames_and_wheels(P: SymbolicParameters, c: _Coordinates, rear: _RearFrame,
                           front: _FrontFrame, masses: list) -> None:
    """Rear and front frames, then the wheels spinning at u/R about their axles (in -y)."""
    system = c.system
    b_r, h_r = P.position("rear_frame.position")
    _add_frame_body(system, masses, rear, "rear_frame", P["rear_frame.mass"], b_r, h_r,
                    P.tensor("rear_frame.inertia"))
    b_f, h_f = P.position("front_frame.position")
    _add_frame_body(system, masses, front, "front_frame", P["front_frame.mass"], b_f, h_f,
                    P.tensor("front_frame.inertia"))

    R_r_radius, R_f_radius = P["rear_wheel.radius"], P["front_wheel.radius"]
    spin_r, spin_f = -c.u / R_r_radius, -c.u / R_f_radius
    for name, radius, b, frame, spin in (
            ("rear_wheel", R_r_radius, 0, rear, spin_r),
            ("front_wheel", R_f_radius, P["steering.wheelbase"], front, spin_f)):
        i_x, i_y = P[f"{name}.diametral_inertia"], P[f"{name}.spin_inertia"]
        _add_frame_body(system, masses, frame, name, P[f"{name}.mass"], b, radius,
                        ca.diag(vec3(i_x, i_y, i_x)), frame.omega + spin * (frame.R @ E_Y))


def _add_rider(P: SymbolicParameters, structure: _Structure, c: _Coordinates, rear: _RearFrame,
               masses: list) -> None:
    """The upper body, leaning by theta about a rear-frame x axis rho_ur below its CoM."""
    b_s, h_s = P.position("rider.position")
    rho_ur = P["rider.pivot_distance"]
    pivot = vec3(b_s, 0, -(h_s - rho_ur))
    R_lean = rot_x(c.theta)
    lean_rate = c.nu[c.inu["lean_rate"]] if structure.lean_free else 0
    com = rear.origin + rear.R @ (pivot + R_lean @ vec3(0, 0, -rho_ur))
    c.system.add_body(Body("rider", P["rider.mass"], com, rear.R @ R_lean,
                           rear.omega + lean_rate * (rear.R @ E_X), P.tensor("rider.inertia")))
    masses.append((P["rider.mass"], b_s, h_s))


def _add_gyroscope(P: SymbolicParameters, structure: _Structure, c: _Coordinates,
                   rear: _RearFrame, masses: list) -> list:
    """The unit's mass, then its rotors: gimbals swinging by +-sigma about (sin alpha, 0,
    cos alpha), rotors spinning at Omega about the gimbal's -y (rotor 2 of a twin: +y).

    Returns the rotors' gyroscopic torques G (paper eq. 3), in rear-frame axes.
    """
    system = c.system
    b_g, h_g = P.position("gyroscope.position")
    # The unit's mass is a point on the rear frame (rotor centres lie on the swing axis).
    _add_frame_body(system, masses, rear, "gyroscope_mass", P["gyroscope.mass"], b_g, h_g,
                    ca.SX.zeros(3, 3))
    alpha = P["gyroscope.swing_axis_angle"]
    swing_axis = vec3(ca.sin(alpha), 0, ca.cos(alpha))
    swing_rate = c.nu[c.inu["swing_rate"]] if structure.swinging else 0
    # (swing sense, spin sense along y)
    rotors = ((1, -1), (-1, 1)) if structure.twin else ((1, -1),)
    share = 1.0 / len(rotors)
    Omega = P["gyroscope.spin_speed"]
    I_g, I_d = share * P["gyroscope.spin_inertia"], share * P["gyroscope.diametral_inertia"]
    gyro_torque_terms = []
    for k, (swing_sense, spin_sense) in enumerate(rotors):
        R_gimbal = rear.R @ axis_angle(swing_axis, swing_sense * c.sigma)
        omega_gimbal = rear.omega + swing_sense * swing_rate * (rear.R @ swing_axis)
        spin_axis = spin_sense * (R_gimbal @ E_Y)
        omega_rotor = omega_gimbal + Omega * spin_axis
        system.add_body(Body(f"rotor_{k + 1}", 0, rear.point(b_g, h_g), R_gimbal, omega_rotor,
                             ca.diag(vec3(I_d, I_g, I_d)),
                             spin=(Omega, I_g, ca.dot(omega_gimbal, spin_axis))))
        # Paper eq. (3): G = omega x I Omega, summed over rotors, in rear-frame axes.
        gyro_torque_terms.append(rear.R.T @ ca.cross(omega_gimbal, I_g * Omega * spin_axis))
    return gyro_torque_terms


# -- gravity -----------------------------------------------------------------------------------

def _gravity(system: Multibody, g: ca.SX) -> ca.SX:
    """Weight m g (z down) at every centre of mass; returns the potential energy -sum m g z."""
    potential = ca.SX(0)
    for body in system.bodies:
        if isinstance(body.mass, (int, float)) and body.mass == 0:
            continue
        system.add_force(body.mass * g * E_Z, body.position)
        potential -= body.mass * g * body.position[2]
    return potential


# -- inputs ------------------------------------------------------------------------------------

def _inputs(P: SymbolicParameters) -> _Inputs:
    """w, with braking (F_x < 0) shared as X_f = front_fraction F_x and X_r = F_x - X_f."""
    w = ca.SX.sym("w", len(INPUT_NAMES))
    T_delta, T_sigma, T_theta, F_x = (w[i] for i in range(4))
    X_f = P["braking.front_fraction"] * ca.fmin(F_x, 0)
    X_r = F_x - X_f
    return _Inputs(w, T_delta, T_sigma, T_theta, F_x, X_r, X_f)


# -- aerodynamic drag at the centre of pressure ------------------------------------------------

def _aerodynamic_drag(P: SymbolicParameters, c: _Coordinates,
                      rear: _RearFrame) -> tuple[ca.SX, ca.SX]:
    """F_D = rho C_D A u |u| / 2 against the heading at (b_A, h_A); returns (F_D, h_A)."""
    u = c.u
    drag = 0.5 * P["aerodynamics.air_density"] * P["aerodynamics.drag_area"] * u * ca.fabs(u)
    b_A, h_A = P.position("aerodynamics.pressure_centre")
    c.system.add_force(-drag * (rot_z(c.psi) @ E_X), rear.point(b_A, h_A))
    return drag, h_A


# -- normal loads: quasi-static pitch balance about the rear contact ---------------------------

def _normal_loads(P: SymbolicParameters, masses: list, inputs: _Inputs, drag: ca.SX,
                  h_A: ca.SX) -> tuple[ca.SX, ca.SX]:
    """N_f = (m g b_G - h_G (X_r + X_f - F_D) - h_A F_D) / w and N_r = m g - N_f."""
    g, w_base = P["gravity"], P["steering.wheelbase"]
    m_total = sum(m for m, _, _ in masses)
    b_G = sum(m * b for m, b, _ in masses) / m_total
    h_G = sum(m * h for m, _, h in masses) / m_total
    N_f = (m_total * g * b_G - h_G * (inputs.X_r + inputs.X_f - drag) - h_A * drag) / w_base
    N_r = m_total * g - N_f
    return N_r, N_f


# -- tyres -------------------------------------------------------------------------------------

def _tyres(P: SymbolicParameters, c: _Coordinates, rear: _RearFrame, front: _FrontFrame,
           inputs: _Inputs, N_r: ca.SX, N_f: ca.SX) -> _Tyres:
    """The rear then the front tyre, each with its transient slip state s (``tyres.py``)."""
    s = ca.SX.sym("s", 2)
    wheel = {b.name: b for b in c.system.bodies}
    centre_r = rear.point(0, P["rear_wheel.radius"])
    centre_f = front.point(P["steering.wheelbase"], P["front_wheel.radius"])
    tyre_out = {}
    relaxations, relaxation_lengths = [], []
    for k, (name, centre, axle, N, X_long, omega_carrier) in enumerate((
            ("rear", centre_r, rear.R @ E_Y, N_r, inputs.X_r, rear.omega),
            ("front", centre_f, front.R @ E_Y, N_f, inputs.X_f, front.omega))):
        relaxation, length, tyre_out[name] = _tyre(
            P, c, name, s[k], centre, axle, N, X_long, wheel[f"{name}_wheel"].angular_velocity,
            omega_carrier)
        relaxations.append(relaxation)
        relaxation_lengths.append(length)
    return _Tyres(s, relaxations, relaxation_lengths, tyre_out)


def _tyre(P: SymbolicParameters, c: _Coordinates, name: str, s, centre, axle, N, X_long,
          omega_wheel, omega_carrier) -> tuple[ca.SX, ca.SX, dict]:
    """One tyre's forces and moments on the system; returns its slip relaxation sigma s',
    its relaxation length sigma, and its outputs."""
    system = c.system
    tp = f"{name}_tyre."
    radius = P[f"{name}_wheel.radius"]
    contact = tyres.contact_geometry(centre, axle, radius, P[tp + "crown_radius"])
    if name == "rear":
        contact.point = vec3(c.X, c.Y, 0)  # exact by construction; keeps the expression small
    # Slip is the tread's sliding velocity: the wheel's material point at the contact
    # (moving with the rigid wheel, a toroidal tread point has no lateral velocity from
    # roll about the crown); the relaxation runs at the wheel centre's forward speed.
    v_centre = system.velocity(centre)
    tread_velocity = v_centre + ca.cross(omega_wheel, contact.point - centre)
    V_x, V_sy = ca.dot(contact.forward, v_centre), ca.dot(contact.lateral, tread_velocity)
    C_l = P[tp + "cornering_stiffness"]
    shape = (C_l, P[tp + "peak_factor"], P[tp + "shape_factor"], P[tp + "curvature_factor"])
    Y_force = N * tyres.magic_formula(s, *shape)
    # the camber thrust at the present camber (the aligning moment's "slip_force" reading)
    Y_camber = N * tyres.magic_formula(P[tp + "camber_stiffness"] / C_l * contact.camber,
                                       *shape)
    if name == "front":
        system.add_force(-N * E_Z, contact.point)
    # Tangential tyre forces act on the tread too.  At the geometric contact point they
    # would do spurious work as that point moves over the tyre: across the crown as the
    # wheel cambers (losing the roll moment rho Y of a toroidal tyre) and round the rim as
    # a steered wheel rolls.  The drive or brake torque -X R on the wheel is reacted by
    # its carrier frame.
    system.add_force(X_long * contact.forward + Y_force * contact.lateral, contact.point,
                     velocity=tread_velocity)
    axle_torque = -X_long * radius * axle
    system.add_torque(axle_torque, omega_wheel)
    system.add_torque(-axle_torque, omega_carrier)
    M_z = tyres.yaw_moment(Y_force, Y_camber, N, contact.camber, C_l,
                           P[tp + "aligning_coefficient"], P[tp + "twisting_coefficient"],
                           P[tp + "aligning_from_slip"])
    system.add_torque(M_z * E_Z, omega_wheel)
    relaxation = tyres.relaxation(s, V_sy, V_x, contact.camber, C_l, P[tp + "camber_stiffness"])
    out = dict(lateral=Y_force, longitudinal=X_long, normal=N, slip=s,
               camber=contact.camber, contact=contact.point, V_sy=V_sy)
    return relaxation, P[tp + "relaxation_length"], out


# -- joints: steering damper, swing spring and damper, rider lean ------------------------------

def _joints(P: SymbolicParameters, structure: _Structure, c: _Coordinates, inputs: _Inputs,
            potential: ca.SX) -> ca.SX:
    """Joint torques on delta, theta and sigma; returns the potential with the springs added."""
    system, nu, inu, theta, sigma = c.system, c.nu, c.inu, c.theta, c.sigma
    system.add_joint_torque(inu["steer_rate"], inputs.T_delta - P["steering.damping"] * nu[4])
    if structure.lean_free:
        k_th, c_th = P["rider.lean_stiffness"], P["rider.lean_damping"]
        system.add_joint_torque(inu["lean_rate"], inputs.T_theta - c_th * nu[inu["lean_rate"]])
        system.add_joint_torque(inu["lean_rate"], -k_th * theta)
        potential += 0.5 * k_th * theta ** 2
    if structure.swinging:
        k_s, lam = P["gyroscope.swing_stiffness"], P["gyroscope.swing_spring_inverse_square"]
        torque, spring = _gimbal_torque(P, c, inputs)
        system.add_joint_torque(inu["swing_rate"], torque)
        system.add_joint_torque(inu["swing_rate"], spring)
        potential += k_s * (0.5 * sigma ** 2 + 0.25 * lam * sigma ** 4)
    return potential


def _gimbal_torque(P: SymbolicParameters, c: _Coordinates, inputs: _Inputs):
    """(the swing torque less the damper's, T_sigma - c_s sigma', and the spring's,
    -T_s = -k_s (1 + sigma^2 / sigma_0^2) sigma, paper section 4): the torques on the
    gimbal about its swing axis."""
    k_s, c_s = P["gyroscope.swing_stiffness"], P["gyroscope.swing_damping"]
    lam = P["gyroscope.swing_spring_inverse_square"]
    rate = c.nu[c.inu["swing_rate"]]
    return inputs.T_sigma - c_s * rate, -k_s * (1 + lam * c.sigma ** 2) * c.sigma


# -- equations ---------------------------------------------------------------------------------

def _equations(P: SymbolicParameters, c: _Coordinates, tyre: _Tyres, w: ca.SX) -> _Equations:
    """Kane's M(q) nu' = h with q' = K(q) nu and the slip relaxations: implicit and explicit."""
    q, nu, qdot = c.q, c.nu, c.qdot
    mass, forcing = c.system.mass_matrix_and_forcing()
    x = ca.vertcat(q, nu, tyre.s)
    nq, nnu = q.numel(), nu.numel()
    xdot = ca.SX.sym("xdot", x.numel())
    residual = ca.vertcat(xdot[:nq] - qdot,
                          mass @ xdot[nq:nq + nnu] - forcing,
                          ca.vertcat(*tyre.relaxation_lengths) * xdot[nq + nnu:]
                          - ca.vertcat(*tyre.relaxations))
    p = P.vector

    residual_fn = ca.Function("residual", [x, xdot, w, p], [residual],
                              ["x", "xdot", "w", "p"], ["r"])
    mass_fn = ca.Function("mass_matrix", [x, p], [mass], ["x", "p"], ["M"])
    forcing_fn = ca.Function("forcing", [x, w, p], [forcing], ["x", "w", "p"], ["h"])

    # Explicit form through a numeric linear solve of M nu' = h (M is 5x5 to 7x7, dense).
    xm, wm, pm = ca.MX.sym("x", x.numel()), ca.MX.sym("w", w.numel()), ca.MX.sym("p", p.numel())
    slip_rates = ca.vertcat(*tyre.relaxations) / ca.vertcat(*tyre.relaxation_lengths)
    kin_fn = ca.Function("kinematics", [x, w, p], [qdot, slip_rates])
    kin_mx, slip_mx = kin_fn(xm, wm, pm)
    nudot_mx = ca.solve(mass_fn(xm, pm), forcing_fn(xm, wm, pm), "symbolicqr")
    xdot_mx = ca.vertcat(kin_mx, nudot_mx, slip_mx)
    state_derivative = ca.Function("state_derivative", [xm, wm, pm], [xdot_mx],
                                   ["x", "w", "p"], ["xdot"])
    return _Equations(x, residual_fn, mass_fn, state_derivative, xm, wm, pm, nudot_mx)


# -- outputs -----------------------------------------------------------------------------------

def _outputs(P: SymbolicParameters, structure: _Structure, c: _Coordinates, eq: _Equations,
             inputs: _Inputs, tyre: _Tyres, drag: ca.SX, potential: ca.SX,
             gyro_torque_terms: list) -> ca.Function:
    """Named outputs of (x, w, p): tyre forces, normal loads, gyroscopic torque, energies."""
    # Outputs.  Energy rates need nu', so the SX outputs take it as an argument and the MX
    # wrapper supplies the solved value.
    system = c.system
    nudot = system.nudot
    kinetic = system.kinetic_energy()
    gyro = sum(gyro_torque_terms, ca.SX.zeros(3)) if gyro_torque_terms else ca.SX.zeros(3)
    nonconservative, motor, swing_power = _power_balance(P, structure, c, inputs)
    rear, front = tyre.out["rear"], tyre.out["front"]
    out = dict(
        lateral_force=ca.vertcat(rear["lateral"], front["lateral"]),
        longitudinal_force=ca.vertcat(inputs.X_r, inputs.X_f),
        normal_load=ca.vertcat(rear["normal"], front["normal"]),
        camber=ca.vertcat(rear["camber"], front["camber"]),
        lateral_slip_velocity=ca.vertcat(rear["V_sy"], front["V_sy"]),
        front_contact=front["contact"],
        gyroscopic_torque=gyro,
        drag=drag,
        kinetic_energy=kinetic,
        potential_energy=potential,
        nonconservative_power=nonconservative,
        motor_power=motor,
        total_power=nonconservative + motor,
        swing_power=swing_power,
        # the torque on the gimbal: the actuator's, the spring's and the damper's
        gimbal_torque=sum(_gimbal_torque(P, c, inputs)) if structure.swinging else ca.SX(0),
        energy_rate=system.time_derivative(kinetic) + system.time_derivative(potential),
    )
    out_names = list(out)
    outputs_sx = ca.Function("outputs_sx", [eq.x, inputs.w, P.vector, nudot],
                             [out[n] for n in out_names])
    return ca.Function("outputs", [eq.xm, eq.wm, eq.pm],
                       outputs_sx(eq.xm, eq.wm, eq.pm, eq.nudot_mx), ["x", "w", "p"], out_names)


def _power_balance(P: SymbolicParameters, structure: _Structure, c: _Coordinates,
                   inputs: _Inputs) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(non-conservative, motor, swing) power: the loads' power less that of gravity and the
    joint springs, the rotor motors' power, and the swing torque's power."""
    system, nu, inu, theta, sigma = c.system, c.nu, c.inu, c.theta, c.sigma
    g = P["gravity"]
    conservative_joint_power = ca.SX(0)
    if structure.lean_free:
        conservative_joint_power += -P["rider.lean_stiffness"] * theta * nu[inu["lean_rate"]]
    if structure.swinging:
        conservative_joint_power += (-P["gyroscope.swing_stiffness"]
                                     * (1 + P["gyroscope.swing_spring_inverse_square"] * sigma ** 2)
                                     * sigma * nu[inu["swing_rate"]])
    gravity_power = ca.SX(0)
    for body in system.bodies:
        if not (isinstance(body.mass, (int, float)) and body.mass == 0):
            gravity_power += body.mass * g * system.velocity(body.position)[2]
    nonconservative = system.load_power() - gravity_power - conservative_joint_power
    motor = system.motor_power()
    swing_power = inputs.T_sigma * nu[inu["swing_rate"]] if structure.swinging else ca.SX(0)
    return nonconservative, motor, swing_power
