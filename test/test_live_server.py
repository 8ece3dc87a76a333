"""The live server's contracts with a real client: read-only capabilities, loopback by default, a
port in use as one LiveError, a stalled client that costs neither time nor unbounded memory; the
pacer's timing; message definitions from installed interface packages, rosbag2 style."""
from __future__ import annotations

import json
import os
import socket
import sys
import time
from pathlib import Path

import psutil
import pytest

from foxglove_client import FoxgloveClient, listening_addresses
from roller_twin.live.definitions import DefinitionError, dependencies, ros2msg_definition
from roller_twin.live.pacing import Pacer
from roller_twin.live.server import BACKLOG, LiveError, LiveOptions, LiveServer, exposure_warning, is_loopback

SEP = "=" * 80


def test_read_only_server_on_loopback():
    with LiveServer(LiveOptions(port=0), "t") as server:
        assert listening_addresses(server.port) == {"127.0.0.1"}
        client = FoxgloveClient(server.url)
        assert client.server_info["capabilities"] == []     # no publish, parameters, services, graph
        assert client.server_info["name"] == "t"
        # a client that tries to publish is refused (no channel is opened for it)
        client.ws.send(json.dumps({"op": "advertise", "channels": [
            {"id": 1, "topic": "/cmd", "encoding": "cdr", "schemaName": "std_msgs/msg/String"}]}))
        client.pump(lambda: client.status, 3)
        assert client.status and client.status[0]["level"] == 2    # error
        client.close()
    with LiveServer(LiveOptions(port=0), "t", sim_time=True) as server:
        assert FoxgloveClient(server.url).server_info["capabilities"] == ["time"]


def test_a_port_in_use_is_one_line():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(LiveError) as err:
            LiveServer(LiveOptions(port=port), "t")
    text = str(err.value)
    assert f"port {port} on 127.0.0.1 is in use" in text and "\n" not in text and "--port" in text


def test_exposure_warning_for_hosts_others_can_reach():
    for host in ("127.0.0.1", "localhost", "::1", "127.0.0.2"):
        assert is_loopback(host) and exposure_warning(host) is None, host
    for host in ("0.0.0.0", "::", "192.0.2.7"):
        line = exposure_warning(host)
        assert line and "anyone who can reach this port sees the data" in line and "\n" not in line


def test_options_are_validated():
    for bad in ({"port": 70000}, {"port": -1}, {"pace": -1.0}, {"pace": float("nan")}, {"host": ""}):
        with pytest.raises(ValueError):
            LiveOptions(**bad)


def test_a_stalled_client_costs_neither_time_nor_unbounded_memory():
    """20 000 messages of 10 kB (200 MB) to a subscribed client that reads nothing: log() does
    not block, memory grows by at most the backlog (~10 MB) plus buffers, and when the client
    reads again it gets the newest messages, the oldest queued ones dropped."""
    n, size = 20000, 10_000
    with LiveServer(LiveOptions(port=0), "t") as server:
        ch = server.channel("/big", "std_msgs/msg/UInt8MultiArray", "uint8[] data\n")
        client = FoxgloveClient(server.url, max_queue=1)
        client.pump(lambda: client.by_topic("/big"), 5)
        client.subscribe(None)
        client.pump(lambda: ch.has_sinks(), 5)
        time.sleep(0.5)            # the subscription is in place
        payload = b"\x00\x01\x00\x00" + os.urandom(size)
        rss0 = psutil.Process().memory_info().rss
        t0 = time.perf_counter()
        for k in range(n):
            ch.log(payload, log_time=k)
        logged = time.perf_counter() - t0
        time.sleep(0.5)
        grown = psutil.Process().memory_info().rss - rss0
        client.pump(quiet=1.0, timeout=30)
    got = [t for t, _ in client.messages["/big"]]
    assert logged < 2.0, logged                              # ~0.05 s here: never waits for the client
    assert grown < 60e6, grown                               # not 200 MB
    assert BACKLOG <= len(got) < n // 4                      # the newest backlog and what the sockets held
    assert got[-1] == n - 1 and got == sorted(got)           # the oldest were dropped, not the newest


def test_pacer_holds_simulated_time_to_the_wall_clock():
    now = [100.0]
    slept = []

    def sleep(dt):
        slept.append(dt)
        now[0] += dt

    p = Pacer(2.0, clock=lambda: now[0], sleep=sleep, max_lag=0.5)
    p.wait_until(1)                      # origin: (100 s, 1 ns)
    p.wait_until(1 + 10**9)              # 1 s simulated at pace 2: due 0.5 s later
    assert slept == [pytest.approx(0.5)]
    now[0] += 0.2                        # the loop took 0.2 s for the next 1 s simulated: waits 0.3
    p.wait_until(1 + 2 * 10**9)
    assert slept[-1] == pytest.approx(0.3)
    now[0] += 3.0                        # far behind: no burst afterwards, the origin moves
    p.wait_until(1 + 3 * 10**9)
    assert p.resets == 1 and len(slept) == 2
    p.wait_until(1 + 4 * 10**9)
    assert slept[-1] == pytest.approx(0.5)
    with pytest.raises(ValueError):
        Pacer(0.0)


def _package(prefix: Path, name: str, msgs: dict[str, str]) -> None:
    index = prefix / "share" / "ament_index" / "resource_index" / "packages"
    index.mkdir(parents=True, exist_ok=True)
    (index / name).write_text("")
    d = prefix / "share" / name / "msg"
    d.mkdir(parents=True)
    for typ, text in msgs.items():
        (d / f"{typ}.msg").write_text(text)


def test_definitions_from_installed_packages_rosbag2_style(tmp_path, monkeypatch):
    a = ("# A: uses B twice, a header, a bounded string\n# C c   (a comment, not a field)\n"
         "uint8 MODE_X=1\nstd_msgs/Header header\nB b\nB[] bs\nstring<=8 name\ntpkg/C[<=3] cs\n")
    b = "float64 x  # metres\ntpkg/C c\n"
    c = "int32 n 7\n"
    _package(tmp_path, "tpkg", {"A": a, "B": b, "C": c})
    monkeypatch.setenv("AMENT_PREFIX_PATH", os.pathsep.join([str(tmp_path), os.environ["AMENT_PREFIX_PATH"]]))
    ros2msg_definition.cache_clear()
    try:
        assert dependencies(a, "tpkg") == ["std_msgs/Header", "tpkg/B", "tpkg/C"]
        header = (Path(sys.prefix) / "share/std_msgs/msg/Header.msg").read_text()
        time_msg = (Path(sys.prefix) / "share/builtin_interfaces/msg/Time.msg").read_text()
        # depth first, sorted, each type once (C comes with B, not again at A's level)
        expected = (a + f"\n{SEP}\nMSG: std_msgs/Header\n" + header + f"\n{SEP}\nMSG: builtin_interfaces/Time\n"
                    + time_msg + f"\n{SEP}\nMSG: tpkg/B\n" + b + f"\n{SEP}\nMSG: tpkg/C\n" + c)
        assert ros2msg_definition("tpkg/msg/A") == expected
        with pytest.raises(DefinitionError):
            ros2msg_definition("tpkg/msg/Missing")
        with pytest.raises(DefinitionError):
            ros2msg_definition("nopkg/msg/X")
    finally:
        ros2msg_definition.cache_clear()
