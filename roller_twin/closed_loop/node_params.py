"""Parameter sets of the estimator and controller nodes, and how a node's values split into
its core's settings and the node's own (no rclpy import: shared by the nodes, the twin and the
in-process loop, :mod:`.loop`; the topics: :mod:`roller_twin.topics`).

- :data:`ESTIMATOR_NODE_PARAMS`: the estimator's ``ESTIMATOR_PARAMS``, the machine constants as
  ``machine.*`` and the node's ``diagnostics_period`` / ``input_depth``;
- :data:`CONTROLLER_NODE_PARAMS`: ``CONTROLLER_PARAMS`` and ``diagnostics_period``;
- :data:`TWIN_NAMES`: every parameter name of the three nodes of the one-process ``twin``;
"""
from __future__ import annotations

from dataclasses import replace
from typing import Any, Mapping

from ..control import CONTROLLER_PARAMS
from ..estimation.config import ESTIMATOR_PARAMS, MACHINE_PREFIX
from ..model.machine import MACHINE_PARAMS
from ..params import Param
from .scenario import DIAGNOSTICS_PERIOD, SCENARIO_PARAM, SENSOR_RELIABILITY, SIMULATOR_PARAMS

__all__ = ["ESTIMATOR_NODE_PARAMS", "CONTROLLER_NODE_PARAMS", "ESTIMATOR_NODE_ONLY", "CONTROLLER_NODE_ONLY",
           "TWIN_NAMES", "NODE_PARAMS", "estimator_core", "controller_core"]

_ESTIMATOR_ONLY = (
    DIAGNOSTICS_PERIOD,
    Param("input_depth", 2000, "QoS history depth of the vibration subscription (messages)", "",
          min=1, max=1000000),
    SENSOR_RELIABILITY,
)
_CONTROLLER_ONLY = (
    DIAGNOSTICS_PERIOD,
)
ESTIMATOR_NODE_ONLY = tuple(p.name for p in _ESTIMATOR_ONLY)
CONTROLLER_NODE_ONLY = tuple(p.name for p in _CONTROLLER_ONLY)

ESTIMATOR_NODE_PARAMS: tuple[Param, ...] = (ESTIMATOR_PARAMS + tuple(replace(p, name=MACHINE_PREFIX + p.name)
                                                                     for p in MACHINE_PARAMS) + _ESTIMATOR_ONLY)
CONTROLLER_NODE_PARAMS: tuple[Param, ...] = CONTROLLER_PARAMS + _CONTROLLER_ONLY

#: node name -> its full parameter set (the simulator's includes ``scenario``)
NODE_PARAMS: dict[str, tuple[Param, ...]] = {
    "simulator": (SCENARIO_PARAM,) + SIMULATOR_PARAMS,
    "estimator": ESTIMATOR_NODE_PARAMS,
    "controller": CONTROLLER_NODE_PARAMS,
}

TWIN_NAMES: tuple[str, ...] = tuple(sorted({p.name for specs in NODE_PARAMS.values() for p in specs}))


def estimator_core(values: Mapping[str, Any]) -> dict[str, Any]:
    """The SoilStiffnessEstimator settings among an estimator node's values."""
    return {k: v for k, v in values.items() if k not in ESTIMATOR_NODE_ONLY}


def controller_core(values: Mapping[str, Any]) -> dict[str, Any]:
    """The ExcitationController settings among a controller node's values."""
    return {k: v for k, v in values.items() if k not in CONTROLLER_NODE_ONLY}
