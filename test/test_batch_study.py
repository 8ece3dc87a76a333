"""`roller-twin study`: spec checks, runs on Dask (threads here, processes in the killed-worker
test), the contract columns, identical results for 1 and 2 workers, failed runs as rows."""
from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from roller_twin.batch.study import METRIC_COLUMNS, load_spec, run_study
from roller_twin.batch.tables import read_table
from roller_twin.cli.main import main
from roller_twin.loop import Collector, LoopConfig, run_loop, twin_sections
from roller_twin.params import ParamError
from roller_twin.report.metrics import run_metrics, truth_series

SPEC = """\
scenario: dd138_sand_bed
params: {params}
duration: 1.0
grid:
  controller.strategy: [fixed, resonance_tracking]
  controller.envelope.frequency_min: [20.0, 35.0]   # 35 Hz: nominal 30 Hz outside the envelope
samples:
  n: 2
  seed: 3
  uniform:
    simulator.soil.profile.random.cov: [0.1, 0.3]
"""

CONTRACT = ["run", "controller.strategy", "controller.envelope.frequency_min",
            "simulator.soil.profile.random.cov", "status", "reason", "ks_mape_pct", "ks_worst_pct", "ks_bias_pct",
            "valid_fraction", "contact_loss_cycles_pct", "frequency_min_hz", "frequency_max_hz",
            "eccentric_moment_min", "eccentric_moment_max", "lost_samples", "sim_s", "wall_s"]


@pytest.fixture
def spec(tmp_path):
    from roller_twin.closed_loop.scenario import config_dir
    path = tmp_path / "study.yaml"
    path.write_text(SPEC.format(params=config_dir() / "demo.yaml"))
    return path


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


def test_study_rows_follow_the_contract_fail_per_run_and_do_not_depend_on_workers(spec, tmp_path):
    one = run_study(spec, tmp_path / "one", workers=1, processes=False, show_progress=False)
    two = run_study(spec, tmp_path / "two", workers=2, processes=False, show_progress=False)
    rows = read_table(tmp_path / "one" / "runs.parquet")
    assert list(rows[0]) == CONTRACT
    assert [r["run"] for r in rows] == list(range(8))
    # 2 strategies x 2 envelopes x 2 samples, the last grid key fastest, samples innermost
    assert [r["controller.strategy"] for r in rows] == ["fixed"] * 4 + ["resonance_tracking"] * 4
    assert [r["controller.envelope.frequency_min"] for r in rows] == [20.0, 20.0, 35.0, 35.0] * 2
    # the frequency_min 35 Hz runs are a bad combination: failed rows with the reason, the rest ran
    for r in rows:
        if r["controller.envelope.frequency_min"] == 35.0:
            assert r["status"] == "failed" and "nominal.frequency = 30 Hz: must be inside the envelope" in r["reason"]
            assert math.isnan(r["ks_mape_pct"]) and r["lost_samples"] is None
        else:
            assert r["status"] == "ok" and r["reason"] == "" and r["sim_s"] == 1.0 and r["lost_samples"] == 0
            assert 0 < r["ks_mape_pct"] < 10 and 0.5 < r["valid_fraction"] <= 1.0 and r["wall_s"] > 0
    # identical for 1 and 2 workers (except the wall time)
    rows2 = read_table(tmp_path / "two" / "runs.parquet")
    for a, b in zip(rows, rows2):
        assert all(_same(a[k], b[k]) for k in CONTRACT if k != "wall_s"), (a, b)
    # an independent recomputation of one row: the loop with the same values, metrics from its records
    r = rows[5]
    s = twin_sections(load_spec(spec).params, "dd138_sand_bed", overrides={
        "simulator": {"duration": 1.0, "soil.profile.random.cov": r["simulator.soil.profile.random.cov"]},
        "controller": {"strategy": "resonance_tracking", "envelope.frequency_min": 20.0}})
    rec = Collector()
    run_loop(LoopConfig.from_sections(**s), on_message=rec)
    m = run_metrics(rec.estimates, truth_series(rec.truth), rec.vibration, rec.commands)
    assert r["ks_mape_pct"] == m.methods[0].mape_pct and r["frequency_min_hz"] == m.frequency_range_hz[0]
    # CSV: the same rows; summary by each varied parameter, with the failed runs listed
    lines = (tmp_path / "one" / "runs.csv").read_text().splitlines()
    assert lines[0].split(",") == CONTRACT and len(lines) == 9
    text = (tmp_path / "one" / "summary.md").read_text()
    for key in CONTRACT[1:4]:
        assert f"## By `{key}`" in text
    assert "| fixed | 4 | 2 |" in text and "## Failed runs" in text
    assert (tmp_path / "one" / "summary.png").read_bytes()[:4] == b"\x89PNG"
    assert one.failed == two.failed == 4


def test_bad_specs_fail_before_anything_runs(tmp_path, capsys):
    def problems(text):
        p = tmp_path / "bad.yaml"
        p.write_text(textwrap.dedent(text))
        with pytest.raises(ParamError) as info:
            load_spec(p)
        return str(info.value)

    text = problems("""\
        scenario: dd138_sand_bed
        durations: 3
        grid:
          controller.strategy: [fixed, bogus]
          controller.no_such: [1]
          estimator.window.cycles: [0]
          simulator.machine.drum_mass: [-5]
          pump.speed: [1]
        samples: {n: 0, uniform: {simulator.soil.profile.random.seed: [1, 2]}}
        """)
    for expected in ("unknown key 'durations'", "controller.strategy = 'bogus': must be one of fixed",
                     "unknown parameter 'controller.no_such'", "estimator.window.cycles = 0",
                     "simulator.machine.drum_mass = -5 kg: must be > 0", "no node 'pump'", "samples.n = 0",
                     "simulator.soil.profile.random.seed: not a real-valued parameter"):
        assert expected in text, expected
    assert "grid is empty" in problems("scenario: dd138_sand_bed\ngrid: {}\n")
    assert "no_such_bed" in problems("grid:\n  simulator.scenario: [no_such_bed]\n")
    # from the command line: exit 1, the messages, nothing written
    bad = tmp_path / "bad.yaml"
    bad.write_text("grid: {}\n")
    assert main(["study", str(bad), "-o", str(tmp_path / "out"), "--workers", "1"]) == 1
    err = capsys.readouterr().err
    assert "grid is empty" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists() and not list(tmp_path.glob(".out*"))


def test_study_command_keeps_bags_and_never_overwrites_without_permission(tmp_path, capsys, monkeypatch):
    import roller_twin.batch.cluster as cluster
    threads = cluster.dask_client
    monkeypatch.setattr(cluster, "dask_client", lambda *a, **k: threads(*a, **{**k, "processes": False}))
    spec = tmp_path / "s.yaml"
    spec.write_text("duration: 1.0\ngrid:\n  controller.strategy: [fixed, resonance_tracking]\n")
    out = tmp_path / "out"
    args = ["study", str(spec), "-o", str(out), "--workers", "1", "--keep-bags", "-q"]
    assert main(args) == 0
    from roller_twin.report.run_report import read_run
    rows = read_table(out / "runs.parquet")
    for r in rows:
        run = read_run(out / "runs" / str(r["run"]))
        assert not run.problems and len(run.vibration) == 40 and run.estimates
    assert main(args) == 1                         # exists: refused, untouched
    assert "exists already" in capsys.readouterr().err
    assert read_table(out / "runs.parquet") == rows
    assert main(args + ["--overwrite"]) == 0
    # a failing combination: its row, one line on stderr, exit status 4, every output written
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration: 1.0\ngrid:\n  controller.envelope.frequency_max: [40.0, 25.0]\n")
    capsys.readouterr()
    assert main(["study", str(bad), "-o", str(tmp_path / "bad"), "--workers", "1", "-q"]) == 4
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("roller-twin study: run 1 failed: ParamError") and "envelope" in err[0]
    assert [r["status"] for r in read_table(tmp_path / "bad" / "runs.parquet")] == ["ok", "failed"]
    assert main(["study", str(spec), "-o", str(tmp_path), "-q"]) == 1   # would overwrite the spec
    assert "contains the input" in capsys.readouterr().err


def test_study_completes_when_a_worker_process_is_killed(spec, tmp_path, capfd):
    import dask
    from distributed import Client

    from roller_twin.batch.cluster import local_cluster

    cluster = local_cluster(2)   # the embedded cluster of --workers 2 (processes)
    try:
        with Client(cluster) as client:
            pids = set(client.run(os.getpid).values())
        killed = []

        def kill_one(done, row):
            if not killed:   # one run finished, others are running: kill a worker process
                pid = sorted(pids)[0]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

        res = run_study(spec, tmp_path / "out", scheduler=cluster.scheduler_address, security=cluster.security,
                        progress=kill_one, show_progress=False)
        with Client(cluster) as client:
            client.wait_for_workers(2, timeout=60)
            new_pids = set(client.run(os.getpid).values())
            # every worker, the restarted one too, runs without the statistical profiler
            profiling = set(client.run(lambda: dask.config.get("distributed.worker.profile.enabled")).values())
            # the scheduler's story: some run was sent to a worker ("processing") more than once
            starts = [sum(1 for ev in client.story(f"roller-twin-run-{i}")
                          if ev[0] == "scheduler" and ev[3] == "processing") for i in range(8)]
    finally:
        cluster.close()
    assert killed and killed[0] not in new_pids            # the nanny started a new worker process
    assert profiling == {False}
    rows = read_table(tmp_path / "out" / "runs.parquet")
    assert [r["run"] for r in rows] == list(range(8))
    assert [r["status"] for r in rows] == [r2["status"] for r2 in res.rows]
    assert sum(r["status"] == "ok" for r in rows) == 4     # every good run completed
    assert not any("task lost" in r["reason"] for r in rows), [r["reason"] for r in rows]
    assert max(starts) >= 2, starts                          # ... and was rerun after the kill
    err = capfd.readouterr().err.splitlines()   # Dask's own messages: one line each, no traceback
    assert not [line for line in err if not line.startswith("dask ")], err


def test_tasks_are_small_and_each_run_assembles_its_parameters_where_it_runs(spec, tmp_path, monkeypatch):
    """The client ships values and overrides (no parameter trees); the worker's assembly is
    exactly twin_sections of them, and a run whose files fail is its row's reason."""
    import pickle

    from roller_twin.batch.study import check_setup, run_one, run_sections, study_tasks

    s = load_spec(spec)
    check_setup(s)
    tasks = study_tasks(s)
    assert len(tasks) == 8 and all(len(pickle.dumps(t)) < 1000 for t in tasks)
    t = tasks[5]
    assert run_sections(t) == twin_sections(s.params, "dd138_sand_bed", overrides={
        "simulator": {"duration": 1.0, "soil.profile.random.cov": t["values"]["simulator.soil.profile.random.cov"]},
        "controller": {"strategy": "resonance_tracking", "envelope.frequency_min": 20.0},
        "estimator": {}})
    gone = tmp_path / "gone.yaml"   # a scenario file that disappeared after the spec was checked
    row = run_one({**t, "setup": (t["setup"][0], str(gone), t["setup"][2])})
    assert row["status"] == "failed" and "gone.yaml" in row["reason"] and row["run"] == 5
    assert row["controller.strategy"] == "resonance_tracking" and math.isnan(row.get("ks_mape_pct", math.nan))
    bad = tmp_path / "bad.yaml"   # the base set-up is checked before anything runs
    bad.write_text(f"scenario: {gone}\ngrid:\n  controller.strategy: [fixed]\n")
    with pytest.raises((ParamError, OSError)):
        check_setup(load_spec(bad))
    # relative paths of the spec reach the workers absolute (their working directory may differ)
    import shutil
    from roller_twin.closed_loop.scenario import config_dir
    shutil.copy(config_dir() / "demo.yaml", tmp_path / "p.yaml")
    shutil.copy(config_dir() / "scenarios" / "dd138_sand_bed.yaml", tmp_path / "bed.yaml")
    (tmp_path / "rel.yaml").write_text("scenario: bed.yaml\nparams: p.yaml\ngrid:\n  simulator.scenario: [bed.yaml]\n")
    monkeypatch.chdir(tmp_path)
    (task,) = study_tasks(load_spec("rel.yaml"), bag_dir=Path("runs"))
    assert task["setup"][:2] == (str(tmp_path / "p.yaml"), str(tmp_path / "bed.yaml"))
    assert task["setup"][2]["simulator"]["scenario"] == str(tmp_path / "bed.yaml")
    assert task["values"]["simulator.scenario"] == "bed.yaml" and task["bag"] == str(tmp_path / "runs" / "0")


@pytest.fixture
def threads_only(monkeypatch):
    """The commands' embedded cluster with threads (no worker processes to start)."""
    import roller_twin.batch.cluster as cluster
    threads = cluster.dask_client
    monkeypatch.setattr(cluster, "dask_client", lambda *a, **k: threads(*a, **{**k, "processes": False}))


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


def test_overwrite_never_deletes_a_file_the_spec_names_or_a_users_file(tmp_path, capsys):
    """-o DIR --overwrite with the spec's scenario (scenario:, the grid's simulator.scenario,
    the parameter file's) or its parameter file in DIR: refused, nothing deleted; DIR with a
    file study does not write: refused."""
    from roller_twin.closed_loop.scenario import config_dir, scenario_dir
    out = tmp_path / "out"
    out.mkdir()
    shutil.copy(scenario_dir() / "dd138_sand_bed.yaml", out / "bed.yaml")
    (out / "p.yaml").write_text(f"simulator:\n  ros__parameters:\n    scenario: {out / 'bed.yaml'}\n")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    specs = {"scenario": f"scenario: {out / 'bed.yaml'}\n", "grid": "",
             "params": f"params: {out / 'p.yaml'}\n"}
    for case, head in specs.items():
        spec = tmp_path / f"{case}.yaml"
        grid = f"  simulator.scenario: [{out / 'bed.yaml'}]\n" if case == "grid" else "  controller.strategy: [fixed]\n"
        spec.write_text(f"{head}duration: 0.5\ngrid:\n{grid}")
        assert main(["study", str(spec), "-o", str(out), "--overwrite", "-q"]) == 1, case
        line = _one_error_line(capsys)
        assert f"contains the input {out}" in line, line
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    # the scenario the parameter file names is an input too (the "params" case: p.yaml names bed.yaml)
    from roller_twin.batch.study import spec_inputs
    assert out / "bed.yaml" in spec_inputs(load_spec(tmp_path / "params.yaml"))
    # a previous output with a user's file beside it
    spec = tmp_path / "plain.yaml"
    spec.write_text(f"params: {config_dir() / 'demo.yaml'}\ngrid:\n  controller.strategy: [fixed]\n")
    prev = tmp_path / "prev"
    prev.mkdir()
    (prev / "runs.csv").write_text("run\n0\n")
    (prev / "notes.md").write_text("my notes\n")
    assert main(["study", str(spec), "-o", str(prev), "--overwrite", "-q"]) == 1
    assert "holds files study does not write (notes.md)" in _one_error_line(capsys)
    assert sorted(p.name for p in prev.iterdir()) == ["notes.md", "runs.csv"]


def test_a_study_too_large_is_refused_before_anything_is_made(tmp_path, capsys):
    import resource

    from roller_twin.batch.study import check_size
    spec = tmp_path / "huge.yaml"
    spec.write_text("duration: 20.0\ngrid:\n  controller.strategy: [fixed, resonance_tracking]\n"
                    "samples:\n  n: 1000000000\n  uniform:\n    simulator.soil.profile.random.cov: [0.1, 0.3]\n")
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    assert main(["study", str(spec), "-o", str(tmp_path / "out"), "--keep-bags", "-q"]) == 1
    line = _one_error_line(capsys)
    for part in ("2,000,000,000 runs (2 grid points x 1,000,000,000 samples)", "--max-runs 10,000",
                 "TB of memory", "CPU-hours (20 s each", "of bags",
                 "give --max-runs 2000000000"):
        assert part in line, (part, line)
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 200_000   # KB: nothing allocated per run
    assert sorted(p.name for p in tmp_path.iterdir()) == ["huge.yaml"]   # no output, no temporary
    small = load_spec(spec)
    small.n = 2
    check_size(small, 20.0, max_runs=4)   # 4 runs: within the limit
    with pytest.raises(ValueError, match="4 runs .* more than --max-runs 3"):
        check_size(small, 20.0, max_runs=3)


def test_spec_errors_are_one_line_each(tmp_path, capsys):
    cases = {"unknown": "grid:\n  controller.no_such: [1]\n  controller.strategy: [fixed]\n  pump.speed: [2]\n",
             "type": "grid:\n  controller.strategy: [3]\n  simulator.machine.drum_mass: [abc]\n",
             "yaml": "grid:\n  controller.strategy: [fixed\n  x: 1\n"}
    expected = {"unknown": ("unknown parameter 'controller.no_such'", "no node 'pump'"),
                "type": ("controller.strategy = 3: must be a string", "drum_mass = 'abc': must be a number"),
                "yaml": ("not valid YAML at line 3, column 4", "expected ',' or ']'")}
    for case, text in cases.items():
        spec = tmp_path / f"{case}.yaml"
        spec.write_text(text)
        assert main(["study", str(spec), "-o", str(tmp_path / "out"), "-q"]) == 1
        line = _one_error_line(capsys)
        assert line.startswith(f"roller-twin study: error: invalid study spec {spec}: ")
        assert all(e in line for e in expected[case]), line


def test_workers_beyond_the_cores_are_capped_with_one_line():
    from roller_twin.batch.cluster import dask_client, default_workers
    warned = []
    with dask_client(default_workers() + 3, processes=False, warn=warned.append) as client:
        assert len(client.scheduler_info()["workers"]) == default_workers()
    assert len(warned) == 1 and "only add overhead" in warned[0] and f"--workers {default_workers() + 3}" in warned[0]


def test_scheduler_addresses_and_tls_credentials(tmp_path, capsys):
    """'' refused; tls:// without credentials refused; nothing listening: one line after
    --connect-timeout; a TLS cluster with --tls-ca-file/--tls-cert/--tls-key: the study runs."""
    import socket
    import time

    from distributed import LocalCluster, Security

    spec = tmp_path / "s.yaml"
    spec.write_text("duration: 0.3\ngrid:\n  controller.strategy: [fixed]\n")
    base = ["study", str(spec), "-o", str(tmp_path / "out"), "-q"]
    assert main(base + ["--scheduler", ""]) == 1
    assert "--scheduler '': give the address of a Dask scheduler" in _one_error_line(capsys)
    assert main(base + ["--scheduler", "tls://127.0.0.1:9"]) == 1
    assert "TLS needs credentials: give --tls-ca-file" in _one_error_line(capsys)
    with socket.socket() as s:   # a free port: nothing listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.perf_counter()
    assert main(base + ["--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "1"]) == 1
    assert f"cannot connect to the Dask scheduler at tcp://127.0.0.1:{port}" in _one_error_line(capsys)
    assert time.perf_counter() - t0 < 10
    sec = Security.temporary()
    pem = {"ca": sec.tls_ca_file, "cert": sec.tls_client_cert, "key": sec.tls_client_key}
    for name, text in pem.items():
        (tmp_path / f"{name}.pem").write_text(text)
    tls = ["--tls-ca-file", str(tmp_path / "ca.pem"), "--tls-cert", str(tmp_path / "cert.pem"),
           "--tls-key", str(tmp_path / "key.pem")]
    assert main(base + ["--scheduler", "tcp://127.0.0.1:9"] + tls) == 1
    assert "the --tls-* options need a tls:// address" in _one_error_line(capsys)
    assert main(base + ["--scheduler", "tls://127.0.0.1:9", "--tls-ca-file", str(tmp_path / "no.pem")]) == 1
    assert "--tls-ca-file" in _one_error_line(capsys)
    with LocalCluster(n_workers=1, processes=False, threads_per_worker=1, dashboard_address=None,
                      security=sec) as cluster:
        assert cluster.scheduler_address.startswith("tls://")
        assert main(base + ["--scheduler", cluster.scheduler_address] + tls) == 0
    assert [r["status"] for r in read_table(tmp_path / "out" / "runs.parquet")] == ["ok"]


def test_the_embedded_cluster_accepts_only_its_own_client():
    """TLS with temporary credentials: a client with other credentials is refused; no dashboard;
    the workers ignore SIGINT."""
    import urllib.error
    import urllib.request

    from distributed import Client, Security

    from roller_twin.batch.cluster import local_cluster

    cluster = local_cluster(1)
    try:
        assert cluster.scheduler_address.startswith("tls://127.0.0.1:")
        with Client(cluster) as client:
            port = client.scheduler_info()["services"]["dashboard"]   # Dask's HTTP server: no route answers
            direct = urllib.request.build_opener(urllib.request.ProxyHandler({}))   # no proxy for loopback
            for page in ("status", "info/main/workers.html", "json/identity.json", "health", "metrics"):
                with pytest.raises(urllib.error.HTTPError, match="404"):
                    direct.open(f"http://127.0.0.1:{port}/{page}", timeout=5)
            assert list(client.run(signal.getsignal, signal.SIGINT).values()) == [signal.SIG_IGN]
        with pytest.raises((OSError, TimeoutError)):
            Client(cluster.scheduler_address, security=Security.temporary(), timeout=3)
    finally:
        cluster.close()


def test_a_run_without_valid_estimates_has_nan_metrics_a_reason_and_no_warnings(tmp_path, capsys, threads_only):
    import warnings

    spec = tmp_path / "short.yaml"
    spec.write_text("duration: 0.03\ngrid:\n  controller.strategy: [fixed]\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        assert main(["study", str(spec), "-o", str(tmp_path / "out"), "--workers", "1", "-q"]) == 0
    (row,) = read_table(tmp_path / "out" / "runs.parquet")
    assert row["status"] == "ok" and row["reason"] == "no ks metrics: no estimates"
    assert math.isnan(row["ks_mape_pct"]) and math.isnan(row["ks_worst_pct"]) and math.isnan(row["valid_fraction"])
    assert "## Runs without ks metrics" in (tmp_path / "out" / "summary.md").read_text()
    assert "1 run without ks metrics (run 0): see the reason column" in _one_error_line(capsys)


def _python(*args, **kwargs) -> subprocess.Popen:
    """A Python subprocess in its own process group (as a terminal's foreground job)."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1", **kwargs.pop("env", {})}
    return subprocess.Popen([sys.executable, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, start_new_session=True, **kwargs)


def test_ctrl_c_to_the_process_group_exits_130_with_one_line_and_leaves_nothing(tmp_path):
    """SIGINT to the whole process group (the worker process too) once the first run is done
    and a long one is running: exit 130, one line after the progress lines, no output, no
    temporary, no Dask scratch space (and its lock files) in the temporary directory."""
    spec = tmp_path / "s.yaml"
    spec.write_text("grid:\n  simulator.duration: [0.1, 400.0]\n")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = _python("-m", "roller_twin.cli.main", "study", str(spec), "-o", str(tmp_path / "out"), "--workers", "1",
                   "--progress", env={"TMPDIR": str(tmp)})
    try:
        progress = proc.stderr.readline()
        assert "1/2 runs" in progress, progress
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    lines = [line for line in err.splitlines() if not line.startswith("study: [")]
    assert proc.returncode == 130 and lines == ["roller-twin: interrupted"], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml", "tmp"]
    assert not list(tmp.glob("dask-scratch-space")) and not list(tmp.glob("roller-twin-dask-*")), list(tmp.iterdir())


def test_a_lost_scheduler_fails_the_study_in_one_line_and_writes_nothing(tmp_path, capfd):
    """The external scheduler (with its worker: one process) is killed after the first run: an
    error of the command (ClusterError, one line), not failed rows; nothing written."""
    code = ("from distributed import LocalCluster; import time; "
            "c = LocalCluster(n_workers=1, processes=False, threads_per_worker=1, dashboard_address=None, "
            "protocol='tcp://', host='127.0.0.1'); print(c.scheduler_address, flush=True); time.sleep(300)")
    cluster = _python("-c", code)
    spec = tmp_path / "s.yaml"
    spec.write_text("duration: 0.3\ngrid:\n  controller.strategy: [fixed, resonance_tracking]\n"
                    "  simulator.soil.profile.random.seed: [1, 2, 3, 4]\n")
    try:
        address = cluster.stdout.readline().strip()
        assert address.startswith("tcp://127.0.0.1:"), cluster.stderr.read()

        def kill(done, row):
            if done == 1:
                os.killpg(cluster.pid, signal.SIGKILL)

        with pytest.raises(OSError, match="lost the Dask scheduler") as lost:   # ClusterError
            run_study(spec, tmp_path / "out", scheduler=address, progress=kill, show_progress=False)
    finally:
        if cluster.poll() is None:
            os.killpg(cluster.pid, signal.SIGKILL)
        cluster.communicate()
    from roller_twin.batch.cluster import ClusterError
    assert isinstance(lost.value, ClusterError) and "\n" not in str(lost.value)
    assert "lost the Dask scheduler after 1 of 8 tasks" in str(lost.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]
    assert "Traceback" not in capfd.readouterr().err
