"""The vessel as the simulation sees it: closed wall rings, the valve region and the insertion pose [mm]."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon


def _ring(points: Any) -> np.ndarray:
    """An (N, 2) float ring without the repeated closing point."""
    ring = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(ring) > 1 and np.array_equal(ring[0], ring[-1]):
        ring = ring[:-1]
    if len(ring) < 3:
        raise ValueError(f"a wall ring needs at least 3 points, got {len(ring)}")
    return ring


@dataclass(frozen=True)
class Vessel:
    """A 2D lumen bounded by closed wall rings.

    ``walls[0]`` is the outer boundary of the lumen, any further rings are holes (tissue islands). Rings are
    (N, 2) arrays [mm] whose last point is not the first (the closure is implicit). The valve polygon is the
    sensitive region of the lumen; the wire enters at ``insertion_point`` along ``insertion_direction``.
    """

    walls: tuple[np.ndarray, ...]
    """Closed wall rings, each (N, 2) [mm]; walls[0] outer boundary, others holes."""
    valve_polygon: np.ndarray
    """(M, 2) closed ring of the sensitive valve region [mm]."""
    insertion_point: np.ndarray
    """(2,) where the wire enters the lumen [mm]."""
    insertion_direction: np.ndarray
    """(2,) unit vector along the vessel into the body."""

    def __post_init__(self) -> None:
        walls = tuple(_ring(w) for w in self.walls)
        if not walls:
            raise ValueError("a vessel needs at least one wall ring")
        direction = np.asarray(self.insertion_direction, dtype=float).reshape(2)
        norm = float(np.hypot(*direction))
        if not norm > 0:
            raise ValueError("insertion_direction must be a non-zero vector")
        object.__setattr__(self, "walls", walls)
        object.__setattr__(self, "valve_polygon", _ring(self.valve_polygon))
        object.__setattr__(self, "insertion_point", np.asarray(self.insertion_point, dtype=float).reshape(2))
        object.__setattr__(self, "insertion_direction", direction / norm)
        lumen = Polygon(walls[0], walls[1:])
        shapely.prepare(lumen)
        object.__setattr__(self, "_lumen", lumen)
        if not self.contains(self.insertion_point[None, :])[0]:
            raise ValueError(f"insertion_point {self.insertion_point.tolist()} is not inside the lumen")

    @classmethod
    def from_arch(cls, arch: Any) -> Vessel:
        """The vessel of a geometry arch (attributes walls, valve_polygon, insertion_point, insertion_direction)."""
        return cls(
            walls=tuple(np.asarray(w, dtype=float) for w in arch.walls),
            valve_polygon=np.asarray(arch.valve_polygon, dtype=float),
            insertion_point=np.asarray(arch.insertion_point, dtype=float),
            insertion_direction=np.asarray(arch.insertion_direction, dtype=float),
        )

    @property
    def lumen(self) -> Polygon:
        """The lumen as a (prepared) shapely polygon [mm]."""
        return self._lumen  # type: ignore[attr-defined]

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(K, 2) points [mm] -> (K,) bool, True strictly inside the lumen."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        return shapely.contains_xy(self.lumen, pts[:, 0], pts[:, 1])

    def wall_segments(self) -> np.ndarray:
        """(S, 2, 2) every straight wall segment [mm], ring by ring, in ring order."""
        return np.concatenate([np.stack([w, np.roll(w, -1, axis=0)], axis=1) for w in self.walls])
