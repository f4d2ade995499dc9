"""Foxglove's own ``foxglove.SceneUpdate``, built from the foxglove-sdk message types, and a Foxglove layout.

The scene is made of ``foxglove.messages`` objects (``SceneUpdate``, ``SceneEntity``, ``LinePrimitive``,
``SpherePrimitive``, ``TriangleListPrimitive``) and encoded by the SDK as protobuf; the MCAP channel
carries the SDK's own schema (``SceneUpdate.get_schema()``: name ``foxglove.SceneUpdate``, encoding
``protobuf``, a FileDescriptorSet). So every message conforms to Foxglove's schema by construction.

Why protobuf rather than JSON: Foxglove decodes its well-known schemas natively from protobuf (no
JSON-schema parsing, no per-message JSON decoding), the messages are about a third of the size, and the
SDK's types cannot emit a message that lacks a field the schema requires. The data topics stay JSON
(plain rows, readable by any tool; see :mod:`guidewire.recording.mcap_io`).

The scene lies in the z = 0 plane, frame ``arch``, in mm (Foxglove shows the numbers as metres).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from foxglove import messages as fm

SCHEMA_NAME = "foxglove.SceneUpdate"
FRAME_ID = "arch"
MESSAGE_ENCODING = "protobuf"


def scene_update_schema() -> tuple[str, str, bytes]:
    """``(name, encoding, data)`` of the SDK's SceneUpdate schema, for an MCAP schema record."""
    schema = fm.SceneUpdate.get_schema()
    return schema.name, schema.encoding, bytes(schema.data)


def encode(update: fm.SceneUpdate) -> bytes:
    """The protobuf bytes of a scene update (deterministic: fields in schema order)."""
    return bytes(update.encode())


# ---------------------------------------------------------------------------------------------- builders
NO_ROTATION = fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
IDENTITY_POSE = fm.Pose(position=fm.Vector3(x=0.0, y=0.0, z=0.0), orientation=NO_ROTATION)
FOREVER = fm.Duration(sec=0, nsec=0)
"""A lifetime of 0: the entity stays until one with the same id replaces it."""


def time_of(ns: int) -> fm.Timestamp:
    """A timestamp of ``ns`` nanoseconds (>= 0)."""
    return fm.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def color(rgba: tuple[float, float, float, float]) -> fm.Color:
    r, g, b, a = rgba
    return fm.Color(r=r, g=g, b=b, a=a)


def points3(xs: list[float | None], ys: list[float | None]) -> list[fm.Point3]:
    """Point3 values of points [mm] in the z = 0 plane; a point with a null coordinate (a blown-up
    simulation step records non-finite values as null) is left out."""
    return [fm.Point3(x=float(x), y=float(y), z=0.0) for x, y in zip(xs, ys) if x is not None and y is not None]


def line_strip(xs: list[float], ys: list[float], thickness_mm: float, rgba: fm.Color) -> fm.LinePrimitive:
    """A LINE_STRIP through the points, ``thickness_mm`` wide in world units."""
    return fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, pose=IDENTITY_POSE, thickness=thickness_mm,
                            scale_invariant=False, points=points3(xs, ys), color=rgba)


def sphere(x: float | None, y: float | None, diameter_mm: float, rgba: fm.Color) -> fm.SpherePrimitive:
    """A sphere (a circle seen from above) of ``diameter_mm`` centred at (x, y) [mm]; a null coordinate
    (a blown-up step) gives a sphere of size 0."""
    if x is None or y is None:
        x, y, diameter_mm = 0.0, 0.0, 0.0
    pose = fm.Pose(position=fm.Vector3(x=float(x), y=float(y), z=0.0), orientation=NO_ROTATION)
    return fm.SpherePrimitive(pose=pose, size=fm.Vector3(x=diameter_mm, y=diameter_mm, z=diameter_mm), color=rgba)


def triangle_list(triangles: np.ndarray, rgba: fm.Color) -> fm.TriangleListPrimitive:
    """A filled region from (T, 3, 2) triangles [mm]."""
    xy = np.asarray(triangles, dtype=float).reshape(-1, 2)
    return fm.TriangleListPrimitive(pose=IDENTITY_POSE, points=points3(xy[:, 0].tolist(), xy[:, 1].tolist()),
                                    color=rgba)


def entity(entity_id: str, timestamp_ns: int, *, lines: list | None = None, spheres: list | None = None,
           triangles: list | None = None) -> fm.SceneEntity:
    """A SceneEntity in frame ``arch`` that stays until an entity of the same id replaces it (lifetime 0).

    :param entity_id: the id; a later entity with the same id replaces this one.
    :param timestamp_ns: the entity's time [ns].
    """
    return fm.SceneEntity(timestamp=time_of(timestamp_ns), frame_id=FRAME_ID, id=entity_id, lifetime=FOREVER,
                          frame_locked=False, lines=lines or [], spheres=spheres or [], triangles=triangles or [])


def scene_update(entities: list[fm.SceneEntity]) -> fm.SceneUpdate:
    return fm.SceneUpdate(deletions=[], entities=entities)


# ---------------------------------------------------------------------------------------------- layout
PLOT_COLORS = ("#4e98e2", "#f5774d", "#55b35b", "#b07cd8", "#e0c14a", "#9aa0a6")


def _plot(title: str, fields: list[tuple[str, str]], topic: str, y_label: str,
          y_range: tuple[float, float] | None = None) -> dict[str, Any]:
    """A Plot panel of ``topic.field`` series against log time."""
    config: dict[str, Any] = {
        "title": title,
        "paths": [{"value": f"{topic}.{field}", "enabled": True, "timestampMethod": "receiveTime",
                   "label": label, "color": PLOT_COLORS[i % len(PLOT_COLORS)]}
                  for i, (field, label) in enumerate(fields)],
        "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True, "legendDisplay": "floating",
        "showPlotValuesInLegend": True, "isSynced": True, "xAxisVal": "timestamp", "yAxisLabel": y_label,
    }
    if y_range is not None:
        config["minYValue"], config["maxYValue"] = y_range
    return config


def _column(panels: list[str]) -> dict[str, Any] | str:
    """Panels stacked top to bottom with equal heights (Foxglove's nested binary splits)."""
    if len(panels) == 1:
        return panels[0]
    return {"direction": "column", "splitPercentage": 100.0 / len(panels), "first": panels[0],
            "second": _column(panels[1:])}


def layout(bounds_mm: tuple[float, float, float, float], *, scene_topics: tuple[str, ...], steps_topic: str,
           max_translation_mm_s: float, max_rotation_rad_s: float) -> dict[str, Any]:
    """A Foxglove layout: the 3D panel looking down on the arch beside plots of force, velocities, reward.

    :param bounds_mm: (x_min, y_min, x_max, y_max) of the arch [mm]: where the camera looks.
    :param scene_topics: the SceneUpdate topics shown in the 3D panel.
    :param steps_topic: the JSON topic of the per-step rows.
    """
    x0, y0, x1, y1 = bounds_mm
    three_d = {
        "cameraState": {"perspective": False, "distance": 1.6 * max(x1 - x0, y1 - y0), "phi": 0.0,
                        "thetaOffset": 0.0, "targetOffset": [(x0 + x1) / 2, (y0 + y1) / 2, 0.0],
                        "target": [0, 0, 0], "targetOrientation": [0, 0, 0, 1], "fovy": 45, "near": 0.5,
                        "far": 5000},
        "followMode": "follow-none", "followTf": FRAME_ID,
        "scene": {"transforms": {"showLabel": False, "axisScale": 0.0}, "backgroundColor": "#15171c"},
        "transforms": {}, "layers": {},
        "topics": {topic: {"visible": True} for topic in scene_topics},
    }
    reward_terms = [("reward_step", "step"), ("reward_pathlength", "path length"), ("reward_force", "force"),
                    ("reward_valve", "valve")]
    config = {
        "3D!arch": three_d,
        "Plot!force": _plot("contact force [uN]", [("contact_force_uN", "total wall force"),
                                                   ("peak_contact_force_uN", "substep peak")],
                            steps_topic, "uN"),
        "Plot!translation": _plot("translation velocity [mm/s]", [("translation_mm_s", "translation")],
                                  steps_topic, "mm/s", (-max_translation_mm_s, max_translation_mm_s)),
        "Plot!rotation": _plot("rotation velocity [rad/s]", [("rotation_rad_s", "rotation")], steps_topic,
                               "rad/s", (-max_rotation_rad_s, max_rotation_rad_s)),
        "Plot!reward": _plot("reward terms (shaping)", reward_terms, steps_topic, "reward per step"),
        "Plot!target": _plot("reward (total, target bonus)", [("reward", "total"), ("reward_target", "target")],
                             steps_topic, "reward per step"),
    }
    return {
        "configById": config,
        "globalVariables": {}, "userNodes": {}, "linkedGlobalVariables": [],
        "playbackConfig": {"speed": 1.0},
        "layout": {
            "direction": "row", "splitPercentage": 55,
            "first": "3D!arch",
            "second": _column(["Plot!force", "Plot!translation", "Plot!rotation", "Plot!reward", "Plot!target"]),
        },
    }
