"""Shared fixtures: the shipped vehicles and their variants.

The suite runs the interpreter (``GYRODESIGN_COMPILE=never`` unless set): on a fresh machine
every OCP structure solved twice would otherwise be compiled, minutes in all, and compiled
code computes the interpreter's bits (``tests/test_native.py``, which compiles).
"""

import dataclasses
import os

import pytest

from gyrodesign.model import vehicle_model
from gyrodesign.vehicle import load_vehicle

os.environ.setdefault("GYRODESIGN_COMPILE", "never")


@pytest.fixture(scope="session")
def reference():
    return load_vehicle("reference")


@pytest.fixture(scope="session")
def original(reference):
    """The paper's original motorcycle: no gyroscope."""
    return dataclasses.replace(reference, gyroscope=None)


@pytest.fixture(scope="session")
def paper_like(reference):
    """The reference with the paper's stable capsize (aligning moment removed)."""
    from tests.helpers import without_aligning_moment

    return without_aligning_moment(reference)


@pytest.fixture(scope="session")
def reference_model(reference):
    return vehicle_model(reference)

