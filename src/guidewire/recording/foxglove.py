"""Foxglove's well-known ``foxglove.SceneUpdate`` message, JSON-encoded, for the MCAP ``/scene`` topic.

The JSON Schema below follows Foxglove's published ``SceneUpdate.json`` (same titles, field names and
types) for the parts this project emits: entities with line, sphere and triangle primitives, and
deletions. Foxglove recognises the message by the schema name ``foxglove.SceneUpdate`` with schema
encoding ``jsonschema`` and message encoding ``json``. The scene lies in the z = 0 plane, frame ``arch``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

SCHEMA_NAME = "foxglove.SceneUpdate"
FRAME_ID = "arch"
LINE_STRIP = 0
"""``foxglove.LineType.LINE_STRIP``: connected segments 0-1, 1-2, ..."""

_NUMBER = {"type": "number"}


def _object(title: str, **properties: Any) -> dict[str, Any]:
    return {"title": title, "type": "object", "properties": properties}


def _xyz(title: str) -> dict[str, Any]:
    return _object(title, x=_NUMBER, y=_NUMBER, z=_NUMBER)


def _time(title: str) -> dict[str, Any]:
    return _object(title, sec={"type": "integer", "minimum": 0},
                   nsec={"type": "integer", "minimum": 0, "maximum": 999999999})


def _array(items: dict[str, Any]) -> dict[str, Any]:
    return {"type": "array", "items": items}


def scene_update_schema() -> dict[str, Any]:
    """The JSON Schema of ``foxglove.SceneUpdate`` (the primitives this project uses)."""
    color = _object("foxglove.Color", r=_NUMBER, g=_NUMBER, b=_NUMBER, a=_NUMBER)
    pose = _object("foxglove.Pose", position=_xyz("foxglove.Vector3"),
                   orientation=_object("foxglove.Quaternion", x=_NUMBER, y=_NUMBER, z=_NUMBER, w=_NUMBER))
    point3 = _xyz("foxglove.Point3")
    indices = _array({"type": "integer", "minimum": 0})
    line_type = {"title": "foxglove.LineType", "oneOf": [
        {"title": "LINE_STRIP", "const": 0}, {"title": "LINE_LOOP", "const": 1}, {"title": "LINE_LIST", "const": 2}]}
    line = _object("foxglove.LinePrimitive", type=line_type, pose=pose, thickness=_NUMBER,
                   scale_invariant={"type": "boolean"}, points=_array(point3), color=color,
                   colors=_array(color), indices=indices)
    sphere = _object("foxglove.SpherePrimitive", pose=pose, size=_xyz("foxglove.Vector3"), color=color)
    triangles = _object("foxglove.TriangleListPrimitive", pose=pose, points=_array(point3), color=color,
                        colors=_array(color), indices=indices)
    key_value = _object("foxglove.KeyValuePair", key={"type": "string"}, value={"type": "string"})
    entity = _object(
        "foxglove.SceneEntity",
        timestamp=_time("time"),
        frame_id={"type": "string"},
        id={"type": "string"},
        lifetime=_object("duration", sec={"type": "integer"},
                         nsec={"type": "integer", "minimum": 0, "maximum": 999999999}),
        frame_locked={"type": "boolean"},
        metadata=_array(key_value),
        lines=_array(line),
        spheres=_array(sphere),
        triangles=_array(triangles),
    )
    deletion_type = {"title": "foxglove.SceneEntityDeletionType", "oneOf": [
        {"title": "MATCHING_ID", "const": 0}, {"title": "ALL", "const": 1}]}
    deletion = _object("foxglove.SceneEntityDeletion", timestamp=_time("time"), type=deletion_type,
                       id={"type": "string"})
    schema = _object(SCHEMA_NAME, deletions=_array(deletion), entities=_array(entity))
    schema["description"] = "An update to the entities displayed in a 3D scene"
    return schema


# ---------------------------------------------------------------------------------------------- builders
# Builders take plain lists and share constant sub-objects: a scene update is built every step.
ORIENTATION = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
IDENTITY_POSE = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": ORIENTATION}
FOREVER = {"sec": 0, "nsec": 0}
"""A lifetime of 0: the entity stays until one with the same id replaces it."""


def time_of(ns: int) -> dict[str, int]:
    """A ``time`` value of ``ns`` nanoseconds (>= 0)."""
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def color(rgba: tuple[float, float, float, float]) -> dict[str, float]:
    r, g, b, a = rgba
    return {"r": r, "g": g, "b": b, "a": a}


def points3(xs: list[float], ys: list[float]) -> list[dict[str, float]]:
    """Point3 values of points [mm] in the z = 0 plane."""
    return [{"x": x, "y": y, "z": 0.0} for x, y in zip(xs, ys)]


def line_strip(xs: list[float], ys: list[float], thickness_mm: float, rgba: dict[str, float]) -> dict[str, Any]:
    """A LinePrimitive (LINE_STRIP) through the points, ``thickness_mm`` wide in world units."""
    return {"type": LINE_STRIP, "pose": IDENTITY_POSE, "thickness": thickness_mm, "scale_invariant": False,
            "points": points3(xs, ys), "color": rgba, "colors": [], "indices": []}


def sphere(x: float, y: float, diameter_mm: float, rgba: dict[str, float]) -> dict[str, Any]:
    """A SpherePrimitive (a circle seen from above) of ``diameter_mm`` centred at (x, y) [mm]."""
    return {"pose": {"position": {"x": x, "y": y, "z": 0.0}, "orientation": ORIENTATION},
            "size": {"x": diameter_mm, "y": diameter_mm, "z": diameter_mm}, "color": rgba}


def triangle_list(triangles: np.ndarray, rgba: dict[str, float]) -> dict[str, Any]:
    """A TriangleListPrimitive of (T, 3, 2) triangles [mm]: a filled region."""
    xy = np.asarray(triangles, dtype=float).reshape(-1, 2)
    return {"pose": IDENTITY_POSE, "points": points3(xy[:, 0].tolist(), xy[:, 1].tolist()), "color": rgba,
            "colors": [], "indices": []}


def entity(entity_id: str, timestamp_ns: int, *, lines: list | None = None, spheres: list | None = None,
           triangles: list | None = None) -> dict[str, Any]:
    """A SceneEntity in frame ``arch`` that stays until an entity of the same id replaces it (lifetime 0).

    :param entity_id: the id; a later entity with the same id replaces this one.
    :param timestamp_ns: the entity's time [ns].
    """
    return {
        "timestamp": time_of(timestamp_ns),
        "frame_id": FRAME_ID,
        "id": entity_id,
        "lifetime": FOREVER,
        "frame_locked": False,
        "metadata": [],
        "lines": lines or [],
        "spheres": spheres or [],
        "triangles": triangles or [],
    }
