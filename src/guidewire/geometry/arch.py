"""The 2D aortic arch phantom of the paper's Fig. 1, built from ``params.yaml``'s ``geometry`` section.

Layout (mm, y up): the descending aorta rises at +x from its closed distal end, where the wire is
inserted; the arch is a half circle on top; the ascending aorta descends at -x to the aortic valve,
whose lower part is the sensitive valve region. Straight branches leave the top of the arch (the
brachiocephalic trunk, splitting into right subclavian and right common carotid; the left common
carotid; the left subclavian). The lumen is the union of the vessel tubes with the concave corners at
the junctions rounded; its boundary is the wall. All vessel ends are closed: the wire enters through no
opening, its base is held at the insertion point inside the lumen.

A seeded variant scales the whole arch by a width factor (x), a height factor (y) and all diameters by a
diameter factor, each uniform in ``[scale_min, scale_max]``, and jitters every branch's arch angle and
direction by up to ``angle_jitter_deg``. The arch's half circle then becomes a half ellipse.

``arch.json`` schema (``"schema": "guidewire.arch/1"``, lengths in mm)::

    units          {"length": "mm"}
    variation      {"seed", "width_scale", "height_scale", "diameter_scale", "angle_jitter_deg": {branch: [arch, direction]}}
    params         the geometry section the arch was built from
    walls          list of closed rings [[x, y], ...]; last point != first (closure implicit);
                   walls[0] is the outer boundary of the lumen (counter-clockwise), the rest are holes
    lumen_area_mm2 area of the lumen
    centerlines    {"spacing_mm", "nodes": [{"name", "point"}],
                    "edges": [{"name", "vessel", "start", "end", "diameter_mm", "length_mm", "points"}]}
                   start/end are node indices; points are samples from start to end node, both included
    regions        {"valve": {"polygon": ring, "length_mm"},
                    "targets": [{"edge", "vessel", "s_min_mm", "s_max_mm"}]}  (arc length along the edge)
    insertion      {"point", "direction" (unit, into the body), "edge", "s_mm"}
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon
from shapely.geometry.polygon import orient

from guidewire.config import ConfigError, GeometryConfig, to_plain
from guidewire.geometry.centerline import CenterlineGraph, Edge

SCHEMA = "guidewire.arch/1"
COORD_DECIMALS = 6
"""Coordinates are rounded to 1 nm: far below any physical scale, and it keeps arch.json stable."""
VALVE_REGION_OVERHANG_MM = 1.0
"""The valve polygon reaches this far past the walls so that wall segments on its edge lie inside it."""
END_WALL_CLEARANCE_MM = 1.0
"""The aorta's closed end walls stand this far beyond its centerline ends, which so lie inside the lumen."""


@dataclass(frozen=True)
class TargetRegion:
    """Part of a branch centerline where targets may lie: ``s_min_mm <= s <= s_max_mm`` along ``edge``."""

    edge: int
    vessel: str
    s_min_mm: float
    s_max_mm: float

    @property
    def length_mm(self) -> float:
        return self.s_max_mm - self.s_min_mm


@dataclass(frozen=True)
class Variation:
    """The factors and jitters a seeded variant applied (all neutral for the fixed arch)."""

    seed: int | None = None
    width_scale: float = 1.0
    height_scale: float = 1.0
    diameter_scale: float = 1.0
    angle_jitter_deg: dict[str, tuple[float, float]] = field(default_factory=dict)
    """Per branch: (arch angle jitter, direction jitter) [deg]."""


@dataclass(frozen=True)
class Arch:
    """A built arch: walls, centerline graph, valve and target regions, insertion point."""

    walls: list[np.ndarray]
    centerlines: CenterlineGraph
    valve_polygon: np.ndarray
    valve_length_mm: float
    target_regions: list[TargetRegion]
    insertion_point: np.ndarray
    insertion_direction: np.ndarray
    insertion_edge: int
    insertion_s_mm: float
    params: dict[str, Any]
    variation: Variation

    @property
    def lumen(self) -> Polygon:
        """The lumen as a shapely polygon (walls[0] outside, the rest holes)."""
        return Polygon(self.walls[0], self.walls[1:])

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(K,) True where a point of ``points`` ((2,) or (K, 2) [mm]) lies strictly inside the lumen."""
        p = np.atleast_2d(points)
        return shapely.contains_xy(self.lumen, p[:, 0], p[:, 1])

    @property
    def target_length_mm(self) -> float:
        """Total centerline length of the target region [mm]."""
        return float(sum(r.length_mm for r in self.target_regions))

    def target_at(self, u: float | np.ndarray) -> np.ndarray:
        """Target point(s) [mm] at fraction ``u`` in [0, 1) of the target region's total length.

        ``u`` uniform gives targets uniform along the branch centerlines.
        """
        lengths = np.array([r.length_mm for r in self.target_regions])
        bounds = np.concatenate([[0.0], np.cumsum(lengths)])
        along = np.asarray(u, dtype=float) * bounds[-1]
        k = np.clip(np.searchsorted(bounds, along, side="right") - 1, 0, len(lengths) - 1)
        points = [
            self.centerlines.position(self.target_regions[i].edge, self.target_regions[i].s_min_mm + a - bounds[i])
            for i, a in zip(np.atleast_1d(k), np.atleast_1d(along))
        ]
        return np.asarray(points[0] if np.ndim(u) == 0 else points)

    def sample_target(self, rng: np.random.Generator) -> np.ndarray:
        """One target [mm] drawn uniformly from the target region with ``rng``."""
        return self.target_at(float(rng.uniform()))

    # ------------------------------------------------------------------------------ (de)serialise
    def to_dict(self) -> dict[str, Any]:
        g = self.centerlines
        v = self.variation
        return {
            "schema": SCHEMA,
            "units": {"length": "mm"},
            "variation": {
                "seed": v.seed,
                "width_scale": v.width_scale,
                "height_scale": v.height_scale,
                "diameter_scale": v.diameter_scale,
                "angle_jitter_deg": {k: list(j) for k, j in v.angle_jitter_deg.items()},
            },
            "params": self.params,
            "walls": [_coords(w) for w in self.walls],
            "lumen_area_mm2": round(self.lumen.area, 3),
            "centerlines": {
                "spacing_mm": self.params["spacing_mm"],
                "nodes": [{"name": n, "point": _coords(p)} for n, p in zip(g.node_names, g.node_points)],
                "edges": [
                    {
                        "name": e.name,
                        "vessel": e.vessel,
                        "start": e.start,
                        "end": e.end,
                        "diameter_mm": e.diameter_mm,
                        "length_mm": round(e.length_mm, COORD_DECIMALS),
                        "points": _coords(e.points),
                    }
                    for e in g.edges
                ],
            },
            "regions": {
                "valve": {"polygon": _coords(self.valve_polygon), "length_mm": self.valve_length_mm},
                "targets": [
                    {"edge": r.edge, "vessel": r.vessel, "s_min_mm": r.s_min_mm, "s_max_mm": r.s_max_mm}
                    for r in self.target_regions
                ],
            },
            "insertion": {
                "point": _coords(self.insertion_point),
                "direction": _coords(self.insertion_direction),
                "edge": self.insertion_edge,
                "s_mm": self.insertion_s_mm,
            },
        }

    def to_json(self) -> str:
        """Deterministic JSON text (same arch, same bytes)."""
        return json.dumps(self.to_dict(), separators=(",", ":")) + "\n"

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Arch:
        if data.get("schema") != SCHEMA:
            raise ValueError(f"schema is {data.get('schema')!r}, expected {SCHEMA!r}")
        c = data["centerlines"]
        edges = [
            Edge(e["name"], e["vessel"], e["start"], e["end"], e["diameter_mm"], np.asarray(e["points"], dtype=float))
            for e in c["edges"]
        ]
        graph = CenterlineGraph([n["name"] for n in c["nodes"]], np.array([n["point"] for n in c["nodes"]]), edges)
        v = data["variation"]
        regions = data["regions"]
        ins = data["insertion"]
        return cls(
            walls=[np.asarray(w, dtype=float) for w in data["walls"]],
            centerlines=graph,
            valve_polygon=np.asarray(regions["valve"]["polygon"], dtype=float),
            valve_length_mm=regions["valve"]["length_mm"],
            target_regions=[TargetRegion(**r) for r in regions["targets"]],
            insertion_point=np.asarray(ins["point"], dtype=float),
            insertion_direction=np.asarray(ins["direction"], dtype=float),
            insertion_edge=ins["edge"],
            insertion_s_mm=ins["s_mm"],
            params=data["params"],
            variation=Variation(
                v["seed"], v["width_scale"], v["height_scale"], v["diameter_scale"],
                {k: tuple(j) for k, j in v["angle_jitter_deg"].items()},
            ),
        )


def load_arch(path: str | Path) -> Arch:
    """Read ``arch.json``; a missing, truncated or foreign file raises ConfigError naming it."""
    path = Path(path)
    try:
        return Arch.from_dict(json.loads(path.read_text()))
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found (run the geometry stage: dvc repro geometry)") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{path}: not a valid arch file ({exc})") from None


def _coords(a: np.ndarray) -> list:
    return np.round(np.asarray(a, dtype=float), COORD_DECIMALS).tolist()


# ---------------------------------------------------------------------------------------------- build
def draw_variation(cfg: GeometryConfig, seed: int | None) -> Variation:
    """The scale factors and angle jitters of variant ``seed`` (``None``: the fixed arch)."""
    if seed is None:
        return Variation()
    rng = np.random.default_rng(seed)
    v = cfg.variation
    width, height, diameter = (float(x) for x in rng.uniform(v.scale_min, v.scale_max, size=3))
    jitter = {
        name: tuple(float(x) for x in rng.uniform(-v.angle_jitter_deg, v.angle_jitter_deg, size=2))
        for name in cfg.branches
    }
    return Variation(seed, width, height, diameter, jitter)


def _densify(points: np.ndarray, spacing_mm: float) -> np.ndarray:
    """Insert points so that no two neighbours are more than ``spacing_mm`` apart (endpoints kept exactly)."""
    out = [points[:1]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, math.ceil(np.linalg.norm(b - a) / spacing_mm - 1e-9))
        t = np.arange(1, n + 1)[:, None] / n
        out.append(a + t * (b - a))
    return np.concatenate(out)


def _extend_ends(points: np.ndarray, by_mm: float) -> np.ndarray:
    """The polyline with both end segments lengthened by ``by_mm``."""
    head = points[0] - by_mm * _unit(points[1] - points[0])
    tail = points[-1] + by_mm * _unit(points[-1] - points[-2])
    return np.concatenate([[head], points, [tail]])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _aorta_keypoints(cfg: GeometryConfig, junction_deg: list[float]) -> tuple[np.ndarray, list[int]]:
    """Aorta centerline from the distal end to the valve (unscaled), and the indices of the junctions.

    The arch is sampled at 0.5 deg plus the exact junction angles, so that junctions are samples.
    """
    a = cfg.aorta
    r, d = a.arch_radius_mm, a.descending_length_mm
    angles = np.unique(np.concatenate([np.arange(0.0, 180.0, 0.5), [180.0], junction_deg]))
    arch = np.stack([r * np.cos(np.radians(angles)), d + r * np.sin(np.radians(angles))], axis=1)
    points = np.concatenate([[[r, 0.0]], arch, [[-r, d - a.ascending_length_mm]]])
    index = [1 + int(np.flatnonzero(angles == j)[0]) for j in junction_deg]
    return points, index


class _Builder:
    """Assembles nodes, edges and tubes; one instance builds one arch."""

    def __init__(self, cfg: GeometryConfig, variation: Variation) -> None:
        self.cfg = cfg
        self.var = variation
        self.scale = np.array([variation.width_scale, variation.height_scale])
        self.node_names: list[str] = []
        self.node_points: list[np.ndarray] = []
        self.edges: list[Edge] = []
        self.tubes: dict[str, Polygon] = {}
        self.centerline_of: dict[str, np.ndarray] = {}

    def diameter(self, vessel: str) -> float:
        base = self.cfg.aorta.diameter_mm if vessel == "aorta" else self.cfg.branches[vessel].diameter_mm
        return base * self.var.diameter_scale

    def node(self, name: str, point: np.ndarray) -> int:
        if name in self.node_names:
            return self.node_names.index(name)
        self.node_names.append(name)
        self.node_points.append(np.asarray(point, dtype=float))
        return len(self.node_names) - 1

    def add_edge(self, name: str, vessel: str, start: str, end: str, points: np.ndarray) -> None:
        # A hair below the spacing, so that rounding to COORD_DECIMALS never pushes a gap above it.
        points = _densify(points, self.cfg.spacing_mm - 10.0 ** (1 - COORD_DECIMALS))
        i, j = self.node(start, points[0]), self.node(end, points[-1])
        self.edges.append(Edge(name, vessel, i, j, self.diameter(vessel), points))

    def angle(self, name: str, which: int) -> float:
        b = self.cfg.branches[name]
        base = b.arch_angle_deg if which == 0 else b.direction_deg
        return base + self.var.angle_jitter_deg.get(name, (0.0, 0.0))[which]

    def build_aorta(self) -> None:
        on_aorta = sorted(
            (self.angle(n, 0), n) for n, b in self.cfg.branches.items() if b.parent == "aorta"
        )
        points, index = _aorta_keypoints(self.cfg, [a for a, _ in on_aorta])
        points = points * self.scale
        self.centerline_of["aorta"] = points
        tube = _extend_ends(points, END_WALL_CLEARANCE_MM)
        self.tubes["aorta"] = LineString(tube).buffer(self.diameter("aorta") / 2, quad_segs=32, cap_style="flat")
        cuts = [0, *index, len(points) - 1]
        names = ["aorta_distal", *(f"{n}_origin" for _, n in on_aorta), "valve"]
        for k in range(len(cuts) - 1):
            segment = points[cuts[k] : cuts[k + 1] + 1]
            self.add_edge(f"aorta[{k}]", "aorta", names[k], names[k + 1], segment)

    def build_branch(self, name: str) -> None:
        b = self.cfg.branches[name]
        if b.parent == "aorta":
            start_name = f"{name}_origin"
        else:
            start_name = f"{b.parent}_end"
        start = self.node_points[self.node_names.index(start_name)]
        # Direction and length are of the unscaled branch; the variant scales its end point.
        theta = math.radians(self.angle(name, 1))
        offset = b.length_mm * np.array([math.cos(theta), math.sin(theta)]) * self.scale
        points = np.stack([start, start + offset])
        self.centerline_of[name] = points
        self.tubes[name] = LineString(points).buffer(self.diameter(name) / 2, quad_segs=32, cap_style="round")
        self.add_edge(name, name, start_name, f"{name}_end", points)

    def build_centerlines(self) -> CenterlineGraph:
        self.build_aorta()
        done = {"aorta"}
        while len(done) <= len(self.cfg.branches):  # parents before children
            for name, b in self.cfg.branches.items():
                if name not in done and b.parent in done:
                    self.build_branch(name)
                    done.add(name)
        return CenterlineGraph(self.node_names, np.array(self.node_points), self.edges)


def _lumen(tubes: dict[str, Polygon], fillet_mm: float, wall_segment_mm: float) -> Polygon:
    """Union of the tubes, concave corners rounded (a morphological closing), walls segmentised."""
    union = shapely.union_all(list(tubes.values()))
    if fillet_mm > 0:
        union = union.buffer(fillet_mm, quad_segs=16).buffer(-fillet_mm, quad_segs=16)
    if not isinstance(union, Polygon):
        raise ConfigError("geometry: the vessels do not form one connected lumen; check the branch angles")
    return orient(shapely.segmentize(union.simplify(1e-4), wall_segment_mm), sign=1.0)


def _rings(lumen: Polygon) -> list[np.ndarray]:
    rings = [lumen.exterior, *lumen.interiors]
    return [np.asarray(r.coords)[:-1] for r in rings]


def _valve_region(graph: CenterlineGraph, length_mm: float) -> np.ndarray:
    """Polygon of the lowest ``length_mm`` of the ascending aorta, reaching just past the walls."""
    valve = graph.node_index("valve")
    edge = next(i for i, e in enumerate(graph.edges) if e.end == valve)
    total = graph.lengths_mm[edge]
    if length_mm > total:
        raise ConfigError(
            f"geometry.valve_region_length_mm must be <= {total:.1f} (the aorta below the last branch), "
            f"got {length_mm:g}"
        )
    s = np.linspace(total - length_mm, total, 64)
    line = graph.position(edge, s)
    beyond = END_WALL_CLEARANCE_MM + VALVE_REGION_OVERHANG_MM
    line = np.concatenate([line, [line[-1] + beyond * graph.heading(edge, total)]])
    radius = graph.radius(edge) + VALVE_REGION_OVERHANG_MM
    ring = LineString(line).buffer(radius, cap_style="flat", quad_segs=4).exterior
    return np.asarray(orient(Polygon(ring), 1.0).exterior.coords)[:-1]


def _target_regions(b: _Builder, graph: CenterlineGraph) -> list[TargetRegion]:
    """Per branch edge: from where it leaves its parent's lumen to ``target_end_margin_mm`` before its end."""
    has_children = {br.parent for br in b.cfg.branches.values()}
    regions = []
    for i, edge in enumerate(graph.edges):
        if edge.vessel == "aorta":
            continue
        parent = b.tubes[b.cfg.branches[edge.vessel].parent]
        inside = shapely.contains_xy(parent, edge.points[:, 0], edge.points[:, 1])
        outside_from = int(np.flatnonzero(inside)[-1]) + 1 if inside.any() else 0
        s_min = float(edge.arc_length[min(outside_from, len(edge.points) - 1)])
        margin = 0.0 if edge.vessel in has_children else b.cfg.target_end_margin_mm
        s_max = edge.length_mm - margin
        if s_max <= s_min:
            raise ConfigError(
                f"geometry.branches.{edge.vessel}.length_mm leaves no target region "
                f"({edge.length_mm:.1f} mm long, {s_min:.1f} mm inside its parent, margin {margin:g} mm)"
            )
        regions.append(TargetRegion(i, edge.vessel, round(s_min, COORD_DECIMALS), round(s_max, COORD_DECIMALS)))
    return regions


def build_arch(cfg: GeometryConfig, variation_seed: int | None = None) -> Arch:
    """Build the arch of ``cfg``; ``variation_seed`` (default: ``cfg.variation.seed``) picks a variant."""
    seed = cfg.variation.seed if variation_seed is None else variation_seed
    variation = draw_variation(cfg, seed)
    builder = _Builder(cfg, variation)
    graph = builder.build_centerlines()
    lumen = _lumen(builder.tubes, cfg.fillet_radius_mm, cfg.wall_segment_mm)
    descending = graph.edges[0]
    if cfg.insertion_offset_mm >= descending.length_mm:
        raise ConfigError(
            f"geometry.insertion_offset_mm must be < {descending.length_mm:.1f} (the aorta below the first "
            f"branch), got {cfg.insertion_offset_mm:g}"
        )
    insertion = graph.position(0, cfg.insertion_offset_mm)
    arch = Arch(
        walls=_rings(lumen),
        centerlines=graph,
        valve_polygon=_valve_region(graph, cfg.valve_region_length_mm),
        valve_length_mm=cfg.valve_region_length_mm,
        target_regions=_target_regions(builder, graph),
        insertion_point=insertion,
        insertion_direction=graph.heading(0, cfg.insertion_offset_mm),
        insertion_edge=0,
        insertion_s_mm=cfg.insertion_offset_mm,
        params=to_plain(cfg),
        variation=variation,
    )
    # Round-trip through the file format so that a built arch and a loaded one are the same numbers.
    return Arch.from_dict(json.loads(arch.to_json()))
