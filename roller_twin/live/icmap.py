"""The IC map as it grows: a ``foxglove.GeoJSON`` channel of the site job's cells (no rclpy).

:class:`MapFeed` collects the GNSS fixes (/roller/fix) and the estimates
(/roller/soil_stiffness) of a running site job and republishes the map of everything so far —
the cells of ``cells.geojson``, built by the same code (:func:`roller_twin.site.map.build_map`,
:func:`roller_twin.site.export.cells_geojson`) with the job's map options (cell size, drum
width, target, origin = the lift's start corner) — on :data:`TOPIC`:

- at least once per pass: whenever half the duration of the shortest pass of the plan has been
  simulated since the last map (so a map falls inside every pass), and besides every
  ``wall_period`` wall seconds while new estimates come (at real time the map fills in every
  second), or every 5 times the last map's build time if that is longer;
- once more when the run ends (:meth:`close`): that map is the job's ``cells.geojson``;
- only while a client has subscribed to it (no map is built for nobody).

Each feature keeps the properties of ``cells.geojson`` (``passes``, ``ks``, ``ks_pass_k``, ...)
and gains a ``style`` for the Map panel (Leaflet path options): fill green where the cell's ks
is at or above the target, orange below it, grey without a valid ks.

Cost: a map is rebuilt from all fixes and estimates so far, on the thread that feeds the map
(the loop's): linear in the job so far. The site_lift job (409 s, 855 cells) at ``--pace 0``
with a client: 31 maps, the last built in 0.6 s, 4.3 s in all of the 27 s run; at real time the
wall-clock maps take at most about a sixth of the loop's thread.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass

from ..bag.convert import decode_fix, deserialize
from ..bag.typestore import STIFFNESS
from ..closed_loop.sinks import ClockTick
from ..site.export import cells_geojson
from ..site.map import MapConfig, build_map
from ..topics import TOPICS
from .channels import log_geojson

__all__ = ["MapFeed", "TOPIC", "site_map_config", "styled"]

TOPIC = "/site/ic_map"

_GREEN, _ORANGE, _GREY = "#2ca02c", "#ff7f0e", "#9e9e9e"


def site_map_config(site, cell: float, target_ks: float | None = None) -> MapConfig:
    """The map options of the site job (``roller-twin site``) for ``site``
    (:class:`roller_twin.model.site.Site`)."""
    target = float(target_ks) if target_ks is not None else site.cfg.target_ks
    return MapConfig(cell=cell, drum_width=site.drum_width, target_ks=target,
                     origin=(site.cfg.latitude, site.cfg.longitude))


def shortest_pass_s(site) -> float:
    """Simulated seconds of the plan's shortest pass: the lift and both run-outs at the speed."""
    c = site.cfg
    return (c.length + 2.0 * c.run_out) / site.plan.speed


def styled(text: str, target_ks: float | None) -> str:
    """``cells.geojson`` text with a ``style`` per feature (module docstring)."""
    doc = json.loads(text)
    for feat in doc["features"]:
        ks = feat["properties"].get("ks")
        colour = _GREY if ks is None else _GREEN if target_ks is not None and ks >= target_ks else _ORANGE
        feat["properties"]["style"] = {"color": colour, "weight": 0, "fillColor": colour, "fillOpacity": 0.6}
    return json.dumps(doc, separators=(",", ":"))


@dataclass
class _State:
    last_sim_ns: int = 0
    last_wall: float = 0.0
    new: bool = False                   # estimates since the last map
    seen: tuple = (-1, -1)              # (fixes, estimates) in the last map logged
    build_s: float = 0.0                # wall s the last map took to build


class MapFeed:
    """``on_message`` sink (loop records) or :meth:`on_cdr` (serialized messages) publishing the
    growing IC map on ``channel`` (:func:`.channels.geojson_channel`; module docstring)."""

    def __init__(self, channel, config: MapConfig, sim_period_s: float, *, wall_period: float = 1.0):
        if not sim_period_s > 0:
            raise ValueError(f"sim_period_s {sim_period_s!r}: must be > 0")
        self.config = config
        self.channel = channel
        self.sim_period_ns = int(sim_period_s * 1e9)
        self.wall_period = float(wall_period)
        self.fixes: list = []
        self.estimates: list = []
        self.published = 0
        self.last_text = ""
        self._state = _State(last_wall=time.monotonic())

    @classmethod
    def for_site(cls, channel, site, cell: float, target_ks: float | None = None, **kw) -> "MapFeed":
        """The feed of a site job: its map options, a map at least twice per pass."""
        return cls(channel, site_map_config(site, cell, target_ks), shortest_pass_s(site) / 2.0, **kw)

    def __call__(self, topic: str, record, receive_ns: int) -> None:
        if topic == TOPICS["fix"]:
            self.fixes.append(record)
        elif topic == TOPICS["estimate"]:
            self.estimates.append(record)
            self._state.new = True
        elif isinstance(record, ClockTick):
            self.tick(record.stamp_ns)

    def on_cdr(self, topic: str, data: bytes, stamp_ns: int) -> None:
        """The same from serialized messages (a bridge's raw subscriptions)."""
        if topic == TOPICS["fix"]:
            self.fixes.append(decode_fix(data))
        elif topic == TOPICS["estimate"]:
            self.estimates.append(deserialize(STIFFNESS, data))
            self._state.new = True
        elif topic == TOPICS["clock"]:
            self.tick(stamp_ns)

    def tick(self, now_ns: int) -> None:
        """Publish a map if one is due at simulated time ``now_ns``."""
        st = self._state
        if not st.new:
            return
        wall = max(self.wall_period, 5.0 * st.build_s)
        if now_ns - st.last_sim_ns >= self.sim_period_ns or time.monotonic() - st.last_wall >= wall:
            self.publish(now_ns)

    def publish(self, now_ns: int, force: bool = False) -> bool:
        """Build and log the map of everything so far (True if one was logged)."""
        st = self._state
        st.last_sim_ns, st.last_wall, st.new = int(now_ns), time.monotonic(), False
        if not self.fixes or not (force or self.channel.has_sinks()):
            return False
        st.seen = (len(self.fixes), len(self.estimates))
        t0 = time.perf_counter()
        try:
            m = build_map(self.fixes, self.estimates, self.config)
        except ValueError:   # no usable fix yet
            return False
        self.last_text = cells_geojson(m)
        text = styled(self.last_text, self.config.target_ks)
        st.build_s = time.perf_counter() - t0
        log_geojson(self.channel, text, now_ns)
        self.published += 1
        return True

    def close(self, now_ns: int) -> None:
        """The map of the whole run (the job's cells.geojson), unless the last one was."""
        if self._state.seen != (len(self.fixes), len(self.estimates)):
            self.publish(now_ns)
