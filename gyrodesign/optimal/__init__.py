"""Optimal control on the shared non-linear model: OCPs, transcriptions, gyroscope sizing.

Problems are built in code (``scenarios.py``, ``cornering.py``) and solved by ``solve``::

    >>> import math
    >>> import gyrodesign as gd
    >>> from gyrodesign.optimal import SwingLimits, standstill_recovery
    >>> bike = gd.load_vehicle("reference")
    >>> problem = standstill_recovery(bike, roll=math.radians(5.0), duration=3.0,
    ...                               limits=SwingLimits(swing_torque=100.0))
    >>> [lim.label for lim in problem.limits]
    ['roll_angle', 'swing_angle', 'swing_torque', 'swing_rate']
"""

from .cornering import lean_in, minimum_time
from .ocp import DesignVariable, Limit, OptimalControlProblem, Pulse
from .plant import Plant, SteerLaw, plant
from .result import OCPResult
from .scenarios import (SwingLimits, braking_to_stop, largest_recoverable_roll,
                        minimum_angular_momentum, standstill_recovery)
from .transcription import Collocation, MultipleShooting, solve

__all__ = ["DesignVariable", "Limit", "OptimalControlProblem", "Pulse", "Plant", "SteerLaw",
           "plant", "OCPResult", "Collocation", "MultipleShooting", "solve", "SwingLimits",
           "standstill_recovery", "minimum_angular_momentum", "largest_recoverable_roll",
           "braking_to_stop", "lean_in", "minimum_time"]
