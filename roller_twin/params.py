"""Parameter specifications, validation and ROS 2 parameter-file loading.

One mechanism serves the pure core and the nodes: each concern declares its parameters once,
as the fields of a frozen config dataclass made with :func:`param` (default, description, unit,
bounds; the dotted parameter name when it differs from the field name). :func:`record_params`
derives the :class:`Param` specs from them (which the nodes turn into ROS parameter
descriptors and the tests compare with config/*.yaml), :func:`record_from_params` builds the
record from a flat parameter dict and :func:`validate_record` checks a record built directly.
A few option sets without a record declare :class:`Param` tuples directly. :func:`validate` checks a mapping
of values against it (unknown keys, wrong types, NaN, out-of-range, bad choices) and reports
*every* problem in one :class:`ParamError`; :func:`load_param_file` reads a ROS 2 parameter
file (``node: {ros__parameters: {...}}``, nested keys flattened with dots, as ROS 2 does).
The nodes use the same specs to declare their ROS parameters with descriptors and ranges.
No rclpy import here.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import yaml

__all__ = ["Param", "ParamError", "validate", "flatten", "load_param_file", "read_param_file", "yaml_load",
           "node_section", "param", "record_params", "record_from_params", "record_values",
           "validate_record"]


class _RosYamlLoader(yaml.SafeLoader):
    """SafeLoader that reads numbers the way ROS 2's parameter-file parser does.

    PyYAML follows YAML 1.1, where ``58e6`` or ``3.4e6`` (no sign in the exponent) are strings;
    rcl_yaml_param_parser reads them as doubles. Parameter files are written for ROS, so here
    they are floats too.
    """


_RosYamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def yaml_load(text: str):
    """Parse YAML text as ROS 2 parameter files are parsed (see :class:`_RosYamlLoader`)."""
    return yaml.load(text, Loader=_RosYamlLoader)


class ParamError(ValueError):
    """A parameter set failed validation; the message lists every problem found."""

    def __init__(self, problems: Sequence[str], source: str = ""):
        self.problems = list(problems)
        where = f" in {source}" if source else ""
        if len(self.problems) == 1:
            super().__init__(f"invalid parameter{where}: {self.problems[0]}")
        else:
            super().__init__(f"invalid parameters{where}:\n  - " + "\n  - ".join(self.problems))


@dataclass(frozen=True)
class Param:
    """Specification of one parameter.

    ``min``/``max`` are inclusive bounds unless ``min_exclusive``/``max_exclusive``.
    ``type`` is inferred from ``default`` (float, int, bool, str, or a list of float/str).
    """

    name: str
    default: Any
    description: str
    unit: str = ""
    min: float | None = None
    max: float | None = None
    min_exclusive: bool = False
    max_exclusive: bool = False
    choices: tuple | None = None
    #: further check of a value of the right type: None if fine, else what is wrong (words)
    validator: Callable[[Any], str | None] | None = field(default=None, compare=False)

    @property
    def type(self) -> type:
        return type(self.default)

    def bounds_text(self) -> str:
        parts = []
        if self.min is not None:
            parts.append(f"{'>' if self.min_exclusive else '>='} {self.min:g}")
        if self.max is not None:
            parts.append(f"{'<' if self.max_exclusive else '<='} {self.max:g}")
        if self.choices is not None:
            parts.append("one of " + ", ".join(map(str, self.choices)))
        return " and ".join(parts)

    def check(self, value: Any) -> tuple[Any, str | None]:
        """Return (coerced value, problem or None)."""
        unit = f" {self.unit}" if self.unit else ""
        t = self.type
        if t is bool:
            if not isinstance(value, bool):
                return value, f"{self.name} = {value!r}: must be true or false"
            return value, None
        if t in (int, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return value, f"{self.name} = {value!r}: must be a number{unit}"
            if t is int and isinstance(value, float):
                if not value.is_integer():
                    return value, f"{self.name} = {value!r}: must be a whole number"
                value = int(value)
            value = t(value)
            if isinstance(value, float) and not math.isfinite(value):
                return value, f"{self.name} = {value!r}: must be finite"
            if self.min is not None and (value < self.min or (self.min_exclusive and value == self.min)):
                return value, f"{self.name} = {value:g}{unit}: must be {self.bounds_text()}"
            if self.max is not None and (value > self.max or (self.max_exclusive and value == self.max)):
                return value, f"{self.name} = {value:g}{unit}: must be {self.bounds_text()}"
        elif t is str:
            if not isinstance(value, str):
                return value, f"{self.name} = {value!r}: must be a string"
        elif t in (list, tuple):
            if not isinstance(value, (list, tuple)):
                return value, f"{self.name} = {value!r}: must be a list"
            value = list(value)
            if self.default and isinstance(self.default[0], (int, float)):
                try:
                    value = [float(v) for v in value]
                except (TypeError, ValueError):
                    return value, f"{self.name} = {value!r}: must be a list of numbers"
                if not all(math.isfinite(v) for v in value):
                    return value, f"{self.name}: list entries must be finite"
                for v in value:
                    if self.min is not None and v < self.min:
                        return value, f"{self.name}: entry {v:g} must be {self.bounds_text()}"
                    if self.max is not None and v > self.max:
                        return value, f"{self.name}: entry {v:g} must be {self.bounds_text()}"
        if self.choices is not None and value not in self.choices:
            return value, f"{self.name} = {value!r}: must be {self.bounds_text()}"
        if self.validator is not None:
            problem = self.validator(value)
            if problem:
                return value, f"{self.name} = {value!r}: {problem}"
        return value, None


def param(default: Any, description: str, unit: str = "", *, name: str | None = None,
          to_record: Callable[[Any], Any] | None = None, **bounds) -> Any:
    """A dataclass field that declares one parameter: its default (in parameter-file units),
    description, unit and bounds (the keywords of :class:`Param`: min, max, min_exclusive,
    max_exclusive, choices). ``name``: the dotted parameter name when it is not the field
    name; ``to_record``: conversion from the file's unit to the record's (e.g. math.radians),
    applied to the default as well."""
    spec = Param(name or "", default, description, unit, **bounds)
    _, problem = replace(spec, name=name or "default").check(default)
    if problem:   # a declaration error, caught at import
        raise ValueError(f"parameter default out of its own bounds: {problem}")
    value = to_record(default) if to_record is not None else default
    meta = {"param": spec, "to_record": to_record}
    if isinstance(value, list):
        return field(default_factory=lambda: list(value), metadata=meta)
    return field(default=value, metadata=meta)


def _declared(cls) -> list[tuple[Any, Param]]:
    """(dataclass field, its Param spec named) for every field of cls made with :func:`param`."""
    out = []
    for f in fields(cls):
        spec = f.metadata.get("param")
        if spec is not None:
            out.append((f, spec if spec.name else replace(spec, name=f.name)))
    return out


def record_params(cls, prefix: str = "") -> tuple[Param, ...]:
    """The Param specs a config dataclass declares with :func:`param`, in field order, their
    names preceded by ``prefix``."""
    return tuple(replace(spec, name=prefix + spec.name) if prefix else spec
                 for _, spec in _declared(cls))


def record_from_params(cls, values: Mapping[str, Any] | None = None, source: str = "",
                       allow_unknown: bool = False, prefix: str = "", **extra):
    """Validate a flat dotted-name dict (names preceded by ``prefix``) against the record's
    specs — every problem reported at once, :class:`ParamError` — and build the record
    (``to_record`` conversions applied); ``extra``: values of fields that are not parameters."""
    v = validate(record_params(cls, prefix), dict(values or {}), source=source,
                 allow_unknown=allow_unknown)
    kwargs = dict(extra)
    for f, spec in _declared(cls):
        conv = f.metadata["to_record"]
        value = v[prefix + spec.name]
        kwargs[f.name] = conv(value) if conv is not None else value
    return cls(**kwargs)


def record_values(record) -> dict[str, Any]:
    """A record's parameter values as a flat dotted-name dict. Fields with a ``to_record``
    conversion are left out (their file value is not kept)."""
    return {spec.name: getattr(record, f.name) for f, spec in _declared(type(record))
            if f.metadata["to_record"] is None}


def validate_record(record, source: str = "") -> None:
    """Check a record's field values against their specs (for a record built directly rather
    than from a parameter dict); raises :class:`ParamError` naming every bad value. Fields
    with a ``to_record`` conversion are checked by their own record's rules, not here."""
    specs = [spec for f, spec in _declared(type(record)) if f.metadata["to_record"] is None]
    validate(specs, record_values(record), source=source or type(record).__name__)


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten nested mappings into dotted names, as ROS 2 does with parameter files."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def validate(specs: Iterable[Param], values: Mapping[str, Any], source: str = "",
             allow_unknown: bool = False) -> dict[str, Any]:
    """Check ``values`` against ``specs``; return the complete set (defaults filled in).

    Raises :class:`ParamError` naming every bad value and every unknown key.
    """
    by_name = {p.name: p for p in specs}
    out = {name: p.default for name, p in by_name.items()}
    problems = []
    for name, value in values.items():
        spec = by_name.get(name)
        if spec is None:
            if not allow_unknown:
                close = [n for n in by_name if n.split(".")[-1] == name.split(".")[-1]]
                hint = f" (did you mean {close[0]}?)" if close else ""
                problems.append(f"unknown parameter {name!r}{hint}")
            continue
        coerced, problem = spec.check(value)
        if problem:
            problems.append(problem)
        else:
            out[name] = coerced
    if problems:
        raise ParamError(problems, source)
    return out


def read_param_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """Read a ROS 2 parameter file: ``{node_name: {flat parameter dict}}``.

    Node names may be plain (``simulator``), namespaced (``/roller/simulator``) or ``/**``.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParamError([f"cannot read parameter file: {exc.strerror}"], str(path)) from None
    try:
        tree = yaml_load(text) or {}
    except yaml.YAMLError as exc:
        raise ParamError([f"not valid YAML: {exc}"], str(path)) from None
    if not isinstance(tree, Mapping):
        raise ParamError(["top level must map node names to {ros__parameters: ...}"], str(path))
    nodes: dict[str, dict[str, Any]] = {}
    problems = []
    for node, body in tree.items():
        if not isinstance(body, Mapping) or "ros__parameters" not in body:
            problems.append(f"node {node!r}: expected a 'ros__parameters' mapping")
            continue
        params = body["ros__parameters"] or {}
        if not isinstance(params, Mapping):
            problems.append(f"node {node!r}: 'ros__parameters' must be a mapping")
            continue
        nodes[str(node)] = flatten(params)
    if problems:
        raise ParamError(problems, str(path))
    return nodes


def node_section(path: str | Path, node_name: str, required: bool = False) -> dict[str, Any]:
    """The raw (unvalidated) flat parameters of ``node_name`` in a ROS 2 parameter file.

    Sections ``/**`` and ``node_name`` (with or without a leading namespace) are merged in
    that order. With ``required``, a file without a matching section is an error.
    """
    nodes = read_param_file(path)
    merged: dict[str, Any] = {}
    found = False
    for key in ("/**", "**"):
        if key in nodes:
            merged.update(nodes[key])
            found = True
    for key, params in nodes.items():
        if key.split("/")[-1] == node_name:
            merged.update(params)
            found = True
    if required and not found:
        raise ParamError([f"no section for node {node_name!r} (sections: {', '.join(nodes) or 'none'})"],
                         str(path))
    return merged


def load_param_file(path: str | Path, node_name: str, specs: Iterable[Param],
                    required: bool = False) -> dict[str, Any]:
    """Load and validate the parameters of ``node_name`` from a ROS 2 parameter file (see
    :func:`node_section`); returns the complete set, defaults filled in."""
    return validate(specs, node_section(path, node_name, required), source=str(path))
