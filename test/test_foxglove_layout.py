"""The Foxglove layout shipped for the recorded bags names only topics and fields that exist."""
from __future__ import annotations

import json
import re
from pathlib import Path

from msg_samples import fields_of

REPO = Path(__file__).resolve().parents[1]
TOPICS = {"/roller/vibration": "RollerVibration", "/twin/truth": "TwinTruth",
          "/roller/soil_stiffness": "SoilStiffness", "/roller/excitation_command": "ExcitationCommand"}


def panel_ids(node):
    if isinstance(node, str):
        yield node
    else:
        yield from panel_ids(node["first"])
        yield from panel_ids(node["second"])


def test_layout_is_consistent_with_the_messages():
    doc = json.loads((REPO / "foxglove" / "roller_twin.json").read_text())
    ids = list(panel_ids(doc["layout"]))
    assert sorted(ids) == sorted(doc["configById"]), "every panel placed once, none missing"
    paths = [p["value"] for cfg in doc["configById"].values() for p in cfg.get("paths", [])]
    paths += [cfg["topicPath"] for cfg in doc["configById"].values() if "topicPath" in cfg]
    assert len(paths) >= 15
    for path in paths:
        m = re.match(r"^(/[a-z_/]+?)(\{[^}]*\})?(?:\.([a-z_]+)(\[\d+\])?)?$", path)
        assert m, path
        topic, flt, field, index = m.groups()
        assert topic in TOPICS, path
        types = {f: (t, arr) for t, f, arr in fields_of(TOPICS[topic])}
        if flt:
            assert flt[1:-1].split("==")[0] in types, path
        if field:
            assert field in types, path
            assert bool(index) == types[field][1], f"{path}: array fields need an index, scalars none"


def test_map_panel_follows_the_fix_beside_the_ks_plot():
    doc = json.loads((REPO / "foxglove" / "roller_twin.json").read_text())
    maps = [k for k in doc["configById"] if k.startswith("Map!")]
    assert len(maps) == 1 and doc["configById"][maps[0]]["followTopic"] == "/roller/fix"

    def parent_of(node, panel):
        if isinstance(node, str):
            return None
        if panel in (node["first"], node["second"]):
            return node
        return parent_of(node["first"], panel) or parent_of(node["second"], panel)

    split = parent_of(doc["layout"], maps[0])
    assert {split["first"], split["second"]} == {maps[0], "Plot!ks"} and split["direction"] == "row"
    from roller_twin.topics import NODE_TOPICS, record_topics
    assert NODE_TOPICS["fix"] in record_topics() and NODE_TOPICS["fix"] == "roller/fix"   # recorded
