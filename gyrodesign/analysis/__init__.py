"""Analyses on the linear model: modes and critical speeds, frequency responses, cornering."""

from .modes import Mode, ModeSweep, classify, eigen_sweep, vehicle_modes
from .tracking import modal_assurance, track_modes

__all__ = ["Mode", "ModeSweep", "classify", "eigen_sweep", "modal_assurance", "track_modes",
           "vehicle_modes"]
