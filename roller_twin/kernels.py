"""The compiled numerical kernels: say when they are being compiled, and compile them ahead.

The simulator's and the estimator's kernels are numba functions cached on disk beside their
sources (``__pycache__/*.nbi``, ``*.nbc``; see :mod:`roller_twin.model._jit`). A process that
finds them cached loads them in about a second; the first run after installing (or after
editing a kernel's source) compiles them instead — 70 s of CPU, 1-2 minutes on a shared 2-core
machine — with nothing else to show. :func:`announce_compilation` prints one line when that happens: it listens to numba's
documented event API (``numba.core.event``), whose ``"numba:compile"`` event is broadcast
only when a function is really compiled — a kernel loaded from the cache raises none.

``python -m roller_twin.kernels`` (``make setup``) compiles the kernels of the closed loop —
simulator, estimator, controller, as ``make demo``, ``twin`` and ``roller-twin replay`` use
them — by running one simulated second of the demo's pass; with everything cached it takes a
few seconds and prints nothing. No rclpy import.
"""
from __future__ import annotations

import sys
import time

__all__ = ["NOTICE", "announce_compilation", "stop_announcing", "compiled_in_process", "warm_up", "main"]

NOTICE = "compiling numerical kernels (first run only, 1-2 minutes)"

_state = {"listener": None, "prog": "", "compiled": 0, "stream": None}


def _listener_class():
    from numba.core import event

    class _CompileNotice(event.Listener):
        """Prints NOTICE at the start of the first compilation in this process."""

        def on_start(self, ev) -> None:
            _state["compiled"] += 1
            if _state["compiled"] == 1:
                prefix = f"{_state['prog']}: " if _state["prog"] else ""
                print(prefix + NOTICE, file=_state["stream"] or sys.stderr, flush=True)

        def on_end(self, ev) -> None:
            pass

    return _CompileNotice


def announce_compilation(prog: str = "", stream=None) -> bool:
    """From now on, print ``PROG: compiling numerical kernels (...)`` (to ``stream``, default
    stderr) once, when numba starts compiling a function in this process. Calling it again only
    changes the prefix and stream. False when numba is not installed (nothing is compiled)."""
    try:
        from numba.core import event
    except ImportError:
        return False
    _state["prog"], _state["stream"] = prog, stream
    if _state["listener"] is None:
        _state["listener"] = _listener_class()()
        _state["compiled"] = 0
        event.register("numba:compile", _state["listener"])
    return True


def stop_announcing() -> None:
    """The end of the command that called :func:`announce_compilation`: no more notice (a
    command run in-process, as the tests run them, leaves no listener behind to print into
    another command's output)."""
    listener, _state["listener"] = _state["listener"], None
    if listener is not None:
        from numba.core import event
        event.unregister("numba:compile", listener)


def compiled_in_process() -> int:
    """How many compilations numba started since :func:`announce_compilation` (0: every kernel
    used so far came from the cache)."""
    return int(_state["compiled"])


def warm_up(duration: float = 1.0) -> int:
    """Compile (or load) the closed loop's kernels: ``duration`` simulated seconds of the
    demo's pass (config/demo.yaml) and of the twin's (config/twin.yaml: the high eccentric
    moment, loss of contact), then a replay of the loop's messages. Returns the number of
    compilations it caused."""
    from .closed_loop.config import LoopConfig
    from .closed_loop.loop import run_loop
    from .closed_loop.scenario import config_dir
    from .closed_loop.sinks import Collector

    from .estimation.estimator import SoilStiffnessEstimator

    before = compiled_in_process()
    for params in ("demo.yaml", "twin.yaml"):
        rec = Collector(keep=("vibration",))
        run_loop(LoopConfig.from_files(config_dir() / params, duration=duration), on_message=rec)
    est = SoilStiffnessEstimator()
    for block in rec.vibration:
        est.process(block)
    est.flush()
    return compiled_in_process() - before


def main(argv=None) -> int:
    prog = (argv or sys.argv[1:] or ["setup"])[0]
    announce_compilation(prog)
    t0 = time.perf_counter()
    n = warm_up()
    if n:
        print(f"{prog}: {n} numerical kernels compiled in {time.perf_counter() - t0:.0f} s (cached beside "
              "their sources, in __pycache__/)", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
