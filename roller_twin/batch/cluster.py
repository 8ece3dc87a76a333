"""Dask for the batch commands: a client and a list of independent tasks (no rclpy import).

By default an embedded ``LocalCluster`` on the loopback interface: ``workers`` worker processes
(default and at most: one per core) of one thread each, each under a nanny that restarts it if
it dies (the scheduler then reruns its lost tasks elsewhere). It trusts only this process:

- its scheduler, nannies and workers talk TLS with temporary credentials
  (``Security.temporary()``: a key and a self-signed certificate made for this cluster, held in
  this process's memory and handed only to its own workers), and every side asks for a
  certificate, so another process on the machine that connects to the loopback port is
  refused during the TLS handshake and cannot run code on the workers;
- no dashboard, and no HTTP routes: Dask always opens an HTTP port on the scheduler and on each
  worker (here on free loopback ports); they answer 404 to everything, showing nothing;
- the workers' scratch space in a temporary directory of its own, removed when the cluster
  closes (no ``dask-scratch-space`` lock files left behind);
- the workers ignore SIGINT (a terminal's Ctrl-C reaches the whole process group): the
  client gets the KeyboardInterrupt and stops them, so Ctrl-C prints one line, no tracebacks;
- Dask's own log records (errors only) come out as one line each, without tracebacks.

``scheduler="tcp://host:8786"`` (or ``tls://``, with ``security``) connects to an existing cluster
instead (``dask scheduler`` / ``dask worker`` on each host, dask-jobqueue, Kubernetes ...): its
workers need the same venv and the input / output paths. A scheduler that does not answer
within ``timeout`` s, or that goes away while the tasks run, is an error of the command
(:class:`ClusterError`, one line), not of the runs. Only public ``distributed`` API is used.
"""
from __future__ import annotations

import logging
import os
import shutil
import signal
import sys
import tempfile
import time
import weakref
from concurrent.futures import CancelledError
from contextlib import contextmanager
from typing import Any, Callable, Sequence

__all__ = ["dask_client", "local_cluster", "run_tasks", "ProgressLine", "default_workers", "WORKER_CONFIG",
           "ClusterError", "check_scheduler", "tls_security", "one_line_dask_logging", "dask_setup"]


class ClusterError(ConnectionError):
    """The Dask cluster cannot be reached or was lost (an OSError: one line, exit status 1)."""


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:   # not on Linux
        return max(1, os.cpu_count() or 1)


#: the worker processes' Dask settings in the embedded cluster: no statistical profiler (it
#: samples the task's stack every 10 ms for a dashboard nobody sees here; on the loop's and the
#: estimator's Python-heavy tasks that cost ~10 % of the worker's CPU). Restarted workers too.
#: No HTTP routes on the workers (Dask's /health, /metrics pages): their HTTP port, on the loopback
#: interface, answers 404 to everything.
WORKER_CONFIG = {"distributed": {"worker": {"profile": {"enabled": False}, "http": {"routes": []}}}}
#: the embedded scheduler's: no dashboard and no HTTP routes (Dask's /info, /json, /metrics pages:
#: its HTTP port, on the loopback interface, answers 404 to everything)
_SCHEDULER_CONFIG = {"distributed.scheduler.http.routes": []}

_LOG_WIDTH = 300


class _OneLine(logging.Formatter):
    """A log record on one line: its message (whitespace collapsed) and, for an exception, the
    exception's type and text instead of the traceback."""

    def format(self, record: logging.LogRecord) -> str:
        text = " ".join(record.getMessage().split())
        if record.exc_info and record.exc_info[1] is not None:
            exc = record.exc_info[1]
            text += f" ({type(exc).__name__}: {' '.join(str(exc).split())})"
        return f"dask {record.name} {record.levelname.lower()}: {text}"[:_LOG_WIDTH]


def one_line_dask_logging(level: int = logging.ERROR) -> None:
    """Dask's loggers in this process: ``level`` and up, one line per record (the handler
    ``distributed`` installs gets :class:`_OneLine`); the client's own connection messages
    are left to the command, which reports a lost or unreachable scheduler itself."""
    base = logging.getLogger("distributed")
    base.setLevel(level)
    if not base.handlers:
        base.addHandler(logging.StreamHandler(sys.stderr))
    for handler in base.handlers:
        handler.setFormatter(_OneLine())
    logging.getLogger("distributed.client").setLevel(logging.CRITICAL)


def dask_setup(worker) -> None:
    """The embedded cluster's worker preload (``preload=["roller_twin.batch.cluster"]``): in
    the worker process, ignore SIGINT (the client stops the workers on Ctrl-C) and log Dask's
    records on one line."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:   # not the main thread (a threads-only cluster): nothing to do
        pass
    one_line_dask_logging()


def local_cluster(workers: int, *, processes: bool = True, silence_logs: int = logging.ERROR,
                  directory: str | None = None):
    """The embedded cluster (see the module docstring): ``workers`` worker processes (or threads
    with ``processes=False``: in-process transport, no network) of one thread each, with
    :data:`WORKER_CONFIG` (their nannies pass it on); connect with ``Client(cluster)`` or with
    ``cluster.security``. The workers' scratch space goes into ``directory`` (the caller
    removes it), else into a temporary directory removed with the cluster object at the latest."""
    import dask.config
    from distributed import LocalCluster, Security

    one_line_dask_logging(silence_logs)
    own = directory is None
    directory = tempfile.mkdtemp(prefix="roller-twin-dask-") if own else directory
    where: dict = {}
    if processes:
        # a nanny replaces whole top-level sections of this process's configuration with what it is
        # given: hand it the whole configuration with the override merged in
        where = {"host": "127.0.0.1", "security": Security.temporary(), "preload": [__name__],
                 "config": dask.config.merge(dask.config.config, WORKER_CONFIG)}
    with dask.config.set({**_SCHEDULER_CONFIG, "temporary-directory": directory}):
        # no dashboard; Dask's HTTP server (always started) on a free loopback port, with no routes
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=processes, silence_logs=silence_logs,
                               dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": False},
                               local_directory=directory, **where)
    if own:
        weakref.finalize(cluster, shutil.rmtree, directory, True)
    return cluster


def tls_security(ca_file: str | None = None, cert: str | None = None, key: str | None = None):
    """The ``Security`` of a client of a TLS cluster from the commands' ``--tls-ca-file``,
    ``--tls-cert`` and ``--tls-key`` (None: nothing given; a missing file: ValueError)."""
    given = {"--tls-ca-file": ca_file, "--tls-cert": cert, "--tls-key": key}
    if not any(given.values()):
        return None
    for option, path in given.items():
        if path and not os.path.isfile(path):
            raise ValueError(f"{option} {path}: no such file")
    if not (ca_file and cert):
        raise ValueError("TLS needs both --tls-ca-file (the cluster's CA certificate) and --tls-cert "
                         "(this client's certificate; its key in it or in --tls-key)")
    from distributed import Security
    return Security(tls_ca_file=ca_file, tls_client_cert=cert, tls_client_key=key, require_encryption=True)


def check_scheduler(scheduler: str | None, security=None) -> None:
    """Refuse (ValueError, one line) a scheduler address the client cannot use, before any work:
    an empty one, ``tls://`` without credentials (``security``, or Dask's configuration
    ``distributed.comm.tls.ca-file`` and ``.client.cert``), credentials without ``tls://``."""
    if scheduler is None:
        if security is not None:
            raise ValueError("--tls-* options need --scheduler tls://HOST:PORT (the embedded cluster makes its own)")
        return
    if not scheduler.strip():
        raise ValueError("--scheduler '': give the address of a Dask scheduler (tcp://HOST:PORT or "
                         "tls://HOST:PORT), or leave the option out for the embedded cluster")
    tls = scheduler.startswith("tls://")
    if security is not None and not tls:
        raise ValueError(f"--scheduler {scheduler}: the --tls-* options need a tls:// address")
    if tls and security is None:
        from distributed import Security
        configured = Security()
        if not (configured.tls_ca_file and configured.tls_client_cert):
            raise ValueError(f"--scheduler {scheduler}: TLS needs credentials: give --tls-ca-file, --tls-cert and "
                             "--tls-key (or set distributed.comm.tls.ca-file, .client.cert and .client.key "
                             "in Dask's configuration)")


def _capped(workers: int | None, warn: Callable[[str], None]) -> int:
    """The embedded cluster's worker count: at most one per core (the tasks are CPU-bound and
    single-threaded: more workers on one machine only add overhead)."""
    cores = default_workers()
    if workers is None:
        return cores
    if workers < 1:
        raise ValueError(f"--workers {workers}: must be >= 1")
    if workers > cores:
        warn(f"--workers {workers}: this machine has {cores} cores for this process; using {cores} workers "
             "(more workers than cores only add overhead)")
        return cores
    return workers


@contextmanager
def _connected(scheduler: str, security, timeout: float):
    from distributed import Client

    try:
        client = Client(scheduler, timeout=timeout, security=security)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise ClusterError(f"cannot connect to the Dask scheduler at {scheduler}: {text}") from None
    try:
        yield client
    finally:
        client.close()


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None, *, processes: bool = True,
                timeout: float = 5.0, security=None, warn: Callable[[str], None] = lambda s: None):
    """A ``distributed.Client`` for the block: on ``scheduler`` (an address; ``security`` for
    ``tls://``; ``timeout`` s to connect) or on a new embedded cluster (:func:`local_cluster`:
    ``workers`` processes, or threads with ``processes=False``, at most one per core; more are
    capped, with a ``warn`` line). Connection problems raise :class:`ClusterError` (one line)."""
    from distributed import Client

    check_scheduler(scheduler, security)
    one_line_dask_logging()
    if scheduler:
        with _connected(scheduler, security, timeout) as client:
            yield client
        return
    directory = tempfile.mkdtemp(prefix="roller-twin-dask-")
    try:
        cluster = local_cluster(_capped(workers, warn), processes=processes, directory=directory)
        try:
            with Client(cluster) as client:
                yield client
        except KeyboardInterrupt:
            # the command says "interrupted"; what Dask logs while its workers are stopped
            # (a nanny's cancelled kill: "nanny error: (CancelledError)") says nothing more
            logging.getLogger("distributed").setLevel(logging.CRITICAL + 1)
            _stop_workers_now(cluster)
            raise
        finally:
            cluster.close()
    finally:
        shutil.rmtree(directory, ignore_errors=True)


def _stop_workers_now(cluster) -> None:
    """On Ctrl-C: end the worker processes within about half a second each (Dask's graceful
    close gives a worker busy with a task 4 s before it kills it)."""
    for nanny in list(cluster.workers.values()):
        kill = getattr(nanny, "kill", None)   # a Nanny (worker processes); threads have none
        if kill is not None:
            try:
                cluster.sync(kill, timeout=0.5, reason="interrupted")
            except Exception:   # noqa: BLE001 - closing anyway: cluster.close() follows
                pass


class ProgressLine:
    """``label: [#####.....] 5/16 runs, 1 failed, 12 s`` on stderr: redrawn in place on a terminal
    (or with ``show``), else nothing until the end. :meth:`row_done` is :func:`run_tasks`'
    progress callback: a row whose ``status`` is not "ok" counts as failed, and ``forward``
    (the caller's own callback, optional) gets every (done, row) after the redraw."""

    def __init__(self, label: str, total: int, unit: str, show: bool | None = None, stream=None,
                 forward: Callable[[int, Any], None] | None = None):
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.show = self.tty if show is None else show
        self.label, self.total, self.unit = label, total, unit
        self.forward = forward
        self.failed = 0
        self.t0 = time.perf_counter()

    def row_done(self, done: int, row: dict) -> None:
        """One more result row: count it, redraw, pass it on."""
        self.failed += row["status"] != "ok"
        self.update(done, self.failed)
        if self.forward is not None:
            self.forward(done, row)

    def update(self, done: int, failed: int) -> None:
        if not self.show:
            return
        width = 30
        fill = int(width * done / self.total) if self.total else width
        text = (f"{self.label}: [{'#' * fill}{'.' * (width - fill)}] {done}/{self.total} {self.unit}"
                f"{f', {failed} failed' if failed else ''}, {time.perf_counter() - self.t0:.0f} s")
        print(text, end="\r" if self.tty else "\n", file=self.stream, flush=True)

    def close(self) -> None:
        if self.show and self.tty:
            print(file=self.stream, flush=True)


def run_tasks(client, fn: Callable, items: Sequence, *, keys: Sequence[str],
              on_error: Callable[[Any, BaseException], Any], progress: Callable[[int, Any], None] | None = None
              ) -> list:
    """``fn(item)`` for every item, one Dask task each; results in the order of ``items``.

    A task that fails for good (it raised, or the workers running it died more often than the
    scheduler allows) gives ``on_error(item, exception)`` instead. Two failures are the
    command's, not the item's, and stop everything: a task that *returns* an OutputError
    (its output cannot be written: disk full, ...) raises it here, and a cancelled task
    (the scheduler was lost) raises :class:`ClusterError`. ``progress(done, result)`` after
    each result."""
    from distributed import as_completed

    from ..output import OutputError

    futures = client.map(fn, list(items), key=list(keys), pure=False)
    position = {f.key: i for i, f in enumerate(futures)}
    results: list = [None] * len(futures)
    done = 0
    for fut, value in as_completed(futures, with_results=True, raise_errors=False):
        i = position[fut.key]
        if isinstance(value, OutputError):
            raise value
        if isinstance(value, CancelledError) or fut.status == "cancelled":
            raise ClusterError(f"lost the Dask scheduler after {done} of {len(futures)} tasks "
                               f"({' '.join(str(value).split()) or 'cancelled'}); nothing written")
        if fut.status == "error" or isinstance(value, BaseException):
            exc = value if isinstance(value, BaseException) else RuntimeError(str(value))
            results[i] = on_error(items[i], exc)   # the task failed for good: that item's row says so
        else:
            results[i] = value
        done += 1
        if progress is not None:
            progress(done, results[i])
        fut.release()
    return results
