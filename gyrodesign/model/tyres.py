"""Toroidal tyres: contact geometry, magic-formula lateral force, relaxation (paper sec. 3, ref. [38]).

Contact geometry.  A toroidal tyre is the surface swept by a circle of radius rho
(the crown radius) whose centre runs on a circle of radius R - rho in the wheel
plane.  With the axle direction n, the point of the centre circle nearest the
ground lies along d = unit(z - (z.n) n) from the wheel centre C, and the contact
point is P = C + (R - rho) d + rho z: when the wheel cambers by gamma the
contact point moves across the crown by rho sin(gamma).  rho = 0 is a knife edge.

Tyre axes: t = unit(n x z) (forward along the ground) and l = z x t (lateral, in
the ground plane).  The tangential forces act on the tread, the wheel's material
point at P, and the lateral slip velocity V_sy = l.V_tread is that point's sliding
velocity; the relaxation runs at the wheel centre's forward speed V_x.  The normal
load acts at the geometric point P (for a normal force the two coincide).  With
this choice the linear model has the paper's zero pattern in the paper's
coordinates (``model/linearise.py``).

Lateral force with relaxation, well defined at zero speed.  The state is a
transient equivalent slip s (camber folded in through k = C_phi / C_lambda):

    sigma ds/dt = -V_sy + |V_x| (k gamma - s),       Y = N MF(s),
    MF(s) = D sin(C atan(B s - E (B s - atan(B s)))),  B = C_lambda / (C D).

Nothing divides by the speed: at standstill the tyre is a lateral spring of
stiffness N C_lambda / sigma.  Linearised, Y = N C_lambda s gives exactly the
paper's relaxation rows sigma Y' = -N C_lambda V_sy + u N C_phi gamma - u Y
(a(5,1), a(5,5), a(5,7) and a(6,*)).

Moments about the ground normal: an aligning moment with pneumatic trail t_p = C_a /
C_lambda (C_a the load-normalised aligning stiffness), and the twisting moment C_t N gamma
of a cambered tyre (Table 1's C_t, in the yaw rows of A).  The paper does not say what the
trail acts on, and the two readings differ where it matters (capsize):

- ``total_force`` (the default, our first reading): -t_p Y, the whole relaxed lateral
  force, camber thrust included.  The paper's printed a(2,5), a(2,6), a(4,6) are lever arms
  of the relaxed forces, which reads so; but then the camber thrust has a trail too, and
  the net camber yaw moment (C_t - t_p C_phi) N gamma is negative on both tyres of Table 1:
  a leaning tyre steers out of the lean.
- ``slip_force``: -t_p (Y - Y_gamma), Y_gamma = N MF(k gamma) the camber thrust at the
  present camber, so the trail acts on the slip-generated part of the relaxed force and a
  camber acts through C_t alone (steady state: C_t N gamma).  That is the split of the Magic
  Formula tyre model, where the pneumatic trail multiplies the side force of slip and camber
  adds a residual moment of its own (Pacejka, "Tire and Vehicle Dynamics"); the camber
  thrust's share is removed unrelaxed (relaxing it apart needs one more state per tyre, for
  a lag of sigma / u).  Linearised, the yaw rows gain t_p C_phi N gamma.

With zero camber stiffness the two coincide.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .kinematics import E_Z, unit

__all__ = ["ContactGeometry", "contact_geometry", "magic_formula", "relaxation", "yaw_moment"]


@dataclass
class ContactGeometry:
    """Contact point and tyre axes of a wheel (ground axes)."""

    point: ca.SX
    forward: ca.SX
    lateral: ca.SX
    camber: ca.SX


def contact_geometry(centre, axle, radius, crown_radius) -> ContactGeometry:
    """Contact point P, tyre axes and camber of a toroidal wheel on flat ground z = 0."""
    down_in_plane = unit(E_Z - ca.dot(E_Z, axle) * axle)
    point = centre + (radius - crown_radius) * down_in_plane + crown_radius * E_Z
    forward = unit(ca.cross(axle, E_Z))
    lateral = ca.cross(E_Z, forward)
    camber = ca.asin(ca.dot(axle, E_Z))
    return ContactGeometry(point, forward, lateral, camber)


def magic_formula(slip, cornering_stiffness, peak, shape, curvature):
    """Normalised lateral force Y/N of the (transient, equivalent) slip; slope C_lambda at 0."""
    stiffness_factor = cornering_stiffness / (shape * peak)
    bs = stiffness_factor * slip
    return peak * ca.sin(shape * ca.atan(bs - curvature * (bs - ca.atan(bs))))


def relaxation(slip, lateral_velocity, forward_velocity, camber, cornering_stiffness,
               camber_stiffness):
    """sigma ds/dt of the transient equivalent slip (first-order relaxation, no division by speed)."""
    speed = ca.fabs(forward_velocity)
    camber_slip = camber_stiffness / cornering_stiffness * camber
    return -lateral_velocity + speed * (camber_slip - slip)


def yaw_moment(lateral_force, camber_force, normal_load, camber, cornering_stiffness, aligning,
               twisting, from_slip):
    """Tyre moment about the ground normal (z down): aligning plus twisting.  The trail acts
    on the lateral force less ``from_slip`` (0 or 1: the reading, module doc) times the camber
    thrust ``camber_force``."""
    trail = aligning / cornering_stiffness
    return -trail * (lateral_force - from_slip * camber_force) + twisting * normal_load * camber
