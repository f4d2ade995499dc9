"""The Vessel value: rings, containment, validation."""

from __future__ import annotations

import numpy as np
import pytest
from sim_vessels import ARCH_SEEDS, arch_vessels, straight_vessel

from guidewire.sim import Vessel


def test_contains_is_vectorised_and_strict() -> None:
    vessel = straight_vessel(diameter_mm=18.0)
    points = np.array([[0.0, 10.0], [8.9, 10.0], [9.1, 10.0], [0.0, -6.0]])
    assert vessel.contains(points).tolist() == [True, True, False, False]


def test_rings_lose_the_closing_point_and_the_direction_is_normalised() -> None:
    ring = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0]])
    vessel = Vessel((ring,), ring, np.zeros(2), np.array([0.0, 3.0]))
    assert len(vessel.walls[0]) == 4
    assert np.allclose(vessel.insertion_direction, [0.0, 1.0])


def test_insertion_outside_the_lumen_is_refused() -> None:
    ring = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    with pytest.raises(ValueError, match="insertion_point"):
        Vessel((ring,), ring, np.array([5.0, 0.0]), np.array([0.0, 1.0]))


@pytest.mark.skipif(not arch_vessels(), reason="guidewire.geometry is not there yet")
def test_from_arch() -> None:
    vessels = arch_vessels()
    assert set(vessels) == set(ARCH_SEEDS)
    for vessel in vessels.values():
        assert vessel.contains(vessel.insertion_point[None, :])[0]
        assert abs(np.hypot(*vessel.insertion_direction) - 1.0) < 1e-12
