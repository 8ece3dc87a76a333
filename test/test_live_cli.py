"""The command lines of the live view: a port in use is one line naming it (exit 1, nothing
written), live options without --live are refused, Ctrl-C of `demo --live` exits 130 with the
server closed and no bag left behind, and the demo's server listens on 127.0.0.1 only."""
from __future__ import annotations

import re
import signal
import socket
import subprocess
import sys
import time

import pytest

from conftest import REPO, ros_env
from foxglove_client import FoxgloveClient, listening_addresses
from roller_twin.cli.main import main


def _default_sigint():
    """In the child: SIGINT with its default action, also when the suite itself was started in
    the background of a non-interactive shell (which starts it, and so its children, with SIGINT
    ignored: Python then installs no KeyboardInterrupt handler)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def busy_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield s.getsockname()[1]


@pytest.mark.parametrize("argv", [
    ["demo", "--engine", "loop", "--duration", "1", "--live", "--quiet"],
    ["site", "site_lift", "--live", "--quiet"],
    ["bridge"],
])
def test_a_port_in_use_is_one_line_and_exit_1(argv, busy_port, tmp_path, capsys):
    outputs = ["--bag", str(tmp_path / "bag"), "--out", str(tmp_path / "out")] if argv[0] == "demo" else \
        ["-o", str(tmp_path / "job")] if argv[0] == "site" else []
    assert main(argv + outputs + ["--port", str(busy_port)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"port {busy_port} on 127.0.0.1 is in use" in err[0], err
    assert err[0].startswith(f"roller-twin {argv[0]}: error:") and "Traceback" not in err[0]
    assert not list(tmp_path.iterdir())                     # nothing written


def test_twin_with_a_port_in_use_is_one_line(busy_port, ros_domain_id):
    p = subprocess.run([sys.executable, "-m", "roller_twin.nodes.twin", "--live", "--port", str(busy_port),
                        "--ros-args", "-p", "duration:=1.0", "-p", "clock:=sim_time"],
                       env=ros_env(ros_domain_id), cwd=REPO, capture_output=True, text=True, timeout=120)
    lines = [ln for ln in p.stderr.splitlines() if not ln.startswith("[")]   # rclpy's own log lines
    assert p.returncode != 0 and "Traceback" not in p.stderr
    assert len(lines) == 1 and f"port {busy_port} on 127.0.0.1 is in use" in lines[0], p.stderr


@pytest.mark.parametrize("extra", [["--pace", "2"], ["--port", "9000"], ["--host", "0.0.0.0"]])
def test_live_options_need_live(extra, tmp_path, capsys):
    assert main(["demo", "--engine", "loop", "--quiet", "--bag", str(tmp_path / "b"), "--out", str(tmp_path / "o")]
                + extra) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "need --live" in err[0]
    assert not list(tmp_path.iterdir())


def test_ctrl_c_of_a_live_demo_exits_130_and_closes_the_server(tmp_path):
    bag = tmp_path / "bag"
    p = subprocess.Popen([sys.executable, "-m", "roller_twin.cli.main", "demo", "--engine", "loop", "--live",
                          "--port", "0", "--pace", "1", "--duration", "60", "--bag", str(bag), "--out",
                          str(tmp_path / "out")], env=ros_env(0), cwd=REPO, stderr=subprocess.PIPE, text=True,
                         preexec_fn=_default_sigint)
    try:
        m = re.search(r"live view on ws://127\.0\.0\.1:(\d+) \(pace 1x real time", p.stderr.readline())
        assert m
        port = int(m.group(1))
        assert listening_addresses(port) == {"127.0.0.1"}
        client = FoxgloveClient(f"ws://127.0.0.1:{port}", auto_subscribe=True)
        assert "scenario dd138_sand_bed" in p.stderr.readline()
        client.pump(lambda: len(client.messages["/roller/vibration"]) >= 10, 20)   # running, in real time
        time.sleep(0.5)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=30)
    finally:
        p.kill()
    assert p.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    client.pump(timeout=5)
    assert client.closed                                     # the server closed the connection
    assert not listening_addresses(port)
    assert not bag.exists() and not list(tmp_path.glob("bag*"))   # the unfinished bag is discarded
    # real time: what was served covers about as much simulated time as the wall time it ran
    clock = client.times[-1] * 1e-9
    assert 0.5 < clock < 30
