"""Fixtures of the simulation tests (vessels and config from sim_vessels)."""

from __future__ import annotations

import pytest

from guidewire.config import SimConfig
from guidewire.sim import Vessel
from sim_vessels import bent_vessel, sim_config, straight_vessel


@pytest.fixture(scope="session")
def cfg() -> SimConfig:
    return sim_config()


@pytest.fixture(scope="session")
def straight() -> Vessel:
    return straight_vessel()


@pytest.fixture(scope="session")
def wide() -> Vessel:
    """A tube so wide that the wire never touches it: free-wire kinematics."""
    return straight_vessel(diameter_mm=80.0)


@pytest.fixture(scope="session")
def bent() -> Vessel:
    return bent_vessel()
