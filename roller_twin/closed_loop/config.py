"""The parameters of a closed-loop run: the three nodes' sections of a twin parameter file, a
run's values as ``roller-twin demo`` assembles them, and :class:`LoopConfig`, the validated
values of one run (no rclpy import; the ROS twin's nodes read the same files and validate with
the same specs, :mod:`.scenario` and :mod:`.node_params`).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from ..control import ControllerConfig
from ..params import ParamError, read_param_file, validate
from .node_params import CONTROLLER_NODE_PARAMS, ESTIMATOR_NODE_PARAMS, controller_core
from .scenario import SIMULATOR_PARAMS, config_dir, load_scenario

__all__ = ["NODES", "node_sections", "twin_sections", "LoopConfig"]

NODES = ("simulator", "estimator", "controller")


def node_sections(params_file: str | Path) -> dict[str, dict]:
    """The simulator / estimator / controller sections of a twin parameter file (``/**``
    applies to all three); any other section is an error."""
    nodes = read_param_file(params_file)
    unknown = [n for n in nodes if n.split("/")[-1] not in NODES + ("**",)]
    if unknown:
        raise ParamError([f"sections must be simulator, estimator, controller (not {unknown[0]!r})"],
                         str(params_file))
    out: dict[str, dict] = {name: {} for name in NODES}
    for key, values in nodes.items():
        name = key.split("/")[-1]
        for target in (NODES if name == "**" else (name,)):
            out[target].update(values)
    return out


def twin_sections(params_file: str | Path | None = None, scenario: str | None = None, *,
                  overrides: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, dict]:
    """Raw per-node values of a twin run as ``roller-twin demo`` assembles them.

    Simulator: the scenario (``scenario``, else the file's ``simulator.scenario``, else
    ``dd138_sand_bed``), then the file's simulator section, then ``overrides['simulator']``;
    estimator and controller: the file's section, then the overrides. ``params_file`` None:
    ``config/demo.yaml``. One excitation: the controller's nominal frequency / eccentric moment
    is where the simulator's actuator starts (an override of either wins, the controller's
    first; overriding both keeps both), so there is no start-up ramp."""
    params_file = Path(params_file) if params_file else config_dir() / "demo.yaml"
    sections = node_sections(params_file)
    overrides = {k: dict(v) for k, v in (overrides or {}).items()}
    bad = [k for k in overrides if k not in NODES]
    if bad:
        raise ParamError([f"unknown node {bad[0]!r} (nodes: {', '.join(NODES)})"])
    file_sim = dict(sections["simulator"])
    scen = scenario or overrides.get("simulator", {}).get("scenario") or file_sim.get("scenario") or "dd138_sand_bed"
    file_sim.pop("scenario", None)
    sim = dict(load_scenario(scen))
    sim.update(file_sim)
    sim_over = {k: v for k, v in overrides.get("simulator", {}).items() if k != "scenario"}
    sim.update(sim_over)
    sim["scenario"] = str(scen)
    est = {**sections["estimator"], **overrides.get("estimator", {})}
    ctl_over = overrides.get("controller", {})
    ctl = {**sections["controller"], **ctl_over}
    for key in ("frequency", "eccentric_moment"):
        nominal, start = f"nominal.{key}", f"actuator.{key}"
        if nominal in ctl_over and start in sim_over:
            continue
        value = ctl_over.get(nominal, sim_over.get(start, ctl.get(nominal, sim.get(start))))
        if value is not None:
            ctl[nominal] = sim[start] = value
    return {"simulator": sim, "estimator": est, "controller": ctl}


@dataclass
class LoopConfig:
    """Validated parameter values of the three nodes (``controller`` None: open loop, the
    excitation stays where the simulator starts)."""

    simulator: dict
    estimator: dict
    controller: dict | None
    scenario: str = ""          # the simulator's scenario (its values are in ``simulator``)

    @classmethod
    def from_sections(cls, simulator: Mapping | None = None, estimator: Mapping | None = None,
                      controller: Mapping | None = None, *, with_controller: bool = True) -> "LoopConfig":
        """As the nodes read their parameters: the simulator's ``scenario`` values first, then
        the given ones; every value validated (one ParamError per node naming each problem)."""
        sim = dict(simulator or {})
        scen = sim.pop("scenario", "") or ""
        base = dict(load_scenario(scen)) if scen else {}
        base.update(sim)
        problems: list[str] = []
        values = {}
        for name, specs, given in (("simulator", SIMULATOR_PARAMS, base),
                                   ("estimator", ESTIMATOR_NODE_PARAMS, estimator),
                                   ("controller", CONTROLLER_NODE_PARAMS, controller if with_controller else None)):
            if name == "controller" and not with_controller:
                values[name] = None
                continue
            try:
                values[name] = validate(specs, dict(given or {}), source=f"node {name}")
            except ParamError as exc:
                problems += [f"{name}: {p}" for p in exc.problems]
        if problems:
            raise ParamError(problems)
        if values["controller"] is not None:
            ControllerConfig.from_params(controller_core(values["controller"]))   # cross-checks
        if not values["simulator"]["duration"] > 0 and not values["simulator"].get("site.enabled", False):
            raise ParamError(["simulator: duration = 0: the loop needs a duration > 0 s (or a site's pass plan)"])
        return cls(values["simulator"], values["estimator"], values["controller"], str(scen))

    @classmethod
    def from_files(cls, params_file: str | Path | None = None, scenario: str | None = None, *,
                   duration: float | None = None, overrides: Mapping[str, Mapping[str, Any]] | None = None
                   ) -> "LoopConfig":
        """:func:`twin_sections` (as ``roller-twin demo``), optionally with another duration."""
        overrides = {k: dict(v) for k, v in (overrides or {}).items()}
        if duration is not None:
            overrides.setdefault("simulator", {})["duration"] = float(duration)
        s = twin_sections(params_file, scenario, overrides=overrides)
        return cls.from_sections(s["simulator"], s["estimator"], s["controller"])

    @property
    def duration(self) -> float:
        """Simulated seconds per run (the ``duration``; 0 with a site: its pass plan decides)."""
        return float(self.simulator["duration"])

    def parameters_yaml(self) -> str:
        """Every node's parameters of the run as a ROS 2 parameter file (the simulator's with its
        ``scenario``): what a bag of the run records (:mod:`roller_twin.bag.metadata`)."""
        from ..bag.metadata import parameters_yaml
        return parameters_yaml({"simulator": {"scenario": self.scenario, **self.simulator},
                                "estimator": self.estimator, "controller": self.controller})

