"""The configuration inside a bag: the MCAP metadata record ``roller_twin``.

Every bag the project writes (:class:`~.writer.BagWriter`) carries one, a map of text values:

- ``version``: the roller_twin package version that wrote the bag;
- ``parameters``: a ROS 2 parameter file (YAML, ``node: {ros__parameters: {...}}``) of every
  node's parameters in effect for the data: the simulator's (scenario, machine constants,
  soil, sensor chain, site, ``clock_start``), the estimator's (with its machine constants and
  calibration settings), the controller's; for measured input the adapter's or the CSV import's
  (``imu_adapter``, ``import_csv``: axes, signs, units, eccentric moment). Empty when unknown;
- for the outputs of ``replay`` / ``replay-many`` (and the future ``calibrate``):
  ``estimator_parameters`` (a parameter file with the one ``estimator`` section that made the
  estimates) and ``input`` (YAML: ``path``, ``size`` in bytes, ``first_stamp`` / ``last_stamp``
  of the input bag as ISO 8601 UTC and ns, the time range replayed when one was given);
- ``made_by``: the program that wrote it (``roller-twin replay``, ``twin``, ...).

Read it with :func:`read_bag_metadata` (the summary's metadata index of an MCAP, else a scan
of its records; a bag without one gives None). :func:`nodes_from_yaml` turns the parameter
text back into ``{node: {flat dotted values}}`` (as :func:`roller_twin.params.read_param_file`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from .. import __version__
from ..params import flatten, yaml_load
from ..utc import format_utc

__all__ = ["RECORD_NAME", "BagMetadata", "parameters_yaml", "nodes_from_yaml", "input_yaml",
           "estimator_values", "read_bag_metadata"]

RECORD_NAME = "roller_twin"


def _nest(flat: Mapping[str, Any]) -> dict:
    """Dotted names -> nested mappings (the inverse of :func:`roller_twin.params.flatten`)."""
    out: dict = {}
    for name in sorted(flat):
        node = out
        *path, leaf = name.split(".")
        for part in path:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ValueError(f"parameter {name!r} clashes with a parameter named by its prefix")
        value = flat[name]
        node[leaf] = list(value) if isinstance(value, tuple) else value
    return out


def parameters_yaml(nodes: Mapping[str, Mapping[str, Any] | None]) -> str:
    """A ROS 2 parameter file's text of ``{node: {flat dotted values}}`` (None sections left out)."""
    doc = {name: {"ros__parameters": _nest(values)} for name, values in nodes.items() if values is not None}
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=False, width=100) if doc else ""


def nodes_from_yaml(text: str) -> dict[str, dict[str, Any]]:
    """``{node: {flat dotted values}}`` of parameter-file text ({} for empty text; ValueError
    for text that is not a parameter file)."""
    if not text or not text.strip():
        return {}
    tree = yaml_load(text)
    if not isinstance(tree, Mapping):
        raise ValueError("the recorded parameters are not a ROS 2 parameter file")
    out = {}
    for node, body in tree.items():
        if not isinstance(body, Mapping) or not isinstance(body.get("ros__parameters", {}), Mapping):
            raise ValueError(f"the recorded parameters of {node!r} are not a ros__parameters mapping")
        out[str(node)] = flatten(body.get("ros__parameters") or {})
    return out


def estimator_values(estimator) -> dict[str, Any] | None:
    """The flat parameter values (estimator keys and ``machine.*``) of a SoilStiffnessEstimator
    (or of a wrapper holding one as ``.estimator``); None for anything else."""
    from ..params import record_values
    est = getattr(estimator, "estimator", estimator)
    config, machine = getattr(est, "config", None), getattr(est, "machine", None)
    if config is None or machine is None or not hasattr(config, "to_params"):
        return None
    return {**config.to_params(), **{f"machine.{k}": v for k, v in record_values(machine).items()}}


def input_yaml(path, size: int, first_ns: int | None, last_ns: int | None,
               time_range: tuple[int | None, int | None] | None = None) -> str:
    """The ``input`` text: path (absolute), size (bytes), first / last stamp (ISO 8601 UTC and
    ns), and the range used when one was given."""
    doc: dict[str, Any] = {"path": str(Path(path).absolute()), "size": int(size)}
    for key, ns in (("first_stamp", first_ns), ("last_stamp", last_ns)):
        doc[key] = format_utc(ns, 9) if ns is not None else None
        doc[key + "_ns"] = int(ns) if ns is not None else None
    if time_range is not None:
        lo, hi = time_range
        doc["range"] = {"start": format_utc(lo, 9) if lo is not None else None,
                        "end": format_utc(hi, 9) if hi is not None else None}
    return yaml.safe_dump(doc, sort_keys=False)


@dataclass
class BagMetadata:
    """The ``roller_twin`` record of a bag (all values text, as stored)."""

    version: str = __version__
    parameters: str = ""
    estimator_parameters: str = ""
    input: str = ""
    made_by: str = ""
    other: dict[str, str] = field(default_factory=dict)

    _KEYS = ("version", "parameters", "estimator_parameters", "input", "made_by")

    def record(self) -> dict[str, str]:
        """The MCAP metadata map (empty optional values left out; version and parameters always)."""
        out = {"version": self.version, "parameters": self.parameters}
        for key in ("estimator_parameters", "input", "made_by"):
            if getattr(self, key):
                out[key] = getattr(self, key)
        return {**out, **self.other}

    @classmethod
    def from_record(cls, data: Mapping[str, str]) -> "BagMetadata":
        known = {k: str(data.get(k, "")) for k in cls._KEYS}
        return cls(**known, other={k: str(v) for k, v in data.items() if k not in cls._KEYS})

    def nodes(self) -> dict[str, dict[str, Any]]:
        """The recorded parameters by node (see :func:`nodes_from_yaml`)."""
        return nodes_from_yaml(self.parameters)

    def estimator(self) -> dict[str, Any] | None:
        """The estimator's flat values the bag was made with: ``estimator_parameters`` (replay
        outputs), else the ``estimator`` section of ``parameters``; None when neither exists."""
        for text in (self.estimator_parameters, self.parameters):
            for name, values in nodes_from_yaml(text).items():
                if name.split("/")[-1] == "estimator":
                    return values
        return None

    def input_info(self) -> dict[str, Any]:
        try:
            doc = yaml.safe_load(self.input) if self.input else {}
        except yaml.YAMLError:
            return {}
        return doc if isinstance(doc, dict) else {}


def read_bag_metadata(path_or_reader) -> BagMetadata | None:
    """The ``roller_twin`` record of a bag (a path or an open BagReader; the last record if a
    file holds several); None without one (or for sqlite3 storage)."""
    from .reader import BagReader
    reader = path_or_reader if isinstance(path_or_reader, BagReader) else BagReader(path_or_reader)
    data = reader.metadata_record(RECORD_NAME)
    return BagMetadata.from_record(data) if data is not None else None
