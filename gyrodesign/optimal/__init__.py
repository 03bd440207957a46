"""Optimal control on the shared non-linear model: OCPs, transcriptions, gyroscope sizing."""

from .ocp import DesignVariable, Limit, OptimalControlProblem
from .plant import Plant, SteerLaw, plant
from .result import OCPResult
from .transcription import Collocation, MultipleShooting, solve

__all__ = ["DesignVariable", "Limit", "OptimalControlProblem", "Plant", "SteerLaw", "plant",
           "OCPResult", "Collocation", "MultipleShooting", "solve"]
