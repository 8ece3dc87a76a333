"""`site --live`: the IC map as it grows on a foxglove.GeoJSON channel (RFC 7946, the cells'
pass counts, at least one map in every pass, the last one = the job's cells.geojson) and the
drum position on /roller/fix, seen by a real WebSocket client."""
from __future__ import annotations

import json
import math

import pytest

from foxglove_client import FoxgloveClient, geojson_of
from roller_twin.live import LiveOptions, LiveView, SiteMap, twin_types
from roller_twin.site.job import run_site_job
from test_live_demo import read_bag

LENGTH, RUN_OUT, PASSES, SPEED = 3.0, 0.5, 2, 1.0
SMALL = f"""simulator:
  ros__parameters:
    travel_speed: {SPEED}
    soil:
      profile: {{type: uniform, ks: 6.0e+7, cs: 2.1e+5, damping_exponent: 0.5}}
    actuator: {{frequency: 30.0, eccentric_moment: 0.98}}
    sensors: {{noise_rms: 0.05, seed: 3}}
    site:
      enabled: true
      length: {LENGTH}
      width: 2.0
      plan: {{pattern: forward_reverse, passes_per_lane: {PASSES}, run_out: {RUN_OUT}}}
"""


def signed_area(ring) -> float:
    return 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(ring, ring[1:]))


def check_rfc7946(doc: dict) -> None:
    """A FeatureCollection of Polygons: closed counter-clockwise rings of >= 4 [lon, lat]
    positions in range, a bbox that holds them, properties an object (RFC 7946 3.1.6, 3.2, 5)."""
    assert doc["type"] == "FeatureCollection" and doc["features"]
    lons, lats = [], []
    for feat in doc["features"]:
        assert feat["type"] == "Feature" and isinstance(feat["properties"], dict)
        geom = feat["geometry"]
        assert geom["type"] == "Polygon" and len(geom["coordinates"]) == 1
        ring = geom["coordinates"][0]
        assert len(ring) >= 4 and ring[0] == ring[-1]
        assert all(len(p) == 2 and -180 <= p[0] <= 180 and -90 <= p[1] <= 90 for p in ring)
        assert signed_area(ring) > 0                      # exterior ring counter-clockwise
        lons += [p[0] for p in ring]
        lats += [p[1] for p in ring]
    w, s, e, n = doc["bbox"]
    assert w <= min(lons) and s <= min(lats) and e >= max(lons) and n >= max(lats)


def test_site_live_serves_the_growing_ic_map_and_the_drum(tmp_path):
    scen = tmp_path / "small_site.yaml"
    scen.write_text(SMALL)
    view = LiveView(LiveOptions(port=0, pace=0), "site", advertise=twin_types(fix=True),
                    site_map=SiteMap(0.5, 70e6))
    client = FoxgloveClient(view.server.url, auto_subscribe=True)
    fix_channel = view.server.channels["/roller/fix"]
    client.pump(lambda: view.map_channel.has_sinks() and fix_channel.has_sinks(), 5)
    client.start()
    try:
        r = run_site_job(str(scen), tmp_path / "job", strategy="fixed", target_ks=70e6, cell=0.5, quiet=True,
                         engine="loop", live=view)
        client.stop()
    finally:
        view.close()
    pass_s = (LENGTH + 2 * RUN_OUT) / SPEED
    assert r.simulated_s == pytest.approx(PASSES * pass_s)
    ch = client.by_topic("/site/ic_map")
    assert (ch["schemaName"], ch["encoding"]) == ("foxglove.GeoJSON", "protobuf")
    maps = [(t, json.loads(geojson_of(p))) for t, p in client.messages["/site/ic_map"]]
    for _, doc in maps:
        check_rfc7946(doc)
    # at least one map in every pass (log times: simulated time, from the first /clock), and the
    # pass counts grow to the plan's
    bag, schemas = read_bag(tmp_path / "job" / "bag")
    first = bag["/clock"][0][0]
    origin = first if first > 1 else 0            # clock_start, or 0 (the first tick is 1 ns)
    for k in range(PASSES):
        assert any(k * pass_s < (t - origin) * 1e-9 <= (k + 1) * pass_s + 1e-9 for t, _ in maps), k
    tops = [max(f["properties"]["passes"] for f in doc["features"]) for _, doc in maps]
    assert tops == sorted(tops) and tops[0] >= 1 and tops[-1] == PASSES
    # the last map is the job's cells.geojson (+ a style per cell for the Map panel)
    last = maps[-1][1]
    ref = json.loads((tmp_path / "job" / "cells.geojson").read_text())
    for feat in last["features"]:
        style = feat["properties"].pop("style")
        ks = feat["properties"]["ks"]
        assert style["fillColor"] == ("#9e9e9e" if ks is None else "#2ca02c" if ks >= 70e6 else "#ff7f0e")
    assert last == ref
    assert {f["properties"]["passes"] for f in ref["features"]} <= set(range(1, PASSES + 1))
    # the drum: /roller/fix as recorded, a sensor_msgs/NavSatFix the Map panel shows
    fix = client.by_topic("/roller/fix")
    assert fix["schemaName"] == "sensor_msgs/msg/NavSatFix" and fix["schema"] == schemas["/roller/fix"][2]
    assert client.messages["/roller/fix"] == bag["/roller/fix"]
    assert len(bag["/roller/fix"]) == math.floor(r.simulated_s * 10 + 0.5)


def test_the_layout_map_panel_shows_the_ic_map_with_the_drum():
    from conftest import REPO
    from roller_twin.live.icmap import TOPIC

    doc = json.loads((REPO / "foxglove" / "roller_twin.json").read_text())
    (cfg,) = [c for k, c in doc["configById"].items() if k.startswith("Map!")]
    assert TOPIC in cfg["topicColors"] and TOPIC not in cfg["disabledTopics"]
    assert cfg["followTopic"] == "/roller/fix"
