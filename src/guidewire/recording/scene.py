"""What the MCAP scene and the rerun recording draw, shared so that both show the same picture.

Static geometry comes from a :class:`~guidewire.geometry.Arch` (walls, valve region, centerlines);
colours are RGBA in [0, 1]; sizes are in mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from guidewire.geometry import Arch

WALL_RGBA = (0.55, 0.55, 0.6, 1.0)
VALVE_RGBA = (0.85, 0.1, 0.1, 0.6)
"""The sensitive valve region, red as in the paper's Fig. 1."""
CENTERLINE_RGBA = (0.3, 0.6, 0.9, 0.8)
WIRE_RGBA = (0.1, 0.1, 0.1, 1.0)
TIP_RGBA = (0.95, 0.75, 0.1, 1.0)
TARGET_RGBA = (0.1, 0.75, 0.3, 0.5)
CONTACT_RGBA = (1.0, 0.45, 0.0, 0.85)

WALL_WIDTH_MM = 0.5
CENTERLINE_WIDTH_MM = 0.25
TIP_DIAMETER_MM = 2.0
"""Drawn larger than the wire (0.9 mm) so that the tip stays visible at the scale of the arch."""

CONTACT_RADIUS_MM_PER_SQRT_MN = 1.0
"""A contact circle's area grows with its force: radius = this * sqrt(force [mN]), 1 mm at 1 mN."""
CONTACT_MIN_RADIUS_MM = 0.3
"""Tiny forces still show a dot."""
CONTACT_MAX_RADIUS_MM = 6.0
"""A huge force does not hide the arch."""


def contact_radius_mm(force_uN: np.ndarray) -> np.ndarray:
    """Radius [mm] of the circle drawn at a contact of force ``force_uN`` [uN]."""
    f_mN = np.maximum(np.asarray(force_uN, dtype=float), 0.0) / 1000.0
    return np.clip(CONTACT_RADIUS_MM_PER_SQRT_MN * np.sqrt(f_mN), CONTACT_MIN_RADIUS_MM, CONTACT_MAX_RADIUS_MM)


def rgba8(rgba: tuple[float, float, float, float]) -> tuple[int, int, int, int]:
    """The 0-255 form of an RGBA colour in [0, 1]."""
    return tuple(int(round(255 * c)) for c in rgba)  # type: ignore[return-value]


@dataclass(frozen=True)
class StaticScene:
    """The arch as drawable geometry [mm]."""

    walls: list[np.ndarray]
    """Closed rings, first point repeated at the end."""
    valve: np.ndarray
    """(M, 2) valve region polygon, closed."""
    valve_triangles: np.ndarray
    """(T, 3, 2) triangles that tile the valve region (for a filled drawing)."""
    centerlines: list[np.ndarray]
    """One (N, 2) polyline per centerline edge."""
    insertion_point: np.ndarray
    """(2,) where the wire enters [mm]."""


def _closed(ring: np.ndarray) -> np.ndarray:
    ring = np.asarray(ring, dtype=float)
    return ring if np.array_equal(ring[0], ring[-1]) else np.vstack([ring, ring[:1]])


def _triangles(polygon: np.ndarray) -> np.ndarray:
    """(T, 3, 2) triangles of ``polygon`` (closure implicit or explicit), concave ones included."""
    shape = shapely.Polygon(polygon)
    parts = shapely.get_parts(shapely.constrained_delaunay_triangles(shape))
    return np.array([shapely.get_coordinates(t)[:3] for t in parts]).reshape(-1, 3, 2)


def static_scene(arch: Arch) -> StaticScene:
    """The drawable geometry of ``arch``.

    :param arch: the built arch.
    """
    return StaticScene(
        walls=[_closed(w) for w in arch.walls],
        valve=_closed(arch.valve_polygon),
        valve_triangles=_triangles(arch.valve_polygon),
        centerlines=[np.asarray(e.points, dtype=float) for e in arch.centerlines.edges],
        insertion_point=np.asarray(arch.insertion_point, dtype=float),
    )


def hatch(polygon: np.ndarray, spacing_mm: float) -> list[np.ndarray]:
    """Horizontal segments that fill ``polygon`` at ``spacing_mm``: a filled look with lines only.

    :param polygon: (M, 2) polygon [mm].
    :param spacing_mm: distance between the segments [mm]; draw them at least this wide.
    """
    shape = shapely.Polygon(polygon)
    x0, y0, x1, y1 = shape.bounds
    ys = np.arange(y0 + spacing_mm / 2, y1, spacing_mm)
    lines = shapely.linestrings([[[x0 - 1, y], [x1 + 1, y]] for y in ys])
    cut = shapely.intersection(lines, shape)
    return [shapely.get_coordinates(part) for c in cut for part in shapely.get_parts(c) if not part.is_empty]
