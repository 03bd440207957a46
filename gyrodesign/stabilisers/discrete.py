"""The scheduled stabiliser as a sampled-data controller: what runs on the microcontroller.

At the controller's rate f (sample time T_s = 1/f) it reads the speed u, the commanded
acceleration a_x and a measurement y, and holds a swing torque over the next sample
(zero-order hold).  With full-state feedback y is the paper's ten controlled states
x_c and

    T_cmd = -K(u, a_x) x_c                                                (eq. 22)

with K interpolated as the continuous schedule is (``lookup.table_lookup``).  With the
observer, y is the sensor set of ``observer.SENSORS`` and the state is the predicted
estimate x_bar of x_c: a discrete steady-state Kalman filter in its current-estimate form,
designed at every set-point of the schedule on the reduced model discretised at T_s,

    x_hat = x_bar + M (y - C x_bar),       T_cmd = -K x_hat,
    x_bar' = Phi x_hat + Gamma T,

with Phi = e^(A T_s), Gamma = int_0^T_s e^(A s) ds b_sigma (exact zero-order hold), the
process noise of ``observer.process_covariance`` discretised exactly (Van Loan) and the
sensor noise of ``observer.SENSORS`` sampled (variance / T_s per sample: the continuous
filter's noise, so that the discrete filter tends to it as T_s -> 0); M = P C^T (C P C^T + R)^-1 with P the
prior covariance of the discrete Riccati equation.  Phi, Gamma and M are interpolated
between set-points like K.  The command is then limited: saturated at the swing-torque
limit T_max, and set to zero where it would drive the gimbal further out beyond the
swing-angle limit sigma_max (|sigma| >= sigma_max and T sigma > 0).  The prediction uses
the torque actually applied.

The computation delay (the torque applied at the instant its measurement was taken) is not
modelled: at 1 kHz a controller takes microseconds of its millisecond (``gyrodesign bench``).

``DiscreteController.law`` is this law as one CasADi Function: the sampled-data simulation
(``simulation/sampled.py``) evaluates it and the C export generates its code, so the two are
one expression.  ``sampled_check`` says at which frozen speeds the discrete loop on the full
linear model is stable, and ``slowest_rate`` finds the lowest rate at which it is stable
over a speed range.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from ..errors import ParameterError
from ..model import linearise, vehicle_model
from ..validate import shown
from ..vehicle.parameters import Vehicle
from .active import (CONTROLLED_STATES, GainSchedule, active_vehicle, closed_loop,
                     interpolate_schedule)
from .lookup import flat_table, table_lookup
from .observer import (SENSORS, design_observer, observer_closed_loop, output_matrix,
                       process_covariance)

__all__ = ["DiscreteController", "FilterUndefined", "SampledCheck", "RATE_RANGE", "SWING_LIMIT_DEG",
           "check_speeds", "continuous_growth", "discrete_controller", "sampled_check",
           "slowest_rate"]

# Hz: the rates a controller may be designed for (below 1 Hz no stabiliser holds a weave of
# a few hertz; at 20 kHz e^(A T_s) is so close to I that the discrete Riccati equation of the
# observer fails to solve at some set-points)
RATE_RANGE = (1.0, 1e4)
# deg: CHOSEN swing-angle limit when the gyroscope gives no end-stop, 5 deg inside the
# simulator's hard stop (85 deg), where the run would end
SWING_LIMIT_DEG = 80.0


class FilterUndefined(ParameterError):
    """No discrete Kalman filter at this rate (below about 10 Hz e^(A T_s) is too far from
    I for the Riccati solver): the rate is too slow, not the input wrong."""


@dataclass(frozen=True)
class DiscreteController:
    """A gain schedule sampled at ``rate`` (Hz), with its limits (N m, rad) and, with an
    observer, the tables (n_a, len(observer_speeds), ...) of Phi (10 x 10), Gamma (10) and
    M (10 x sensors) on the observer's grid."""

    schedule: GainSchedule
    rate: float
    torque_limit: float
    swing_limit: float
    transition: np.ndarray | None = None
    input_gain: np.ndarray | None = None
    correction: np.ndarray | None = None
    observer_speeds: tuple[float, ...] = ()
    vehicle_name: str = ""

    @property
    def sample_time(self) -> float:
        return 1.0 / self.rate

    @property
    def observed(self) -> bool:
        return self.correction is not None

    @property
    def measurements(self) -> tuple[str, ...]:
        """The measured signals, in the order of the law's ``y``."""
        return tuple(SENSORS) if self.observed else CONTROLLED_STATES

    @property
    def axes(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The gains' set-points (speeds, accelerations)."""
        return self.schedule.speeds, self.schedule.accelerations

    @property
    def observer_axes(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The observer tables' grid: ``observer_speeds`` and the schedule's accelerations."""
        return self.observer_speeds, self.schedule.accelerations

    def tables(self, speed, acceleration=0.0) -> dict[str, np.ndarray]:
        """K, and with an observer Phi, Gamma and M, at ``speed`` (array) by numpy's
        interpolation (``interpolate_schedule``): the law's lookup, checked against it."""
        out = {"K": self.schedule.at(speed, acceleration)}
        if self.observed:
            for name, table in (("Phi", self.transition), ("Gamma", self.input_gain),
                                ("M", self.correction)):
                out[name] = interpolate_schedule(*self.observer_axes, table, speed, acceleration)
        return out

    @functools.cached_property
    def law(self) -> ca.Function:
        """(speed, acceleration, y, estimate) -> (torque, command, estimate'): one step.
        Without an observer the estimate is not used and comes back unchanged."""
        n, p = len(CONTROLLED_STATES), len(self.measurements)
        u, a = ca.MX.sym("speed"), ca.MX.sym("acceleration")
        y, x_bar = ca.MX.sym("y", p), ca.MX.sym("estimate", n)
        x_hat, lookup = y, functools.partial(table_lookup, self.observer_axes)
        if self.observed:
            C = ca.DM(output_matrix(CONTROLLED_STATES, self.measurements))
            M = ca.reshape(lookup(_column_major(self.correction), n * p, u, a, "correction"), n, p)
            x_hat = x_bar + ca.mtimes(M, y - ca.mtimes(C, x_bar))
        K = table_lookup(self.axes, flat_table(self.schedule.table), n, u, a)
        command = -ca.dot(K, x_hat)
        torque = ca.fmin(ca.fmax(command, -self.torque_limit), self.torque_limit)
        sigma = y[self.measurements.index("swing")]
        outward = ca.logic_and(ca.fabs(sigma) >= self.swing_limit, torque * sigma > 0)
        torque = ca.if_else(outward, 0.0, torque)
        estimate = x_bar
        if self.observed:
            Phi = ca.reshape(lookup(_column_major(self.transition), n * n, u, a, "transition"), n, n)
            Gamma = lookup(flat_table(self.input_gain), n, u, a, "input_gain")
            estimate = ca.mtimes(Phi, x_hat) + Gamma * torque
        return ca.Function("gd_law", [u, a, y, x_bar], [torque, command, estimate],
                           ["speed", "acceleration", "y", "estimate"],
                           ["torque", "command", "estimate_next"])

    def step(self, speed: float, acceleration: float, y, estimate):
        """One step in Python (the law evaluated by CasADi): (torque, command, estimate')."""
        torque, command, estimate = self.law(speed, acceleration, y, estimate)
        return float(torque), float(command), np.asarray(estimate).ravel()


def _column_major(table: np.ndarray) -> np.ndarray:
    """A table of matrices (n_a, n_u, r, c) flattened with each matrix column-major (the
    order of CasADi's reshape), then speed, then acceleration."""
    return np.swapaxes(table, -1, -2).reshape(-1)


def _discretised(a: np.ndarray, b: np.ndarray, W: np.ndarray, T: float):
    """Exact zero-order hold of x' = a x + b T_sigma + noise(W) over T: (Phi, Gamma, W_d),
    W_d = int_0^T e^(a s) W e^(a^T s) ds by Van Loan's block exponential."""
    n = a.shape[0]
    hold = scipy.linalg.expm(np.block([[a, b[:, None]], [np.zeros((1, n + 1))]]) * T)
    van_loan = scipy.linalg.expm(np.block([[-a, W], [np.zeros((n, n)), a.T]]) * T)
    Phi = van_loan[n:, n:].T
    W_d = Phi @ van_loan[:n, n:]
    return hold[:n, :n], hold[:n, n], 0.5 * (W_d + W_d.T)


# m/s: the observer's tables are designed every this much over the schedule's speeds (and at
# its set-points): between set-points as far apart as Table 2's 16 and 80 m/s, an observer
# interpolating Phi between them models the vehicle so badly that its loop has a weave
# growing at 0.16 1/s at 75 m/s where the exact model's filter is stable (-0.99 1/s)
OBSERVER_SPEED_STEP = 1.0


def observer_speeds(schedule: GainSchedule) -> tuple[float, ...]:
    """The schedule's set-points and every ``OBSERVER_SPEED_STEP`` between its ends."""
    low, high = schedule.speeds[0], schedule.speeds[-1]
    grid = np.arange(low, high, OBSERVER_SPEED_STEP)
    return tuple(float(u) for u in np.unique(np.concatenate([grid, schedule.speeds])))


def _observer_tables(vehicle: Vehicle, schedule: GainSchedule, speeds, T: float):
    """Phi, Gamma and M (n_a, n_speeds, ...) at ``speeds`` and the schedule's accelerations."""
    model = vehicle_model(active_vehicle(vehicle))
    C = output_matrix(CONTROLLED_STATES, tuple(SENSORS))
    # the sensors' white noise of observer.SENSORS (its intensity per unit bandwidth, as in
    # the continuous filter) sampled at 1/T: a variance of intensity / T per sample, so that
    # the discrete filter tends to the continuous one as T -> 0
    R = np.diag([SENSORS[s] ** 2 for s in SENSORS]) / T
    tables = ([], [], [])
    for a_x in schedule.accelerations:
        lin = linearise(model, list(speeds), a_x).reduced()
        a, b = lin.standard_form()
        j = lin.input_names.index("swing_torque")
        rows = ([], [], [])
        for k, u in enumerate(speeds):
            W = process_covariance(b[k], lin.input_names, lin.state_names)
            Phi, Gamma, W_d = _discretised(a[k], b[k][:, j], W, T)
            try:
                P = scipy.linalg.solve_discrete_are(Phi.T, C.T, W_d, R)
            except (np.linalg.LinAlgError, ValueError) as exc:
                raise FilterUndefined(f"observer at {u:g} m/s, {a_x:g} m/s^2, {1 / T:g} Hz: "
                                      f"the discrete Kalman filter has no solution ({exc})"
                                      ) from None
            M = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
            for row, value in zip(rows, (Phi, Gamma, M)):
                row.append(value)
        for table, row in zip(tables, rows):
            table.append(row)
    return tuple(np.array(t) for t in tables)


def checked_rate(rate) -> float:
    """``rate`` (Hz) if a finite number in ``RATE_RANGE``; ``ParameterError`` otherwise."""
    low, high = RATE_RANGE
    if not (isinstance(rate, (int, float)) and not isinstance(rate, bool)
            and low <= rate <= high):
        raise ParameterError(f"rate = {shown(rate)} Hz: must be a finite number from "
                             f"{low:g} to {high:g} Hz")
    return float(rate)


def discrete_controller(vehicle: Vehicle, schedule: GainSchedule, rate: float, *,
                        observer: bool = False, torque_limit: float | None = None,
                        swing_limit: float | None = None) -> DiscreteController:
    """``schedule`` sampled at ``rate`` Hz for ``vehicle``, with the discrete Kalman observer
    if ``observer``; limits ``torque_limit`` (N m) and ``swing_limit`` (rad), by default the
    gyroscope's ``max_swing_torque`` (or none) and ``end_stop_deg`` (or ``SWING_LIMIT_DEG``).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> bike = gd.load_vehicle("reference")
    >>> law = gd.discrete_controller(bike, gd.table2_schedule(bike), 400.0)
    >>> law.measurements[6], law.sample_time
    ('roll', 0.0025)
    >>> y = [0.0] * 10
    >>> y[6] = 0.01                                    # 0.01 rad of roll at 20 m/s
    >>> torque, command, _ = law.step(20.0, 0.0, y, [0.0] * 10)
    >>> round(torque, 1)                               # N m
    65.5
    """
    rate = checked_rate(rate)
    gyro = active_vehicle(vehicle).gyroscope
    if torque_limit is None:
        torque_limit = math.inf if gyro.max_swing_torque is None else gyro.max_swing_torque
    if swing_limit is None:
        swing_limit = math.radians(SWING_LIMIT_DEG) if gyro.end_stop is None else gyro.end_stop
    if not torque_limit > 0:
        raise ParameterError(f"swing-torque limit = {torque_limit:g} N m (--torque-limit or "
                             "gyroscope.max_swing_torque): must be > 0 N m")
    if not 0 < swing_limit < math.pi:
        raise ParameterError(f"swing-angle limit = {math.degrees(swing_limit):g} deg "
                             "(--swing-limit or gyroscope.end_stop_deg): must be above 0 and "
                             "below 180 deg")
    tables, grid = (None, None, None), ()
    if observer:
        grid = observer_speeds(schedule)
        tables = _observer_tables(vehicle, schedule, grid, 1.0 / rate)
    return DiscreteController(schedule, rate, float(torque_limit), float(swing_limit),
                              *tables, observer_speeds=grid, vehicle_name=vehicle.name)


def loop_matrices(controller: DiscreteController, lin) -> np.ndarray:
    """The discrete closed loop z' = F z at each speed of ``lin`` (the full linear model, rider
    lean free and unmodelled as for the gains; limits inactive): z = x, or (x, x_bar) with the
    observer."""
    a, b = lin.standard_form()
    j = lin.input_names.index("swing_torque")
    T, n = controller.sample_time, len(lin.state_names)
    S = output_matrix(lin.state_names, CONTROLLED_STATES)            # x_c = S x
    C = output_matrix(CONTROLLED_STATES, controller.measurements)
    t = controller.tables(lin.speeds, lin.acceleration)
    F = []
    for k in range(lin.speeds.size):
        hold = scipy.linalg.expm(np.block([[a[k], b[k][:, j:j + 1]],
                                           [np.zeros((1, n + 1))]]) * T)
        Phi_f, Gamma_f = hold[:n, :n], hold[:n, n:]
        K = t["K"][k][None, :]
        if not controller.observed:
            F.append(Phi_f - Gamma_f @ K @ S)
            continue
        M = t["M"][k]
        # x_hat = M C S x + (I - M C) x_bar, T = -K x_hat
        blend = np.hstack([M @ C @ S, np.eye(C.shape[1]) - M @ C])
        closed = t["Phi"][k] - t["Gamma"][k][:, None] @ K
        F.append(np.block([[np.hstack([Phi_f, np.zeros((n, C.shape[1]))]) - Gamma_f @ K @ blend],
                           [closed @ blend]]))
    return np.array(F)


# m/s: CHOSEN.  Sampling moves the speed at which a mode crosses into instability by an
# amount that vanishes with T_s, so next to a speed where the continuous loop is not stable
# (Table 2's gaps on our reference, the torque-free steady turns of analysis/steady_turn.py)
# every rate fails somewhere.  Within this distance of such a speed the sampled loop is
# excused; everywhere else it must be stable, however slowly the continuous loop decays there.
EXCUSED_SPEED = 0.5
# 1/s: a continuous loop whose largest real part is above -NEUTRAL is not stable there (a
# structurally zero root, a torque-free steady turn)
NEUTRAL = 1e-9


def check_speeds(low: float, high: float) -> np.ndarray:
    """The check's frozen speeds: at least 200, and at most a quarter of ``EXCUSED_SPEED``
    apart, so that where the continuous loop fails is known to well within the excuse."""
    count = max(200, int(math.ceil((high - low) / (EXCUSED_SPEED / 4))) + 1)
    return np.linspace(low, high, count)


@dataclass(frozen=True)
class SampledCheck:
    """Largest |z| of the discrete loop (``radius``, n_a x speeds) and largest real part of
    the continuous loop (``continuous``) at frozen speeds and each design acceleration.

    The rate holds when the sampled loop is stable at every speed except within
    ``EXCUSED_SPEED`` of a speed where the continuous loop itself is not stable (no rate mends
    that: it is the schedule's failure, ``gyrodesign certify``'s business, and is said beside
    the verdict), and there is at least one speed to judge."""

    rate: float
    speeds: np.ndarray
    accelerations: tuple[float, ...]
    radius: np.ndarray
    continuous: np.ndarray

    @property
    def excused(self) -> np.ndarray:
        """(n_a, speeds): within ``EXCUSED_SPEED`` of a speed where the continuous loop is not
        stable, at that acceleration."""
        failing = self.continuous >= -NEUTRAL
        near = np.abs(self.speeds[:, None] - self.speeds[None, :]) <= EXCUSED_SPEED + 1e-12
        return (failing.astype(float) @ near) > 0

    def _flags(self, which: str) -> np.ndarray:
        if which == "continuous":
            return np.any(self.continuous >= -NEUTRAL, axis=0)
        return np.any((self.radius >= 1.0) & ~self.excused, axis=0)

    @property
    def judged(self) -> int:
        """How many (speed, acceleration) points the verdict rests on."""
        return int((~self.excused).sum())

    @property
    def holds(self) -> bool:
        return self.judged > 0 and not self._flags("sampled").any()

    def unstable_speeds(self, which: str = "sampled") -> list[tuple[float, float]]:
        """Speed intervals (at any acceleration) where the sampled loop is unstable and not
        excused (``"sampled"``), or where the continuous one is not stable."""
        return _intervals(self.speeds, self._flags(which))

    def describe(self) -> str:
        span = f"{self.speeds[0]:g}-{self.speeds[-1]:g} m/s"
        if not self.judged:
            return (f"nothing to check over {span}: the continuous loop is stable at none of "
                    "its speeds, so the schedule stabilises nothing there")
        worst = float(self.radius[~self.excused].max())
        where = (f"{self.judged} of {self.radius.size} (speed, acceleration) points, those "
                 f"more than {EXCUSED_SPEED:g} m/s from where the continuous loop is not stable")
        if self.holds:
            text = (f"at {self.rate:g} Hz the sampled loop is stable over {span} at {where} "
                    f"(largest |z| there {worst:.6f})")
        else:
            text = (f"at {self.rate:g} Hz the sampled loop is unstable at "
                    f"{_shown_intervals(self.unstable_speeds())} m/s (largest |z| {worst:.6f}, "
                    f"judged at {where}): the rate is too slow")
        continuous = self.unstable_speeds("continuous")
        if continuous:
            text += (f"; the continuous loop itself is not stable at "
                     f"{_shown_intervals(continuous)} m/s, which no rate mends")
        return text

    def to_dict(self) -> dict:
        return {"rate_hz": self.rate, "holds": self.holds, "judged_points": self.judged,
                "excused_speed_m_per_s": EXCUSED_SPEED,
                "speeds": [float(self.speeds[0]), float(self.speeds[-1]), int(self.speeds.size)],
                "accelerations": list(self.accelerations),
                "largest_radius_judged": (float(self.radius[~self.excused].max())
                                          if self.judged else None),
                "rate_unstable_speeds": self.unstable_speeds(),
                "continuous_unstable_speeds": self.unstable_speeds("continuous")}


def _intervals(speeds: np.ndarray, flags: np.ndarray) -> list[tuple[float, float]]:
    out, start = [], None
    for u, flag in zip(speeds, flags):
        if flag and start is None:
            start = u
        if flag:
            end = u
        elif start is not None:
            out.append((float(start), float(end)))
            start = None
    if start is not None:
        out.append((float(start), float(end)))
    return out


def _shown_intervals(intervals) -> str:
    return ", ".join(f"{a:.3g}" if a == b else f"{a:.3g}-{b:.3g}" for a, b in intervals)


def frozen_models(vehicle: Vehicle, schedule: GainSchedule, speeds) -> list:
    """The full linear model at ``speeds`` at each of the schedule's design accelerations
    (the check's frozen points: the same for every rate tried)."""
    model = vehicle_model(active_vehicle(vehicle))
    return [linearise(model, list(speeds), a_x) for a_x in schedule.accelerations]


def continuous_growth(vehicle: Vehicle, schedule: GainSchedule, speeds, *,
                      observer: bool = False, models: list | None = None) -> np.ndarray:
    """Largest real part (1/s; n_a x speeds) of the continuous loop the sampled one tends to
    as the rate grows: the full-state loop, or with ``observer`` the 22-state loop with the
    continuous Kalman filter of ``observer.design_observer`` (the same noise) on the discrete
    observer's grid; ``models``: ``frozen_models`` already built."""
    models = models or frozen_models(vehicle, schedule, speeds)
    kalman = design_observer(vehicle, schedule, observer_speeds(schedule)) if observer else None
    out = []
    for lin in models:
        loop = (closed_loop(lin, schedule) if kalman is None
                else observer_closed_loop(lin, schedule, kalman))
        out.append(np.linalg.eigvals(loop.standard_form()[0]).real.max(axis=1))
    return np.array(out)


def sampled_check(vehicle: Vehicle, controller: DiscreteController, speeds,
                  continuous: np.ndarray | None = None,
                  models: list | None = None) -> SampledCheck:
    """The discrete loop's largest |z| at each of ``speeds`` (m/s) and each of the schedule's
    design accelerations, frozen, beside ``continuous_growth`` (computed unless given);
    ``models``: ``frozen_models`` already built."""
    speeds = np.asarray(speeds, dtype=float)
    models = models or frozen_models(vehicle, controller.schedule, speeds)
    if continuous is None:
        continuous = continuous_growth(vehicle, controller.schedule, speeds,
                                       observer=controller.observed, models=models)
    radius = [np.abs(np.linalg.eigvals(loop_matrices(controller, lin))).max(axis=1)
              for lin in models]
    return SampledCheck(controller.rate, speeds, controller.schedule.accelerations,
                        np.array(radius), np.asarray(continuous))


# Hz: the rates ``slowest_rate`` tries, 20 % apart, from the fastest down (sampled
# stability is not monotone in the rate with the observer: at 30 Hz a loop may hold that
# fails at 60 Hz)
LADDER = tuple(float(r) for r in np.geomspace(10.0, RATE_RANGE[1], 39))


def slowest_rate(vehicle: Vehicle, schedule: GainSchedule, speeds, *, observer: bool = False,
                 tolerance: float = 0.01) -> float | None:
    """The lowest rate (Hz) from which the check holds at ``speeds`` at every faster rate of
    ``LADDER`` (walked down from 10 kHz to the first that fails), refined by bisection
    (to ``tolerance`` relative) between that ladder rate and the one above it; None when
    even 10 kHz does not hold.  A rate at which the filter cannot be designed does not hold."""
    models = frozen_models(vehicle, schedule, speeds)          # once, for every rate
    continuous = continuous_growth(vehicle, schedule, speeds, observer=observer, models=models)

    def holds(rate: float) -> bool:
        try:
            controller = discrete_controller(vehicle, schedule, rate, observer=observer)
        except ParameterError:
            return False
        return sampled_check(vehicle, controller, speeds, continuous, models).holds

    lowest = None
    for k in range(len(LADDER) - 1, -1, -1):
        if not holds(LADDER[k]):
            break
        lowest = k
    if lowest is None:
        return None
    if lowest == 0:
        return LADDER[0]
    low, high = LADDER[lowest - 1], LADDER[lowest]
    while high / low > 1.0 + tolerance:
        middle = math.sqrt(low * high)
        low, high = (low, middle) if holds(middle) else (middle, high)
    return high
