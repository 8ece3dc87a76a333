"""The README is a contract (issue 22): its fenced code blocks are read here, and a curated,
explicit subset — the quick, safe ones — is run as written: the Python loop snippet (twice: a
second run must work too) and the listed `roller-twin` commands, from a scratch directory that
sees the repository's `bags/` and `config/`, with every `/tmp/...` path moved into the test's
own temporary directory. A listed command that disappears from the README, or fails, fails here.
The other blocks are checked for what made them untypeable or self-defeating: background jobs
without their process ids, two commands recording into the same place, a pip line that does not
name what its requirements file pins."""
from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"

#: run in-process through the `roller-twin` entry point (each a few seconds at most)
COMMANDS = [
    ".venv/bin/roller-twin --help",
    "roller-twin sweep --model 3dof --ks 58e6 --cs 210e3 --m0e0 0.98 --freq 10:45:1 --out sweep.csv --plot sweep.png",
    "roller-twin transient --csv fig12.csv --plot fig12.png",
    "roller-twin replay bags/twin_steady -o /tmp/est --csv /tmp/est.csv",
    "roller-twin replay bags/measured_imu --imu-drum /drum/imu --imu-frame /frame/imu --frame-axis x "
    "--frame-sign -1 --joint-name eccentric --csv imu.csv",
    "roller-twin import-csv bags/daq_export.csv -o daq --time-col time_ms --time-unit ms --drum-col drum_g "
    "--frame-col frame_g --acc-unit g --gravity included --angle-col eccentric_deg --angle-unit deg "
    "--eccentric-moment 0.98",
    "roller-twin replay daq --csv daq.csv",   # after import-csv (this order)
]
#: what each command must have written (relative to the scratch directory)
WRITES = {"sweep": ["sweep.csv", "sweep.png"], "transient": ["fig12.csv", "fig12.png"],
          "bags/twin_steady": ["tmp/est/est_0.mcap", "tmp/est.csv"], "bags/measured_imu": ["imu.csv"],
          "import-csv": ["daq/daq_0.mcap"], "replay daq": ["daq.csv"]}


def fenced(lang: str) -> list[str]:
    """The README's fenced code blocks in ``lang``."""
    return re.findall(rf"^```{lang}\n(.*?)^```", README.read_text(), flags=re.M | re.S)


def shell_commands() -> list[str]:
    """Every command of the sh blocks: continuation lines joined, comments and blank lines dropped."""
    out = []
    for block in fenced("sh"):
        for line in block.replace("\\\n", " ").splitlines():
            line = re.sub(r"(^|\s)#.*$", "", line).strip()
            if line:
                out.append(" ".join(line.split()))
    return out


def _in_tmp(token: str, tmp: Path) -> str:
    return str(tmp / token[len("/tmp/"):]) if token.startswith("/tmp/") else token


def test_listed_commands_are_in_the_readme_and_run_as_written(tmp_path, monkeypatch, capsys):
    from roller_twin.cli.main import main

    written = shell_commands()
    missing = [c for c in COMMANDS if c not in written]
    assert not missing, f"README no longer has: {missing}"
    work = tmp_path / "clone"
    work.mkdir()
    for name in ("bags", "config"):
        (work / name).symlink_to(REPO / name)
    monkeypatch.chdir(work)
    for command in COMMANDS:
        argv = [_in_tmp(t, work / "tmp") for t in shlex.split(command)]
        assert argv[0] in ("roller-twin", ".venv/bin/roller-twin"), command
        try:
            code = main(argv[1:])
        except SystemExit as exc:   # --help
            code = exc.code
        out = capsys.readouterr()
        assert code == 0, (command, out.err[-2000:])
        assert "Traceback" not in out.err
        for key, files in WRITES.items():
            if key in command:
                for f in files:
                    assert (work / f).stat().st_size > 0, (command, f)


def test_python_loop_snippet_runs_and_reruns(tmp_path):
    """The Batch section's snippet, as pasted into a fresh interpreter from the repository root:
    it leaves a finished bag (not BAG.partial), and running it again works (issue 22: the second
    run ended in an OutputError traceback)."""
    snippets = [b for b in fenced("python") if "BagSink" in b and "run_loop" in b]
    assert len(snippets) == 1, "the README's loop snippet is gone (or duplicated)"
    assert set(re.findall(r"/tmp/[\w./-]*", snippets[0])) == {"/tmp/run"}   # its only output, moved here
    code = snippets[0].replace("/tmp/run", str(tmp_path / "run"))
    for attempt in (1, 2):
        proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, (attempt, proc.stderr[-2000:])
        factor, estimates = proc.stdout.split()
        assert float(factor) > 1.0 and int(estimates) > 300
        assert (tmp_path / "run" / "run_0.mcap").is_file() and not (tmp_path / "run.partial").exists()
    from roller_twin.report.run_report import read_run
    run = read_run(tmp_path / "run")
    assert not run.problems and len(run.estimates) == int(estimates) and len(run.vibration) == 800


def test_background_jobs_keep_their_pids_and_are_stopped():
    """One shell can run a README block as written: every command sent to the background keeps
    its process id (``cmd & NAME=$!``), and every id kept is used again (kill or wait)."""
    commands = shell_commands()
    for c in commands:
        for part in re.split(r"&&", c):
            jobs = re.findall(r"&(?!&)\s*(\S*)", part)
            assert all(re.fullmatch(r"[A-Z_]+=\$!;?", j) for j in jobs), f"background job without its pid: {c}"
    kept = {m for c in commands for m in re.findall(r"&\s*([A-Z_]+)=\$!", c)}
    used = " ".join(c for c in commands if re.match(r"(kill|wait)\b", c))
    assert kept and all(f"${name}" in used for name in kept), (kept, used)


def test_no_two_readme_commands_record_into_the_same_place():
    """issue 22: two sections recorded into /tmp/live; the second failed in the background."""
    targets = []
    for c in shell_commands():
        tokens = shlex.split(c.replace("&", " & ").replace(";", " ; "))
        for i, t in enumerate(tokens[:-1]):
            if t == "--record" or (t == "record" and i and tokens[i - 1].endswith("roller-twin")):
                targets.append(tokens[i + 1])
    assert targets and len(targets) == len(set(targets)), targets


def test_pip_only_line_names_every_pinned_package():
    pinned = [line.split("==")[0] for line in (REPO / "requirements" / "pip-only.txt").read_text().splitlines()
              if line.strip() and not line.startswith("#")]
    line = next(c for b in fenced("sh") for c in b.splitlines() if "requirements/pip-only.txt" in c)
    comment = line.split("#", 1)[1]
    named = [n.strip() for n in comment.replace("(pinned)", "").split(",")]
    assert named == pinned, (named, pinned)


def test_stale_statements_are_gone():
    """issue 22: `twin` prints two log lines, not nothing; it and `simulator` have --overwrite now."""
    readme = " ".join(README.read_text().split())
    assert "prints nothing and exits" not in readme
    assert "`twin`/`simulator --record` have no `--overwrite`" not in readme
