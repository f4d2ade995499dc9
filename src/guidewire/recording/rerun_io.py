"""Rollouts as rerun recordings (``.rrd``, rerun-sdk 0.41) with a default blueprint saved in the file.

One code path logs episodes: :class:`EpisodeLogger` takes finished episodes
(:class:`~guidewire.recording.rollout.EpisodeRecord`) and logs them to any ``rr.RecordingStream``. The
file writer :class:`RerunRolloutWriter` (``data/rollouts/<controller>.rrd``) and the live view
(``python -m guidewire watch``, a spawned or running viewer) both use it.

| entity | archetype | timelines |
|---|---|---|
| `/arch/walls`, `/arch/centerlines` | LineStrips2D | static |
| `/arch/valve_region` | LineStrips2D, red, hatched to look filled | static |
| `/rollout/wire` | LineStrips2D, the wire's joints, light on the viewer's dark background | `sim_time`, `episode` |
| `/rollout/tip` | Points2D | `sim_time`, `episode` |
| `/rollout/target` | Points2D, radius = the success threshold, at step 0 | `sim_time`, `episode` |
| `/rollout/contacts` | Points2D, radius grows with the contact's force (none at step 0) | `sim_time`, `episode` |
| `/plots/contact_force_mN`, `/plots/translation_mm_s`, `/plots/rotation_rad_s` | Scalars, steps 1..T | `sim_time`, `episode` |
| `/plots/reward/{total,target,step,pathlength,force,valve}` | Scalars, steps 1..T | `sim_time`, `episode` |
| `/episodes/<k>/path` | LineStrips2D, one segment per step s (the tip at s-1 to the tip at s) | `step`, `sim_time`, `episode` |
| `/episodes/<k>/target` | Points2D in the episode's colour | static |
| `/episodes/<k>/contact_force_mN` | Scalars, steps 1..T | `step`, `sim_time`, `episode` |

Timelines: ``sim_time`` (simulated time, each episode after the previous one with a 1 s gap: the MCAP
log time), ``episode`` (its index) and ``step`` (control step within the episode, 0 = after reset).
Every ``/plots`` series gets a NaN row in the middle of the gap after each episode, so that the viewer
breaks its line there instead of drawing a ramp from one episode's last value to the next one's first.

Why two layouts: on ``sim_time`` the episodes play one after another (tab "rollout"), on ``step`` they
all start at 0. Logging ``/rollout`` and ``/plots`` on ``step`` too would overlay every episode in the
same entity (the wire jumps between episodes, the plots zigzag), so they are not on ``step``; instead
each episode is also logged under its own entity path ``/episodes/<k>`` (tab "episodes"), where the
tip paths (drawn from step 0 up to the time cursor) and the force series of all episodes sit side by
side in the episode's own colour, to compare at equal step. The blueprint opens on ``sim_time``; pick
``step`` in the (collapsed) time panel for the episodes tab.

The blueprint (tab "rollout"): the arch (walls, valve region in red, centerlines, wire, tip, target,
contact circles) beside six time series views in three rows: contact force and the total reward with
the target bonus (apart, so that its spike of 1 does not flatten the per-step terms); translation and
rotation velocity on fixed axes (``VELOCITY_AXIS_MARGIN`` times the drive limits), the tallest row;
the per-step reward terms of R_base (step, path length) and those R_quality adds (wall force, valve),
two legend entries per view. Every series is named and coloured (``SERIES``). The time panel is
collapsed to one row and plays ``step`` at the control rate.
Rerun's 2D views draw y downwards; a static ``Transform3D`` with scale (1, -1, 1) on ``/arch``,
``/rollout``, ``/episodes``, ``/controllers`` and ``/target`` shows the arch y-up as in the paper's
Fig. 1 while the logged values stay in arch coordinates [mm].

Comparison recording (:func:`write_comparison_rrd`, ``data/rollouts/comparison.rrd``): one episode per
controller, all to the same target, each under ``/controllers/<name>/{wire,tip,contacts,path}``, the
target at ``/target``, the time series under ``/plots/<quantity>/<name>`` (contact force, the reward
without the target bonus, the two velocities on fixed axes) on the episodes' own ``step`` and
``sim_time``; the blueprint opens on ``step``, where the controllers are compared step by step.

Rerun stamps every row and chunk with a time-based id, so two runs give different bytes even with the
same recording id (derived from the inputs here); compare recordings by entities and row counts.
"""

from __future__ import annotations

import hashlib
import os
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl
import rerun as rr
import rerun.blueprint as rrb

from guidewire.config import ConfigError, Params, SimConfig
from guidewire.geometry import Arch
from guidewire.recording import scene as sc
from guidewire.recording.mcap_io import EPISODE_GAP_NS, temporary_path
from guidewire.recording.rollout import ClosingWriter, EpisodeRecord
from guidewire.recording.schema import Rollout, steps_frame

APPLICATION_ID = "guidewire"
RECORDING_NAMESPACE = uuid.UUID("0d9a3c1e-5a8b-4c47-9d7e-2f1b6a4e8c30")
"""uuid5 namespace of the recording ids: the same inputs give the same id."""
FLIP_Y = rr.Transform3D(scale=[1.0, -1.0, 1.0])
"""Rerun's 2D view has y down; the arch is drawn y-up."""
VALVE_HATCH_MM = 0.8
"""Spacing of the lines that fill the valve region (drawn as wide as the spacing) [mm]."""
DEFAULT_MAX_EPISODES = 20
"""Enough to watch; a 1000-episode evaluation would make a recording too large to scrub."""
WIRE_RGBA = (0.93, 0.93, 0.86, 1.0)
"""rerun only: the viewer's background is near black, where ``scene.WIRE_RGBA`` (dark grey, for
Foxglove's light theme) vanishes."""
WIRE_MIN_RADIUS_MM = 0.6
"""The wire is drawn at least 1.2 mm wide (it is 0.9 mm): at the arch's scale a thinner line is a hairline."""
CONTROLLER_RGBA = ((1.0, 0.55, 0.1, 1.0), (0.72, 0.58, 1.0, 1.0), (0.3, 0.85, 0.95, 1.0),
                   (0.95, 0.45, 0.75, 1.0), (0.75, 0.85, 0.3, 1.0))
"""Controllers in a comparison, in the order given: Fig. 3's orange and purple first, lightened for the
dark background; none is the valve's red or the target's green."""
EPISODE_RGB = ((255, 140, 40), (110, 180, 255), (120, 220, 120), (240, 100, 200), (250, 220, 80),
               (150, 120, 255), (80, 220, 220), (255, 110, 110), (200, 200, 200), (180, 230, 90))
"""Episode k of the ``/episodes`` tab gets colour k modulo 10."""
PATH_RADIUS_MM = 0.4
"""The ``/episodes`` tip paths: thinner than the wire, many of them overlap."""
ROW_SHARES = (1.0, 2.0, 1.0)
"""Heights of the rollout tab's plot rows (force and total reward, velocities, reward terms). The viewer
labels an axis at powers of ten only: in a 1200 x 700 window (``scripts/rrd_screenshot.py --size
1200x700``) shares (1, 1.5, 1) left the translation axis labelled at 0 only, (1, 2, 1) every 10 mm/s."""
VELOCITY_AXIS_MARGIN = 1.05
"""Velocity axes span this times the drive limit both ways, so that a saturated command stays visible."""


@dataclass(frozen=True)
class Series:
    """One named, coloured time series of the rollout recording."""

    entity: str
    """Path under ``/plots``."""
    column: str
    """Step column (after :func:`_plot_values`)."""
    name: str
    """Legend name."""
    rgb: tuple[int, int, int]
    width: float = 1.5
    """Line width [ui points]."""


SERIES = (
    Series("contact_force_mN", "contact_force_mN", "contact force [mN]", (255, 150, 50)),
    Series("translation_mm_s", "translation_mm_s", "translation [mm/s]", (100, 200, 255)),
    Series("rotation_rad_s", "rotation_rad_s", "rotation [rad/s]", (240, 120, 210)),
    Series("reward/total", "reward", "total", (235, 235, 235)),
    Series("reward/target", "reward_target", "target bonus", (90, 210, 110), width=4.0),  # under the total
    Series("reward/step", "reward_step", "step", (250, 205, 70)),
    Series("reward/pathlength", "reward_pathlength", "path length", (90, 160, 255)),
    Series("reward/force", "reward_force", "wall force", (255, 130, 60)),
    Series("reward/valve", "reward_valve", "valve contact", (235, 70, 90)),
)
COMPARISON_PLOTS = {"contact_force_mN": "contact force [mN]", "translation_mm_s": "translation [mm/s]",
                    "rotation_rad_s": "rotation [rad/s]", "reward_shaping": "reward without the target bonus"}


def recording_id(*parts: str) -> str:
    """A recording id (UUID) derived from ``parts``: the same inputs name the same recording."""
    return str(uuid.uuid5(RECORDING_NAMESPACE, "\x1f".join(parts)))


def _arch_key(arch: Arch) -> str:
    return hashlib.sha256(arch.to_json().encode()).hexdigest()


def _wire_radius_mm(params: Params | None) -> float:
    return max((params.sim.wire_diameter_mm if params else 0.9) / 2, WIRE_MIN_RADIUS_MM)


def _target_radius_mm(params: Params | None) -> float:
    return params.env.target_threshold_mm if params else 5.0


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


def _velocity_axes(params: Params | None) -> tuple[rrb.ScalarAxis, rrb.ScalarAxis]:
    sim = params.sim if params else SimConfig()
    v, w = VELOCITY_AXIS_MARGIN * sim.max_translation_mm_s, VELOCITY_AXIS_MARGIN * sim.max_rotation_rad_s
    return rrb.ScalarAxis(range=(-v, v), zoom_lock=False), rrb.ScalarAxis(range=(-w, w), zoom_lock=False)


def _time_panel(timeline: str, params: Params | None, live: bool) -> rrb.TimePanel:
    """Collapsed to one row; a ``step`` plays at the control rate; a live stream follows the newest data."""
    fps = 1.0 / (params.sim if params else SimConfig()).control_dt_s
    return rrb.TimePanel(timeline=timeline, state="collapsed", fps=fps, play_state="following" if live else None)


def _up_to_cursor(*timelines: str) -> list[rrb.VisibleTimeRange]:
    """Everything from the start of each timeline up to the time cursor (a path that grows as it plays)."""
    return [rrb.VisibleTimeRange(t, start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative())
            for t in timelines]


def rollout_blueprint(arch: Arch, *, params: Params | None = None, live: bool = False) -> rrb.Blueprint:
    """Tab "rollout" (timeline ``sim_time``): the arch with the wire beside force, velocities and reward;
    tab "episodes" (timeline ``step``): every episode's tip path and force side by side.

    :param arch: the arch (the 2D views' bounds).
    :param params: the drive limits for the velocity axes (default: ``SimConfig``'s).
    :param live: for a stream that is still being written: the time panel follows the newest data.
    """
    translation_axis, rotation_axis = _velocity_axes(params)

    def reward_view(name: str, terms: Sequence[str]) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(name=name, origin="/plots/reward", contents=[f"$origin/{t}" for t in terms])

    rollout = rrb.Horizontal(
        rrb.Spatial2DView(name="arch (timeline sim_time)", origin="/", contents=["/arch/**", "/rollout/**"],
                          visual_bounds=_view_bounds(arch)),
        rrb.Vertical(
            rrb.Horizontal(rrb.TimeSeriesView(name="contact force [mN]", origin="/plots/contact_force_mN"),
                           reward_view("reward: total and target bonus", ("total", "target"))),
            rrb.Horizontal(
                rrb.TimeSeriesView(name="translation [mm/s]", origin="/plots/translation_mm_s",
                                   axis_y=translation_axis),
                rrb.TimeSeriesView(name="rotation [rad/s]", origin="/plots/rotation_rad_s", axis_y=rotation_axis)),
            rrb.Horizontal(reward_view("reward terms of R_base, every step", ("step", "pathlength")),
                           reward_view("reward terms R_quality adds, every step", ("force", "valve"))),
            row_shares=list(ROW_SHARES),
        ),
        column_shares=[2, 3],
        name="rollout",
    )
    episodes = rrb.Horizontal(
        rrb.Spatial2DView(name="tip paths up to the cursor (timeline step)", origin="/",
                          contents=["/arch/**", "/episodes/**"], visual_bounds=_view_bounds(arch),
                          time_ranges=_up_to_cursor("step", "sim_time", "episode")),
        rrb.TimeSeriesView(name="contact force per episode [mN]", origin="/episodes"),
        column_shares=[1, 1],
        name="episodes",
    )
    return rrb.Blueprint(rrb.Tabs(rollout, episodes, active_tab=0), _time_panel("sim_time", params, live),
                         collapse_panels=True)


def comparison_blueprint(arch: Arch, *, params: Params | None = None) -> rrb.Blueprint:
    """The controllers' episodes on the arch beside one time series view per quantity (timeline ``step``)."""
    translation_axis, rotation_axis = _velocity_axes(params)
    axes = {"translation_mm_s": translation_axis, "rotation_rad_s": rotation_axis}
    views = {key: rrb.TimeSeriesView(name=title, origin=f"/plots/{key}", axis_y=axes.get(key))
             for key, title in COMPARISON_PLOTS.items()}
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(name="arch", origin="/", contents=["/arch/**", "/controllers/**", "/target"],
                              visual_bounds=_view_bounds(arch)),
            rrb.Vertical(
                rrb.Horizontal(views["contact_force_mN"], views["reward_shaping"]),
                rrb.Horizontal(views["translation_mm_s"], views["rotation_rad_s"]),
                row_shares=[1.0, 1.5],
            ),
            column_shares=[2, 3],
        ),
        _time_panel("step", params, live=False),
        collapse_panels=True,
    )


# ---------------------------------------------------------------------------------------------- columns
def _xy(steps: pl.DataFrame, x: str, y: str) -> list[np.ndarray]:
    """Per row, the (K, 2) points of two list columns (null lists give no points)."""
    xs, ys = steps[x].to_list(), steps[y].to_list()
    return [np.column_stack([a or [], b or []]).astype(float).reshape(-1, 2) for a, b in zip(xs, ys)]


def _times(steps: pl.DataFrame, offset_ns: int, timelines: Sequence[str] = ("step", "episode", "sim_time"),
           ) -> list[rr.TimeColumn]:
    sim_ns = offset_ns + (steps["sim_time_s"].fill_null(0.0).to_numpy() * 1e9).round().astype(np.int64)
    columns = {
        "step": lambda: rr.TimeColumn("step", sequence=steps["step"].to_numpy()),
        "episode": lambda: rr.TimeColumn("episode", sequence=steps["episode"].to_numpy()),
        "sim_time": lambda: rr.TimeColumn("sim_time", duration=sim_ns.astype("timedelta64[ns]")),
    }
    return [columns[t]() for t in timelines]


def _tips(steps: pl.DataFrame) -> np.ndarray:
    return np.column_stack([steps["tip_x_mm"].fill_null(np.nan), steps["tip_y_mm"].fill_null(np.nan)])


def _send_scene(rec: rr.RecordingStream, steps: pl.DataFrame, prefix: str, times: list[rr.TimeColumn],
                wire_radius_mm: float, rgba: tuple[float, float, float, float]) -> None:
    """Wire, tip and contact circles of every row of ``steps`` under ``prefix``."""
    n = len(steps)
    wire = _xy(steps, "wire_x_mm", "wire_y_mm")
    rec.send_columns(f"{prefix}/wire", indexes=times, columns=rr.LineStrips2D.columns(
        strips=wire, radii=np.full(n, wire_radius_mm, np.float32), colors=np.tile(sc.rgba8(rgba), (n, 1))))
    rec.send_columns(f"{prefix}/tip", indexes=times, columns=rr.Points2D.columns(
        positions=_tips(steps), radii=np.full(n, sc.TIP_DIAMETER_MM / 2, np.float32),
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
    """One Scalars column per ``{column: entity path}`` (null values are sent as NaN: a gap in the line)."""
    for column, path in paths.items():
        values = steps[column].cast(pl.Float64).fill_null(np.nan).to_numpy()
        rec.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=values))


def _plot_values(steps: pl.DataFrame) -> pl.DataFrame:
    """The step rows (step >= 1) with the plotted quantities, force in mN."""
    return steps.filter(pl.col("step") >= 1).with_columns(
        (pl.col("contact_force_uN") / 1000.0).alias("contact_force_mN"),
        (pl.col("reward") - pl.col("reward_target")).alias("reward_shaping"))


# ---------------------------------------------------------------------------------------------- episodes
class EpisodeLogger:
    """Logs finished episodes to a rerun stream: the static arch and series styles once, then every
    episode's scene, time series and ``/episodes/<k>`` entities (module docstring). A
    :class:`~guidewire.recording.rollout.RolloutWriter`: pass it to ``rollout_episodes``.

    :param rec: the stream (a file, a spawned viewer, a running viewer).
    :param arch: the arch of the env.
    :param params: the resolved params (wire and target sizes); None for the defaults.
    """

    def __init__(self, rec: rr.RecordingStream, *, arch: Arch, params: Params | None = None) -> None:
        self.rec = rec
        self._wire_radius_mm = _wire_radius_mm(params)
        self._target_radius_mm = _target_radius_mm(params)
        self._offset_ns = 0
        log_arch(rec, arch)
        for root in ("/rollout", "/episodes"):
            rec.log(root, FLIP_Y, static=True)
        for s in SERIES:
            rec.log(f"/plots/{s.entity}", rr.SeriesLines(names=s.name, colors=s.rgb, widths=s.width),
                   static=True)

    def write_episode(self, record: EpisodeRecord) -> None:
        """Log one episode after the previous ones on ``sim_time``."""
        steps = steps_frame(record.steps)
        k = int(record.episode["episode"])
        self._send_rollout(steps)
        self._send_episode(steps, k)
        self._send_breaks(k, self._end_ns(record) + EPISODE_GAP_NS // 2)
        self.skip_episode(record)

    def skip_episode(self, record: EpisodeRecord) -> None:
        """Leave the episode's time on ``sim_time`` without logging it (the MCAP log's times stay aligned)."""
        self._offset_ns = self._end_ns(record) + EPISODE_GAP_NS

    def _end_ns(self, record: EpisodeRecord) -> int:
        return self._offset_ns + round((record.steps[-1]["sim_time_s"] or 0.0) * 1e9)

    def _send_rollout(self, steps: pl.DataFrame) -> None:
        rec, times = self.rec, ("episode", "sim_time")
        _send_scene(rec, steps, "/rollout", _times(steps, self._offset_ns, times), self._wire_radius_mm, WIRE_RGBA)
        first = steps.head(1)
        rec.send_columns("/rollout/target", indexes=_times(first, self._offset_ns, times),
                         columns=rr.Points2D.columns(positions=first.select("target_x_mm", "target_y_mm").to_numpy(),
                                                     radii=[self._target_radius_mm], colors=[sc.rgba8(sc.TARGET_RGBA)]))
        values = _plot_values(steps)
        _send_scalars(rec, values, {s.column: f"/plots/{s.entity}" for s in SERIES},
                      _times(values, self._offset_ns, times))

    def _send_episode(self, steps: pl.DataFrame, k: int) -> None:
        """The episode under ``/episodes/<k>``: tip path segments, target, force series, in its colour."""
        rec, prefix, rgb = self.rec, f"/episodes/{k}", EPISODE_RGB[k % len(EPISODE_RGB)]
        tips = _tips(steps)
        segments = np.stack([tips[:-1], tips[1:]], axis=1)  # (T, 2, 2): step s draws tip s-1 -> tip s
        values = _plot_values(steps)
        times = _times(values, self._offset_ns)
        rec.send_columns(f"{prefix}/path", indexes=times, columns=rr.LineStrips2D.columns(
            strips=list(segments), radii=np.full(len(segments), PATH_RADIUS_MM, np.float32),
            colors=np.tile(rgb, (len(segments), 1))))
        target = steps.head(1).select("target_x_mm", "target_y_mm").to_numpy()
        rec.log(f"{prefix}/target", rr.Points2D(target, radii=1.5, colors=rgb, labels=f"episode {k}"), static=True)
        rec.log(f"{prefix}/contact_force_mN", rr.SeriesLines(names=f"episode {k}", colors=rgb), static=True)
        _send_scalars(rec, values, {"contact_force_mN": f"{prefix}/contact_force_mN"}, times)

    def _send_breaks(self, k: int, at_ns: int) -> None:
        """A NaN in every ``/plots`` series at ``at_ns`` on ``sim_time``: the line stops at the episode's end."""
        times = [rr.TimeColumn("episode", sequence=[k]),
                 rr.TimeColumn("sim_time", duration=np.array([at_ns], dtype="timedelta64[ns]"))]
        for s in SERIES:
            self.rec.send_columns(f"/plots/{s.entity}", indexes=times, columns=rr.Scalars.columns(scalars=[np.nan]))


# ---------------------------------------------------------------------------------------------- writer
class RerunRolloutWriter(ClosingWriter):
    """Writes the first ``max_episodes`` episodes of a rollout to an ``.rrd`` with its blueprint.

    :param path: the ``.rrd`` to write (replaced on success only).
    :param arch: the arch of the env (logged once, static).
    :param params: the resolved params (wire and target sizes, velocity axes; the recording id).
    :param controller: the controller's name (the recording's name, part of its id).
    :param max_episodes: episodes after this many are not recorded.
    """

    def __init__(self, path: str | Path, *, arch: Arch, params: Params | None = None, controller: str = "",
                 max_episodes: int = DEFAULT_MAX_EPISODES) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.max_episodes = max_episodes
        self._tmp = temporary_path(self.path)
        params_key = params.model_dump_json() if params else ""
        self._rec: rr.RecordingStream | None = rr.RecordingStream(
            APPLICATION_ID, recording_id=recording_id("rollout", controller, _arch_key(arch), params_key),
            send_properties=False)
        self._rec.save(self._tmp, default_blueprint=rollout_blueprint(arch, params=params))
        self._rec.send_recording_name(controller or "rollout")
        self._logger = EpisodeLogger(self._rec, arch=arch, params=params)
        self._episodes = 0

    def write_episode(self, record: EpisodeRecord) -> None:
        """Log one episode (ignored once ``max_episodes`` are written)."""
        if self._rec is None:
            raise RuntimeError(f"{self.path}: writer is closed")
        if self._episodes < self.max_episodes:
            self._logger.write_episode(record)
        else:
            self._logger.skip_episode(record)
        self._episodes += 1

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


def live_stream(arch: Arch, params: Params | None, controller: str, *, connect: str | None = None,
                spawn: bool = False) -> rr.RecordingStream:
    """A new recording (random id) streamed to a running viewer at ``connect`` (a ``rerun+http://...``
    URL) or to a viewer spawned now, with the rollout blueprint following the newest data."""
    if (connect is None) == (not spawn):
        raise ValueError("give exactly one of connect= or spawn=True")
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(uuid.uuid4()), send_properties=False)
    blueprint = rollout_blueprint(arch, params=params, live=True)
    if spawn:
        rec.spawn(default_blueprint=blueprint)
    else:
        rec.connect_grpc(connect, default_blueprint=blueprint)
    rec.send_recording_name(f"{controller} (live)")
    return rec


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
    :param params: the resolved params (wire and target sizes, velocity axes).
    :raises ConfigError: a rollout lacks the episode, or the episodes' targets differ.
    """
    path = Path(path)
    episodes = {name: _episode_steps(name, r, episode) for name, r in rollouts.items()}
    target = _same_target(episodes)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(path)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id("comparison", *sorted(rollouts),
                                                                       _arch_key(arch), str(episode)),
                             send_properties=False)
    try:
        rec.save(tmp, default_blueprint=comparison_blueprint(arch, params=params))
        rec.send_recording_name("comparison")
        log_arch(rec, arch)
        rec.log("/controllers", FLIP_Y, static=True)
        rec.log("/target", FLIP_Y, rr.Points2D([target], radii=_target_radius_mm(params),
                                               colors=sc.rgba8(sc.TARGET_RGBA)), static=True)
        for (name, steps), rgba in zip(episodes.items(), _palette(len(episodes))):
            _send_controller(rec, name, steps, rgba, _wire_radius_mm(params))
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
    part = rr.escape_entity_path_part(name)
    prefix = f"/controllers/{part}"
    _send_scene(rec, steps, prefix, _times(steps, 0), wire_radius_mm, rgba)
    tips = steps.select("tip_x_mm", "tip_y_mm").drop_nulls().to_numpy()
    rec.log(f"{prefix}/path", rr.LineStrips2D([tips], radii=wire_radius_mm / 2, colors=sc.rgba8(rgba)),
            static=True)
    rec.log(f"{prefix}/tip", rr.Points2D.from_fields(labels=name), static=True)  # the name follows the tip
    values = _plot_values(steps)
    paths = {key: f"/plots/{key}/{part}" for key in COMPARISON_PLOTS}
    for entity in paths.values():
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
    "EpisodeLogger",
    "RerunRolloutWriter",
    "comparison_blueprint",
    "live_stream",
    "log_arch",
    "read_rrd_summary",
    "recording_id",
    "rollout_blueprint",
    "write_comparison_rrd",
]
