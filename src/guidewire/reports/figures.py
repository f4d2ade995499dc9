"""The paper's figures, drawn with matplotlib (Agg, no screen needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import shapely  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch  # noqa: E402
from shapely.geometry import Polygon  # noqa: E402

from guidewire.geometry import Arch  # noqa: E402

WALL_COLOUR = "#222222"
LUMEN_COLOUR = "#f4efe6"
VALVE_COLOUR = "#d62728"
TARGET_COLOUR = "#2ca02c"
CENTERLINE_COLOUR = "#1f77b4"
# Fixed metadata so the same figure gives the same bytes.
PNG_METADATA = {"Software": None}


def draw_arch(ax: Axes, arch: Arch, *, labels: bool = True) -> None:
    """Draw lumen, walls, valve region, centerlines, target region and insertion point on ``ax``."""
    lumen = arch.lumen
    ax.add_patch(PolygonPatch(arch.walls[0], closed=True, facecolor=LUMEN_COLOUR, edgecolor="none", zorder=0))
    valve = lumen.intersection(Polygon(arch.valve_polygon))
    for part in getattr(valve, "geoms", [valve]):
        if isinstance(part, Polygon) and not part.is_empty:
            ax.add_patch(PolygonPatch(np.asarray(part.exterior.coords), closed=True, facecolor=VALVE_COLOUR,
                                      alpha=0.45, edgecolor="none", zorder=1, label="valve region (sensitive)"))
    for ring in arch.walls:
        closed = np.vstack([ring, ring[:1]])
        ax.plot(closed[:, 0], closed[:, 1], color=WALL_COLOUR, lw=1.4, zorder=3)
    graph = arch.centerlines
    for k, edge in enumerate(graph.edges):
        ax.plot(edge.points[:, 0], edge.points[:, 1], color=CENTERLINE_COLOUR, lw=0.8, ls="--", zorder=2,
                label="centerlines" if k == 0 else None)
    for k, region in enumerate(arch.target_regions):
        s = np.linspace(region.s_min_mm, region.s_max_mm, 100)
        p = graph.position(region.edge, s)
        ax.plot(p[:, 0], p[:, 1], color=TARGET_COLOUR, lw=3.0, alpha=0.8, zorder=2,
                label="target region" if k == 0 else None)
    ax.scatter(*graph.node_points.T, s=8, color=CENTERLINE_COLOUR, zorder=4)
    ins, direction = arch.insertion_point, arch.insertion_direction
    ax.scatter(*ins, s=60, marker="o", color="black", zorder=5, label="insertion point")
    ax.annotate("", xy=ins + 12 * direction, xytext=ins, arrowprops={"arrowstyle": "->", "lw": 1.5}, zorder=5)
    if labels:
        _label_vessels(ax, arch)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")


def _label_vessels(ax: Axes, arch: Arch) -> None:
    graph = arch.centerlines
    names = {"bct": "BCT", "rsa": "RSA", "rcca": "RCCA", "lcca": "LCCA", "lsa": "LSA"}
    for edge in graph.edges:
        if edge.vessel == "aorta":
            continue
        end = edge.points[-1]
        ax.text(end[0], end[1] + 3, names.get(edge.vessel, edge.vessel), ha="center", va="bottom", fontsize=8)
    valve = graph.node_points[graph.node_index("valve")]
    ax.text(valve[0], valve[1] - 4, "aortic valve", ha="center", va="top", fontsize=8, color=VALVE_COLOUR)


def plot_arch(arch: Arch, path: str | Path) -> None:
    """Fig. 1: the arch with centerlines, target region, insertion point and the valve region in red."""
    fig, ax = plt.subplots(figsize=(6.5, 8.0), dpi=120)
    draw_arch(ax, arch)
    title = "Aortic arch phantom"
    if arch.variation.seed is not None:
        title += f" (variant seed {arch.variation.seed})"
    ax.set_title(title)
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)
    bounds = shapely.bounds(arch.lumen)
    ax.set_xlim(bounds[0] - 8, bounds[2] + 8)
    ax.set_ylim(bounds[1] - 12, bounds[3] + 10)
    fig.tight_layout()
    fig.savefig(path, metadata=PNG_METADATA)
    plt.close(fig)
