"""``--live`` of a command that runs the twin: the server, the pacing and what is served.

:class:`LiveView` starts the server at once (a port in use fails before any work is done) and
prints where it listens; then it is attached to the run:

- :meth:`LiveView.loop` — the in-process loop (:class:`roller_twin.closed_loop.loop.ClosedLoop`): a
  :class:`~.pacing.Pacer` first (``pace`` > 0), a :class:`~.sink.LiveSink` serving every
  message the loop publishes, and for a site scenario a :class:`~.icmap.MapFeed`;
- :meth:`LiveView.twin` — the ROS twin (:class:`roller_twin.nodes.twin.Twin`): a
  :class:`~.bridge.LiveBridge` on its context, subscribed to the topics it records, with the
  bags' definitions and the twin's clock (the pace is the simulator's
  ``sim_time.real_time_factor``: :attr:`LiveView.pace`, given to the Twin);

and stopped when the run ends (``with``; :meth:`close`). Without ``--live`` there is no
LiveView and nothing of this runs.
"""
from __future__ import annotations

import sys
from contextlib import contextmanager, nullcontext

from .server import LiveOptions, LiveServer

__all__ = ["LiveView", "SiteMap", "attach_loop", "attach_twin"]


class SiteMap:
    """The site job's map options for the live IC map (``roller-twin site --cell/--target-ks``)."""

    def __init__(self, cell: float, target_ks: float | None = None):
        self.cell, self.target_ks = float(cell), target_ks


class LiveView:
    """A started live server for one run (module docstring)."""

    def __init__(self, options: LiveOptions, name: str, *, sim_time: bool = True, advertise=(),
                 site_map: SiteMap | None = None, layout: str = "foxglove/roller_twin.json"):
        from ..bag.typestore import message_definition

        self.options = options
        self.site_map = site_map
        self.server = LiveServer(options, name, sim_time=sim_time)
        # advertised at once (a client can subscribe before the run starts), with the bags' schemas
        for topic, msgtype in dict(advertise).items():
            self.server.channel(topic, msgtype, message_definition(msgtype))
        self.map_channel = None
        if site_map is not None:
            from .channels import geojson_channel
            from .icmap import TOPIC
            self.map_channel = geojson_channel(self.server.context, TOPIC)
        self.feed = None
        pace = "as fast as possible" if options.pace == 0 else f"pace {options.pace:g}x real time"
        print(f"{name}: live view on {self.server.url} ({pace}; open it in Foxglove, layout {layout})",
              file=sys.stderr, flush=True)

    @property
    def pace(self) -> float:
        return self.options.pace

    def _feed(self, site):
        if self.site_map is None or site is None:
            return None
        from .icmap import MapFeed
        self.feed = MapFeed.for_site(self.map_channel, site, self.site_map.cell, self.site_map.target_ks)
        return self.feed

    @contextmanager
    def loop(self, loop):
        """Serve the in-process ``loop`` while the block runs it."""
        from .pacing import Pacer
        from .sink import LiveSink

        if self.pace > 0:
            loop.sinks.insert(0, Pacer(self.pace))
        loop.sinks.append(LiveSink(self.server))
        feed = self._feed(loop.simulator.site)
        if feed is not None:
            loop.sinks.append(feed)
        yield self.server
        if feed is not None:       # the run ended (not interrupted): the map of all of it
            feed.close(loop.now_ns)

    @contextmanager
    def twin(self, twin, topics):
        """Serve ``topics`` of the ROS ``twin`` while the block runs it."""
        from ..bag.typestore import message_definition
        from ..nodes.recorder import KNOWN_TYPES
        from ..topics import MSGTYPES, TOPICS
        from .bridge import LiveBridge

        site = twin.simulator.sim.site
        feed = self._feed(site)
        known = dict(KNOWN_TYPES, **({TOPICS["fix"]: MSGTYPES["fix"]} if site is not None else {}))
        bridge = LiveBridge(self.server, twin.context, topics, definition=message_definition,
                            clock=twin.estimator.get_clock(), known_types=known,
                            namespace=twin.estimator.get_namespace(),
                            observers=[feed.on_cdr] if feed is not None else ()).start()
        try:
            yield self.server
            bridge.wait_idle()     # what the nodes published last is still on its way
        finally:
            bridge.close()
        if feed is not None:
            feed.close(bridge.last_ns)

    def close(self) -> None:
        if self.map_channel is not None:
            self.map_channel.close()
        self.server.stop()

    def __enter__(self) -> "LiveView":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def attach_loop(live: LiveView | None, loop):
    """``live.loop(loop)``, or nothing without ``--live``."""
    return nullcontext() if live is None else live.loop(loop)


def attach_twin(live: LiveView | None, twin, topics):
    """``live.twin(twin, topics)``, or nothing without ``--live``."""
    return nullcontext() if live is None else live.twin(twin, topics)
