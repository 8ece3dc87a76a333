"""A small Foxglove WebSocket protocol client for the live-view tests (websockets, sync API).

Written from the protocol (https://github.com/foxglove/ws-protocol, spec v1), independent of the
server's code: JSON text frames ``serverInfo`` / ``advertise`` / ``unadvertise`` / ``status``
from the server, ``subscribe`` / ``unsubscribe`` from the client; binary frames from the server:
opcode 0x01 message data (uint32 subscription id, uint64 log time ns, payload) and 0x02 time
(uint64 ns), little-endian.
"""
from __future__ import annotations

import json
import re
import socket
import struct
import threading
import time
from collections import defaultdict

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"


class FoxgloveClient:
    def __init__(self, url: str, timeout: float = 10.0, max_queue: int | None = 1024, auto_subscribe=False):
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=timeout,
                          max_queue=max_queue, legacy=True)
        self.server_info: dict | None = None
        self.channels: dict[int, dict] = {}          # channel id -> advertisement
        self.messages: dict[str, list] = defaultdict(list)   # topic -> [(log_time, payload)]
        self.times: list[int] = []
        self.status: list[dict] = []
        self.other: list = []
        self._subs: dict[int, int] = {}              # subscription id -> channel id
        self.auto_subscribe = auto_subscribe         # subscribe to every channel as it is advertised
        self.retried: set[int] = set()
        self.closed = False
        self.pump(lambda: self.server_info is not None, timeout)

    @property
    def subprotocol(self) -> str | None:
        return self.ws.subprotocol

    def by_topic(self, topic: str) -> dict | None:
        return next((c for c in self.channels.values() if c["topic"] == topic), None)

    def _handle(self, frame) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            op = msg.get("op")
            if op == "serverInfo":
                self.server_info = msg
            elif op == "advertise":
                for ch in msg["channels"]:
                    self.channels[ch["id"]] = ch
                if self.auto_subscribe:
                    self.subscribe({ch["topic"] for ch in msg["channels"]})
            elif op == "unadvertise":
                for cid in msg["channelIds"]:
                    self.channels.pop(cid, None)
            elif op == "status":
                self.status.append(msg)
                self._retry(msg.get("message", ""))
            else:
                self.other.append(msg)
            return
        opcode = frame[0]
        if opcode == 0x01:
            sub, log_time = struct.unpack_from("<IQ", frame, 1)
            ch = self.channels.get(self._subs.get(sub))
            if ch is not None:
                self.messages[ch["topic"]].append((log_time, bytes(frame[13:])))
        elif opcode == 0x02:
            self.times.append(struct.unpack_from("<Q", frame, 1)[0])
        else:
            self.other.append(bytes(frame[:16]))

    def pump(self, until=None, timeout: float = 5.0, quiet: float | None = None, poll: float = 0.1) -> bool:
        """Read frames until ``until()`` is true, ``timeout`` s passed, or (``quiet``) no frame
        came for ``quiet`` s; True if ``until`` became true (or the quiet period was reached)."""
        end = time.monotonic() + timeout
        while True:
            if until is not None and until():
                return True
            left = end - time.monotonic()
            if left <= 0:
                return False
            try:
                frame = self.ws.recv(timeout=min(left, quiet or poll))
            except TimeoutError:
                if quiet:
                    return True
                continue
            except ConnectionClosed:
                self.closed = True
                return until is not None and until()
            self._handle(frame)

    def start(self) -> "FoxgloveClient":
        """Read frames in a background thread until :meth:`stop`."""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.pump, kwargs={"until": self._stop.is_set, "timeout": 600,
                                                                    "quiet": None, "poll": 0.05}, daemon=True)
        self._thread.start()
        return self

    def stop(self, quiet: float = 0.5, timeout: float = 10.0) -> None:
        """Stop the background reader, then read on until no frame came for ``quiet`` s."""
        self._stop.set()
        self._thread.join(5.0)
        self.pump(quiet=quiet, timeout=timeout)

    def _retry(self, text: str) -> None:
        """foxglove-sdk 0.30 answers a subscription that follows an advertisement within about a
        millisecond with "Unknown channel ID" (it registers the channel for the client after
        sending the advertisement): subscribe to it once more, a little later."""
        m = re.fullmatch(r"Unknown channel ID: (\d+)", text)
        cid = int(m.group(1)) if m else None
        if cid in self.channels and cid not in self.retried:
            self.retried.add(cid)
            for sid in [s for s, c in self._subs.items() if c == cid]:
                del self._subs[sid]
            time.sleep(0.01)
            self.subscribe({self.channels[cid]["topic"]})

    def subscribe(self, topics) -> list[str]:
        """Subscribe to the advertised ``topics`` (all with None); returns the topics."""
        subs, names = [], []
        taken = set(self._subs.values())
        for cid, ch in self.channels.items():
            if cid not in taken and (topics is None or ch["topic"] in topics):
                sid = self._next_sid = getattr(self, "_next_sid", 0) + 1
                self._subs[sid] = cid
                subs.append({"id": sid, "channelId": cid})
                names.append(ch["topic"])
        if subs:
            self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        return names

    def close(self) -> None:
        self.ws.close()


def listening_addresses(port: int) -> set[str]:
    """Local addresses with a TCP socket LISTENing on ``port`` (IPv4 and IPv6, /proc/net/tcp*)."""
    out = set()
    for name, family in (("/proc/net/tcp", socket.AF_INET), ("/proc/net/tcp6", socket.AF_INET6)):
        try:
            lines = open(name).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if state != "0A" or int(p, 16) != port:     # 0A: LISTEN
                continue
            raw = bytes.fromhex(addr)
            # /proc prints the address as 32-bit words in host (little-endian) order
            raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
            out.add(socket.inet_ntop(family, raw))
    return out


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def geojson_of(payload: bytes) -> str:
    """The ``geojson`` string of a protobuf-encoded foxglove.GeoJSON message (field 1, string)."""
    if not payload or payload[0] != 0x0A:      # field 1, wire type 2 (length-delimited)
        raise ValueError("not a foxglove.GeoJSON protobuf message")
    n, shift, pos = 0, 0, 1
    while True:
        b = payload[pos]
        n |= (b & 0x7F) << shift
        pos += 1
        shift += 7
        if b < 0x80:
            break
    return payload[pos:pos + n].decode()
