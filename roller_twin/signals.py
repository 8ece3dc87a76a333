"""SIGTERM handled like Ctrl-C, so ``finally`` blocks run (outputs closed or discarded).

A process killed by SIGTERM with its default action dies without running any cleanup: a
recording would stay unfinished and an output's temporary would stay behind. With
:func:`install_sigterm_handler`, SIGTERM raises KeyboardInterrupt in the main thread, as
SIGINT does, and the commands' ``finally``/``except`` paths (see :mod:`roller_twin.output`)
run for both. Used by the ``roller-twin`` command and the nodes (no rclpy import here).
"""
from __future__ import annotations

import signal
import threading

__all__ = ["install_sigterm_handler"]


def _sigterm_as_interrupt(*_):
    raise KeyboardInterrupt


def install_sigterm_handler() -> bool:
    """Make SIGTERM raise KeyboardInterrupt in the main thread (only if SIGTERM has its
    default action and this is the main thread). True if installed."""
    if threading.current_thread() is not threading.main_thread():
        return False
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        return False
    signal.signal(signal.SIGTERM, _sigterm_as_interrupt)
    return True
