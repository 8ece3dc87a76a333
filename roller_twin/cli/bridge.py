"""`roller-twin bridge`: the ROS graph of this ROS_DOMAIN_ID on a Foxglove WebSocket server, for
users of the venv (what ``foxglove_bridge`` does; :mod:`roller_twin.live.bridge`).

Every topic (or the ``--topics`` given), new ones picked up as they appear, is subscribed raw
and served with its type's ``ros2msg`` definition from the installed interface packages; the
CDR bytes are forwarded unchanged, stamped with the time the bridge received them. Listens on
127.0.0.1 unless ``--host`` says otherwise (then one warning line: anyone who can reach the
port sees the data); read-only (no client publishing, parameters or services). A port in use
is one line and exit status 1; Ctrl-C or SIGTERM stops it cleanly (exit 0).
"""
from __future__ import annotations

import os
import sys

NAME = "bridge"
HELP = ("serve the ROS graph (every topic, or --topics) on a Foxglove WebSocket server: "
        "ws://127.0.0.1:8765 for Foxglove, read-only; Ctrl-C to stop")


def add_arguments(p) -> None:
    from ..live.server import DEFAULT_HOST, DEFAULT_PORT
    p.add_argument("--host", default=DEFAULT_HOST,
                   help=f"address to listen on (default {DEFAULT_HOST}: this machine only)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"TCP port (default {DEFAULT_PORT}; 0 any free port)")
    p.add_argument("--topics", nargs="+", metavar="T", default=None,
                   help="serve only these topics (default: every topic, new ones as they appear)")


def run(args) -> int:
    from ..live.server import LiveOptions, LiveServer
    options = LiveOptions(host=args.host, port=args.port)
    server = LiveServer(options, "bridge")        # a port in use: one line, exit 1, before ROS starts
    try:
        from ..nodes.common import run_in_own_context
        return run_in_own_context(lambda a, context: _serve(server, context, args.topics), args)
    finally:
        server.stop()


def _serve(server, context, topics) -> int:
    from ..live.bridge import LiveBridge
    what = " ".join(topics) if topics else "every topic"
    print(f"bridge: serving {what} of ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')} on {server.url} "
          "(open it in Foxglove; Ctrl-C to stop)", file=sys.stderr, flush=True)
    bridge = LiveBridge(server, context, topics)
    try:
        bridge.spin()
    except KeyboardInterrupt:
        pass
    finally:
        bridge.close()
        print(f"bridge: stopped; {bridge.forwarded} messages on {len(bridge.subs)} topics forwarded",
              file=sys.stderr, flush=True)
    return 0
