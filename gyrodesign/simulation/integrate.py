"""Simulate the non-linear model with a rider, a speed target and (optionally) the active stabiliser.

The closed loop is one CasADi expression of (t, x): the rider's PD steer torque on the
roll target, a longitudinal force that follows the speed target (drag, m a_ref, and a
proportional correction), and, with a gain schedule, the swing torque
T_sigma = -K(u, a_ref) x_c with the gains interpolated linearly in speed (and in the
commanded acceleration for a schedule that has that axis), clamped, and x_c the paper's ten controlled states read
off the non-linear state (tyre forces from the magic formula).  The expression is
expanded to one SX graph and CVODES (BDF, the tyre relaxation makes the system stiff at
low speed) integrates it over the output grid half a second at a time (``_integrate``),
with its step bounded by a tenth of the roll ramp so that it cannot stride over the
target; the measured alternative, scipy's ``solve_ivp`` on the same right-hand side, is in
``gyrodesign bench``.

The active loop's actuator may be limited (the gyroscope table's ``max_swing_torque``,
``max_swing_torque_rate``, ``actuator_time_constant``): the commanded torque is saturated at
T_max, and with a rate limit the applied torque is a state of its own, a first-order servo
T' = clip((T_sat - T) / tau, -R, R) starting at rest; the output ``swing_torque_command``
keeps what the gains asked for.  A soft end-stop (``end_stop_deg``, ``end_stop_stiffness``,
``end_stop_damping``) pushes the gimbal back beyond sigma_e, active or passive, before the
hard ``swing_stop`` ends the run.  ``SimulationResult.time_at_limits`` says how long each
held.  Without them nothing changes (fmin/fmax against infinity are exact).

Events stop a run and say so: the vehicle falls (|roll| beyond ``fall_limit``), the swing
reaches its stop (|sigma| beyond ``swing_stop``), a tyre saturates (|Y| beyond
``saturation`` of its peak N D).  They are detected on the output grid; the result ends at
the first grid point past the event.  The integration itself stops after the half
second in which the vehicle fell or the swing reached its stop (beyond them the model is
singular, and nothing after the first event is kept).
"""

from __future__ import annotations

import enum
import functools
import math
import time
import types
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .. import native
from ..errors import ParameterError
from ..files import atomic_write_text, csv_text
from ..results import Result, array, arrays, plain
from ..model import FALLEN_ROLL, SPEED_GAIN, vehicle_model
from ..stabilisers.active import CONTROLLED_STATES
from ..stabilisers.lookup import flat_table, table_lookup
from .manoeuvre import Manoeuvre
from .rider import RiderGains

__all__ = ["SimulationResult", "Stop", "simulate", "closed_loop_expressions", "forget_compiled"]


class Stop(str, enum.Enum):
    """Why a run ended (``SimulationResult.stop``; its ``stop_detail`` gives the numbers)."""

    COMPLETED = "completed"
    FELL = "fell"                      # |roll| beyond the fall limit
    SWING_STOP = "swing_stop"          # |sigma| beyond the gimbal's stop
    TYRE_SATURATED = "tyre_saturated"  # |Y| beyond the saturation fraction of N D
    SOLVER_FAILED = "solver_failed"    # CVODES gave up


@dataclass(frozen=True)
class SimulationResult(Result):
    """Time series of every state, input and output of a run, and why it stopped (``ok``:
    it completed; ``save``/``load``: ``results.Result``)."""

    vehicle_name: str
    manoeuvre: Manoeuvre
    time: np.ndarray
    states: dict[str, np.ndarray]
    inputs: dict[str, np.ndarray]
    outputs: dict[str, np.ndarray]
    roll_target: np.ndarray
    stop: Stop
    stop_detail: str                   # the event with its limit, "" when completed
    settings: dict = field(default_factory=dict)

    @property
    def completed(self) -> bool:
        """The run reached the manoeuvre's end."""
        return self.stop is Stop.COMPLETED

    @property
    def ok(self) -> bool:
        return self.completed

    def time_at_limits(self) -> dict[str, float]:
        """Seconds spent at the gyroscope's limits (``max_swing_torque``,
        ``max_swing_torque_rate``, ``end_stop_deg``; 0 without one): samples where the
        commanded torque exceeds T_max, the applied torque moves at the rate limit, or the
        swing is beyond the soft end-stop."""
        limits = self.settings.get("actuator") or {}
        step = float(self.time[1] - self.time[0]) if self.time.size > 1 else 0.0
        applied = self.inputs["swing_torque"]
        out = {"torque": 0.0, "rate": 0.0, "end_stop": 0.0}
        if limits.get("end_stop_deg") is not None:
            beyond = np.abs(self.states["swing"]) > math.radians(limits["end_stop_deg"])
            out["end_stop"] = step * int(np.sum(beyond))
        if limits.get("max_swing_torque") is not None:
            command = self.outputs["swing_torque_command"]
            out["torque"] = step * int(np.sum(np.abs(command) > limits["max_swing_torque"]))
        if limits.get("max_swing_torque_rate") is not None and applied.size > 1:
            rate = np.abs(np.diff(applied)) / step
            out["rate"] = step * int(np.sum(rate >= 0.999 * limits["max_swing_torque_rate"]))
        return out

    def to_dict(self) -> dict:
        return {"vehicle": self.vehicle_name, "manoeuvre": plain(self.manoeuvre),
                "stop": self.stop.value, "stop_detail": self.stop_detail,
                "settings": plain(self.settings), "time_s": plain(self.time),
                "roll_target_rad": plain(self.roll_target), "states": plain(self.states),
                "inputs": plain(self.inputs), "outputs": plain(self.outputs)}

    @classmethod
    def from_dict(cls, data: dict) -> "SimulationResult":
        return cls(data["vehicle"], Manoeuvre(**data["manoeuvre"]), array(data["time_s"]),
                   arrays(data["states"]), arrays(data["inputs"]), arrays(data["outputs"]),
                   array(data["roll_target_rad"]), Stop(data["stop"]), data["stop_detail"],
                   data["settings"])

    @property
    def stopped_by(self) -> str:
        """Why it ended, in words ("completed", or the event and its limit)."""
        return self.stop_detail or self.stop.value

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
        limited = any(v is not None for v in (self.settings.get("actuator") or {}).values())
        for k, v in self.outputs.items():
            if k == "swing_torque_command" and not limited:
                continue       # the applied swing torque itself, an input column already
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
        from .. import plots   # lazy on purpose: matplotlib only when a figure is drawn

        fig, axes = plots.new_axes(3, 2, size=(5.5, 2.6))
        t = self.time
        panels = [
            (axes[0, 0], [(np.degrees(self.states["roll"]), "roll"),
                          (np.degrees(self.roll_target), "target")], "roll (deg)"),
            (axes[0, 1], [(np.degrees(self.states["steer"]), "steer")], "steer angle (deg)"),
            (axes[1, 0], [(self.inputs["steer_torque"], "T_delta")], "steer torque (N m)"),
            (axes[1, 1], [(np.degrees(self.states["swing"]), "sigma")]
             if "swing" in self.states else [], "swing angle (deg)"),
            # the gimbal's torque: the actuator's, or a passive unit's spring and damper
            (axes[2, 0], [(self.outputs["gimbal_torque"], "gimbal")], "gimbal torque (N m)"),
            (axes[2, 1], [(self.outputs["gimbal_torque"] * self.states["swing_rate"],
                           "gimbal torque dsigma/dt")] if "swing" in self.states else [],
             "gimbal power (W)"),
        ]
        for ax, lines, ylabel in panels:
            for y, label in lines:
                ax.plot(t, y, label=label)
            plots.label_axes(ax, "time (s)", ylabel, legend=len(lines) > 1)
        if path is not None:
            plots.save_figure(fig, path, title or f"{self.vehicle_name}: {self.manoeuvre.name}")
        return fig


_MANOEUVRE_FIELDS = ("speed", "roll", "start", "ramp", "hold", "deceleration", "brake_start")


@dataclass(frozen=True)
class _Loop:
    """The closed loop as Functions of (x, t, theta), theta = (p, rider gains, manoeuvre
    fields, total mass, actuator limits, then the gains table or, in a sampled loop, the
    held swing torque): one per configuration and schedule grid, so that runs differing
    only in numbers share one graph (and one integrator, compiled or not)."""

    rhs: ca.Function          # (x, t, theta) -> x'
    post: ca.Function         # (x, t, theta) -> (w, phi_ref, outputs...)
    output_names: tuple[str, ...]
    size: int                 # theta's length
    measure: ca.Function | None = None   # (x, t, theta) -> (u, a_ref, x_c) when held


def _controlled_states(derivation, x, p, out, idx):
    """The paper's ten controlled states x_c read off the non-linear state: tyre forces from
    the magic formula, and the paper's v, that of the frame point under the rear axle,
    v - rho_r w_phi (model/linearise.py), on which the gains act."""
    if "swing" not in idx:
        raise ParameterError("an active schedule needs a swinging gyroscope (stabiliser active)")
    forces = out["lateral_force"]
    rho = p[derivation.parameter_names.index("rear_tyre.crown_radius")]
    paper_v = x[idx["lateral_velocity"]] - rho * x[idx["roll_rate"]]
    return ca.vertcat(*[forces[0] if s == "rear_lateral_force" else
                        forces[1] if s == "front_lateral_force" else
                        paper_v if s == "lateral_velocity" else x[idx[s]]
                        for s in CONTROLLED_STATES])


@functools.lru_cache(maxsize=32)
def _parametric_loop(derivation, grid: tuple | None, braking: bool,
                     rate_limited: bool = False, end_stopped: bool = False,
                     held: bool = False) -> _Loop:
    """The loop of ``_Loop``; ``grid`` the schedule's set-points (None: passive), or ``held``:
    the swing torque commanded is theta's last entry (a sampled-data controller's hold)."""
    names = derivation.state_names
    idx = {name: i for i, name in enumerate(names)}
    n_p = derivation.residual.size1_in(3)
    per_state = 0 if grid is None else int(np.prod([len(g) for g in grid]))
    n_gains = len(CONTROLLED_STATES) * per_state
    base = n_p + 2 + len(_MANOEUVRE_FIELDS) + 1
    size = base + len(_ACTUATOR) + n_gains + held
    n = len(names)
    # with a rate limit the actuator's torque is a state of its own, after the model's
    x_all = ca.MX.sym("x", n + rate_limited)
    x, t, theta = x_all[:n], ca.MX.sym("t"), ca.MX.sym("theta", size)
    p = theta[:n_p]
    kp, kd = theta[n_p], theta[n_p + 1]
    fields = {f: theta[n_p + 2 + k] for k, f in enumerate(_MANOEUVRE_FIELDS)}
    mass = theta[n_p + 2 + len(_MANOEUVRE_FIELDS)]
    actuator = dict(zip(_ACTUATOR, ca.vertsplit(theta[base:base + len(_ACTUATOR)])))
    profile = types.SimpleNamespace(**fields, braking=braking)
    out = derivation.outputs(x=x, w=ca.MX.zeros(4), p=p)
    phi_ref = Manoeuvre.roll_target(profile, t)
    steer_torque = (kp * (phi_ref - x[idx["roll"]])
                    + kd * (ca.jacobian(phi_ref, t) - x[idx["roll_rate"]]))
    # Speed held or braked along its target: feed-forward m a_ref plus a proportional correction.
    a_ref = Manoeuvre.acceleration_target(profile, t)
    longitudinal = out["drag"] + mass * (
        a_ref + SPEED_GAIN * (Manoeuvre.speed_target(profile, t) - x[idx["speed"]]))
    swing_torque = command = ca.MX(0)
    measure = None
    if grid is not None or held:
        controlled = _controlled_states(derivation, x, p, out, idx)
        if held:
            command = theta[size - 1]
            measure = ca.Function("measure", [x_all, t, theta],
                                  [x[idx["speed"]], a_ref, controlled]).expand()
        else:
            gains = table_lookup(grid, theta[size - n_gains:], len(CONTROLLED_STATES),
                                 x[idx["speed"]], a_ref)
            command = -ca.dot(gains, controlled)
        torque_max = actuator["torque"]
        swing_torque = ca.fmin(ca.fmax(command, -torque_max), torque_max)   # saturation
    if rate_limited:
        # T' = clip((T_sat - T) / tau, -R, R): a first-order servo, rate-limited
        rate = ca.fmin(ca.fmax((swing_torque - x_all[n]) / actuator["tau"], -actuator["rate"]),
                       actuator["rate"])
        swing_torque = x_all[n]
    if end_stopped and "swing" in idx:         # the soft end-stop
        swing_torque = _with_end_stop(swing_torque, x[idx["swing"]], x[idx["swing_rate"]],
                                      actuator)
    w = ca.vertcat(steer_torque, swing_torque, 0, longitudinal)
    xdot = derivation.state_derivative(x, w, p)
    if rate_limited:
        xdot = ca.vertcat(xdot, rate)
    output_names = tuple(derivation.outputs.name_out()) + ("swing_torque_command",)
    symbolic = dict(derivation.outputs(x=x, w=w, p=p), swing_torque_command=command)
    # Expanded to SX (one flat expression graph): 7x faster per step than the MX graph.
    rhs = ca.Function("closed_loop_rhs", [x_all, t, theta], [xdot]).expand()
    post = ca.Function("post", [x_all, t, theta],
                       [w, phi_ref] + [symbolic[k] for k in output_names]).expand()
    return _Loop(rhs, post, output_names, size, measure)


def _theta(vehicle, model, manoeuvre: Manoeuvre, rider: RiderGains, schedule) -> np.ndarray:
    """The numbers of one run, in the layout of ``_parametric_loop``."""
    parts = [np.asarray(model.p, dtype=float).ravel(), [rider.proportional, rider.derivative],
             [float(getattr(manoeuvre, f)) for f in _MANOEUVRE_FIELDS], [vehicle.total_mass],
             _actuator_limits(vehicle)]
    if schedule is not None:
        parts.append(flat_table(schedule.table))
    return np.concatenate([np.asarray(x, dtype=float).ravel() for x in parts])


# theta's actuator entries, in order (``_actuator_limits``)
_ACTUATOR = ("torque", "rate", "tau", "end_stop", "end_stiffness", "end_damping")


def _actuator_limits(vehicle) -> list[float]:
    """The numbers of ``_ACTUATOR`` for the vehicle's gyroscope: T_max (N m), R (N m/s),
    tau (s), sigma_e (rad), k_e, c_e; inf for a limit and 0 for a stop's spring and damper
    that the vehicle does not give (tau: ACTUATOR_TIME_CONSTANT unless given)."""
    g = vehicle.gyroscope

    def value(name, default):
        v = None if g is None else getattr(g, name)
        return default if v is None else float(v)
    return [value("max_swing_torque", math.inf), value("max_swing_torque_rate", math.inf),
            value("actuator_time_constant", ACTUATOR_TIME_CONSTANT),
            value("end_stop", math.inf), value("end_stop_stiffness", 0.0),
            value("end_stop_damping", 0.0)]


def _with_end_stop(torque, sigma, sigma_rate, actuator: dict):
    """``torque`` plus T_e = -k_e (|sigma| - sigma_e) sign(sigma) - c_e sigma' beyond
    sigma_e (only in a loop built with a stop: CasADi's if_else is a sum of two products,
    which turns a -0 torque into +0)."""
    over = ca.fmax(ca.fabs(sigma) - actuator["end_stop"], 0)
    return ca.if_else(over > 0, torque - (actuator["end_stiffness"] * over * ca.sign(sigma)
                                          + actuator["end_damping"] * sigma_rate), torque)


def _actuator_settings(vehicle) -> dict:
    """The limits a run had, for its settings (None: none)."""
    torque, rate, _, stop, _, _ = _actuator_limits(vehicle)
    return {"max_swing_torque": None if math.isinf(torque) else torque,
            "max_swing_torque_rate": None if math.isinf(rate) else rate,
            "end_stop_deg": None if math.isinf(stop) else math.degrees(stop)}


def _check_end_stop(vehicle, swing_stop: float) -> None:
    g = vehicle.gyroscope
    if g is None or g.end_stop is None:
        return
    if not (g.end_stop_stiffness or g.end_stop_damping):
        raise ParameterError(f"gyroscope.end_stop_deg = {math.degrees(g.end_stop):g} deg: "
                             "needs end_stop_stiffness (N m/rad) or end_stop_damping "
                             "(N m s/rad) > 0 to push back")
    if g.end_stop >= swing_stop:
        raise ParameterError(f"gyroscope.end_stop_deg = {math.degrees(g.end_stop):g} deg: "
                             f"must be below the run's hard swing stop "
                             f"{math.degrees(swing_stop):g} deg (the soft stop comes first)")


def _rate_limited(vehicle, active: bool) -> bool:
    return active and math.isfinite(_actuator_limits(vehicle)[1])


def _loop_for(vehicle, manoeuvre, schedule, held: bool = False):
    """The model and its loop: passive, the continuous ``schedule``, or ``held`` torque."""
    model = vehicle_model(vehicle)
    grid = None if schedule is None else (tuple(schedule.speeds), tuple(schedule.accelerations))
    end_stopped = vehicle.gyroscope is not None and vehicle.gyroscope.end_stop is not None
    active = schedule is not None or held
    return model, _parametric_loop(model.derivation, grid, manoeuvre.braking,
                                   _rate_limited(vehicle, active), end_stopped, held)


def closed_loop_expressions(vehicle, manoeuvre: Manoeuvre, rider: RiderGains, schedule=None):
    """MX (x, t, w, x', phi_ref) of the closed loop: rider, speed target, optional active swing."""
    model, loop = _loop_for(vehicle, manoeuvre, schedule)
    theta = ca.DM(_theta(vehicle, model, manoeuvre, rider, schedule))
    x, t = ca.MX.sym("x", loop.rhs.size1_in(0)), ca.MX.sym("t")
    w, phi_ref, *_ = loop.post(x, t, theta)
    return x, t, w, loop.rhs(x, t, theta), phi_ref


# CVODES's step budget per output interval: 20 000 steps per simulated second, at least 500;
# a run that completes takes at most 1 300 per second (every shipped manoeuvre, 50 and 200
# samples per second), so only a run past its stop or fall meets the budget
STEPS_PER_SECOND, MIN_STEPS = 20000.0, 500
# s: CHOSEN time constant of a rate-limited actuator when the vehicle gives none (an 80 Hz
# servo).  Table 2's walking-pace gains do not tolerate 5 ms: the active standstill recovery
# (study active_standstill_recovery) then swings to its stop (tests/simulation/test_actuator.py)
ACTUATOR_TIME_CONSTANT = 0.002
# s: a run is integrated this much at a time, its fall and swing stop checked in between
# (a 5 s cornering run 0.154 s in chunks of 0.5 s, 0.188 s of 0.25 s, 0.145 s in one call)
CHUNK_S = 0.5


@functools.lru_cache(maxsize=16)
def _integrator(rhs: ca.Function, times: tuple[float, ...], opts_key: tuple) -> ca.Function:
    """CVODES from 0 over ``times`` with (t0, theta) as its parameter, t0 the start's time
    (cached: one chunk's integrator serves every chunk of every run of a configuration)."""
    return _make_integrator(rhs, times, dict(opts_key))


def _make_integrator(rhs: ca.Function, times: tuple[float, ...], opts: dict) -> ca.Function:
    xs = ca.SX.sym("x", rhs.size1_in(0))
    ts, t0, theta = ca.SX.sym("t"), ca.SX.sym("t0"), ca.SX.sym("theta", rhs.size1_in(2))
    dae = {"x": xs, "t": ts, "p": ca.vertcat(t0, theta), "ode": rhs(xs, ts + t0, theta)}
    return ca.integrator("closed_loop", "cvodes", dae, 0.0, list(times), opts)


def _integrator_recipe(rhs: ca.Function, times: tuple[float, ...], opts_key: tuple):
    """The integrator compiled (``native``)."""
    return native.Recipe(
        "closed_loop", lambda options: _make_integrator(rhs, times, {**dict(opts_key), **options}),
        lambda: "\0".join([rhs.serialize(), repr(times), repr(opts_key)]).encode(),
        _cvodes_instructions(rhs))


@functools.lru_cache(maxsize=16)
def _cvodes_instructions(rhs: ca.Function) -> int:
    """What CVODES evaluates, f and its Jacobian in x: their instructions, the estimate of
    the compilation (38 000, 11 s, for the motorcycle); derived once per right-hand side,
    not per chunk grid."""
    x, t, theta = ca.SX.sym("x", rhs.size1_in(0)), ca.SX.sym("t"), ca.SX.sym("th", rhs.size1_in(2))
    jacobian = ca.Function("f_x", [x, t, theta], [ca.jacobian(rhs(x, t, theta), x)])
    return rhs.n_instructions() + jacobian.n_instructions()


@functools.lru_cache(maxsize=16)
def _tier(rhs: ca.Function, post: ca.Function, chunks: tuple, opts_key: tuple) -> native.Tier:
    """A configuration's integrators (one per chunk grid of ``chunks``) and output function,
    interpreted or compiled (``native.Tier``: from the cache, or once runs have spent the
    compilation's time)."""
    return native.Tier([*(_integrator(rhs, times, opts_key) for times in chunks), post],
                       [*(_integrator_recipe(rhs, times, opts_key) for times in chunks),
                        native.Recipe.of(post)])


@functools.lru_cache(maxsize=16)
def _post_map(post: ca.Function, count: int, theta_per_sample: bool) -> ca.Function:
    """``post`` mapped over ``count`` samples, theta one per sample or the same for all
    (kept: building the map of 6000 samples took 43 ms a run)."""
    if theta_per_sample:
        return post.map(count)
    return post.map(f"{post.name()}_map", "serial", count, [2], [])


def _evaluated(f: ca.Function, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """{name: array of its (rows, columns)} of every output of ``f`` at ``inputs`` ({name:
    array in the input's shape}; an input not given is zero), evaluated straight from and
    into numpy arrays (CasADi's FunctionBuffer): a 5 s cornering run spent 3 of its 17 ms
    turning DM into numpy and back.  The same evaluation as a call, so the same numbers;
    a Function with a sparse output is called as usual."""
    if not all(f.sparsity_out(i).is_dense() for i in range(f.n_out())):
        return {k: np.asarray(v) for k, v in f(**inputs).items()}
    buffer, _ = f.buffer()
    # column-major, as CasADi stores a matrix: the C order of its transpose
    held = {name: np.ascontiguousarray(np.asarray(value, dtype=float).T)
            for name, value in inputs.items()}
    for name, value in held.items():
        buffer.set_arg(f.index_in(name), memoryview(value))
    out = {f.name_out(i): np.empty((f.size2_out(i), f.size1_out(i))) for i in range(f.n_out())}
    for name, value in out.items():
        buffer.set_res(f.index_out(name), memoryview(value))
    buffer._eval()                     # raises RuntimeError as a call does
    return {name: value.T for name, value in out.items()}


def forget_compiled() -> None:
    """Forget which configurations run compiled in this process (the next run looks in the
    cache again; ``gyrodesign bench`` times a compilation with an empty cache)."""
    _tier.cache_clear()
    _post_map.cache_clear()       # the maps of compiled output functions among them


def simulate(vehicle, manoeuvre: Manoeuvre, rider: RiderGains, schedule=None, *,
             samples_per_second: int = 200, rtol: float = 1e-6, atol: float = 1e-8,
             fall_limit: float = FALLEN_ROLL, swing_stop: float = math.radians(85.0),
             saturation: float = 0.98, initial_state=None, compiled: bool | None = None
             ) -> SimulationResult:
    """Run ``manoeuvre`` on the non-linear model of ``vehicle``.

    ``rider`` steers on the roll target; ``schedule`` (a ``GainSchedule``) closes the active
    swing loop, otherwise the swing is passive (spring and damper of the vehicle file).
    ``compiled``: None (the default) runs CVODES on C code compiled from the closed loop when
    the cache holds it, or once the runs of this configuration have spent the time compiling
    takes (``native``); True compiles now (seconds, once per configuration, output grid and
    tolerances, kept on disk); False interprets.  The numbers are the same every way.

    Examples
    --------
    >>> import gyrodesign as gd
    >>> from gyrodesign.simulation import tune_rider
    >>> bike = gd.load_vehicle("reference")
    >>> turn = gd.cornering(speed=15.0, roll_deg=10.0, duration=1.0)
    >>> run = gd.simulate(bike, turn, tune_rider(bike, 15.0), samples_per_second=50)
    >>> run.stopped_by
    'completed'
    """
    if samples_per_second < 1:
        raise ParameterError(f"samples_per_second = {samples_per_second}: must be >= 1")
    _check_end_stop(vehicle, swing_stop)
    start = time.perf_counter()
    model, loop = _loop_for(vehicle, manoeuvre, schedule)
    theta = _theta(vehicle, model, manoeuvre, rider, schedule)
    grid = np.linspace(0.0, manoeuvre.duration,
                       int(round(manoeuvre.duration * samples_per_second)) + 1)
    x0 = start_state(vehicle, model, manoeuvre, initial_state, schedule is not None)
    opts = cvodes_options(float(grid[1] - grid[0]), manoeuvre, rtol, atol)
    chunks = _chunk_grids(grid)
    tier = (_tier(loop.rhs, loop.post, chunks, opts)
            if compiled or (compiled is None and native.mode() != "never") else None)
    if compiled and not tier.compiled and not tier.compile_now():
        raise ParameterError("compiled=True: no C compiler, GYRODESIGN_COMPILE=never, or the "
                             "build failed (its warning says why)")
    functions = (tier.current if tier is not None else
                 [*(_integrator(loop.rhs, times, opts) for times in chunks), loop.post])
    traj, grid, failure = _integrate(loop.rhs, theta, grid, x0, opts,
                                     stop_limits(model, fall_limit, swing_stop),
                                     dict(zip(chunks, functions)))
    result = assembled(vehicle, manoeuvre, model, loop, (traj, grid, theta, failure),
                       functions[-1], (fall_limit, swing_stop, saturation),
                       dict(rider=rider, schedule=None if schedule is None else schedule.source,
                            integrator="CVODES (BDF)", rtol=rtol, atol=atol,
                            samples_per_second=samples_per_second,
                            actuator=_actuator_settings(vehicle)))
    if tier is not None:
        tier.charge(time.perf_counter() - start)
    return result


def _chunk_grids(grid: np.ndarray) -> tuple:
    """The output times of each distinct chunk of ``_integrate`` on ``grid``: a full chunk
    of ``CHUNK_S``, and the shorter last one where the grid does not divide."""
    step, N = float(grid[1] - grid[0]), grid.size - 1
    per = max(1, int(round(CHUNK_S / step)))
    sizes = dict.fromkeys(s for s in (min(per, N), N % per) if s)
    return tuple(tuple(step * np.arange(1, m + 1)) for m in sizes)


def start_state(vehicle, model, manoeuvre: Manoeuvre, initial_state, active: bool) -> np.ndarray:
    """x(0): upright at the manoeuvre's speed and initial roll (or ``initial_state``), and with
    a rate-limited actuator its torque, at rest."""
    if initial_state is None:
        x0 = model.zero_state(manoeuvre.speed)
        x0[model.state_names.index("roll")] = manoeuvre.initial_roll
    else:
        x0 = np.asarray(initial_state, dtype=float)
    return np.append(x0, 0.0) if _rate_limited(vehicle, active) else x0


def cvodes_options(interval: float, manoeuvre: Manoeuvre, rtol: float, atol: float) -> tuple:
    """CVODES's options for output intervals of ``interval`` seconds (a hashable tuple)."""
    # A bounded step: where the vehicle sits at rest CVODES would otherwise grow its step
    # until it strides over the whole roll target and never sees it.  The step budget
    # (STEPS_PER_SECOND): where the model turns singular CVODES spends all of it before it
    # gives up, and a budget of 20 000 per output interval cost 5-15 s a failed run.
    steps = max(MIN_STEPS, math.ceil(STEPS_PER_SECOND * interval))
    # (a failure is the result's stopped_by; SUNDIALS's own message on stderr is not needed)
    return (("abstol", atol), ("reltol", rtol), ("max_num_steps", steps),
            ("max_step_size", manoeuvre.ramp / 10.0), ("disable_internal_warnings", True))


def stop_limits(model, fall_limit: float, swing_stop: float) -> list[tuple[int, float]]:
    """(state index, bound) of the fall and, with a swing, of the swing stop."""
    names = model.state_names
    return [(names.index("roll"), fall_limit)] + (
        [(names.index("swing"), swing_stop)] if "swing" in names else [])


def assembled(vehicle, manoeuvre, model, loop: _Loop, run: tuple, post: ca.Function,
              events: tuple, settings: dict) -> SimulationResult:
    """The result of ``run`` = (states, their grid, theta (one column, or one per sample),
    failure text): inputs, outputs and the roll target along the grid (by ``post``, the
    loop's output function, interpreted or compiled), cut at the first event of ``events`` =
    (fall limit, swing stop, tyre saturation)."""
    traj, grid, theta, failure = run
    idx = {name: i for i, name in enumerate(model.state_names)}
    # One expanded (SX) function mapped over the samples, 3x faster than the MX graph
    count = grid.size
    mapped = _post_map(post, count, theta.ndim > 1)
    W, target, *O = _evaluated(mapped, dict(zip(mapped.name_in(), (traj, grid[None, :],
                                                                  theta)))).values()
    target = target.ravel()
    outputs = {k: (v.T if v.shape[0] > 1 else v[0]) for k, v in zip(loop.output_names, O)}
    first, stop, detail = _first_event(traj, idx, outputs, vehicle, *events)
    if failure and stop is Stop.COMPLETED:
        stop, detail = Stop.SOLVER_FAILED, failure
    end = count if first is None else first + 1
    states = {name: traj[i, :end] for name, i in idx.items()}
    return SimulationResult(
        vehicle.name, manoeuvre, grid[:end], states,
        {name: W[j, :end] for j, name in enumerate(model.derivation.input_names)},
        {k: v[:end] for k, v in outputs.items()}, target[:end], stop, detail, settings)


def _integrate(rhs, theta, grid, x0, opts, limits, integrators: dict | None = None):
    """The states on ``grid`` from ``x0``, integrated ``CHUNK_S`` at a time (by
    ``integrators[chunk's output times]``, default interpreted ones), up to the chunk in
    which a state first leaves its limit ((index, bound) of ``limits``: the fall, the swing
    stop) or the solver fails; returns (states, their grid, failure text or "").

    Past a stop the model is singular (the gimbal turns over) and CVODES only gives up
    after its whole step budget, twice: the study "synthesis_cornering" spent 6 s of a
    0.7 s run integrating 2 s beyond its swing stop.  A chunk that fails is integrated
    again one output interval at a time, up to the interval that fails.
    """
    step, N = float(grid[1] - grid[0]), grid.size - 1
    per = max(1, int(round(CHUNK_S / step)))
    blocks, k = [np.asarray(x0, dtype=float)[:, None]], 0      # (states, samples) each
    while k < N:
        m = min(per, N - k)
        times = tuple(step * np.arange(1, m + 1))
        chunk = (integrators or {}).get(times) or _integrator(rhs, times, opts)
        try:
            xs = _evaluated(chunk, {"x0": blocks[-1][:, -1],
                                    "p": np.concatenate([[grid[k]], theta])})["xf"]
        except RuntimeError:
            one, xs = _integrator(rhs, (step,), opts), []
            for j in range(k, k + m):
                try:
                    p = np.concatenate([[grid[j]], theta])
                    x = xs[-1] if xs else blocks[-1][:, -1]
                    xs.append(np.asarray(one(x0=x, p=p)["xf"]).ravel())
                except RuntimeError as exc:
                    return (np.hstack(blocks + [np.column_stack(xs)] if xs else blocks),
                            grid[:j + 1], f"integrator failed at t = {grid[j]:.3f} s "
                            f"({str(exc).splitlines()[0]})")
            xs = np.column_stack(xs)
        blocks.append(xs)
        k += m
        if any(np.abs(xs[i]).max() > bound for i, bound in limits):
            break
    return np.hstack(blocks), grid[:k + 1], ""


def _first_event(traj, idx, outputs, vehicle, fall_limit, swing_stop, saturation):
    """(index, ``Stop``, description) of the first grid point past an event, or
    (None, ``Stop.COMPLETED``, "")."""
    checks = [(np.abs(traj[idx["roll"]]) > fall_limit, Stop.FELL,
               f"the vehicle fell (|roll| > {math.degrees(fall_limit):.0f} deg)")]
    if "swing" in idx:
        checks.append((np.abs(traj[idx["swing"]]) > swing_stop, Stop.SWING_STOP,
                       f"the swing reached its stop (|sigma| > {math.degrees(swing_stop):.0f} deg)"))
    normal, lateral = outputs["normal_load"], outputs["lateral_force"]
    for k, tyre in enumerate((vehicle.rear_tyre, vehicle.front_tyre)):
        ratio = np.abs(lateral[:, k]) / np.maximum(tyre.peak_factor * normal[:, k], 1e-9)
        checks.append((ratio > saturation, Stop.TYRE_SATURATED,
                       f"the {('rear', 'front')[k]} tyre saturated (|Y| > {saturation:.0%} of N D)"))
    first, stop, detail = None, Stop.COMPLETED, ""
    for flags, kind, text in checks:
        hits = np.nonzero(flags)[0]
        if hits.size and (first is None or hits[0] < first):
            first, stop, detail = int(hits[0]), kind, text
    return first, stop, detail
