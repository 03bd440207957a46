"""Helpers shared by the tests."""

import dataclasses


def without_aligning_moment(vehicle):
    """``vehicle`` with both tyres' aligning moment removed: its capsize is then stable over
    the paper's speed range, as the paper's is (studies/capsize_pneumatic_trail.toml)."""
    tyres = {k: dataclasses.replace(getattr(vehicle, k), aligning_coefficient=0.0)
             for k in ("front_tyre", "rear_tyre")}
    return dataclasses.replace(vehicle, **tyres)


def with_gyroscope(vehicle, **changes):
    """``vehicle`` with fields of its gyroscope replaced (SI units, angles in radians)."""
    return dataclasses.replace(vehicle, gyroscope=dataclasses.replace(vehicle.gyroscope, **changes))


def design_loop(vehicle, schedule, speeds):
    """The synthesis design model (active unit, rider lean locked) at ``speeds`` closed by
    ``schedule``: a linear model whose standard form is (A - b K, B)."""
    from gyrodesign.model import linearise, vehicle_model
    from gyrodesign.stabilisers.active import active_vehicle, closed_loop

    design = active_vehicle(dataclasses.replace(
        vehicle, rider=dataclasses.replace(vehicle.rider, lean="locked")))
    return closed_loop(linearise(vehicle_model(design), list(speeds)), schedule)


def peak_swing_and_torque(vehicle, schedule, speeds, initial_roll, duration=20.0):
    """Largest |sigma| (rad) and |T_sigma| (N m) of the design loop (``design_loop``) at each
    frozen speed, started from ``initial_roll`` (rad) with zero rates: exact steps of the
    linear loop (matrix exponential)."""
    import numpy as np
    import scipy.linalg

    lin = design_loop(vehicle, schedule, speeds)
    a, _ = lin.standard_form()
    names = lin.state_names
    x0 = np.zeros(len(names))
    x0[names.index("roll")] = initial_roll
    times = np.linspace(0.0, duration, 2001)
    peaks = []
    for k, u in enumerate(speeds):
        step = scipy.linalg.expm(a[k] * (times[1] - times[0]))
        x, swing, torque = x0.copy(), 0.0, 0.0
        K = schedule.at(u)
        for _ in times:
            swing, torque = max(swing, abs(x[names.index("swing")])), max(torque, abs(K @ x))
            x = step @ x
        peaks.append((swing, torque))
    return peaks


def slip_force_trail(vehicle):
    """``vehicle`` with both tyres' pneumatic trail acting on the slip-generated force only
    (``aligning_moment = "slip_force"``, model/tyres.py)."""
    tyres = {k: dataclasses.replace(getattr(vehicle, k), aligning_moment="slip_force")
             for k in ("front_tyre", "rear_tyre")}
    return dataclasses.replace(vehicle, **tyres)
