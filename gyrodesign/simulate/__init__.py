"""Non-linear time-domain simulation: manoeuvres, rider model, integration (paper secs. 4-5)."""

from .integrate import SimulationResult, simulate
from .manoeuvre import Manoeuvre, cornering, lean_in_profile
from .rider import RiderGains, tune_rider

__all__ = ["Manoeuvre", "RiderGains", "SimulationResult", "cornering", "lean_in_profile",
           "simulate", "tune_rider"]
