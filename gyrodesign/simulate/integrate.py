"""Simulate the non-linear model with a rider, a speed target and (optionally) the active stabiliser.

The closed loop is one CasADi expression of (t, x): the rider's PD steer torque on the
roll target, a longitudinal force that follows the speed target (drag, m a_ref, and a
proportional correction), and, with a gain schedule, the swing torque
T_sigma = -K(u, a_ref) x_c with the gains interpolated linearly in speed (and in the
commanded acceleration for a schedule that has that axis), clamped, and x_c the paper's ten controlled states read
off the non-linear state (tyre forces from the magic formula).  The expression is
expanded to one SX graph and CVODES (BDF, the tyre relaxation makes the system stiff at
low speed) integrates it in one call over the output grid, with its step bounded by a
tenth of the roll ramp so that it cannot stride over the target; the measured
alternative, scipy's ``solve_ivp`` on the same right-hand side, is in ``gyrodesign bench``.

Events stop a run and say so: the vehicle falls (|roll| beyond ``fall_limit``), the swing
reaches its stop (|sigma| beyond ``swing_stop``), a tyre saturates (|Y| beyond
``saturation`` of its peak N D).  They are detected on the output grid; the result ends at
the first grid point past the event.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..errors import ParameterError
from ..files import atomic_write_text, csv_text
from ..model import vehicle_model
from ..stabilisers.active import CONTROLLED_STATES
from .manoeuvre import Manoeuvre
from .rider import RiderGains

__all__ = ["SimulationResult", "simulate", "closed_loop_expressions"]

SPEED_GAIN = 1.0  # 1/s: the longitudinal force corrects speed errors with this bandwidth


@dataclass(frozen=True)
class SimulationResult:
    """Time series of every state, input and output of a run, and why it stopped."""

    vehicle_name: str
    manoeuvre: Manoeuvre
    time: np.ndarray
    states: dict[str, np.ndarray]
    inputs: dict[str, np.ndarray]
    outputs: dict[str, np.ndarray]
    roll_target: np.ndarray
    stopped_by: str
    settings: dict = field(default_factory=dict)

    def peak(self, name: str) -> float:
        """Largest absolute value of a state, input or scalar output."""
        for table in (self.states, self.inputs, self.outputs):
            if name in table:
                return float(np.abs(table[name]).max())
        raise KeyError(name)

    def to_csv(self) -> str:
        cols = {"time_s": self.time, "roll_target_rad": self.roll_target}
        cols.update({k: v for k, v in self.states.items()})
        cols.update({k: v for k, v in self.inputs.items()})
        for k, v in self.outputs.items():
            if v.ndim == 1:
                cols[k] = v
            else:
                for i in range(v.shape[1]):
                    cols[f"{k}_{i}"] = v[:, i]
        return csv_text(cols)

    def save_csv(self, path) -> None:
        atomic_write_text(path, self.to_csv())

    def plot(self, path=None, title: str | None = None):
        """Roll (and target), steer angle and torque, swing angle, torque and power."""
        from .. import plots

        fig, axes = plots.new_axes(3, 2, size=(5.5, 2.6))
        t = self.time
        panels = [
            (axes[0, 0], [(np.degrees(self.states["roll"]), "roll"),
                          (np.degrees(self.roll_target), "target")], "roll (deg)"),
            (axes[0, 1], [(np.degrees(self.states["steer"]), "steer")], "steer angle (deg)"),
            (axes[1, 0], [(self.inputs["steer_torque"], "T_delta")], "steer torque (N m)"),
            (axes[1, 1], [(np.degrees(self.states["swing"]), "sigma")]
             if "swing" in self.states else [], "swing angle (deg)"),
            (axes[2, 0], [(self.inputs["swing_torque"], "T_sigma")], "swing torque (N m)"),
            (axes[2, 1], [(self.outputs["swing_power"], "T_sigma dsigma/dt")], "swing power (W)"),
        ]
        for ax, lines, ylabel in panels:
            for y, label in lines:
                ax.plot(t, y, label=label)
            plots.label_axes(ax, "time (s)", ylabel, legend=len(lines) > 1)
        if path is not None:
            plots.save_figure(fig, path, title or f"{self.vehicle_name}: {self.manoeuvre.name}")
        return fig


def _gain_function(schedule) -> ca.Function:
    """K(u, a_x) as CasADi: linear interpolation in speed and acceleration, clamped outside the
    set-points (``GainSchedule.at``)."""
    u, a = ca.MX.sym("u"), ca.MX.sym("a")
    speeds, accels = list(schedule.speeds), list(schedule.accelerations)
    table = schedule.table                                        # (n_a, n_u, 10)
    grid, args = [], []
    for axis, arg in ((speeds, u), (accels, a)):
        if len(axis) > 1:
            grid.append(axis)
            args.append(ca.fmin(ca.fmax(arg, axis[0]), axis[-1]))
    if not grid:
        return ca.Function("K", [u, a], [ca.DM(table[0, 0]).T])
    # CasADi's grid values run over the first axis fastest: speed, then acceleration.
    rows = [ca.interpolant(f"K{j}", "linear", grid,
                           table[:, :, j].ravel().tolist() if len(speeds) > 1
                           else table[:, 0, j].tolist())(ca.vertcat(*args))
            for j in range(table.shape[2])]
    return ca.Function("K", [u, a], [ca.horzcat(*rows)])


def closed_loop_expressions(vehicle, manoeuvre: Manoeuvre, rider: RiderGains, schedule=None):
    """MX (x, t, w, x', phi_ref) of the closed loop: rider, speed hold, optional active swing."""
    model = vehicle_model(vehicle)
    d = model.derivation
    x = ca.MX.sym("x", len(model.state_names))
    t = ca.MX.sym("t")
    out = d.outputs(x=x, w=ca.MX.zeros(4), p=model.p)
    idx = {name: i for i, name in enumerate(model.state_names)}
    phi_ref = manoeuvre.roll_target(t)
    phi_ref_rate = ca.jacobian(phi_ref, t)
    steer_torque = (rider.proportional * (phi_ref - x[idx["roll"]])
                    + rider.derivative * (phi_ref_rate - x[idx["roll_rate"]]))
    # Speed held or braked along its target: feed-forward m a_ref plus a proportional correction.
    a_ref = manoeuvre.acceleration_target(t)
    longitudinal = (out["drag"] + _total_mass(vehicle) * (
        a_ref + SPEED_GAIN * (manoeuvre.speed_target(t) - x[idx["speed"]])))
    swing_torque = ca.MX(0)
    if schedule is not None:
        if "swing" not in idx:
            raise ParameterError("an active schedule needs a swinging gyroscope (stabiliser active)")
        forces = out["lateral_force"]
        # The gains act on the linear model's states: the paper's v is that of the frame
        # point under the rear axle, v - rho_r w_phi (model/linearise.py).
        paper_v = x[idx["lateral_velocity"]] - vehicle.rear_tyre.crown_radius * x[idx["roll_rate"]]
        controlled = ca.vertcat(*[forces[0] if s == "rear_lateral_force" else
                                  forces[1] if s == "front_lateral_force" else
                                  paper_v if s == "lateral_velocity" else x[idx[s]]
                                  for s in CONTROLLED_STATES])
        swing_torque = -(_gain_function(schedule)(x[idx["speed"]], a_ref) @ controlled)
    w = ca.vertcat(steer_torque, swing_torque, 0, longitudinal)
    return x, t, w, d.state_derivative(x, w, model.p), phi_ref


def simulate(vehicle, manoeuvre: Manoeuvre, rider: RiderGains, schedule=None, *,
             samples_per_second: int = 200, rtol: float = 1e-6, atol: float = 1e-8,
             fall_limit: float = math.radians(70.0), swing_stop: float = math.radians(85.0),
             saturation: float = 0.98, initial_state=None) -> SimulationResult:
    """Run ``manoeuvre`` on the non-linear model of ``vehicle``.

    ``rider`` steers on the roll target; ``schedule`` (a ``GainSchedule``) closes the active
    swing loop, otherwise the swing is passive (spring and damper of the vehicle file).
    """
    if samples_per_second < 1:
        raise ParameterError(f"samples_per_second = {samples_per_second}: must be >= 1")
    model = vehicle_model(vehicle)
    d = model.derivation
    x, t, w, xdot, phi_ref = closed_loop_expressions(vehicle, manoeuvre, rider, schedule)
    idx = {name: i for i, name in enumerate(model.state_names)}

    grid = np.linspace(0.0, manoeuvre.duration,
                       int(round(manoeuvre.duration * samples_per_second)) + 1)
    if initial_state is None:
        x0 = model.zero_state(manoeuvre.speed)
        x0[idx["roll"]] = manoeuvre.initial_roll
    else:
        x0 = np.asarray(initial_state, dtype=float)
    # A bounded step: where the vehicle sits at rest CVODES would otherwise grow its step
    # until it strides over the whole roll target and never sees it.
    max_step = manoeuvre.ramp / 10.0
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 20000, "max_step_size": max_step}
    # Expanded to SX (one flat expression graph): 7x faster than the MX graph per step.
    rhs = ca.Function("closed_loop_rhs", [x, t], [xdot]).expand()
    xs, ts = ca.SX.sym("x", x.numel()), ca.SX.sym("t")
    dae = {"x": xs, "t": ts, "ode": rhs(xs, ts)}
    integrator = ca.integrator("closed_loop", "cvodes", dae, 0.0, grid[1:], opts)
    try:
        traj = np.column_stack([x0, np.asarray(integrator(x0=x0)["xf"])])
        failure = ""
    except RuntimeError as exc:  # e.g. the vehicle fell and the solver could not continue
        traj, grid, failure = _chunked(rhs, grid, x0, opts, exc)

    # Inputs, outputs and the roll target along the grid: one expanded (SX) function mapped over
    # the samples, 3x faster than the MX graph.
    names = list(d.outputs.name_out())
    symbolic = d.outputs(x=x, w=w, p=model.p)
    post = ca.Function("post", [x, t], [w, phi_ref] + [symbolic[k] for k in names]).expand()
    count = grid.size
    W, target, *O = (np.asarray(v) for v in post.map(count)(traj, grid[None, :]))
    target = target.ravel()
    outputs = {k: (v.T if v.shape[0] > 1 else v[0]) for k, v in zip(names, O)}

    stop, reason = _first_event(traj, idx, outputs, vehicle, fall_limit, swing_stop, saturation)
    if failure and not reason:
        reason = failure
    end = count if stop is None else stop + 1
    states = {name: traj[i, :end] for name, i in idx.items()}
    return SimulationResult(
        vehicle.name, manoeuvre, grid[:end], states,
        {name: W[j, :end] for j, name in enumerate(d.input_names)},
        {k: v[:end] for k, v in outputs.items()}, target[:end], reason or "completed",
        dict(rider=rider, schedule=None if schedule is None else schedule.source,
             integrator="CVODES (BDF)", rtol=rtol, atol=atol, samples_per_second=samples_per_second))


def _total_mass(vehicle) -> float:
    masses = [vehicle.rear_frame.mass, vehicle.front_frame.mass, vehicle.rear_wheel.mass,
              vehicle.front_wheel.mass]
    if vehicle.rider is not None:
        masses.append(vehicle.rider.mass)
    if vehicle.gyroscope is not None:
        masses.append(vehicle.gyroscope.mass)
    return float(sum(masses))


def _chunked(rhs, grid, x0, opts, exc):
    """Integrate grid interval by grid interval up to the point where the solver fails.

    One integrator over a single interval, in time shifted by a parameter, serves every
    interval.
    """
    xs, ts, offset = ca.SX.sym("x", len(x0)), ca.SX.sym("t"), ca.SX.sym("offset")
    step = float(grid[1] - grid[0])
    one = ca.integrator("interval", "cvodes",
                        {"x": xs, "p": offset, "t": ts, "ode": rhs(xs, ts + offset)},
                        0.0, step, opts)
    states = [np.asarray(x0, dtype=float)]
    for k in range(1, grid.size):
        try:
            states.append(np.asarray(one(x0=states[-1], p=grid[k - 1])["xf"]).ravel())
        except RuntimeError:
            return (np.column_stack(states), grid[:k],
                    f"integrator failed at t = {grid[k - 1]:.3f} s ({str(exc).splitlines()[0]})")
    return np.column_stack(states), grid, ""


def _first_event(traj, idx, outputs, vehicle, fall_limit, swing_stop, saturation):
    """Index and description of the first grid point past an event, or (None, "")."""
    checks = [(np.abs(traj[idx["roll"]]) > fall_limit,
               f"the vehicle fell (|roll| > {math.degrees(fall_limit):.0f} deg)")]
    if "swing" in idx:
        checks.append((np.abs(traj[idx["swing"]]) > swing_stop,
                       f"the swing reached its stop (|sigma| > {math.degrees(swing_stop):.0f} deg)"))
    normal, lateral = outputs["normal_load"], outputs["lateral_force"]
    for k, tyre in enumerate((vehicle.rear_tyre, vehicle.front_tyre)):
        ratio = np.abs(lateral[:, k]) / np.maximum(tyre.peak_factor * normal[:, k], 1e-9)
        checks.append((ratio > saturation, f"the {('rear', 'front')[k]} tyre saturated "
                                            f"(|Y| > {saturation:.0%} of N D)"))
    first, reason = None, ""
    for flags, text in checks:
        hits = np.nonzero(flags)[0]
        if hits.size and (first is None or hits[0] < first):
            first, reason = int(hits[0]), text
    return first, reason
