"""The non-linear closed loop with a sampled-data stabiliser: the controller as it runs on
hardware, at its rate, with a zero-order hold.

Every sample time t_k = k T_s the controller reads the speed, the commanded acceleration
and its measurement (the ten controlled states, or the sensors, read off the non-linear
state as the continuous loop reads them) and returns a swing torque, held until t_{k+1};
CVODES integrates the vehicle (rider, speed target and actuator limits as in
``simulate``) over the sample with that torque.  The controller is any ``step(speed,
acceleration, y, estimate) -> (torque, command, estimate')``: the Python one
(``DiscreteController.step``, the law evaluated by CasADi) or the generated C code loaded
through ctypes (``export.compiled.CompiledController``), so that both are run in the same
loop and compared sample by sample.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import FALLEN_ROLL
from ..stabilisers.active import CONTROLLED_STATES
from ..stabilisers.discrete import DiscreteController
from .integrate import (SimulationResult, _actuator_settings, _check_end_stop, _integrator,
                        _loop_for, _theta, assembled, cvodes_options, start_state,
                        stop_limits)
from .manoeuvre import Manoeuvre
from .rider import RiderGains

__all__ = ["simulate_sampled"]


def simulate_sampled(vehicle, manoeuvre: Manoeuvre, rider: RiderGains,
                     controller: DiscreteController, step=None, *, rtol: float = 1e-6,
                     atol: float = 1e-8, fall_limit: float = FALLEN_ROLL,
                     swing_stop: float = math.radians(85.0), saturation: float = 0.98,
                     initial_state=None, implementation: str = "python") -> SimulationResult:
    """Run ``manoeuvre`` on the non-linear model of ``vehicle`` (active) with ``controller``
    sampled at its rate (the result's samples are its samples); ``step`` replaces its
    Python step (same signature), ``implementation`` names it in the settings.  Two runs
    with the same controller arithmetic are the same to the last bit: the integrator is
    deterministic.

    The output ``swing_torque_command`` is the torque the controller returned at each sample
    (its own limits applied; held until the next), ``swing_torque`` the torque the gimbal got
    (after the actuator's limits and the end-stop).  The run lasts the manoeuvre's duration
    rounded to whole samples.

    Examples
    --------
    >>> import gyrodesign as gd
    >>> from gyrodesign.simulation import tune_rider
    >>> bike = gd.load_vehicle("reference")
    >>> law = gd.discrete_controller(bike, gd.table2_schedule(bike), 400.0)
    >>> turn = gd.cornering(speed=15.0, roll_deg=5.0, duration=0.5)
    >>> run = gd.simulate_sampled(bike, turn, tune_rider(bike, 15.0), law)
    >>> run.stopped_by, run.time.size                  # 0.5 s at 400 Hz
    ('completed', 201)
    """
    _check_end_stop(vehicle, swing_stop)
    step = controller.step if step is None else step
    model, loop = _loop_for(vehicle, manoeuvre, None, held=True)
    theta = np.append(_theta(vehicle, model, manoeuvre, rider, None), 0.0)
    T = controller.sample_time
    count = int(round(manoeuvre.duration / T))
    grid = T * np.arange(count + 1)
    x = start_state(vehicle, model, manoeuvre, initial_state, True)
    one = _integrator(loop.rhs, (T,), cvodes_options(T, manoeuvre, rtol, atol))
    limits = stop_limits(model, fall_limit, swing_stop)
    pick = [CONTROLLED_STATES.index(name) for name in controller.measurements]
    estimate = np.zeros(len(CONTROLLED_STATES))
    states, thetas, failure = [x], [], ""
    for k in range(count):
        speed, a_ref, controlled = (np.asarray(v).ravel() for v in loop.measure(x, grid[k], theta))
        torque, _, estimate = step(float(speed[0]), float(a_ref[0]), controlled[pick], estimate)
        theta = theta.copy()
        theta[-1] = torque
        thetas.append(theta)
        try:
            x = np.asarray(one(x0=x, p=np.concatenate([[grid[k]], theta]))["xf"]).ravel()
        except RuntimeError as exc:
            failure = f"integrator failed at t = {grid[k]:.3f} s ({str(exc).splitlines()[0]})"
            break
        states.append(x)
        if any(abs(x[i]) > bound for i, bound in limits):
            break
    thetas.append(thetas[-1] if thetas else theta)     # the last sample holds the last torque
    n = len(states)
    return assembled(vehicle, manoeuvre, model, loop,
                       (np.column_stack(states), grid[:n], np.column_stack(thetas[:n]), failure),
                       loop.post, (fall_limit, swing_stop, saturation),
                       dict(rider=rider, schedule=controller.schedule.source,
                            controller=dict(rate_hz=controller.rate,
                                            observer=controller.observed,
                                            implementation=implementation),
                            integrator="CVODES (BDF), zero-order hold", rtol=rtol, atol=atol,
                            samples_per_second=controller.rate,
                            actuator=_actuator_settings(vehicle)))
