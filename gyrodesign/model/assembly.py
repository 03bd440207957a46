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
    """Derive the model for a configuration (cached: derivation runs once per process)."""
    rider_mode, gyro_mode = configuration
    has_rider = rider_mode != "no-rider"
    lean_free = rider_mode == "rider-free"
    has_gyro = gyro_mode != "no-gyroscope"
    swinging = gyro_mode.startswith("gyroscope-swinging")
    twin = gyro_mode.endswith("-twin")

    P = SymbolicParameters(list(parameter_names))
    g = P["gravity"]

    # -- coordinates, speeds, kinematics -----------------------------------------------------
    names_q = ["X", "Y", "yaw", "roll", "steer"]
    names_nu = ["speed", "lateral_velocity", "yaw_rate", "roll_rate", "steer_rate"]
    if lean_free:
        names_q.append("lean")
        names_nu.append("lean_rate")
    if swinging:
        names_q.append("swing")
        names_nu.append("swing_rate")
    q = ca.SX.sym("q", len(names_q))
    nu = ca.SX.sym("nu", len(names_nu))
    iq = {n: i for i, n in enumerate(names_q)}
    inu = {n: i for i, n in enumerate(names_nu)}
    X, Y, psi, phi, delta = (q[i] for i in range(5))
    u, v = nu[0], nu[1]
    qdot = ca.vertcat(u * ca.cos(psi) - v * ca.sin(psi), u * ca.sin(psi) + v * ca.cos(psi),
                      nu[2:])
    theta = q[iq["lean"]] if lean_free else 0
    sigma = q[iq["swing"]] if swinging else 0
    system = Multibody(q, qdot=qdot, nu=nu)

    # -- rear frame pose: yaw, roll, rear tyre on the ground ---------------------------------
    R_rear = rot_z(psi) @ rot_x(phi)
    rho_r = P["rear_tyre.crown_radius"]
    origin = vec3(X, Y, 0) + rho_r * (R_rear @ E_Z - E_Z)

    def rear_point(b, h):
        return origin + R_rear @ vec3(b, 0, -h)

    omega_rear = nu[2] * E_Z + nu[3] * (rot_z(psi) @ E_X)

    # -- steering: front frame rotates by delta about the steering axis ----------------------
    eps, w_base = P["steering.caster"], P["steering.wheelbase"]
    R_f_radius, R_r_radius = P["front_wheel.radius"], P["rear_wheel.radius"]
    x_axis = geometry.steering_axis_ground_point(w_base, R_f_radius, eps, P["steering.fork_offset"])
    axis_point = vec3(x_axis, 0, 0)
    steer_axis = vec3(ca.sin(eps), 0, ca.cos(eps))
    R_steer = axis_angle(steer_axis, delta)
    R_front = R_rear @ R_steer

    def front_point(b, h):
        return origin + R_rear @ (axis_point + R_steer @ (vec3(b, 0, -h) - axis_point))

    omega_front = omega_rear + nu[4] * (R_rear @ steer_axis)

    # -- bodies -------------------------------------------------------------------------------
    masses = []  # (mass, b, h) in the upright configuration, for the pitch balance

    def add_frame_body(name, mass, b, h, inertia, rotation, omega, point):
        system.add_body(Body(name, mass, point(b, h), rotation, omega, inertia))
        masses.append((mass, b, h))

    b_r, h_r = P.position("rear_frame.position")
    add_frame_body("rear_frame", P["rear_frame.mass"], b_r, h_r, P.tensor("rear_frame.inertia"),
                   R_rear, omega_rear, rear_point)
    b_f, h_f = P.position("front_frame.position")
    add_frame_body("front_frame", P["front_frame.mass"], b_f, h_f,
                   P.tensor("front_frame.inertia"), R_front, omega_front, front_point)

    spin_r, spin_f = -u / R_r_radius, -u / R_f_radius
    for name, radius, b, rotation, omega, spin, point in (
            ("rear_wheel", R_r_radius, 0, R_rear, omega_rear, spin_r, rear_point),
            ("front_wheel", R_f_radius, w_base, R_front, omega_front, spin_f, front_point)):
        i_x, i_y = P[f"{name}.diametral_inertia"], P[f"{name}.spin_inertia"]
        add_frame_body(name, P[f"{name}.mass"], b, radius, ca.diag(vec3(i_x, i_y, i_x)),
                       rotation, omega + spin * (rotation @ E_Y), point)

    if has_rider:
        b_s, h_s = P.position("rider.position")
        rho_ur = P["rider.pivot_distance"]
        pivot = vec3(b_s, 0, -(h_s - rho_ur))
        R_lean = rot_x(theta)
        lean_rate = nu[inu["lean_rate"]] if lean_free else 0
        com = origin + R_rear @ (pivot + R_lean @ vec3(0, 0, -rho_ur))
        system.add_body(Body("rider", P["rider.mass"], com, R_rear @ R_lean,
                             omega_rear + lean_rate * (R_rear @ E_X), P.tensor("rider.inertia")))
        masses.append((P["rider.mass"], b_s, h_s))

    gyro_torque_terms = []
    if has_gyro:
        b_g, h_g = P.position("gyroscope.position")
        # The unit's mass is a point on the rear frame (rotor centres lie on the swing axis).
        add_frame_body("gyroscope_mass", P["gyroscope.mass"], b_g, h_g, ca.SX.zeros(3, 3),
                       R_rear, omega_rear, rear_point)
        alpha = P["gyroscope.swing_axis_angle"]
        swing_axis = vec3(ca.sin(alpha), 0, ca.cos(alpha))
        swing_rate = nu[inu["swing_rate"]] if swinging else 0
        rotors = ((1, -1), (-1, 1)) if twin else ((1, -1),)  # (swing sense, spin sense along y)
        share = 1.0 / len(rotors)
        Omega = P["gyroscope.spin_speed"]
        I_g, I_d = share * P["gyroscope.spin_inertia"], share * P["gyroscope.diametral_inertia"]
        for k, (swing_sense, spin_sense) in enumerate(rotors):
            R_gimbal = R_rear @ axis_angle(swing_axis, swing_sense * sigma)
            omega_gimbal = omega_rear + swing_sense * swing_rate * (R_rear @ swing_axis)
            spin_axis = spin_sense * (R_gimbal @ E_Y)
            omega_rotor = omega_gimbal + Omega * spin_axis
            system.add_body(Body(f"rotor_{k + 1}", 0, rear_point(b_g, h_g), R_gimbal, omega_rotor,
                                 ca.diag(vec3(I_d, I_g, I_d)),
                                 spin=(Omega, I_g, ca.dot(omega_gimbal, spin_axis))))
            # Paper eq. (3): G = omega x I Omega, summed over rotors, in rear-frame axes.
            gyro_torque_terms.append(R_rear.T @ ca.cross(omega_gimbal, I_g * Omega * spin_axis))

    # -- gravity -----------------------------------------------------------------------------
    potential = ca.SX(0)
    for body in system.bodies:
        if isinstance(body.mass, (int, float)) and body.mass == 0:
            continue
        system.add_force(body.mass * g * E_Z, body.position)
        potential -= body.mass * g * body.position[2]

    # -- inputs --------------------------------------------------------------------------------
    w = ca.SX.sym("w", len(INPUT_NAMES))
    T_delta, T_sigma, T_theta, F_x = (w[i] for i in range(4))
    X_f = P["braking.front_fraction"] * ca.fmin(F_x, 0)
    X_r = F_x - X_f

    # -- aerodynamic drag at the centre of pressure ------------------------------------------
    drag = 0.5 * P["aerodynamics.air_density"] * P["aerodynamics.drag_area"] * u * ca.fabs(u)
    b_A, h_A = P.position("aerodynamics.pressure_centre")
    system.add_force(-drag * (rot_z(psi) @ E_X), rear_point(b_A, h_A))

    # -- normal loads: quasi-static pitch balance about the rear contact ----------------------
    m_total = sum(m for m, _, _ in masses)
    b_G = sum(m * b for m, b, _ in masses) / m_total
    h_G = sum(m * h for m, _, h in masses) / m_total
    N_f = (m_total * g * b_G - h_G * (X_r + X_f - drag) - h_A * drag) / w_base
    N_r = m_total * g - N_f

    # -- tyres ---------------------------------------------------------------------------------
    s = ca.SX.sym("s", 2)
    wheel = {b.name: b for b in system.bodies}
    centre_r = rear_point(0, R_r_radius)
    centre_f = front_point(w_base, R_f_radius)
    tyre_out = {}
    relaxations, relaxation_lengths = [], []
    for k, (name, centre, axle, N, X_long, omega_carrier) in enumerate((
            ("rear", centre_r, R_rear @ E_Y, N_r, X_r, omega_rear),
            ("front", centre_f, R_front @ E_Y, N_f, X_f, omega_front))):
        tp = f"{name}_tyre."
        radius = P[f"{name}_wheel.radius"]
        contact = tyres.contact_geometry(centre, axle, radius, P[tp + "crown_radius"])
        if name == "rear":
            contact.point = vec3(X, Y, 0)  # exact by construction; keeps the expression small
        # Slip is the tread's sliding velocity: the wheel's material point at the contact
        # (moving with the rigid wheel, a toroidal tread point has no lateral velocity from
        # roll about the crown); the relaxation runs at the wheel centre's forward speed.
        omega_wheel = wheel[f"{name}_wheel"].angular_velocity
        v_centre = system.velocity(centre)
        tread_velocity = v_centre + ca.cross(omega_wheel, contact.point - centre)
        V_x, V_sy = ca.dot(contact.forward, v_centre), ca.dot(contact.lateral, tread_velocity)
        C_l = P[tp + "cornering_stiffness"]
        shape = (C_l, P[tp + "peak_factor"], P[tp + "shape_factor"], P[tp + "curvature_factor"])
        Y_force = N * tyres.magic_formula(s[k], *shape)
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
        relaxations.append(tyres.relaxation(s[k], V_sy, V_x, contact.camber, C_l,
                                            P[tp + "camber_stiffness"]))
        relaxation_lengths.append(P[tp + "relaxation_length"])
        tyre_out[name] = dict(lateral=Y_force, longitudinal=X_long, normal=N, slip=s[k],
                              camber=contact.camber, contact=contact.point, V_sy=V_sy)

    # -- joints: steering damper, swing spring and damper, rider lean ------------------------
    system.add_joint_torque(inu["steer_rate"], T_delta - P["steering.damping"] * nu[4])
    if lean_free:
        k_th, c_th = P["rider.lean_stiffness"], P["rider.lean_damping"]
        system.add_joint_torque(inu["lean_rate"], T_theta - c_th * nu[inu["lean_rate"]])
        system.add_joint_torque(inu["lean_rate"], -k_th * theta)
        potential += 0.5 * k_th * theta ** 2
    if swinging:
        k_s, c_s = P["gyroscope.swing_stiffness"], P["gyroscope.swing_damping"]
        lam = P["gyroscope.swing_spring_inverse_square"]
        system.add_joint_torque(inu["swing_rate"], T_sigma - c_s * nu[inu["swing_rate"]])
        # T_s = k_s (1 + sigma^2 / sigma_0^2) sigma (paper section 4)
        system.add_joint_torque(inu["swing_rate"], -k_s * (1 + lam * sigma ** 2) * sigma)
        potential += k_s * (0.5 * sigma ** 2 + 0.25 * lam * sigma ** 4)

    # -- equations -----------------------------------------------------------------------------
    mass, forcing = system.mass_matrix_and_forcing()
    x = ca.vertcat(q, nu, s)
    nq, nnu = q.numel(), nu.numel()
    xdot = ca.SX.sym("xdot", x.numel())
    residual = ca.vertcat(xdot[:nq] - qdot,
                          mass @ xdot[nq:nq + nnu] - forcing,
                          ca.vertcat(*relaxation_lengths) * xdot[nq + nnu:]
                          - ca.vertcat(*relaxations))
    p = P.vector
    state_names = tuple(names_q + names_nu + ["rear_slip", "front_slip"])

    residual_fn = ca.Function("residual", [x, xdot, w, p], [residual],
                              ["x", "xdot", "w", "p"], ["r"])
    mass_fn = ca.Function("mass_matrix", [x, p], [mass], ["x", "p"], ["M"])
    forcing_fn = ca.Function("forcing", [x, w, p], [forcing], ["x", "w", "p"], ["h"])

    # Explicit form through a numeric linear solve of M nu' = h (M is 5x5 to 7x7, dense).
    xm, wm, pm = ca.MX.sym("x", x.numel()), ca.MX.sym("w", w.numel()), ca.MX.sym("p", p.numel())
    slip_rates = ca.vertcat(*relaxations) / ca.vertcat(*relaxation_lengths)
    kin_fn = ca.Function("kinematics", [x, w, p], [qdot, slip_rates])
    kin_mx, slip_mx = kin_fn(xm, wm, pm)
    nudot_mx = ca.solve(mass_fn(xm, pm), forcing_fn(xm, wm, pm), "symbolicqr")
    xdot_mx = ca.vertcat(kin_mx, nudot_mx, slip_mx)
    state_derivative = ca.Function("state_derivative", [xm, wm, pm], [xdot_mx],
                                   ["x", "w", "p"], ["xdot"])

    # Outputs.  Energy rates need nu', so the SX outputs take it as an argument and the MX
    # wrapper supplies the solved value.
    nudot = system.nudot
    kinetic = system.kinetic_energy()
    gyro = sum(gyro_torque_terms, ca.SX.zeros(3)) if gyro_torque_terms else ca.SX.zeros(3)
    conservative_joint_power = ca.SX(0)
    if lean_free:
        conservative_joint_power += -P["rider.lean_stiffness"] * theta * nu[inu["lean_rate"]]
    if swinging:
        conservative_joint_power += (-P["gyroscope.swing_stiffness"]
                                     * (1 + P["gyroscope.swing_spring_inverse_square"] * sigma ** 2)
                                     * sigma * nu[inu["swing_rate"]])
    gravity_power = ca.SX(0)
    for body in system.bodies:
        if not (isinstance(body.mass, (int, float)) and body.mass == 0):
            gravity_power += body.mass * g * system.velocity(body.position)[2]
    nonconservative = system.load_power() - gravity_power - conservative_joint_power
    motor = system.motor_power()
    swing_power = T_sigma * nu[inu["swing_rate"]] if swinging else ca.SX(0)
    out = dict(
        lateral_force=ca.vertcat(tyre_out["rear"]["lateral"], tyre_out["front"]["lateral"]),
        longitudinal_force=ca.vertcat(X_r, X_f),
        normal_load=ca.vertcat(N_r, N_f),
        camber=ca.vertcat(tyre_out["rear"]["camber"], tyre_out["front"]["camber"]),
        lateral_slip_velocity=ca.vertcat(tyre_out["rear"]["V_sy"], tyre_out["front"]["V_sy"]),
        front_contact=tyre_out["front"]["contact"],
        gyroscopic_torque=gyro,
        drag=drag,
        kinetic_energy=kinetic,
        potential_energy=potential,
        nonconservative_power=nonconservative,
        motor_power=motor,
        total_power=nonconservative + motor,
        swing_power=swing_power,
        energy_rate=system.time_derivative(kinetic) + system.time_derivative(potential),
    )
    out_names = list(out)
    outputs_sx = ca.Function("outputs_sx", [x, w, p, nudot], [out[n] for n in out_names])
    outputs = ca.Function("outputs", [xm, wm, pm], outputs_sx(xm, wm, pm, nudot_mx),
                          ["x", "w", "p"], out_names)
    normal_fn = ca.Function("normal_loads", [x, w, p], [ca.vertcat(N_r, N_f)],
                            ["x", "w", "p"], ["N"])
    return Derivation(configuration, tuple(parameter_names), state_names, INPUT_NAMES,
                      residual_fn, state_derivative, outputs, mass_fn, normal_fn)
