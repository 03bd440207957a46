"""Stabilisers: passive gyroscope configurations (and, later, active control)."""

from .passive import STABILISERS, critical_damping, natural_frequency, with_stabiliser

__all__ = ["STABILISERS", "critical_damping", "natural_frequency", "with_stabiliser"]
