"""The MCAP logs as Foxglove reads them: the SDK's SceneUpdate schema, single-typed JSON channels, a
seek-proof scene, and a layout whose panels point at real topics and fields."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest
from foxglove import messages as fm
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

import guidewire
from helpers import ROOT
from guidewire.env.heuristic import heuristic_policy
from guidewire.recording import foxglove as fg
from guidewire.recording.mcap_io import ARCH_TOPIC, EPISODES_TOPIC, SCENE_TOPIC, STEPS_TOPIC, McapRolloutWriter
from guidewire.recording.rollout import rollout_episodes

SEEDS = (3, 4)
STATIC_IDS = {"walls", "centerlines", "valve_region"}
MOVING_IDS = {"wire", "tip", "target", "contacts"}


@pytest.fixture(scope="module")
def heuristic_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real rollout: the scripted heuristic navigating two episodes to their targets."""
    env = gym.make(guidewire.ENV_ID, params=ROOT / "params.yaml", max_episode_steps=200)
    u = env.unwrapped
    path = tmp_path_factory.mktemp("fox") / "heuristic.mcap"
    with McapRolloutWriter(path, arch=u.arch, params=u.params, controller="heuristic") as writer:
        rollout_episodes(env, heuristic_policy(env), SEEDS, writers=[writer], progress=False)
    return path


def read_all(path: Path) -> tuple[Any, list[tuple[str, int, Any, bytes]]]:
    """The summary and every message as (topic, log time, decoded protobuf or None, raw bytes); protobuf
    messages are decoded by mcap's protobuf decoder from the schema embedded in the file."""
    factory = DecoderFactory()
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        out = []
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            decode = factory.decoder_for(channel.message_encoding, schema)
            out.append((channel.topic, message.log_time, decode(message.data) if decode else None, message.data))
    return summary, out


# ------------------------------------------------------------------------------------ Foxglove's JSON rule
ACCEPTED_FIELD_TYPES = {"boolean", "string", "number", "integer", "object", "array"}
ACCEPTED_ITEM_TYPES = {"boolean", "string", "number", "integer", "object"}


def foxglove_json_schema_errors(schema: dict[str, Any], path: str = "") -> list[str]:
    """The rule of Foxglove's JSON-schema channel parser (open-source Foxglove Studio / Lichtblick): the root
    and every nested object is ``"type": "object"``; each property's ``type`` is ONE string of the accepted
    ones (a list such as ``["number", "null"]`` or ``"null"`` is refused and the channel skipped); an array
    has ``items`` of one accepted type."""
    if schema.get("type") != "object":
        return [f"{path or 'root'}: expected type object, got {schema.get('type')!r}"]
    errors = []
    for name, field in schema.get("properties", {}).items():
        where = f"{path}.{name}" if path else name
        kind = field.get("type")
        if not isinstance(kind, str) or kind not in ACCEPTED_FIELD_TYPES:
            errors.append(f"{where}: unsupported type {kind!r}")
        elif kind == "object":
            errors += foxglove_json_schema_errors(field, where)
        elif kind == "array":
            item = field.get("items", {})
            item_kind = item.get("type")
            if not isinstance(item_kind, str) or item_kind not in ACCEPTED_ITEM_TYPES:
                errors.append(f"{where}: unsupported array item type {item_kind!r}")
            elif item_kind == "object":
                errors += foxglove_json_schema_errors(item, where)
    return errors


def test_the_rule_refuses_what_foxglove_refuses() -> None:
    bad = {"type": "object", "properties": {"episode": {"type": ["integer", "null"]},
                                            "xs": {"type": "array", "items": {"type": ["number", "null"]}},
                                            "gone": {"type": "null"}}}
    assert len(foxglove_json_schema_errors(bad)) == 3
    assert foxglove_json_schema_errors({"type": "object", "properties": {"a": {"type": "number"}}}) == []


def test_every_json_channel_has_single_typed_fields(heuristic_log: Path) -> None:
    summary, _ = read_all(heuristic_log)
    json_channels = [c for c in summary.channels.values() if c.message_encoding == "json"]
    assert {c.topic for c in json_channels} == {STEPS_TOPIC, EPISODES_TOPIC}
    for channel in json_channels:
        schema = summary.schemas[channel.schema_id]
        assert schema.encoding == "jsonschema"
        parsed = json.loads(schema.data)
        assert foxglove_json_schema_errors(parsed) == [], channel.topic
        assert len(parsed["properties"]) >= 13


# ------------------------------------------------------------------------------------ the SDK's schema
def test_scene_channels_carry_the_sdk_schema(heuristic_log: Path) -> None:
    summary, _ = read_all(heuristic_log)
    official = fm.SceneUpdate.get_schema()
    for topic in (ARCH_TOPIC, SCENE_TOPIC):
        channel = next(c for c in summary.channels.values() if c.topic == topic)
        schema = summary.schemas[channel.schema_id]
        assert channel.message_encoding == "protobuf"
        assert (schema.name, schema.encoding) == ("foxglove.SceneUpdate", "protobuf")
        assert schema.data == bytes(official.data)


def test_every_scene_message_parses_completely_with_the_official_schema(heuristic_log: Path) -> None:
    """Decoded with the FileDescriptorSet of the foxglove package (mcap's protobuf decoder), every message
    re-serialises to its own bytes: no field outside the schema, nothing lost."""
    _, messages = read_all(heuristic_log)
    scene = [(t, proto, raw) for t, _, proto, raw in messages if t in (ARCH_TOPIC, SCENE_TOPIC)]
    steps = sum(1 for t, *_ in messages if t == STEPS_TOPIC)
    assert len(scene) == 1 + steps
    for _, proto, raw in scene:
        assert proto.DESCRIPTOR.full_name == "foxglove.SceneUpdate"
        assert proto.SerializeToString(deterministic=True) == raw
        for entity in proto.entities:
            assert entity.frame_id == fg.FRAME_ID and entity.id
    contacts = [len(e.spheres) for _, p, _ in scene for e in p.entities if e.id == "contacts"]
    assert max(contacts) >= 1  # the heuristic touches the walls: contact circles are drawn


# ------------------------------------------------------------------------------------ seek-proof scene
def latest_entities(messages: list[tuple[str, int, Any, bytes]], time_ns: int) -> dict[str, Any]:
    """What Foxglove's 3D panel shows after a seek to ``time_ns``: the latest message of each scene topic."""
    latest: dict[str, Any] = {}
    for topic, log_time, proto, _ in messages:
        if topic in (ARCH_TOPIC, SCENE_TOPIC) and log_time <= time_ns:
            latest[topic] = proto
    return {e.id: e for proto in latest.values() for e in proto.entities}


def test_latest_message_per_topic_shows_the_whole_scene(heuristic_log: Path) -> None:
    _, messages = read_all(heuristic_log)
    step_times = [t for topic, t, _, _ in messages if topic == STEPS_TOPIC]
    first_episode_end = [t for topic, t, _, _ in messages if topic == EPISODES_TOPIC][0]
    mid = step_times[len([t for t in step_times if t <= first_episode_end]) // 2]
    for time_ns in (step_times[0], mid, step_times[-1]):
        shown = latest_entities(messages, time_ns)
        assert STATIC_IDS | MOVING_IDS <= set(shown), time_ns
        assert len(shown["walls"].lines) >= 1 and len(shown["valve_region"].triangles) == 1
        assert len(shown["wire"].lines[0].points) >= 3 and len(shown["target"].spheres) == 1


def test_target_is_the_episodes_target_at_every_step(heuristic_log: Path) -> None:
    _, messages = read_all(heuristic_log)
    rows = [json.loads(raw) for topic, _, _, raw in messages if topic == STEPS_TOPIC]
    scenes = [proto for topic, _, proto, _ in messages if topic == SCENE_TOPIC]
    assert len(rows) == len(scenes)
    for row, proto in zip(rows, scenes):
        target = next(e for e in proto.entities if e.id == "target").spheres[0].pose.position
        assert (target.x, target.y) == pytest.approx((row["target_x_mm"], row["target_y_mm"]), abs=1e-9)


# ------------------------------------------------------------------------------------ the layout
def test_layout_panels_point_at_real_topics_and_fields(heuristic_log: Path, tmp_path: Path) -> None:
    arch = tmp_path / "arch.json"
    subprocess.run([sys.executable, str(ROOT / "pipeline/geometry.py"), "--params", str(ROOT / "params.yaml"),
                    "--arch", str(arch), "--figure", str(tmp_path / "arch.png")], check=True, capture_output=True)
    layout_path = tmp_path / "layout.json"
    subprocess.run([sys.executable, str(ROOT / "pipeline/foxglove_layout.py"), "--params",
                    str(ROOT / "params.yaml"), "--arch", str(arch), "--layout", str(layout_path)],
                   check=True, capture_output=True)
    layout = json.loads(layout_path.read_text())
    summary, _ = read_all(heuristic_log)
    topics = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
    three_d = layout["configById"]["3D!arch"]
    assert set(three_d["topics"]) == {ARCH_TOPIC, SCENE_TOPIC}
    assert all(topics[t].name == "foxglove.SceneUpdate" for t in three_d["topics"])
    plotted = [p["value"] for k, c in layout["configById"].items() if k.startswith("Plot!") for p in c["paths"]]
    assert "/rollout/steps.contact_force_uN" in plotted and len(plotted) >= 8
    for value in plotted:
        topic, field = value.split(".", 1)
        assert field in json.loads(topics[topic].data)["properties"], value
    placed = json.dumps(layout["layout"])
    assert all(f'"{panel}"' in placed for panel in layout["configById"])
    committed = json.loads((ROOT / "foxglove/layout.json").read_text())
    assert committed == layout  # the shipped layout is the generated one for params.yaml
