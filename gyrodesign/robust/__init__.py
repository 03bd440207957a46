"""Robust analysis: LPV form over speed/acceleration, Lyapunov certificates as LMIs, verification."""
