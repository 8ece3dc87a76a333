"""Excitation control: strategies (fixed, resonance tracking, decoupling guard), a safety
supervisor over the estimate stream and the actuator envelope. Pure numpy/python, no rclpy.

Entry point: ``ExcitationController(config).update(now, estimate) -> ExcitationCommand``.
"""
from .config import CONTROLLER_PARAMS, STRATEGIES, ControllerConfig
from .controller import ExcitationController
from .envelope import Envelope
from .strategies import DecouplingGuard, FixedStrategy, ResonanceTracking, make_strategy
from .supervisor import FALLBACK, HOLD, NORMAL, SafetySupervisor

__all__ = ["CONTROLLER_PARAMS", "STRATEGIES", "ControllerConfig", "ExcitationController", "Envelope",
           "FixedStrategy", "ResonanceTracking", "DecouplingGuard", "make_strategy", "SafetySupervisor",
           "NORMAL", "HOLD", "FALLBACK"]
