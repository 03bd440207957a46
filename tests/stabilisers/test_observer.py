"""Kalman observer: the gain solves the filter Riccati equation, and on the design model the
observer loop's eigenvalues are the full-state loop's plus the estimation error's (separation
principle) -- both first principles, independent of python-control."""

import dataclasses

import numpy as np
import pytest
import scipy.linalg

from gyrodesign.model import linearise, vehicle_model
from gyrodesign.stabilisers.active import active_vehicle, closed_loop, table2_schedule
from gyrodesign.stabilisers.observer import (SENSORS, design_observer, observer_closed_loop,
                                             output_matrix, process_covariance)


@pytest.fixture(scope="module")
def setup(reference):
    active = active_vehicle(reference)
    schedule = table2_schedule(active)
    return active, schedule, design_observer(active, schedule)


def test_gain_is_the_filter_riccati_solution(setup):
    """L = P C^T R^-1 with P from scipy's Riccati solver, and A - L C stable."""
    active, schedule, observer = setup
    lin = linearise(vehicle_model(active), list(schedule.speeds)).reduced()
    a, b = lin.standard_form()
    C = output_matrix(lin.state_names, tuple(SENSORS))
    R = np.diag([SENSORS[s] ** 2 for s in SENSORS])
    for k in range(lin.speeds.size):
        L = observer.gains[0, k]
        assert np.linalg.eigvals(a[k] - L @ C).real.max() < 0
        W = process_covariance(b[k], lin.input_names, lin.state_names)
        P = scipy.linalg.solve_continuous_are(a[k].T, C.T, W, R)
        np.testing.assert_allclose(L, P @ C.T @ np.linalg.inv(R), rtol=1e-5,
                                   atol=1e-8 * np.abs(L).max())


def test_separation_principle_on_the_design_model(setup):
    """Lean locked, the plant is the design model: eig = eig(A - bK) U eig(A - LC)."""
    active, schedule, observer = setup
    locked = dataclasses.replace(active, rider=dataclasses.replace(active.rider, lean="locked"))
    lin = linearise(vehicle_model(locked), [2.0, 30.0])
    loop = observer_closed_loop(lin, schedule, observer)
    a_loop, _ = loop.standard_form()
    a_full, _ = closed_loop(lin, schedule).standard_form()
    a_red, _ = lin.reduced().standard_form()
    C = output_matrix(lin.reduced().state_names, tuple(SENSORS))
    L = observer.at(lin.speeds)
    for k in range(2):
        expected = np.concatenate([np.linalg.eigvals(a_full[k]),
                                   np.linalg.eigvals(a_red[k] - L[k] @ C)])
        got = np.linalg.eigvals(a_loop[k])
        # Match every expected root to the nearest computed one.
        gap = np.abs(expected[:, None] - got[None, :]).min(axis=1)
        assert np.all(gap <= 1e-6 * np.maximum(np.abs(expected), 1.0))
