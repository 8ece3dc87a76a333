"""Live view: the twin and any ROS graph on a Foxglove WebSocket server (foxglove-sdk).

- :mod:`.server` — :class:`LiveServer` (127.0.0.1 by default, read-only, bounded backlog),
  :class:`LiveOptions` and the ``--live/--port/--host/--pace`` options;
- :mod:`.channels` — ``ros2msg``/``cdr`` channels (the bags' schemas and bytes), the
  ``foxglove.GeoJSON`` channel;
- :mod:`.sink` — :class:`LiveSink`, the in-process loop's messages to their channels;
- :mod:`.pacing` — :class:`Pacer`, the simulated clock against the wall clock;
- :mod:`.icmap` — :class:`MapFeed`, the IC map of a site job as it grows;
- :mod:`.definitions` — message definitions from the installed interface packages;
- :mod:`.bridge` — :class:`LiveBridge`, raw ROS 2 subscriptions forwarded (rclpy);
- :mod:`.view` — :class:`LiveView`, ``--live`` of ``demo``, ``site`` and ``twin``.

Nothing here is imported by a run without ``--live``; only :mod:`.bridge` imports rclpy.
"""
from .server import DEFAULT_HOST, DEFAULT_PORT, LiveError, LiveOptions, add_live_arguments, options_from_args
from .channels import twin_types
from .view import LiveView, SiteMap, attach_loop, attach_twin

__all__ = ["LiveOptions", "LiveError", "LiveView", "SiteMap", "attach_loop", "attach_twin", "twin_types", "add_live_arguments", "options_from_args",
           "DEFAULT_HOST", "DEFAULT_PORT"]
