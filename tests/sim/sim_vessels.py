"""Vessel fixtures for the simulation tests: a straight tube, a bent tube and the project's arches."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from shapely.geometry import LineString

from guidewire.config import SimConfig
from guidewire.sim import Vessel

ROOT = Path(__file__).resolve().parents[2]
ARCH_SEEDS = (None, 1, 3, 4)


def tube(centerline: list[tuple[float, float]], diameter_mm: float, valve_from: int = -2) -> LineString:
    """The lumen of a tube of ``diameter_mm`` around a polyline, with flat closed ends."""
    return LineString(centerline).buffer(diameter_mm / 2, cap_style="flat")


def straight_vessel(diameter_mm: float = 18.0, length_mm: float = 400.0) -> Vessel:
    """A straight tube along +y; insertion at the origin, 5 mm above its closed lower end."""
    lumen = tube([(0.0, -5.0), (0.0, length_mm)], diameter_mm)
    valve = tube([(0.0, length_mm - 30.0), (0.0, length_mm)], diameter_mm)
    return Vessel(
        walls=(np.asarray(lumen.exterior.coords)[:-1],),
        valve_polygon=np.asarray(valve.exterior.coords),
        insertion_point=np.array([0.0, 0.0]),
        insertion_direction=np.array([0.0, 1.0]),
    )


def bent_vessel(diameter_mm: float = 18.0, radius_mm: float = 30.0) -> Vessel:
    """A U-bend like the aorta: up 100 mm at x = +R, a half circle of radius R, down to y = 40 at x = -R."""
    theta = np.linspace(0.0, np.pi, 60)
    arc = np.c_[radius_mm * np.cos(theta), 100.0 + radius_mm * np.sin(theta)]
    line = np.vstack([[(radius_mm, -5.0)], arc, [(-radius_mm, 40.0)]])
    lumen = tube([tuple(p) for p in line], diameter_mm)
    valve = tube([(-radius_mm, 40.0), (-radius_mm, 65.0)], diameter_mm)
    return Vessel(
        walls=(np.asarray(lumen.exterior.coords)[:-1],),
        valve_polygon=np.asarray(valve.exterior.coords),
        insertion_point=np.array([radius_mm, 0.0]),
        insertion_direction=np.array([0.0, 1.0]),
    )


def sim_config(**changes: object) -> SimConfig:
    """The project's ``sim`` section from params.yaml, with changes."""
    raw = yaml.safe_load((ROOT / "params.yaml").read_text())["sim"]
    return SimConfig(**{**raw, **changes})


def arch_vessels() -> dict[int | None, Vessel]:
    """The project's arch and a few seeded variants; empty while the geometry package is not there."""
    try:
        from guidewire.config import GeometryConfig
        from guidewire.geometry import build_arch
    except ImportError:
        return {}
    geometry = GeometryConfig.model_validate(yaml.safe_load((ROOT / "params.yaml").read_text())["geometry"])
    return {seed: Vessel.from_arch(build_arch(geometry, variation_seed=seed)) for seed in ARCH_SEEDS}


