"""gyrodesign: gyroscopic stabilisers for single-track vehicles (Lot & Fleming)."""

__version__ = "0.1.0"
