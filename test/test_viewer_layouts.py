"""docs/foxglove_layout.json and docs/plotjuggler_layout.xml: valid files whose every plotted
path is a numeric field of the message type of a topic of the suite (so a renamed field or
topic breaks this test instead of silently emptying a plot)."""
from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from uav_prop_model.bags.io import msg_class
from uav_prop_model.cli.echo import KNOWN_TYPES

DOCS = Path(__file__).resolve().parents[1] / "docs"
NUMERIC = {"float", "double", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
           "uint64", "boolean", "octet"}


def field_type(topic: str, fields: list[str]) -> str:
    assert topic in KNOWN_TYPES, f"{topic} is not a topic of the suite"
    cls = msg_class(KNOWN_TYPES[topic])
    typ = ""
    for name in fields:
        types = cls.get_fields_and_field_types()
        assert name in types, f"{topic}: {cls.__name__} has no field {name!r}"
        typ = types[name]
        if "/" in typ:
            cls = msg_class(typ)
    return typ


def split(path: str, sep: str) -> tuple[str, list[str]]:
    """'/uav_prop/endurance<sep>soc' -> topic, fields (the topic is the longest known prefix)."""
    for topic in sorted(KNOWN_TYPES, key=len, reverse=True):
        if path.startswith(topic + sep):
            return topic, path[len(topic) + 1:].split(sep)
    raise AssertionError(f"{path}: no topic of the suite")


def test_foxglove_layout_paths_exist():
    doc = json.loads((DOCS / "foxglove_layout.json").read_text())
    paths = []
    for pid, cfg in doc["configById"].items():
        paths += [p["value"] for p in cfg.get("paths", [])]
        paths += [cfg[k]["value"] for k in ("xAxisPath",) if k in cfg]
        paths += [cfg[k] for k in ("path",) if k in cfg]
        for k in ("topicPath", "topicToRender"):
            if cfg.get(k):
                assert cfg[k] in KNOWN_TYPES, (pid, cfg[k])

    def panels(node):
        return [node] if isinstance(node, str) else panels(node["first"]) + \
            panels(node["second"])
    assert sorted(panels(doc["layout"])) == sorted(doc["configById"])
    assert len(paths) >= 20
    for p in paths:
        topic, fields = split(p, ".")
        assert field_type(topic, fields) in NUMERIC, p


def test_plotjuggler_layout_curves_exist():
    root = ET.parse(DOCS / "plotjuggler_layout.xml").getroot()
    curves = root.findall(".//curve")
    assert len(curves) >= 15
    for c in curves:
        names = [c.get("curve_x"), c.get("curve_y")] if c.get("curve_x") else [c.get("name")]
        for name in names:
            topic, fields = split(name, "/")
            assert field_type(topic, fields) in NUMERIC, name
    selected = root.find(".//plugin[@ID='ROS2 Topic Subscriber']/selected_topics").get("value")
    assert all(t in KNOWN_TYPES for t in selected.split(";"))


@pytest.mark.parametrize("path", ["/uav_prop/endurance.soc_pct", "/uav_prop/nope.soc"])
def test_a_wrong_path_is_caught(path):
    with pytest.raises(AssertionError):
        topic, fields = split(path, ".")
        field_type(topic, fields)
