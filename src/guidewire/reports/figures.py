"""The paper's figures, drawn with matplotlib (Agg, no screen needed)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402
import shapely  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle, Patch  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch  # noqa: E402
from shapely.geometry import Polygon  # noqa: E402

from guidewire.config import ConfigError  # noqa: E402
from guidewire.geometry import Arch  # noqa: E402
from guidewire.recording.schema import Rollout  # noqa: E402
from guidewire.reports.curves import across_seeds, read_curve  # noqa: E402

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


# ---------------------------------------------------------------------------------------------- Fig. 2, Fig. 3
CONTROLLER_COLOURS = ("#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")
"""Controllers in the given order; none of the arch's colours (centerlines blue, target green, valve red)."""
FORCE_RADIUS_MIN_PT = 1.5
"""Circle radius of a step without wall contact [pt]: every step stays visible."""
FORCE_RADIUS_MAX_PT = 14.0
"""Circle radius at the force scale's top value [pt]; radius grows linearly with the force."""
TARGET_MATCH_MM = 1e-6
"""Logs of the same seeds give the same target; anything farther apart is another episode [mm]."""


def _controller_colour(index: int) -> str:
    return CONTROLLER_COLOURS[index % len(CONTROLLER_COLOURS)]


CurveSource = str | Path | pl.DataFrame
"""A learning curve: CSV path or frame (:func:`guidewire.reports.curves.read_curve`)."""
SEED_LINE_ALPHA = 0.35
"""Each training seed's own curve: thin and faint, so the mean reads first."""
BAND_ALPHA = 0.18
"""The across-seed min-max band."""


def learning_curves_figure(curves: Mapping[str, Mapping[int, CurveSource]],
                           best_steps: Mapping[str, Mapping[int, int]] | None = None,
                           ) -> tuple[Figure, dict[str, dict[int, tuple[int, float]]]]:
    """Fig. 2 as a matplotlib figure; see :func:`plot_learning_curves`.

    :returns: the figure and the marks drawn, ``{controller: {seed: (step, success rate [%])}}``.
    """
    runs = {name: {seed: read_curve(source) for seed, source in by_seed.items()} for name, by_seed in curves.items()}
    frames = [frame for by_seed in runs.values() for frame in by_seed.values()]
    with_force = bool(frames) and all("mean_contact_force_mN" in f.columns for f in frames)
    fig, axes = plt.subplots(2 if with_force else 1, 1, figsize=(7.0, 6.5 if with_force else 4.2), dpi=120,
                             sharex=True, squeeze=False, layout="constrained")
    success_ax = axes[0, 0]
    marks: dict[str, dict[int, tuple[int, float]]] = {}
    handles: list[Any] = []
    for k, (name, by_seed) in enumerate(runs.items()):
        colour = _controller_colour(k)
        handles.append(_draw_across_seeds(success_ax, name, by_seed, "success_rate", 100.0, colour))
        marks[name] = _mark_kept(success_ax, name, by_seed, (best_steps or {}).get(name, {}), colour)
        if marks[name]:
            handles.append(Line2D([], [], ls="", marker="*", markersize=10, color=colour, markeredgecolor="black",
                                  markeredgewidth=0.5, label=_kept_label(name, marks[name])))
        if with_force:
            _draw_across_seeds(axes[1, 0], name, by_seed, "mean_contact_force_mN", 1.0, colour)
    seeds = _seed_count_text(runs)
    success_ax.set_ylabel("success rate [%]")
    success_ax.set_ylim(-2, 102)
    success_ax.set_title("Success rate during training (deterministic evaluation episodes)")
    spread = _spread_legend(seeds) if seeds != "1" else []  # one seed: no band, no mean
    success_ax.legend(handles=handles + spread, loc="lower right", fontsize=7.5)
    if with_force:
        axes[1, 0].set_ylabel("mean contact force [mN]")
        axes[1, 0].set_ylim(bottom=0)
        axes[1, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("training steps")
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
    return fig, marks


def plot_learning_curves(curves: Mapping[str, Mapping[int, CurveSource]], path: str | Path,
                         best_steps: Mapping[str, Mapping[int, int]] | None = None,
                         ) -> dict[str, dict[int, tuple[int, float]]]:
    """Fig. 2: success rate over training steps for each controller across its training seeds, and the mean
    contact force below it when every curve has ``mean_contact_force_mN``.

    Per controller: the across-seed mean (bold), the min-max range over the seeds (band), each seed's own
    curve (thin), and on it the checkpoint that run kept (star).

    :param curves: ``{controller: {training seed: learning curve}}``.
    :param path: the PNG to write.
    :param best_steps: ``{controller: {training seed: step of the kept checkpoint}}`` (``best_step`` of the
        training metrics, what selection actually kept); runs without one get no mark.
    :returns: ``{controller: {seed: (step, success rate [%])}}`` of the marks drawn.
    :raises ConfigError: a curve without ``step`` / ``success_rate``, seeds of one controller evaluated at
        different steps, or a best step that is not a row of its curve.
    """
    fig, marks = learning_curves_figure(curves, best_steps)
    fig.savefig(path, metadata=PNG_METADATA)
    plt.close(fig)
    return marks


def _draw_across_seeds(ax: Axes, name: str, by_seed: Mapping[int, pl.DataFrame], column: str, scale: float,
                       colour: str) -> Line2D:
    """Each seed's curve thin, the min-max band and the bold mean of ``column`` x ``scale``; returns the mean."""
    spread = across_seeds({f"{name} seed {seed}": frame for seed, frame in by_seed.items()}, column)
    for frame in by_seed.values():
        ax.plot(frame["step"].to_numpy(), scale * frame[column].to_numpy(), color=colour, lw=0.7,
                alpha=SEED_LINE_ALPHA, zorder=2)
    steps = spread["step"].to_numpy()
    ax.fill_between(steps, scale * spread["min"].to_numpy(), scale * spread["max"].to_numpy(), color=colour,
                    alpha=BAND_ALPHA, lw=0, zorder=1)
    (mean,) = ax.plot(steps, scale * spread["mean"].to_numpy(), color=colour, lw=1.6, marker="o", ms=3, zorder=3,
                      label=f"{name}: mean of {len(by_seed)} seeds" if len(by_seed) > 1 else name)
    return mean


def _mark_kept(ax: Axes, name: str, by_seed: Mapping[int, pl.DataFrame], best_steps: Mapping[int, int],
               colour: str) -> dict[int, tuple[int, float]]:
    """A star on each seed's curve at the step of the checkpoint that run kept: ``{seed: (step, success [%])}``."""
    marks: dict[int, tuple[int, float]] = {}
    for seed, frame in by_seed.items():
        if seed not in best_steps:
            continue
        rows = frame.filter(pl.col("step") == best_steps[seed])
        if rows.is_empty():
            raise ConfigError(f"{name} seed {seed}: best_step {best_steps[seed]} is not a step of its learning curve")
        marks[seed] = (int(rows["step"][0]), 100.0 * float(rows["success_rate"][0]))
        ax.scatter(*marks[seed], s=60, marker="*", color=colour, edgecolor="black", linewidth=0.5, zorder=5,
                   gid=f"kept {name} seed {seed}")
    return marks


def _kept_label(name: str, marks: Mapping[int, tuple[int, float]]) -> str:
    seeds = ", ".join(str(seed) for seed in marks)
    kept = ", ".join(f"{success:.0f}% @ {step / 1000:g}k" for step, success in marks.values())
    return f"{name} kept (seed{'s' if len(marks) > 1 else ''} {seeds}): {kept}"


def _seed_count_text(runs: Mapping[str, Mapping[int, pl.DataFrame]]) -> str:
    counts = sorted({len(by_seed) for by_seed in runs.values()})
    return "/".join(str(n) for n in counts)


def _spread_legend(seeds: str) -> list[Any]:
    """What the band and the thin lines are; with a few seeds a 95% interval would say little."""
    return [Patch(facecolor="0.5", alpha=BAND_ALPHA + 0.1, label=f"band: min-max over the {seeds} seeds "
                  "(too few for a 95% interval)"),
            Line2D([], [], color="0.4", lw=0.7, alpha=SEED_LINE_ALPHA + 0.2, label="thin: each training seed")]


def _target(rollout: Rollout, episode: int) -> tuple[float, float]:
    row = rollout.episodes.filter(pl.col("episode") == episode).row(0, named=True)
    return row["target_x_mm"], row["target_y_mm"]


def choose_episode(named_rollouts: Mapping[str, Rollout], episode: int | None = None) -> int:
    """The episode to draw: ``episode`` if given, else the first index in which every controller succeeded
    (else the first index all logs have). Checks that the logs agree on that episode's target.

    :raises ConfigError: no logs, no common episode, or the chosen episode's targets differ.
    """
    if not named_rollouts:
        raise ConfigError("no rollout logs to draw")
    common = set.intersection(*(set(r.episodes["episode"].to_list()) for r in named_rollouts.values()))
    if not common:
        raise ConfigError("the rollout logs have no episode index in common")
    if episode is not None:
        if episode not in common:
            raise ConfigError(f"episode {episode} is not in every rollout log (common: 0..{max(common)})")
        chosen = episode
    else:
        succeeded = set.intersection(*(set(r.episodes.filter(pl.col("success"))["episode"].to_list())
                                       for r in named_rollouts.values()))
        chosen = min(succeeded & common) if succeeded & common else min(common)
    targets = {name: _target(r, chosen) for name, r in named_rollouts.items()}
    first = next(iter(targets.values()))
    if any(np.hypot(t[0] - first[0], t[1] - first[1]) > TARGET_MATCH_MM for t in targets.values()):
        listed = ", ".join(f"{n} ({t[0]:.2f}, {t[1]:.2f})" for n, t in targets.items())
        raise ConfigError(f"episode {chosen} has different targets in the logs: {listed}; "
                          "the logs were not made on the same seeds")
    return chosen


def _scale_forces(top_mN: float) -> list[float]:
    """Forces shown in the legend's scale [mN]: 0 and the largest three of 1, 2, 5 x 10^k up to ``top_mN``."""
    nice = [m * 10.0**k for k in range(-2, 5) for m in (1.0, 2.0, 5.0)]
    return [0.0, *[f for f in nice if f <= top_mN * (1 + 1e-9)][-3:]]


def _force_radius_pt(force_mN: np.ndarray, top_mN: float) -> np.ndarray:
    return FORCE_RADIUS_MIN_PT + (FORCE_RADIUS_MAX_PT - FORCE_RADIUS_MIN_PT) * np.clip(force_mN / top_mN, 0, None)


def _target_threshold_mm(rollout: Rollout) -> float:
    params = json.loads(rollout.metadata.get("params") or "{}")
    return float((params.get("env") or {}).get("target_threshold_mm", 5.0))


def plot_trajectories(arch: Arch, named_rollouts: Mapping[str, Rollout], path: str | Path,
                      episode: int | None = None) -> int:
    """Fig. 3: each controller's tip path in one episode, from the insertion point to the same target.

    One panel per controller on the arch (:func:`draw_arch`); a circle at every step whose radius grows
    linearly with the step's wall contact force (the same scale in every panel, shown in the legend).

    :param arch: the arch the logs were made on.
    :param named_rollouts: ``{controller: rollout}``, logs of the same evaluation seeds.
    :param path: the PNG to write.
    :param episode: the episode index; default :func:`choose_episode`'s choice.
    :returns: the episode drawn.
    """
    chosen = choose_episode(named_rollouts, episode)
    paths = {name: r.steps.filter(pl.col("episode") == chosen).sort("step") for name, r in named_rollouts.items()}
    forces = {name: (s["contact_force_uN"].fill_null(0.0) / 1000.0).to_numpy() for name, s in paths.items()}
    top = max(1.0, *(float(f.max(initial=0.0)) for f in forces.values()))  # largest circle, every panel
    n = len(paths)
    fig, axes = plt.subplots(1, n, figsize=(4.6 * n + 0.6, 8.8), dpi=120, squeeze=False)
    # Placed by hand: the layout engines misplace titles above equal-aspect axes.
    fig.subplots_adjust(left=0.7 / (4.6 * n + 0.6), right=0.99, top=0.89, bottom=0.2, wspace=0.12)
    bounds = shapely.bounds(arch.lumen)
    target = _target(next(iter(named_rollouts.values())), chosen)
    threshold = _target_threshold_mm(next(iter(named_rollouts.values())))
    for k, (ax, (name, steps)) in enumerate(zip(axes[0], paths.items())):
        colour = _controller_colour(k)
        draw_arch(ax, arch, labels=k == 0)
        for wire in (steps.row(0, named=True), steps.row(-1, named=True)):  # the path starts at the tip
            ax.plot(wire["wire_x_mm"], wire["wire_y_mm"], color="0.45", lw=0.9, alpha=0.7, zorder=5)
        x, y = steps["tip_x_mm"].to_numpy(), steps["tip_y_mm"].to_numpy()
        ax.plot(x, y, color=colour, lw=1.3, zorder=6)
        radius = _force_radius_pt(forces[name], top)
        ax.scatter(x[1:], y[1:], s=(2 * radius[1:]) ** 2, facecolors="none", edgecolors=colour, linewidths=0.9,
                   alpha=0.85, zorder=7)
        ax.add_patch(Circle(target, threshold, fill=False, ls=":", lw=1.0, color="black", zorder=7))
        ax.scatter(*target, s=140, marker="*", color=TARGET_COLOUR, edgecolor="black", linewidth=0.6, zorder=8)
        row = named_rollouts[name].episodes.filter(pl.col("episode") == chosen).row(0, named=True)
        f = forces[name][1:]
        outcome = "target reached" if row["success"] else "target missed"
        ax.set_title(f"{name}: {row['steps']} steps, {outcome}\nwall force mean {f.mean() if len(f) else 0:.1f}, "
                     f"max {f.max(initial=0.0):.1f} mN", fontsize=10)
        ax.set_xlim(bounds[0] - 8, bounds[2] + 8)
        ax.set_ylim(bounds[1] - 12, bounds[3] + 10)
        if k > 0:
            ax.set_ylabel("")
    seed = next(iter(named_rollouts.values())).episodes.filter(pl.col("episode") == chosen)["seed"][0]
    fig.suptitle(f"Tip paths to the same target (episode {chosen}, seed {seed})")
    # Both legends below the panels: inside one, the force scale would hide part of the arch.
    fig.legend(handles=_trajectory_legend(axes[0, 0], list(paths), threshold), loc="lower center",
               bbox_to_anchor=(0.5, 0.055), ncol=4 if n > 1 else 2, fontsize=8, frameon=False)
    force_handles = _force_legend(top)
    fig.legend(handles=force_handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncol=len(force_handles),
               fontsize=8, handlelength=3.0, title="circle radius: the step's wall contact force",
               title_fontsize=8, frameon=False)
    fig.savefig(path, metadata=PNG_METADATA)
    plt.close(fig)
    return chosen


def _force_legend(top_mN: float) -> list[Any]:
    """The force scale: circles of the sizes drawn for a few round forces."""
    handles = []
    for force in _scale_forces(top_mN):
        radius = float(_force_radius_pt(np.array([force]), top_mN)[0])
        handles.append(Line2D([], [], ls="", marker="o", markersize=2 * radius, markerfacecolor="none",
                              markeredgecolor="0.3", label=f"{force:g} mN" if force else "0 mN (no contact)"))
    return handles


def _trajectory_legend(ax: Axes, names: list[str], threshold_mm: float) -> list[Any]:
    """Controllers' paths, the wire, the target and the arch's own labelled parts."""
    handles: list[Any] = [Line2D([], [], color=_controller_colour(k), lw=1.3, label=f"{name} tip path")
                          for k, name in enumerate(names)]
    handles.append(Line2D([], [], color="0.45", lw=0.9, alpha=0.7, label="wire at start and end"))
    handles.append(Line2D([], [], ls="", marker="*", markersize=11, color=TARGET_COLOUR, markeredgecolor="black",
                          label=f"target (dotted: {threshold_mm:g} mm success radius)"))
    arch_handles, _ = ax.get_legend_handles_labels()
    return handles + arch_handles
