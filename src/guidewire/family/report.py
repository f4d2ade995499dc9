"""What the arch sets hold: one row per arch (type, variant, sizes) and a figure of a sample."""

from __future__ import annotations

import csv
from collections import Counter
from pathlib import Path
from typing import Any

from guidewire.family.anatomy import VARIANTS, ArchDraw

VARIANT_NAMES = {"ordinary": "ordinary", "common_origin": "common origin", "lcca_from_bct": "LCCA from the BCT"}
ROW_COLUMNS = ("set", "seed", "arch_type", "variant", "drop_lcca_diameters", "bct_arch_angle_deg",
               "arch_radius_mm", "aorta_diameter_mm", "size_mm", "lumen_area_mm2", "target_length_mm")


def arch_row(set_name: str, draw: ArchDraw) -> dict[str, Any]:
    """One arch of a set as a table row (lengths in mm, angles in degrees)."""
    return {
        "set": set_name, "seed": draw.seed, "arch_type": draw.arch_type, "variant": draw.variant,
        "drop_lcca_diameters": round(draw.drop_lcca_diameters, 4),
        "bct_arch_angle_deg": round(float(draw.geometry.branches["bct"].arch_angle_deg), 3),
        "arch_radius_mm": round(draw.arch_radius_mm, 3), "aorta_diameter_mm": round(draw.aorta_diameter_mm, 3),
        "size_mm": round(draw.size_mm, 3), "lumen_area_mm2": round(draw.arch.lumen.area, 1),
        "target_length_mm": round(draw.arch.target_length_mm, 3),
    }


def rows_csv(rows: list[dict[str, Any]]) -> str:
    lines = [",".join(ROW_COLUMNS)]
    lines += [",".join(str(row[c]) for c in ROW_COLUMNS) for row in rows]
    return "\n".join(lines) + "\n"


def read_arch_rows(path: Path, set_name: str | None = None) -> dict[int, dict[str, Any]]:
    """Type, variant and size of the arches of ``reports/generalisation/arch_sets.csv`` (of one set), by seed."""
    with open(path, newline="") as f:
        rows = [row for row in csv.DictReader(f) if set_name is None or row["set"] == set_name]
    return {int(r["seed"]): {"arch_type": r["arch_type"], "variant": r["variant"],
                             "size_mm": float(r["size_mm"])} for r in rows}


def sets_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per set: the number of arches, by type and by variant, and the range of their sizes [mm]."""
    summary: dict[str, Any] = {}
    for name in dict.fromkeys(row["set"] for row in rows):
        mine = [row for row in rows if row["set"] == name]
        sizes = [row["size_mm"] for row in mine]
        summary[name] = {
            "arches": len(mine),
            "seeds": [mine[0]["seed"], mine[-1]["seed"]],
            "by_type": dict(sorted(Counter(row["arch_type"] for row in mine).items())),
            "by_variant": {v: sum(row["variant"] == v for row in mine) for v in VARIANTS},
            "size_mm": [min(sizes), max(sizes)],
        }
    return summary


def plot_arch_sample(draws: list[ArchDraw], path: str | Path, title: str, columns: int = 6) -> None:
    """The arches side by side on one scale, each titled with its seed, type and variant."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from guidewire.reports.figures import PNG_METADATA, draw_arch

    rows = -(-len(draws) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(2.6 * columns, 3.2 * rows), squeeze=False)
    bounds = [d.arch.lumen.bounds for d in draws]
    x0, y0 = min(b[0] for b in bounds), min(b[1] for b in bounds)
    x1, y1 = max(b[2] for b in bounds), max(b[3] for b in bounds)
    for ax in axes.flat:
        ax.axis("off")
    for ax, draw in zip(axes.flat, draws):
        draw_arch(ax, draw.arch, labels=False)
        ax.set_xlim(x0 - 2, x1 + 2)
        ax.set_ylim(y0 - 2, y1 + 2)
        ax.set_aspect("equal")
        variant = f", {VARIANT_NAMES[draw.variant]}" if draw.bovine else ""
        ax.set_title(f"seed {draw.seed}: type {draw.arch_type}{variant}\n"
                     f"R {draw.arch_radius_mm:.0f} mm, D {draw.aorta_diameter_mm:.0f} mm", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110, metadata=PNG_METADATA)
    plt.close(fig)


def readme_section(summary: dict[str, Any]) -> str:
    """The README's table of the arch sets (``reports/generalisation/arch_sets.json``)."""
    variants = " / ".join(VARIANT_NAMES[v] for v in VARIANTS)
    lines = [f"| set | arches | seeds | type I / II / III | {variants} | outer width 2R + D [mm] |",
             "|---|---|---|---|---|---|"]
    for name, entry in summary.items():
        types = " / ".join(str(entry["by_type"].get(t, 0)) for t in ("I", "II", "III"))
        counts = " / ".join(str(entry["by_variant"].get(v, 0)) for v in VARIANTS)
        lines.append(f"| {name} | {entry['arches']} | {entry['seeds'][0]}-{entry['seeds'][1]} | {types} | "
                     f"{counts} | {entry['size_mm'][0]:.0f}-{entry['size_mm'][1]:.0f} |")
    return "\n".join(lines) + "\n"
