"""The trade-off of a sweep: success against contact force, and success by target branch, one row per
run (the points' and the references'), from their criteria files and rollout logs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from guidewire.config import ConfigError, Params, to_plain
from guidewire.geometry import Arch
from guidewire.sweeps.config import SweepConfig, derive_params

TRADEOFF_KEYS = ("success_rate", "mean_contact_force_mN", "max_contact_force_mN", "navigation_time_s")
"""Criteria of each run in the trade-off (keys of :func:`guidewire.criteria.compute_criteria`)."""
PENALTY_WEIGHTS = ("force_per_uN", "valve")
"""The weights R_quality adds to R_base: every row says what they were."""
BRANCH_ORDER = ("lsa", "lcca", "bct", "rcca", "rsa")
"""Target branches nearest to the insertion first: the LSA leaves the arch first on the way up, the
BCT's branches last (the README's and the figure's order)."""


def success_by_vessel(log: str | Path, arch: Arch) -> dict[str, float]:
    """Success rate of a run's final episodes by the branch its target lies in (``success_<vessel>``),
    from its rollout log: which vessels a controller reaches, not only how many episodes."""
    from guidewire.recording.mcap_io import read_rollout

    episodes = read_rollout(log).episodes
    targets = np.stack([episodes["target_x_mm"].to_numpy(), episodes["target_y_mm"].to_numpy()], axis=1)
    graph = arch.centerlines
    vessels = np.array([graph.edges[int(e)].vessel for e in graph.closest(targets).edge])
    success = episodes["success"].to_numpy().astype(float)
    return {f"success_{v}": round(float(success[vessels == v].mean()), 6) if (vessels == v).any() else None
            for v in target_vessels(arch)}


def target_vessels(arch: Arch) -> list[str]:
    """The branches that hold targets, in the order of the arch's target regions."""
    return list(dict.fromkeys(region.vessel for region in arch.target_regions))


def tradeoff_rows(sweep: SweepConfig, params: Params, point_runs: Path, reference_runs: Path,
                  point_logs: Path, reference_logs: Path, arch: Arch) -> list[dict[str, Any]]:
    """One row per run, references first, then the points, each by seed: the penalty weights it was
    trained with, :data:`TRADEOFF_KEYS` and the success by target branch (:func:`success_by_vessel`).

    :param point_runs: folder of the points' ``<run>.json`` (``pipeline/criteria_run.py``).
    :param reference_runs: folder of the main pipeline's ``<run>.json`` (``reports/criteria_runs``).
    :param point_logs: folder of the points' ``<run>.mcap``; ``reference_logs`` the main pipeline's.
    """
    from guidewire.io import run_name

    derived = derive_params(params, sweep)["controllers"]
    sources = [(name, to_plain(params.controller(name)), reference_runs, reference_logs, "reference")
               for name in sweep.references]
    sources += [(name, derived[name], point_runs, point_logs, "point") for name in sweep.points]
    rows = []
    for name, weights, folder, logs, kind in sources:
        for seed in sweep.seeds:
            stem = run_name(name, seed)
            path = Path(folder) / f"{stem}.json"
            try:
                run = json.loads(path.read_text())
            except FileNotFoundError:
                raise ConfigError(f"{path}: no criteria of run {stem}") from None
            missing = [k for k in TRADEOFF_KEYS if k not in run]
            if missing:
                raise ConfigError(f"{path}: missing {', '.join(missing)}")
            rows.append({"name": name, "kind": kind, "seed": seed, **{w: weights[w] for w in PENALTY_WEIGHTS},
                         **{k: run[k] for k in TRADEOFF_KEYS}, **success_by_vessel(Path(logs) / f"{stem}.mcap", arch)})
    return rows


def _criteria_keys(rows: list[dict[str, Any]]) -> list[str]:
    """:data:`TRADEOFF_KEYS` and the ``success_<vessel>`` columns of the rows."""
    return [*TRADEOFF_KEYS, *(k for k in rows[0] if k.startswith("success_") and k != "success_rate")]


def tradeoff_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per reference and point: its penalty weights, the seeds, each key's mean over seeds, the per-seed
    values and their range (with two or three seeds a range says more than an interval would)."""
    summary: dict[str, Any] = {}
    keys = _criteria_keys(rows)
    for row in rows:
        entry = summary.setdefault(row["name"], {"kind": row["kind"], **{w: row[w] for w in PENALTY_WEIGHTS},
                                                 "seeds": []})
        entry["seeds"].append(row["seed"])
        for key in keys:
            entry.setdefault(f"{key}_seeds", []).append(None if row[key] is None else round(float(row[key]), 6))
    for entry in summary.values():
        for key in keys:
            values = [v for v in entry[f"{key}_seeds"] if v is not None]  # a branch no target of a run was in
            entry[key] = round(float(np.mean(values)), 6) if values else None
            entry[f"{key}_range"] = [min(values), max(values)] if values else None
    return summary


def tradeoff_csv(rows: list[dict[str, Any]]) -> str:
    """The rows as CSV, fixed column order, criteria with six decimals."""
    keys = _criteria_keys(rows)
    columns = ["name", "kind", "seed", *PENALTY_WEIGHTS, *keys]
    lines = [",".join(columns)]
    for row in rows:
        lines.append(",".join(("" if row[c] is None else f"{row[c]:.6f}") if c in keys else
                              (f"{row[c]:.4g}" if c in PENALTY_WEIGHTS else str(row[c])) for c in columns))
    return "\n".join(lines) + "\n"


def _label(name: str, entry: dict[str, Any]) -> str:
    return f"{name}\nforce {entry['force_per_uN']:.3g}/µN, valve {entry['valve']:g}"


def _branches(entry: dict[str, Any]) -> list[str]:
    """The target branches of a summary entry, in :data:`BRANCH_ORDER` (others after, as they come)."""
    vessels = [k.removeprefix("success_") for k in entry if k.startswith("success_") and
               k != "success_rate" and not k.endswith(("_seeds", "_range"))]
    return [v for v in BRANCH_ORDER if v in vessels] + [v for v in vessels if v not in BRANCH_ORDER]


SEED_MARKERS = ("o", "^", "s", "D", "v", "P", "X", "*")
"""Markers of the training seeds (in seed order), the same in every panel, so that a seed's runs can be
followed from point to point."""


def _seed_markers(summary: dict[str, Any]) -> dict[int, str]:
    seeds = sorted({seed for entry in summary.values() for seed in entry["seeds"]})
    return {seed: SEED_MARKERS[i % len(SEED_MARKERS)] for i, seed in enumerate(seeds)}


def _draw_dots(ax: Any, summary: dict[str, Any], key: str, scale: float, colours: dict[str, Any]) -> None:
    """One row per point: a marker per training seed and a bar at the mean over seeds of ``key``."""
    markers = _seed_markers(summary)
    for row, (name, entry) in enumerate(summary.items()):
        for seed, value in zip(entry["seeds"], entry[f"{key}_seeds"]):
            ax.scatter([scale * value], [row], s=36, color=colours[name], edgecolor="black", linewidth=0.5,
                       marker=markers[seed], zorder=3)
        ax.plot([scale * entry[key]] * 2, [row - 0.32, row + 0.32], color="black", linewidth=2, zorder=4)
    ax.grid(alpha=0.3, axis="x")


def success_axis_limits(summary: dict[str, Any]) -> tuple[float, float]:
    """The success axis [%]: from a little below the lowest run to 100, so that points that all
    succeed nearly always still stand apart; never below 0."""
    lowest = min(min(entry["success_rate_seeds"]) for entry in summary.values())
    span = max(100.0 * (1.0 - lowest), 1.0)
    return max(0.0, 100.0 * lowest - 0.25 * span), 100.0 + 0.08 * span


def _draw_by_vessel(ax: Any, summary: dict[str, Any]) -> None:
    """Each point's success (mean over seeds) by target branch, nearest branch first: a grid of
    numbers, shaded from 80% (or the lowest value, if lower) to 100%, so that a shade marks a real gap."""
    order = _branches(next(iter(summary.values())))
    grid = np.array([[np.nan if entry[f"success_{v}"] is None else 100 * entry[f"success_{v}"] for v in order]
                     for entry in summary.values()])
    low = min(float(np.nanmin(grid)), 80.0) if np.isfinite(grid).any() else 0.0
    ax.imshow(grid, cmap="RdYlGn", vmin=low, vmax=100.0, aspect="auto", alpha=0.55)
    for (row, col), value in np.ndenumerate(grid):
        ax.text(col, row, "n/a" if np.isnan(value) else f"{value:.1f}", ha="center", va="center", fontsize=8)
    ax.set_xticks(np.arange(len(order)), [v.upper() for v in order])
    ax.set_xlabel("success [%] by target branch\n(nearest to the insertion first)")


def plot_tradeoff(rows: list[dict[str, Any]], path: str | Path, title: str) -> None:
    """One row per point (references first): its success, mean and max contact force on the final
    episodes, a marker per training seed and a bar at the mean over seeds, and its success by target
    branch. Rows never overlap whatever the values, and the success axis follows the data."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    from guidewire.reports.figures import PNG_METADATA

    summary = tradeoff_summary(rows)
    colours = {name: plt.get_cmap("tab10")(i % 10) for i, name in enumerate(summary)}
    fig, axes = plt.subplots(1, 4, figsize=(16.5, 1.6 + 0.62 * len(summary)), sharey=True,
                             gridspec_kw={"width_ratios": [1, 1, 1, 1.1]})
    panels = (("success_rate", 100.0, "success on the final episodes [%]"),
              ("mean_contact_force_mN", 1.0, "mean contact force per episode [mN]"),
              ("max_contact_force_mN", 1.0, "max contact force per episode [mN]"))
    for ax, (key, scale, label) in zip(axes, panels):
        _draw_dots(ax, summary, key, scale, colours)
        ax.set_xlabel(label)
    axes[0].set_xlim(*success_axis_limits(summary))
    for ax in axes[1:3]:
        ax.set_xlim(left=0)
    _draw_by_vessel(axes[3], summary)
    axes[0].set_yticks(np.arange(len(summary)), [_label(n, e) for n, e in summary.items()], fontsize=8)
    axes[0].set_ylim(len(summary) - 0.5, -0.5)
    for tick, (name, entry) in zip(axes[0].get_yticklabels(), summary.items()):
        tick.set_fontweight("bold" if entry["kind"] == "reference" else "normal")
    handles = [Line2D([], [], linestyle="", marker=marker, color="grey", markeredgecolor="black",
                      label=f"training seed {seed}") for seed, marker in _seed_markers(summary).items()]
    handles.append(Line2D([], [], color="black", linewidth=2, label="mean over seeds"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    fig.suptitle(title + " (bold: main pipeline)", fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=130, metadata=PNG_METADATA)
    plt.close(fig)


def readme_section(summary: dict[str, Any]) -> str:
    """The README's sweep table: per reference and point, its penalty weights and the means over seeds."""
    first = next(iter(summary.values()))
    branches = _branches(first)
    head = ("| run | force_per_uN [1/µN] | valve | success (per seed) | mean / max contact force [mN] | "
            "success by target branch: " + " / ".join(v.upper() for v in branches) + " |")
    lines = [head, "|---|---|---|---|---|---|"]
    for name, entry in summary.items():
        label = f"{name} (main pipeline)" if entry["kind"] == "reference" else name
        seeds = ", ".join(f"{100 * v:.1f}%" for v in entry["success_rate_seeds"])
        by_branch = " / ".join("–" if entry[f"success_{v}"] is None else f"{100 * entry[f'success_{v}']:.0f}%"
                               for v in branches)
        lines.append(f"| {label} | {entry['force_per_uN']:.3g} | {entry['valve']:g} | "
                     f"{100 * entry['success_rate']:.1f}% ({seeds}) | {entry['mean_contact_force_mN']:.2f} / "
                     f"{entry['max_contact_force_mN']:.2f} | {by_branch} |")
    seeds = ", ".join(map(str, first["seeds"]))
    return (f"Training seeds {seeds}, 1000 final episodes per run (the main pipeline's episodes); success and forces "
            "are means over the seeds (`reports/sweeps/reward/tradeoff.json`, per run in `tradeoff.csv`).\n\n"
            + "\n".join(lines) + "\n")
