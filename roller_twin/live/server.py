"""The Foxglove WebSocket server of a live view (foxglove-sdk; no rclpy here).

:class:`LiveServer` starts ``foxglove.start_server`` on a :class:`foxglove.Context` of its own
(so several servers and the tests never share channels) with:

- **the address**: ``127.0.0.1`` unless told otherwise; a host that is not a loopback address
  gets one warning line (:func:`exposure_warning`): anyone who can reach the port sees the data
  (the protocol has no authentication);
- **read-only**: no client capabilities (no client publishing, parameters, services or
  connection graph); ``Capability.Time`` only when the data runs on simulated time, so that
  Foxglove's clock follows the twin's ``/clock`` (server -> client only);
- **a bounded backlog**: at most :data:`BACKLOG` outgoing messages are queued per client
  (the SDK's ``message_backlog_size``). A client that reads slower than the data comes loses
  the *oldest* queued data messages (it sees gaps, e.g. in ``first_index``), and one whose
  control queue (advertisements, status) fills is disconnected by the SDK. ``log`` never
  blocks: a slow or stalled client cannot slow the loop, and memory stays at most the backlog
  (plus the socket buffers) per client. Measured: 20 000 messages of 10 kB logged to a stalled
  client in 0.05 s with 10 MB more memory (``test_live_server.py``).

A port in use (or an unusable host) is a :class:`LiveError` (an OSError: one line, exit 1 in
``roller-twin``). Channels (:mod:`.channels`) are made through :meth:`LiveServer.channel`.
"""
from __future__ import annotations

import ipaddress
import math
import socket
import sys
from dataclasses import dataclass

__all__ = ["LiveOptions", "LiveServer", "LiveError", "DEFAULT_HOST", "DEFAULT_PORT", "BACKLOG",
           "SUBPROTOCOL", "is_loopback", "exposure_warning", "add_live_arguments", "options_from_args"]

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
#: outgoing messages queued per client before the oldest data message is dropped
BACKLOG = 1024
#: the WebSocket subprotocol foxglove-sdk speaks (the Foxglove WebSocket protocol)
SUBPROTOCOL = "foxglove.sdk.v1"


class LiveError(OSError):
    """The live server cannot start (port in use, host unknown): one line, no traceback."""


@dataclass(frozen=True)
class LiveOptions:
    """Where to serve and how fast to run: ``pace`` = simulated seconds per wall second
    (1 real time, 10 ten times faster, 0 as fast as possible)."""

    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT
    pace: float = 1.0

    def __post_init__(self):
        if not isinstance(self.port, int) or not 0 <= self.port <= 65535:
            raise ValueError(f"--port {self.port!r}: must be 0..65535 (0: any free port)")
        if not isinstance(self.host, str) or not self.host.strip():
            raise ValueError(f"--host {self.host!r}: must be a host name or address")
        if not (isinstance(self.pace, (int, float)) and math.isfinite(self.pace) and self.pace >= 0):
            raise ValueError(f"--pace {self.pace!r}: must be a finite number >= 0 (1 real time, 10 ten "
                             "times faster, 0 as fast as possible)")


def add_live_arguments(p, *, pace: bool = True) -> None:
    """``--live --port --host [--pace]`` for a command that runs the twin."""
    p.add_argument("--live", action="store_true",
                   help="serve every recorded topic live on a Foxglove WebSocket server "
                        "(open ws://HOST:PORT in Foxglove; layout foxglove/roller_twin.json)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT,
                   help=f"--live: TCP port (default {DEFAULT_PORT}; 0 any free port)")
    p.add_argument("--host", default=DEFAULT_HOST,
                   help=f"--live: address to listen on (default {DEFAULT_HOST}: this machine only)")
    if pace:
        p.add_argument("--pace", type=float, default=None,
                       help="--live: simulated seconds per wall second (default 1 = real time; 10 ten "
                            "times faster; 0 as fast as possible)")


def options_from_args(args) -> LiveOptions | None:
    """LiveOptions of parsed ``--live`` arguments (None without ``--live``; ValueError for a bad
    value, or for ``--port/--host/--pace`` given without ``--live``)."""
    pace = getattr(args, "pace", None)
    if not args.live:
        if pace is not None or args.port != DEFAULT_PORT or args.host != DEFAULT_HOST:
            raise ValueError("--port, --host and --pace need --live (without it the run is as before)")
        return None
    return LiveOptions(host=args.host, port=args.port, pace=1.0 if pace is None else float(pace))


def is_loopback(host: str) -> bool:
    """True if every address ``host`` resolves to is a loopback address (127/8, ::1)."""
    try:
        infos = socket.getaddrinfo(host, None, proto=socket.IPPROTO_TCP)
    except OSError:
        return False
    addrs = {info[4][0].split("%")[0] for info in infos}
    return bool(addrs) and all(ipaddress.ip_address(a).is_loopback for a in addrs)


def exposure_warning(host: str) -> str | None:
    """The one warning line for a server reachable from other machines (None on loopback)."""
    if is_loopback(host):
        return None
    return (f"warning: the live view listens on {host}: anyone who can reach this port sees the data "
            "(no authentication)")


class LiveServer:
    """A running Foxglove WebSocket server (see the module docstring); ``with`` stops it."""

    def __init__(self, options: LiveOptions, name: str = "roller_twin", *, sim_time: bool = False,
                 warn=None):
        import foxglove
        from foxglove.websocket import Capability

        self.options = options
        self.context = foxglove.Context()
        caps = [Capability.Time] if sim_time else []
        try:
            self.server = foxglove.start_server(name=name, host=options.host, port=options.port,
                                                capabilities=caps, context=self.context,
                                                message_backlog_size=BACKLOG)
        except RuntimeError as exc:   # the SDK reports bind/lookup failures as RuntimeError
            raise LiveError(_start_error(options, exc)) from None
        self.sim_time = sim_time
        self.channels: dict = {}
        self._stopped = False
        line = exposure_warning(options.host)
        if line:
            (warn or _to_stderr)(f"{name}: {line}")

    @property
    def port(self) -> int:
        return int(self.server.port)

    @property
    def url(self) -> str:
        host = self.options.host
        return f"ws://{'[' + host + ']' if ':' in host else host}:{self.port}"

    def channel(self, topic: str, msgtype: str, definition: str):
        """The ros2msg/CDR channel of ``topic`` (made on first use; see :mod:`.channels`)."""
        ch = self.channels.get(topic)
        if ch is None:
            from .channels import ros2_channel
            ch = self.channels[topic] = ros2_channel(self.context, topic, msgtype, definition)
        return ch

    def broadcast_time(self, stamp_ns: int) -> None:
        """The data's clock to every client (only with ``sim_time``)."""
        if self.sim_time and not self._stopped:
            self.server.broadcast_time(int(stamp_ns))

    def stop(self) -> None:
        """Close every channel and stop the server (idempotent)."""
        if self._stopped:
            return
        self._stopped = True
        for ch in self.channels.values():
            ch.close()
        self.server.stop()

    def __enter__(self) -> "LiveServer":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def _to_stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def _start_error(options: LiveOptions, exc: Exception) -> str:
    text = str(exc)
    where = f"{options.host}:{options.port}"
    if "in use" in text.lower():
        return f"live view: port {options.port} on {options.host} is in use (another server?): choose " \
               "another with --port"
    if "lookup" in text.lower() or "not known" in text.lower():
        return f"live view: cannot listen on {where}: unknown host {options.host!r}"
    return f"live view: cannot listen on {where}: {text.removeprefix('FoxgloveError: ')}"
