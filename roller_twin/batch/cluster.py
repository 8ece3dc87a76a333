"""Dask for the batch commands: a client and a list of independent tasks (no rclpy import).

By default an embedded ``LocalCluster`` on the loopback interface: ``workers`` worker processes
(default: one per core) of one thread each, each under a nanny that restarts it if it dies (the
scheduler then reruns its lost tasks elsewhere). ``scheduler="tcp://host:8786"`` connects to an
existing cluster instead (``dask scheduler`` / ``dask worker`` on each host, dask-jobqueue,
Kubernetes ...): its workers need the same venv and the input / output paths.
Only public ``distributed`` API is used.
"""
from __future__ import annotations

import logging
import os
import sys
import time
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Sequence

__all__ = ["dask_client", "local_cluster", "run_tasks", "ProgressLine", "default_workers", "WORKER_CONFIG"]


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:   # not on Linux
        return max(1, os.cpu_count() or 1)


#: the worker processes' Dask settings in the embedded cluster: no statistical profiler (it
#: samples the task's stack every 10 ms for a dashboard nobody sees here; on the loop's and the
#: estimator's Python-heavy tasks that cost ~10 % of the worker's CPU). Restarted workers too.
WORKER_CONFIG = {"distributed": {"worker": {"profile": {"enabled": False}}}}


def local_cluster(workers: int, *, processes: bool = True, silence_logs: int = logging.ERROR):
    """The embedded cluster: ``workers`` worker processes (or threads with ``processes=False``)
    of one thread each, processes on the loopback interface only with :data:`WORKER_CONFIG`
    (their nannies pass it on), the scheduler's HTTP endpoint on a free loopback port (what
    ``--workers N`` runs on; the benchmark uses the same)."""
    import dask.config
    from distributed import LocalCluster

    # a nanny replaces whole top-level sections of this process's configuration with what it is
    # given: hand it the whole configuration with the override merged in
    config = dask.config.merge(dask.config.config, WORKER_CONFIG)
    where = {"host": "127.0.0.1", "config": config} if processes else {}
    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=processes, silence_logs=silence_logs,
                        dashboard_address="127.0.0.1:0", **where)


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None, *, processes: bool = True,
                timeout: float = 30.0) -> Iterator[Any]:
    """A ``distributed.Client`` for the block: on ``scheduler`` (an address) or on a new
    LocalCluster (``workers`` processes, or threads with ``processes=False``, one thread each,
    loopback only, no dashboard). Connection problems raise OSError (one line)."""
    from distributed import Client

    if workers is not None and workers < 1:
        raise ValueError(f"--workers {workers}: must be >= 1")
    if scheduler:
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise OSError(f"cannot connect to the Dask scheduler at {scheduler}: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    cluster = local_cluster(workers or default_workers(), processes=processes)
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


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
    scheduler allows) gives ``on_error(item, exception)`` instead. ``progress(done, result)``
    after each result."""
    from distributed import as_completed

    futures = client.map(fn, list(items), key=list(keys), pure=False)
    position = {f.key: i for i, f in enumerate(futures)}
    results: list = [None] * len(futures)
    done = 0
    for fut, value in as_completed(futures, with_results=True, raise_errors=False):
        i = position[fut.key]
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
