"""Kane's method on CasADi SX: rigid bodies and loads to equations of motion.

The system has generalised coordinates q and generalised speeds nu with the
kinematic relation q' = K(q) nu.  For every body the centre-of-mass position
r(q), its rotation matrix and angular velocity omega(q, nu) (ground axes) are
given; omega may contain a prescribed term that no generalised speed multiplies
(a rotor spinning at constant Omega relative to its gimbal, paper section 2).

Kane's equations F_r + F*_r = 0 (Kane & Levinson, *Dynamics: Theory and
Applications*, 1985) with

    F*_r = -sum_b [ m a . dv/dnu_r + (I alpha + omega x I omega) . domega/dnu_r ]
    F_r  =  sum_loads [ F . dv_P/dnu_r + T . domega/dnu_r ]  +  joint torques

are linear in nu' and give M(q) nu' = h(q, nu, w); M is symmetric positive
definite.  Partial velocities come from exact symbolic Jacobians, so the
equations conserve energy to round-off: the kinetic-energy theorem
dT/dt = sum_r nu_r F_r + P_motor holds, where P_motor is the power of the
motors that keep the prescribed spins (see ``motor_power``).  That identity is
the check of the derivation in ``tests/model/test_energy.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

__all__ = ["Body", "Multibody"]


@dataclass
class Body:
    """A rigid body: mass at ``position``, ``inertia`` about the CoM in body axes."""

    name: str
    mass: ca.SX
    position: ca.SX
    rotation: ca.SX
    angular_velocity: ca.SX
    inertia: ca.SX
    # Prescribed spin relative to the carrier, as (rate Omega, axial inertia, axis expression
    # of the carrier's angular velocity component).  Used only for the motor power.
    spin: tuple | None = None


@dataclass
class Multibody:
    """Collects bodies and loads for coordinates ``q`` and generalised speeds ``nu``.

    ``qdot`` is q' expressed in (q, nu).  Loads are added as forces at points
    (with the point's position, from which its velocity follows), torques on
    bodies, and generalised forces on joint speeds.
    """

    q: ca.SX
    nu: ca.SX
    qdot: ca.SX
    bodies: list[Body] = field(default_factory=list)
    _generalised: list = field(default_factory=list)
    _power: list = field(default_factory=list)

    def __post_init__(self):
        self.nudot = ca.SX.sym("nudot", self.nu.numel())

    # -- kinematics -----------------------------------------------------------------------------
    def velocity(self, position: ca.SX) -> ca.SX:
        """Velocity of a point whose position is a function of q."""
        return ca.jacobian(position, self.q) @ self.qdot

    def time_derivative(self, expr: ca.SX) -> ca.SX:
        """d/dt of an expression in (q, nu), with nu' the symbol ``nudot``."""
        return ca.jacobian(expr, self.q) @ self.qdot + ca.jacobian(expr, self.nu) @ self.nudot

    # -- loads ----------------------------------------------------------------------------------
    def add_body(self, body: Body) -> Body:
        self.bodies.append(body)
        return body

    def add_force(self, force: ca.SX, position: ca.SX, velocity: ca.SX | None = None) -> None:
        """A force (ground axes) applied at the point ``position(q)``.

        ``velocity`` is that of the material point the force acts on, where it differs from
        the rate of change of ``position`` (a contact point moving over a rolling body).
        """
        v = self.velocity(position) if velocity is None else velocity
        self._generalised.append(ca.jacobian(v, self.nu).T @ force)
        self._power.append(ca.dot(force, v))

    def add_torque(self, torque: ca.SX, angular_velocity: ca.SX) -> None:
        """A torque (ground axes) on a body with the given angular velocity."""
        self._generalised.append(ca.jacobian(angular_velocity, self.nu).T @ torque)
        self._power.append(ca.dot(torque, angular_velocity))

    def add_joint_torque(self, index: int, torque: ca.SX) -> None:
        """A torque acting on the joint whose relative rate is nu[index]."""
        q = ca.SX.zeros(self.nu.numel())
        q[index] = torque
        self._generalised.append(q)
        self._power.append(torque * self.nu[index])

    # -- equations ------------------------------------------------------------------------------
    def generalised_active_forces(self) -> ca.SX:
        total = ca.SX.zeros(self.nu.numel())
        for g in self._generalised:
            total += g
        return total

    def generalised_inertia_forces(self) -> ca.SX:
        total = ca.SX.zeros(self.nu.numel())
        for b in self.bodies:
            omega = b.angular_velocity
            inertia = b.rotation @ b.inertia @ b.rotation.T
            alpha = self.time_derivative(omega)
            euler = inertia @ alpha + ca.cross(omega, inertia @ omega)
            total -= ca.jacobian(omega, self.nu).T @ euler
            if not _is_zero(b.mass):
                v = self.velocity(b.position)
                a = self.time_derivative(v)
                total -= b.mass * (ca.jacobian(v, self.nu).T @ a)
        return total

    def mass_matrix_and_forcing(self) -> tuple[ca.SX, ca.SX]:
        """M(q) and h(q, nu, w) with M nu' = h."""
        residual = self.generalised_active_forces() + self.generalised_inertia_forces()
        mass = -ca.jacobian(residual, self.nudot)
        forcing = ca.substitute(residual, self.nudot, ca.SX.zeros(self.nudot.numel()))
        return ca.simplify(mass), forcing

    def kinetic_energy(self) -> ca.SX:
        total = ca.SX(0)
        for b in self.bodies:
            omega = b.angular_velocity
            inertia = b.rotation @ b.inertia @ b.rotation.T
            total += 0.5 * ca.dot(omega, inertia @ omega)
            if not _is_zero(b.mass):
                v = self.velocity(b.position)
                total += 0.5 * b.mass * ca.dot(v, v)
        return total

    def load_power(self) -> ca.SX:
        """Power of every load added (forces, torques, joint torques)."""
        total = ca.SX(0)
        for p in self._power:
            total += p
        return total

    def motor_power(self) -> ca.SX:
        """Power of the motors holding each prescribed spin: Omega I_g d/dt(omega_carrier . s).

        For an axisymmetric rotor the axial Euler equation is
        I_g d/dt(omega_carrier . s + Omega) = M_motor, so with Omega constant the motor
        delivers M_motor Omega = Omega I_g d/dt(omega_carrier . s).  Depends on nudot.
        """
        total = ca.SX(0)
        for b in self.bodies:
            if b.spin is not None:
                rate, axial_inertia, carrier_axial_rate = b.spin
                total += rate * axial_inertia * self.time_derivative(carrier_axial_rate)
        return total


def _is_zero(x) -> bool:
    return isinstance(x, (int, float)) and x == 0
