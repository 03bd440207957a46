"""Shared fixtures: the shipped vehicles and their variants."""

import dataclasses

import pytest

from gyrodesign.model import vehicle_model
from gyrodesign.vehicle import load_vehicle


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

