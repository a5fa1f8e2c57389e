"""Foxglove: the logs' /tf, /scene and /twmr/log messages against Foxglove's published JSON schemas
(vendored in tests/data/foxglove_schemas, validated with the jsonschema library), and the shipped
layout (io/foxglove_layout.json) against what write_mcap writes."""

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from test_logs import make_result, raw_messages

from twmr_drake.io.mcap import CHANNELS, LAYOUT_PATH, SCHEMAS, read_mcap, write_mcap

SCHEMA_DIR = Path(__file__).parent / "data" / "foxglove_schemas"
#: channel → the published schema file its messages must satisfy
PUBLISHED = {"/tf": "FrameTransform", "/scene": "SceneUpdate", "/twmr/log": "Log"}


def published(name: str) -> dict:
    return json.loads((SCHEMA_DIR / f"{name}.json").read_text())


def validator(name: str):
    schema = published(name)
    cls = jsonschema.validators.validator_for(schema, default=jsonschema.Draft7Validator)
    cls.check_schema(schema)
    return cls(schema)


@pytest.fixture(scope="module")
def log_path(tmp_path_factory):
    return write_mcap(tmp_path_factory.mktemp("fox") / "run.mcap", make_result(200))


@pytest.fixture(scope="module")
def messages(log_path):
    return raw_messages(log_path)


# ------------------------------------------------------------------ published Foxglove schemas
@pytest.mark.parametrize("topic", sorted(PUBLISHED))
def test_messages_satisfy_the_published_schema(messages, topic):
    check = validator(PUBLISHED[topic])
    decoded = [d for t, _, d, _ in messages if t == topic]
    assert decoded, topic
    for message in decoded:
        errors = list(check.iter_errors(message))
        assert errors == [], (topic, errors[0].message)


def test_transforms_also_fit_the_frame_transforms_list(messages):
    """foxglove.FrameTransforms is a list of FrameTransform: one sample's transforms fit it."""
    check = validator("FrameTransforms")
    first = [d for t, _, d, _ in messages if t == "/tf"][:3]
    assert {m["child_frame_id"] for m in first} == {"base_link", "wheel", "reference"}
    check.validate({"transforms": first})


@pytest.mark.parametrize(
    "name, damage",
    [
        ("FrameTransform", lambda m: m["translation"].pop("x")),
        ("FrameTransform", lambda m: m["rotation"].update(w="1")),
        ("FrameTransform", lambda m: m["timestamp"].update(nsec=10**9)),
        ("Log", lambda m: m.update(level=7)),
        ("Log", lambda m: m.update(line=-1)),
        ("SceneUpdate", lambda m: m["entities"][0].pop("frame_id")),
        ("SceneUpdate", lambda m: m["entities"][1]["cubes"][0]["color"].update(a=None)),
    ],
)
def test_the_published_schemas_reject_damaged_messages(messages, name, damage):
    """The validation above can fail: a damaged copy of a real message is rejected."""
    topic = {v: k for k, v in PUBLISHED.items()}[name]
    message = json.loads(json.dumps(next(d for t, _, d, _ in messages if t == topic)))
    damage(message)
    assert list(validator(name).iter_errors(message)) != []


def _structure(schema):
    """A schema without its annotations (descriptions and comments differ in wording)."""
    if isinstance(schema, dict):
        return {k: _structure(v) for k, v in schema.items() if k not in ("description", "$comment")}
    if isinstance(schema, list):
        return [_structure(v) for v in schema]
    return schema


@pytest.mark.parametrize("name", ["FrameTransform", "SceneUpdate", "Log"])
def test_written_schemas_have_the_published_structure(log_path, name):
    """The schema records in the file are Foxglove's: the same titles, types, properties, bounds
    and required fields as the published files."""
    from mcap.reader import make_reader

    with open(log_path, "rb") as f:
        summary = make_reader(f).get_summary()
    records = {s.name: json.loads(s.data) for s in summary.schemas.values()}
    assert records[f"foxglove.{name}"] == SCHEMAS[f"foxglove.{name}"]
    assert _structure(records[f"foxglove.{name}"]) == _structure(published(name))


def test_vendored_schemas_carry_their_source_and_licence():
    note = (SCHEMA_DIR / "README.md").read_text()
    assert "MIT" in note and "@foxglove/schemas" in note and "Permission is hereby granted" in note
    for name in ("FrameTransform", "FrameTransforms", "SceneUpdate", "Log"):
        assert published(name)["title"] == f"foxglove.{name}"


# --------------------------------------------------------------------------------- the layout
def _panels(node) -> list[str]:
    """The panel ids at the leaves of a layout's split tree."""
    if isinstance(node, str):
        return [node]
    assert set(node) <= {"first", "second", "direction", "splitPercentage"}, node
    assert node["direction"] in ("row", "column")
    assert 0 < node.get("splitPercentage", 50) < 100
    return _panels(node["first"]) + _panels(node["second"])


@pytest.fixture(scope="module")
def layout():
    return json.loads(LAYOUT_PATH.read_text(encoding="utf-8"))


def test_layout_is_packaged():
    pyproject = (Path(__file__).parents[1] / "pyproject.toml").read_text()
    assert '"io/foxglove_layout.json"' in pyproject
    assert LAYOUT_PATH.parent.name == "io" and LAYOUT_PATH.is_file()


def test_layout_structure(layout):
    """Foxglove's layout file: configById (panel id "Type!suffix" → config), the split tree of
    those ids, global variables, user scripts and the playback configuration."""
    assert set(layout) == {"configById", "globalVariables", "userNodes", "playbackConfig", "layout"}
    panels = _panels(layout["layout"])
    assert sorted(panels) == sorted(layout["configById"])  # each panel once, none unplaced
    types = [p.split("!", 1)[0] for p in panels]
    assert all("!" in p for p in panels)
    assert types.count("3D") == 1 and types.count("RosOut") == 1 and types.count("Plot") >= 4
    for pid, config in layout["configById"].items():
        if pid.startswith("Plot!"):
            assert config["title"] and config["paths"]
            for p in config["paths"]:
                assert p["enabled"] is True and p["timestampMethod"] == "receiveTime"


def _split_path(value: str) -> tuple[str, str]:
    """ "/topic/name.field.sub" → ("/topic/name", "field.sub") (message path syntax)."""
    topic, _, field = value.partition(".")
    return topic, field


def test_layout_plots_what_the_paper_and_the_issue_ask_for(layout):
    plotted = {
        _split_path(p["value"])
        for pid, c in layout["configById"].items()
        if pid.startswith("Plot!")
        for p in c["paths"]
    }
    assert {
        ("/twmr/state", "x"),
        ("/twmr/state", "theta"),
        ("/twmr/torque", "torque"),
        ("/twmr/reference", "x_r"),
        ("/twmr/reference", "theta_r"),
        ("/twmr/estimate", "x"),
        ("/twmr/estimate", "theta"),
    } <= plotted
    estimate_panels = [
        c
        for c in layout["configById"].values()
        if any(p["value"].startswith("/twmr/estimate.") for p in c.get("paths", ()))
    ]
    for c in estimate_panels:  # each estimate is drawn against the truth of the same field
        fields = {_split_path(p["value"]) for p in c["paths"]}
        assert {("/twmr/state", f) for t, f in fields if t == "/twmr/estimate"} <= fields
    three_d = layout["configById"]["3D!twmr"]
    assert {"/scene", "/tf"} <= set(three_d["topics"])


def test_every_layout_reference_is_written(tmp_path, layout):
    """Every topic, message path, frame and log topic of the layout is a channel, a field and a
    frame that write_mcap actually writes (read back from a written log)."""
    log = read_mcap(write_mcap(tmp_path / "run.mcap", make_result(50)))
    frames = set(log["/tf"]["child_frame_id"]) | set(log["/tf"]["parent_frame_id"])
    for pid, config in layout["configById"].items():
        kind = pid.split("!", 1)[0]
        if kind == "Plot":
            for p in config["paths"]:
                topic, field = _split_path(p["value"])
                assert topic in log, p["value"]
                assert field in log[topic], p["value"]
                assert log[topic][field].dtype == np.float64 and len(log[topic][field]) == 50
        elif kind == "3D":
            assert set(config["topics"]) <= set(log)
            assert config["followTf"] in frames
            assert {k.removeprefix("frame:") for k in config["transforms"]} <= frames
        elif kind == "RosOut":
            assert CHANNELS[config["topicToRender"]] == "foxglove.Log"
            assert len(log[config["topicToRender"]]["message"]) > 0
        else:
            pytest.fail(f"unexpected panel {pid}")
