"""Non-linear time-domain simulation: manoeuvres, rider model, integration (paper secs. 4-5)."""

from .integrate import SimulationResult, Stop, simulate
from .manoeuvre import (MANOEUVRES, Manoeuvre, braking, cornering, lean_in_profile,
                        load_manoeuvre, resolve_manoeuvre, standstill_recovery)
from .rider import RiderGains, tune_rider

__all__ = ["MANOEUVRES", "Manoeuvre", "RiderGains", "SimulationResult", "Stop", "braking",
           "cornering", "lean_in_profile", "load_manoeuvre", "resolve_manoeuvre", "simulate",
           "standstill_recovery", "tune_rider"]
