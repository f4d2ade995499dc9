"""One arch of the family: its type, variant and sizes drawn from a seed, built by ``guidewire.geometry``.

**Arch type** (the classification used to plan carotid and supra-aortic interventions; Madhwal et al.
2008): the vertical distance from the origin of the brachiocephalic trunk (BCT) to the top of the arch's
outer curvature, in diameters of the left common carotid artery (LCCA): type I below 1, type II 1 to 2,
type III above 2. Higher types (more common with age, as the arch unfolds) need the wire to turn back
more sharply into the BCT. In this 2D model the arch is a half circle of centerline radius R and lumen
diameter D, so an origin at arch angle theta (0 = top of the descending limb, 180 = top of the ascending
limb) lies (R + D/2)(1 - sin theta) below the top: the draw picks the distance in the type's interval
and solves for theta on the ascending side.

**Bovine variants** (Layton et al. 2006: the most common variant of the branching pattern, in two forms;
Pop and Safian: a common origin of BCT and LCCA in about a quarter of angiograms, the LCCA from the BCT
in a further 7%), each drawn with its probability in ``variant_shares``:

- ``common_origin``: the LCCA and the BCT open into the arch through one shared ostium (their centerlines
  leave the arch a quarter of their summed diameters apart, so the openings overlap by half) and part in
  a V: the LCCA runs from there to where the arch's ordinary LCCA would end (the neck does not move);
- ``lcca_from_bct``: the LCCA leaves the end of the BCT beside the right subclavian (RSA) and right common
  carotid (RCCA) instead of the arch.

**Sizes**: arch radius, aortic diameter and a common scale of the branch diameters are uniform in their
ranges around the phantom of ``params.yaml`` (the paper's phantom is not life size; the ranges are a
choice, not population statistics); branch directions follow the origin (a branch further down the
ascending side leans further right) plus a uniform jitter. The LCCA and left subclavian (LSA) origins
follow the BCT towards the descending side, with a drawn length of wall between neighbouring openings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from shapely.geometry import LineString
from pydantic import BaseModel, ConfigDict, Field, model_validator

from guidewire.config import BranchConfig, ConfigError, GeometryConfig
from guidewire.geometry import Arch, build_arch
from guidewire.geometry.centerline import Edge

ARCH_TYPES = ("I", "II", "III")
VARIANTS = ("ordinary", "common_origin", "lcca_from_bct")
"""The branching patterns: three origins on the arch, and the two bovine forms."""
COMMON_OSTIUM_OFFSET = 0.25
"""In the common-origin form the LCCA's centerline leaves the arch this fraction of the BCT's and the
LCCA's summed diameters from the BCT's (half of where two separate openings would just touch)."""
COMMON_OSTIUM_VESSELS = frozenset({"bct", "lcca"})
"""The two vessels of the common-origin form's one ostium."""
DIRECTION_FOLLOWS_ORIGIN = 0.4
"""A branch's direction turns by this fraction of how far its origin moves along the arch (the phantom:
BCT at 140 deg leaves at 110 deg, LSA at 65 deg at 65 deg)."""
MAX_ATTEMPTS = 20
"""Draws per seed before giving up: a draw whose vessels do not form one valid lumen is drawn again."""


class FamilyConfig(BaseModel):
    """The ranges of the arch family (``family`` in ``generalisation/params.yaml``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type_weights: dict[str, float] = Field(default_factory=lambda: {t: 1.0 for t in ARCH_TYPES})
    """Relative frequency of each arch type (equal: every type is trained and tested as often)."""
    drop_lcca_diameters: dict[str, tuple[float, float]] = Field(
        default_factory=lambda: {"I": (0.3, 1.0), "II": (1.0, 2.0), "III": (2.0, 3.0)})
    """Per type: the range of the BCT origin's distance below the arch top [LCCA diameters]."""
    variant_shares: dict[str, float] = Field(default_factory=lambda: {"common_origin": 0.25, "lcca_from_bct": 0.07})
    """Probability of each bovine form (:data:`VARIANTS`); the rest of the arches are ordinary."""
    arch_radius_mm: tuple[float, float] = (24.0, 36.0)
    """Range of the arch's centerline radius [mm] (phantom: 30)."""
    aorta_diameter_mm: tuple[float, float] = (15.0, 21.0)
    """Range of the aortic lumen diameter [mm] (phantom: 18)."""
    branch_diameter_scale: tuple[float, float] = (0.85, 1.15)
    """Range of one scale factor of every branch diameter (phantom: 1)."""
    direction_jitter_deg: float = Field(default=8.0, ge=0, le=30)
    """Branch directions are jittered uniformly by up to this [deg]."""
    branch_gap_mm: tuple[float, float] = (3.0, 15.0)
    """Range of the wall between two neighbouring branch openings on the outer curvature [mm] (drawn
    for each pair; phantom: about 25)."""
    min_lsa_angle_deg: float = Field(default=40.0, ge=0, le=90)
    """The LSA leaves the arch at this arch angle or above: on the arch, not the descending limb [deg]."""

    @model_validator(mode="after")
    def _valid(self) -> FamilyConfig:
        for name in self.type_weights:
            if name not in ARCH_TYPES:
                raise ValueError(f"type_weights.{name}: not an arch type ({', '.join(ARCH_TYPES)})")
        if sum(self.type_weights.values()) <= 0 or min(self.type_weights.values()) < 0:
            raise ValueError("type_weights must be >= 0 and not all 0")
        for name in self.type_weights:
            if name not in self.drop_lcca_diameters:
                raise ValueError(f"drop_lcca_diameters.{name} is missing")
        for name, share in self.variant_shares.items():
            if name not in VARIANTS[1:]:
                raise ValueError(f"variant_shares.{name}: not a bovine form ({', '.join(VARIANTS[1:])})")
            if share < 0:
                raise ValueError(f"variant_shares.{name} must be >= 0, got {share:g}")
        if sum(self.variant_shares.values()) > 1:
            raise ValueError(f"variant_shares must sum to at most 1, got {sum(self.variant_shares.values()):g}")
        for key in ("arch_radius_mm", "aorta_diameter_mm", "branch_diameter_scale", "branch_gap_mm"):
            low, high = getattr(self, key)
            if not 0 < low <= high:
                raise ValueError(f"{key} must be a range 0 < low <= high, got [{low:g}, {high:g}]")
        for name, (low, high) in self.drop_lcca_diameters.items():
            if not 0 <= low <= high:
                raise ValueError(f"drop_lcca_diameters.{name} must be a range 0 <= low <= high")
        return self


@dataclass(frozen=True)
class ArchDraw:
    """One drawn arch: its seed, what was drawn, the geometry it builds and the arch itself."""

    seed: int
    arch_type: str
    variant: str
    """The branching pattern, one of :data:`VARIANTS`."""
    drop_lcca_diameters: float
    """The BCT origin's distance below the arch top [LCCA diameters], as drawn."""
    arch_radius_mm: float
    aorta_diameter_mm: float
    geometry: GeometryConfig
    arch: Arch

    @property
    def bovine(self) -> bool:
        """One of the two bovine forms."""
        return self.variant != "ordinary"

    @property
    def size_mm(self) -> float:
        """Outer width of the arch [mm]: 2 R + D."""
        return 2 * self.arch_radius_mm + self.aorta_diameter_mm


def bct_drop_lcca_diameters(geometry: GeometryConfig) -> float:
    """How far below the top of the arch's outer curvature the BCT leaves, in LCCA diameters."""
    aorta, bct = geometry.aorta, geometry.branches["bct"]
    outer = aorta.arch_radius_mm + aorta.diameter_mm / 2
    drop = outer * (1 - math.sin(math.radians(bct.arch_angle_deg)))
    return drop / geometry.branches["lcca"].diameter_mm


def _arc_deg(gap_mm: float, outer_mm: float) -> float:
    return math.degrees(gap_mm / outer_mm)


def _draw_type(cfg: FamilyConfig, rng: np.random.Generator) -> tuple[str, str]:
    """The arch type and the variant: one uniform number falls into the variants' shares in the order of
    :data:`VARIANTS`' bovine forms, or past them (ordinary)."""
    types = list(cfg.type_weights)
    weights = np.array([cfg.type_weights[t] for t in types], dtype=float)
    arch_type = types[int(rng.choice(len(types), p=weights / weights.sum()))]
    u, edge = float(rng.random()), 0.0
    for name in VARIANTS[1:]:
        edge += cfg.variant_shares.get(name, 0.0)
        if u < edge:
            return arch_type, name
    return arch_type, "ordinary"


def _draw_geometry(base: GeometryConfig, cfg: FamilyConfig, rng: np.random.Generator, arch_type: str,
                   variant: str) -> tuple[GeometryConfig, float]:
    """Sizes and angles of an arch of ``arch_type``; ConfigError if its branches do not fit the arch."""
    radius = float(rng.uniform(*cfg.arch_radius_mm))
    diameter = float(rng.uniform(*cfg.aorta_diameter_mm))
    scale = float(rng.uniform(*cfg.branch_diameter_scale))
    drop = float(rng.uniform(*cfg.drop_lcca_diameters[arch_type]))
    jitter = {name: float(rng.uniform(-cfg.direction_jitter_deg, cfg.direction_jitter_deg))
              for name in ("bct", "rsa", "rcca", "lcca", "lsa")}

    phantom = base.branches
    d = {name: phantom[name].diameter_mm * scale for name in ("bct", "rsa", "rcca", "lcca", "lsa")}
    outer = radius + diameter / 2
    sine = 1 - drop * d["lcca"] / outer
    if sine < 0:
        raise ConfigError(f"drop of {drop:.2f} LCCA diameters is below the arch's side")
    bct_angle = 180.0 - math.degrees(math.asin(sine))  # on the ascending side
    origins = {"bct": bct_angle}
    previous = "bct"
    for name in ("lsa",) if variant == "lcca_from_bct" else ("lcca", "lsa"):
        gap = d[previous] / 2 + d[name] / 2 + float(rng.uniform(*cfg.branch_gap_mm))
        origins[name] = origins[previous] - _arc_deg(gap, outer)
        previous = name
    if origins["lsa"] < cfg.min_lsa_angle_deg:
        raise ConfigError(f"the LSA would leave the arch at {origins['lsa']:.1f} deg")

    def follows(name: str) -> float:
        return phantom[name].direction_deg + DIRECTION_FOLLOWS_ORIGIN * (
            origins[name] - phantom[name].arch_angle_deg) + jitter[name]

    branches = {
        "bct": BranchConfig(parent="aorta", arch_angle_deg=round(bct_angle, 6), direction_deg=follows("bct"),
                            length_mm=phantom["bct"].length_mm, diameter_mm=d["bct"]),
        "rsa": phantom["rsa"].model_copy(update={"direction_deg": phantom["rsa"].direction_deg + jitter["rsa"],
                                                 "diameter_mm": d["rsa"]}),
    }
    if variant == "lcca_from_bct":
        # Three vessels leave the trunk's end: fan them out so that their lumens part.
        branches["rcca"] = phantom["rcca"].model_copy(update={"direction_deg": 115.0 + jitter["rcca"],
                                                              "diameter_mm": d["rcca"]})
        branches["lcca"] = BranchConfig(parent="bct", direction_deg=70.0 + jitter["lcca"],
                                        length_mm=phantom["lcca"].length_mm, diameter_mm=d["lcca"])
    else:
        branches["rcca"] = phantom["rcca"].model_copy(update={"direction_deg": phantom["rcca"].direction_deg
                                                              + jitter["rcca"], "diameter_mm": d["rcca"]})
        branches["lcca"] = BranchConfig(parent="aorta", arch_angle_deg=round(origins["lcca"], 6),
                                        direction_deg=follows("lcca"), length_mm=phantom["lcca"].length_mm,
                                        diameter_mm=d["lcca"])
        if variant == "common_origin":
            branches["lcca"] = _from_common_ostium(branches["lcca"], bct_angle, d["bct"], radius, outer,
                                                   base.aorta.descending_length_mm)
    branches["lsa"] = BranchConfig(parent="aorta", arch_angle_deg=round(origins["lsa"], 6),
                                   direction_deg=follows("lsa"), length_mm=phantom["lsa"].length_mm,
                                   diameter_mm=d["lsa"])
    aorta = base.aorta.model_copy(update={"arch_radius_mm": radius, "diameter_mm": diameter})
    geometry = base.model_copy(update={"aorta": aorta, "branches": branches,
                                       "variation": base.variation.model_copy(update={"seed": None})})
    return GeometryConfig.model_validate(geometry.model_dump()), drop


def _from_common_ostium(lcca: BranchConfig, bct_angle_deg: float, bct_diameter_mm: float, radius_mm: float,
                        outer_mm: float, centre_y_mm: float) -> BranchConfig:
    """The ordinary LCCA moved to the BCT's ostium: it leaves the arch :data:`COMMON_OSTIUM_OFFSET` of the
    two diameters beside the BCT and runs to the end the ordinary LCCA has (the neck does not move)."""
    def on_centerline(angle_deg: float) -> np.ndarray:
        a = math.radians(angle_deg)
        return np.array([radius_mm * math.cos(a), centre_y_mm + radius_mm * math.sin(a)])

    heading = math.radians(lcca.direction_deg)
    end = on_centerline(lcca.arch_angle_deg) + lcca.length_mm * np.array([math.cos(heading), math.sin(heading)])
    angle = bct_angle_deg - _arc_deg(COMMON_OSTIUM_OFFSET * (bct_diameter_mm + lcca.diameter_mm), outer_mm)
    run = end - on_centerline(angle)
    return lcca.model_copy(update={"arch_angle_deg": round(angle, 6),
                                   "direction_deg": math.degrees(math.atan2(run[1], run[0])),
                                   "length_mm": float(np.linalg.norm(run))})


PARTING_MM = 2.0
"""Wall between two branches at least [mm], away from a junction they share."""
JUNCTION_CLEARANCE = 2.5
"""Near a shared junction two branches may touch: the check skips this many of the larger diameter."""


def _check_branches_part(arch: Arch, common_ostium: frozenset[str] = frozenset()) -> None:
    """Two branches may touch only at a junction they share, or at their origins if they are the two
    vessels of ``common_ostium``: elsewhere their lumens stay apart by :data:`PARTING_MM` (no loop in the
    lumen, no vessel running into another)."""
    graph = arch.centerlines
    branches = [e for e in graph.edges if e.vessel != "aorta"]
    for i, a in enumerate(branches):
        for b in branches[i + 1:]:
            shared = {a.start, a.end} & {b.start, b.end}
            if {a.vessel, b.vessel} == common_ostium:
                shared |= {a.start, b.start}
            trim = JUNCTION_CLEARANCE * max(a.diameter_mm, b.diameter_mm) if shared else 0.0
            line_a, line_b = (_away_from(e, shared, trim) for e in (a, b))
            if line_a is None or line_b is None:
                continue
            if line_a.distance(line_b) < (a.diameter_mm + b.diameter_mm) / 2 + PARTING_MM:
                raise ConfigError(f"the lumens of {a.vessel} and {b.vessel} touch")


def _away_from(edge: Edge, shared: set[int], trim_mm: float) -> LineString | None:
    """The edge's centerline without its first ``trim_mm`` from each node in ``shared``."""
    s = edge.arc_length
    keep = np.ones(len(s), dtype=bool)
    if edge.start in shared:
        keep &= s >= trim_mm
    if edge.end in shared:
        keep &= s <= s[-1] - trim_mm
    points = edge.points[keep]
    return LineString(points) if len(points) >= 2 else None


def draw_arch(base: GeometryConfig, cfg: FamilyConfig, seed: int) -> ArchDraw:
    """The arch of ``seed``: drawn from ``numpy.random.default_rng(seed)`` and built. The type and variant
    come first; sizes and angles that do not build one valid lumen are drawn again from the same
    generator (at most :data:`MAX_ATTEMPTS`), so the types keep their weights."""
    rng = np.random.default_rng(seed)
    arch_type, variant = _draw_type(cfg, rng)
    reasons = []
    for _ in range(MAX_ATTEMPTS):
        try:
            geometry, drop = _draw_geometry(base, cfg, rng, arch_type, variant)
            arch = build_arch(geometry)
            _check_branches_part(arch, COMMON_OSTIUM_VESSELS if variant == "common_origin" else frozenset())
        except ConfigError as exc:
            reasons.append(str(exc))
            continue
        return ArchDraw(seed, arch_type, variant, drop, geometry.aorta.arch_radius_mm, geometry.aorta.diameter_mm,
                        geometry, arch)
    raise ConfigError(f"family: no valid arch for seed {seed} in {MAX_ATTEMPTS} draws ({reasons[-1]})")
