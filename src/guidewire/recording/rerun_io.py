"""Rollouts as rerun recordings (``.rrd``) with a default blueprint saved in the file.

Per-controller recording (:class:`RerunRolloutWriter`, ``data/rollouts/<controller>.rrd``):

| entity | archetype | when |
|---|---|---|
| `/arch/walls`, `/arch/centerlines` | LineStrips2D | static |
| `/arch/valve_region` | LineStrips2D, red, hatched to look filled | static |
| `/rollout/wire` | LineStrips2D, the wire's joints | every step row |
| `/rollout/tip` | Points2D | every step row |
| `/rollout/target` | Points2D, radius = the success threshold | step 0 of each episode |
| `/rollout/contacts` | Points2D, radius grows with the contact's force | every step row (none at step 0) |
| `/plots/contact_force_mN`, `/plots/translation_mm_s`, `/plots/rotation_rad_s` | Scalars | steps 1..T |
| `/plots/reward/{total,step,pathlength,target,force,valve}` | Scalars | steps 1..T |

Timelines: ``step`` (control step within the episode, 0 = after reset), ``episode`` (its index) and
``sim_time`` (simulated time, each episode after the previous one with a 1 s gap: the MCAP log time).
The blueprint puts the 2D view of the arch (walls, valve region in red, centerlines, wire, target,
contact circles) beside four time series (contact force, translation and rotation velocity, reward)
and selects the ``sim_time`` timeline. Rerun's 2D views draw y downwards; a static ``Transform3D``
with scale (1, -1, 1) on ``/arch``, ``/rollout``, ``/controllers`` and ``/target`` shows the arch y-up as in the
paper's Fig. 1 while the logged values stay in arch coordinates [mm].

Comparison recording (:func:`write_comparison_rrd`, ``data/rollouts/comparison.rrd``): one episode per
controller, all to the same target, each under ``/controllers/<name>/{wire,tip,contacts,path}``, the target at ``/target``, the
time series under ``/plots/<quantity>/<name>``, on the episodes' own ``step`` and ``sim_time``.

Rerun stamps every row and chunk with a time-based id, so two runs give different bytes even with the
same recording id (derived from the inputs here); compare recordings by entities and row counts.
"""

from __future__ import annotations

import hashlib
import os
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl
import rerun as rr
import rerun.blueprint as rrb

from guidewire.config import ConfigError, Params
from guidewire.geometry import Arch
from guidewire.recording import scene as sc
from guidewire.recording.mcap_io import EPISODE_GAP_NS, temporary_path
from guidewire.recording.rollout import ClosingWriter, EpisodeRecord
from guidewire.recording.schema import REWARD_TERMS, Rollout, steps_frame

APPLICATION_ID = "guidewire"
RECORDING_NAMESPACE = uuid.UUID("0d9a3c1e-5a8b-4c47-9d7e-2f1b6a4e8c30")
"""uuid5 namespace of the recording ids: the same inputs give the same id."""
FLIP_Y = rr.Transform3D(scale=[1.0, -1.0, 1.0])
"""Rerun's 2D view has y down; the arch is drawn y-up."""
VALVE_HATCH_MM = 0.8
"""Spacing of the lines that fill the valve region (drawn as wide as the spacing) [mm]."""
DEFAULT_MAX_EPISODES = 20
"""Enough to watch; a 1000-episode evaluation would make a recording too large to scrub."""
CONTROLLER_RGBA = ((0.12, 0.47, 0.71, 1.0), (0.84, 0.15, 0.16, 1.0), (0.17, 0.63, 0.17, 1.0),
                   (0.58, 0.40, 0.74, 1.0), (0.55, 0.34, 0.29, 1.0))
"""Colours of the controllers in a comparison, in the order given."""
PLOTS = {"contact_force_mN": "contact force [mN]", "translation_mm_s": "translation [mm/s]",
         "rotation_rad_s": "rotation [rad/s]", "reward": "reward"}


def recording_id(*parts: str) -> str:
    """A recording id (UUID) derived from ``parts``: the same inputs name the same recording."""
    return str(uuid.uuid5(RECORDING_NAMESPACE, "\x1f".join(parts)))


def _arch_key(arch: Arch) -> str:
    return hashlib.sha256(arch.to_json().encode()).hexdigest()


# ---------------------------------------------------------------------------------------------- static
def log_arch(rec: rr.RecordingStream, arch: Arch) -> None:
    """Log the arch once, static: walls, valve region (red, filled), centerlines."""
    s = sc.static_scene(arch)
    rec.log("/arch", FLIP_Y, static=True)
    rec.log("/arch/walls", rr.LineStrips2D(s.walls, radii=sc.WALL_WIDTH_MM / 2, colors=sc.rgba8(sc.WALL_RGBA),
                                           draw_order=10.0), static=True)
    fill = sc.hatch(s.valve, VALVE_HATCH_MM)
    rec.log("/arch/valve_region", rr.LineStrips2D([s.valve, *fill], radii=VALVE_HATCH_MM / 2,
                                                  colors=sc.rgba8(sc.VALVE_RGBA), draw_order=5.0), static=True)
    rec.log("/arch/centerlines", rr.LineStrips2D(s.centerlines, radii=sc.CENTERLINE_WIDTH_MM / 2,
                                                 colors=sc.rgba8(sc.CENTERLINE_RGBA), draw_order=6.0), static=True)


def _view_bounds(arch: Arch, margin_mm: float = 10.0) -> rrb.VisualBounds2D:
    """The arch's bounding box in view coordinates (y flipped)."""
    pts = np.vstack(arch.walls)
    (x0, y0), (x1, y1) = pts.min(axis=0) - margin_mm, pts.max(axis=0) + margin_mm
    return rrb.VisualBounds2D(x_range=[float(x0), float(x1)], y_range=[float(-y1), float(-y0)])


def rollout_blueprint(arch: Arch) -> rrb.Blueprint:
    """2D view of the arch and the wire beside time series of force, velocities and reward."""
    plots = [rrb.TimeSeriesView(name=title, origin=f"/plots/{key}") for key, title in PLOTS.items()]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(name="arch", origin="/", contents=["/**", "- /plots/**"],
                              visual_bounds=_view_bounds(arch)),
            rrb.Vertical(*plots),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="sim_time"),
        collapse_panels=True,
    )


# ---------------------------------------------------------------------------------------------- steps
def _xy(steps: pl.DataFrame, x: str, y: str) -> list[np.ndarray]:
    """Per row, the (K, 2) points of two list columns (null lists give no points)."""
    xs, ys = steps[x].to_list(), steps[y].to_list()
    return [np.column_stack([a or [], b or []]).astype(float).reshape(-1, 2) for a, b in zip(xs, ys)]


def _times(steps: pl.DataFrame, offset_ns: int) -> list[rr.TimeColumn]:
    sim_ns = offset_ns + (steps["sim_time_s"].fill_null(0.0).to_numpy() * 1e9).round().astype(np.int64)
    return [
        rr.TimeColumn("step", sequence=steps["step"].to_numpy()),
        rr.TimeColumn("episode", sequence=steps["episode"].to_numpy()),
        rr.TimeColumn("sim_time", duration=sim_ns.astype("timedelta64[ns]")),
    ]


def _send_scene(rec: rr.RecordingStream, steps: pl.DataFrame, prefix: str, times: list[rr.TimeColumn],
                wire_radius_mm: float, rgba: tuple[float, float, float, float]) -> None:
    """Wire, tip and contact circles of every row of ``steps`` under ``prefix``."""
    n = len(steps)
    wire = _xy(steps, "wire_x_mm", "wire_y_mm")
    rec.send_columns(f"{prefix}/wire", indexes=times, columns=rr.LineStrips2D.columns(
        strips=wire, radii=np.full(n, wire_radius_mm, np.float32), colors=np.tile(sc.rgba8(rgba), (n, 1))))
    tips = np.column_stack([steps["tip_x_mm"].fill_null(np.nan), steps["tip_y_mm"].fill_null(np.nan)])
    rec.send_columns(f"{prefix}/tip", indexes=times, columns=rr.Points2D.columns(
        positions=tips, radii=np.full(n, sc.TIP_DIAMETER_MM / 2, np.float32),
        colors=np.tile(sc.rgba8(sc.TIP_RGBA), (n, 1))))
    contacts = _xy(steps, "contact_x_mm", "contact_y_mm")
    forces = [np.asarray(f or [], dtype=float) for f in steps["contact_uN"].to_list()]
    lengths = [len(c) for c in contacts]
    rec.send_columns(f"{prefix}/contacts", indexes=times, columns=rr.Points2D.columns(
        positions=np.vstack([*contacts, np.zeros((0, 2))]),
        radii=sc.contact_radius_mm(np.concatenate([*forces, np.zeros(0)])).astype(np.float32),
        colors=np.tile(sc.rgba8(sc.CONTACT_RGBA), (sum(lengths), 1)).reshape(-1, 4),
    ).partition(lengths))


def _send_scalars(rec: rr.RecordingStream, steps: pl.DataFrame, paths: Mapping[str, str],
                  times: list[rr.TimeColumn]) -> None:
    """One Scalars column per ``{column or expression name: entity path}`` for the rows with an action."""
    for column, path in paths.items():
        rec.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=steps[column].to_numpy()))


def _plot_values(steps: pl.DataFrame) -> pl.DataFrame:
    """The step rows (step >= 1) with the plotted quantities, force in mN."""
    return steps.filter(pl.col("step") >= 1).with_columns(
        (pl.col("contact_force_uN") / 1000.0).alias("contact_force_mN"))


# ---------------------------------------------------------------------------------------------- writer
class RerunRolloutWriter(ClosingWriter):
    """Writes the first ``max_episodes`` episodes of a rollout to an ``.rrd`` with its blueprint.

    :param path: the ``.rrd`` to write (replaced on success only).
    :param arch: the arch of the env (logged once, static).
    :param params: the resolved params (wire and target sizes; the recording id).
    :param controller: the controller's name (the recording's name, part of its id).
    :param max_episodes: episodes after this many are not recorded.
    """

    def __init__(self, path: str | Path, *, arch: Arch, params: Params | None = None, controller: str = "",
                 max_episodes: int = DEFAULT_MAX_EPISODES) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.max_episodes = max_episodes
        self._tmp = temporary_path(self.path)
        self._wire_radius_mm = (params.sim.wire_diameter_mm if params else 0.9) / 2
        self._target_radius_mm = params.env.target_threshold_mm if params else 5.0
        params_key = params.model_dump_json() if params else ""
        self._rec: rr.RecordingStream | None = rr.RecordingStream(
            APPLICATION_ID, recording_id=recording_id("rollout", controller, _arch_key(arch), params_key),
            send_properties=False)
        self._rec.save(self._tmp, default_blueprint=rollout_blueprint(arch))
        self._rec.send_recording_name(controller or "rollout")
        log_arch(self._rec, arch)
        self._rec.log("/rollout", FLIP_Y, static=True)
        for key, title in PLOTS.items():
            if key != "reward":
                self._rec.log(f"/plots/{key}", rr.SeriesLines(names=title), static=True)
        self._episodes = 0
        self._offset_ns = 0

    def write_episode(self, record: EpisodeRecord) -> None:
        """Log one episode (ignored once ``max_episodes`` are written)."""
        if self._rec is None:
            raise RuntimeError(f"{self.path}: writer is closed")
        last_ns = self._offset_ns + round((record.steps[-1]["sim_time_s"] or 0.0) * 1e9)
        if self._episodes < self.max_episodes:
            self._send(steps_frame(record.steps))
        self._episodes += 1
        self._offset_ns = last_ns + EPISODE_GAP_NS

    def _send(self, steps: pl.DataFrame) -> None:
        rec = self._rec
        assert rec is not None
        _send_scene(rec, steps, "/rollout", _times(steps, self._offset_ns), self._wire_radius_mm, sc.WIRE_RGBA)
        first = steps.head(1)
        rec.send_columns("/rollout/target", indexes=_times(first, self._offset_ns), columns=rr.Points2D.columns(
            positions=first.select("target_x_mm", "target_y_mm").to_numpy(),
            radii=[self._target_radius_mm], colors=[sc.rgba8(sc.TARGET_RGBA)]))
        values = _plot_values(steps)
        paths = {"contact_force_mN": "/plots/contact_force_mN", "translation_mm_s": "/plots/translation_mm_s",
                 "rotation_rad_s": "/plots/rotation_rad_s", "reward": "/plots/reward/total",
                 **{t: f"/plots/reward/{t.removeprefix('reward_')}" for t in REWARD_TERMS}}
        _send_scalars(rec, values, paths, _times(values, self._offset_ns))

    def close(self) -> None:
        """Flush the recording and move the file into place."""
        if self._rec is None:
            return
        self._rec.flush()
        self._rec.disconnect()
        self._rec = None
        os.replace(self._tmp, self.path)

    def abort(self) -> None:
        """Stop recording and drop the temporary file."""
        if self._rec is not None:
            self._rec.disconnect()
            self._rec = None
        self._tmp.unlink(missing_ok=True)



# ---------------------------------------------------------------------------------------------- comparison
def _episode_steps(name: str, rollout: Rollout, episode: int) -> pl.DataFrame:
    steps = rollout.steps.filter(pl.col("episode") == episode).sort("step")
    if steps.is_empty():
        raise ConfigError(f"controllers.{name}: its rollout has no episode {episode}")
    return steps


def _same_target(episodes: Mapping[str, pl.DataFrame]) -> tuple[float, float]:
    targets = {name: (s["target_x_mm"][0], s["target_y_mm"][0]) for name, s in episodes.items()}
    if len(set(targets.values())) != 1:
        listed = ", ".join(f"{n}: ({x:.2f}, {y:.2f}) mm" for n, (x, y) in targets.items())
        raise ConfigError(f"comparison: the episodes have different targets ({listed}); use the same seeds")
    return next(iter(targets.values()))


def write_comparison_rrd(path: str | Path, arch: Arch, rollouts: Mapping[str, Rollout], episode: int = 0,
                         params: Params | None = None) -> None:
    """One recording of several controllers' episodes to the same target, each under its own entity path.

    :param path: the ``.rrd`` to write (``data/rollouts/comparison.rrd``).
    :param arch: the arch the rollouts ran in.
    :param rollouts: per controller name, its rollout (from :func:`~guidewire.recording.mcap_io.read_rollout`).
    :param episode: the episode index to compare (evaluations share seeds, so the same target).
    :param params: the resolved params (wire and target sizes).
    :raises ConfigError: a rollout lacks the episode, or the episodes' targets differ.
    """
    path = Path(path)
    episodes = {name: _episode_steps(name, r, episode) for name, r in rollouts.items()}
    target = _same_target(episodes)
    wire_radius_mm = (params.sim.wire_diameter_mm if params else 0.9) / 2
    target_radius_mm = params.env.target_threshold_mm if params else 5.0
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(path)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id("comparison", *sorted(rollouts),
                                                                       _arch_key(arch), str(episode)),
                             send_properties=False)
    try:
        rec.save(tmp, default_blueprint=rollout_blueprint(arch))
        rec.send_recording_name("comparison")
        log_arch(rec, arch)
        rec.log("/controllers", FLIP_Y, static=True)
        rec.log("/target", FLIP_Y, rr.Points2D([target], radii=target_radius_mm, colors=sc.rgba8(sc.TARGET_RGBA)),
                static=True)
        for (name, steps), rgba in zip(episodes.items(), _palette(len(episodes))):
            _send_controller(rec, name, steps, rgba, wire_radius_mm)
        rec.flush()
        rec.disconnect()
        os.replace(tmp, path)
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise


def _palette(n: int) -> Sequence[tuple[float, float, float, float]]:
    return [CONTROLLER_RGBA[i % len(CONTROLLER_RGBA)] for i in range(n)]


def _send_controller(rec: rr.RecordingStream, name: str, steps: pl.DataFrame,
                     rgba: tuple[float, float, float, float], wire_radius_mm: float) -> None:
    """One controller's episode: scene under ``/controllers/<name>``, plots under ``/plots/*/<name>``."""
    prefix = f"/controllers/{rr.escape_entity_path_part(name)}"
    _send_scene(rec, steps, prefix, _times(steps, 0), wire_radius_mm, rgba)
    tips = steps.select("tip_x_mm", "tip_y_mm").drop_nulls().to_numpy()
    rec.log(f"{prefix}/path", rr.LineStrips2D([tips], radii=wire_radius_mm / 2, colors=sc.rgba8(rgba),
                                              labels=name), static=True)
    values = _plot_values(steps)
    paths = {key: f"/plots/{key}/{rr.escape_entity_path_part(name)}" for key in PLOTS}
    for key, entity in paths.items():
        rec.log(entity, rr.SeriesLines(names=name, colors=sc.rgba8(rgba)), static=True)
    _send_scalars(rec, values, paths, _times(values, 0))


def read_rrd_summary(path: str | Path) -> dict[str, Any]:
    """Entities of an ``.rrd`` and their row counts (static and temporal), and whether it has a blueprint.

    :param path: the ``.rrd`` file.
    :returns: ``{"entities": {path: {"static": rows, "temporal": rows}}, "blueprints": n,
        "timelines": [...], "recording_id": id}``.
    :raises ConfigError: the file is missing or not a readable recording.
    """
    from rerun.chunk import RrdReader

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: file not found")
    try:
        reader = RrdReader(path)
        recordings = reader.recordings()
        entities: dict[str, dict[str, int]] = {}
        timelines: set[str] = set()
        for chunk in reader.stream():
            counts = entities.setdefault(chunk.entity_path, {"static": 0, "temporal": 0})
            counts["static" if chunk.is_static else "temporal"] += chunk.num_rows
            timelines.update(chunk.timeline_names)
    except Exception as exc:
        raise ConfigError(f"{path}: not a readable rerun recording ({exc})") from None
    return {"entities": entities, "blueprints": len(reader.blueprints()), "timelines": sorted(timelines),
            "recording_id": recordings[0].recording_id if recordings else None}


__all__ = [
    "DEFAULT_MAX_EPISODES",
    "RerunRolloutWriter",
    "log_arch",
    "read_rrd_summary",
    "recording_id",
    "rollout_blueprint",
    "write_comparison_rrd",
]
