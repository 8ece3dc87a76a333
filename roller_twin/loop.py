"""The closed loop in one Python process, without ROS: the public names of
:mod:`roller_twin.closed_loop` in one import (README "Batch")::

    from roller_twin.loop import BagSink, Collector, LoopConfig, run_loop

The code lives in :mod:`roller_twin.closed_loop` (:mod:`~roller_twin.closed_loop.loop` has the
loop's semantics); this module only names it.
"""
from .closed_loop.config import NODES, LoopConfig, node_sections, twin_sections
from .closed_loop.loop import ClosedLoop, LoopResult, run_loop
from .closed_loop.sinks import BagSink, ClockTick, Collector, Serialized

__all__ = ["LoopConfig", "ClosedLoop", "LoopResult", "run_loop", "Collector", "BagSink", "ClockTick",
           "Serialized", "node_sections", "twin_sections", "NODES"]
