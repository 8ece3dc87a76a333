"""Command-line options made from parameter specs (:class:`~roller_twin.params.Param`): the
option's type, default and choices come from the parameter's one declaration, so a command
line never repeats them; negative numbers as option values (:func:`negative_values`); and the
value types of numeric options shared by several commands (:func:`number_list`,
:func:`target_ks`)."""
from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path
from typing import Iterable, NamedTuple, Sequence

from ..params import Param

__all__ = ["add_param_option", "add_time_range_options", "negative_values", "number_list", "TargetKs",
           "target_ks", "time_range_of"]

_NUM = r"-?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|-?inf|-?nan"


def _negative(token: str) -> bool:
    """A negative number (-5, -5e6, -.5, -inf) or a comma list of numbers starting with one."""
    if not token.startswith("-"):
        return False
    return all(re.fullmatch(_NUM, part, re.I) for part in token.split(","))


def negative_values(argv: Sequence[str]) -> list[str]:
    """``--opt -5e6`` -> ``--opt=-5e6`` (and ``--origin -33.9,151.2``): argparse takes a token
    starting with '-' for an option unless it is a plain ``-5`` or ``-5.0`` (no exponent, no
    list), so the value of a numeric long option written after a space would be refused. Only
    a long option without '=' directly followed by a negative number (or a comma list of
    numbers starting with one) is joined; nothing after ``--`` is touched."""
    out: list[str] = []
    for token in argv:
        prev = out[-1] if out else ""
        if ("--" not in out and prev.startswith("--") and len(prev) > 2 and "=" not in prev
                and _negative(token)):
            out[-1] = f"{prev}={token}"
        else:
            out.append(token)
    return out


def number_list(count: int | tuple[int, int], *, name: str, integer: bool = False):
    """An argparse type: ``count`` comma-separated numbers (or between count[0] and count[1]),
    finite; a tuple (a missing optional item: None)."""
    lo, hi = (count, count) if isinstance(count, int) else count

    def parse(text: str):
        parts = [p.strip() for p in text.split(",")]
        try:
            values = [float(p) for p in parts]
        except ValueError:
            values = None
        if (values is None or not lo <= len(values) <= hi or not all(math.isfinite(v) for v in values)
                or (integer and any(v != int(v) for v in values))):
            raise argparse.ArgumentTypeError(f"{text!r}: expected {name}")
        values = [int(v) for v in values] if integer else values
        return tuple(values) + (None,) * (hi - len(values))
    return parse


class TargetKs(NamedTuple):
    """A target ks (N/m) and where it came from (None: the command line)."""

    value: float
    source: Path | None = None


def target_ks(text: str) -> TargetKs:
    """An argparse type: a target ks in N/m, or a ``correlation.json`` of `roller-twin correlate`
    (its ``target_ks``; a directory: its correlation.json)."""
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is not None:
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"{text}: the target ks must be a number > 0 N/m")
        return TargetKs(value)
    path = Path(text)
    path = path / "correlation.json" if path.is_dir() else path
    try:
        doc = json.loads(path.read_text())
        value = doc["target_ks"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise argparse.ArgumentTypeError(
            f"{text}: neither a number (N/m) nor a readable correlation.json with target_ks "
            f"({exc.__class__.__name__}: {exc})") from None
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{path}: target_ks is {value!r} (run correlate with --target)")
    return TargetKs(float(value), path)


def add_param_option(group, specs: Iterable[Param], name: str, help: str | None = None, *,
                     required: bool = False, flag: str | None = None, metavar: str | None = None
                     ) -> None:
    """Add ``--name`` (or ``flag``; dest: the parameter name) for the parameter ``name`` of
    ``specs`` to ``group`` (a parser, argument group or mutually exclusive group). The help is
    the parameter's description with its unit and default, unless ``help`` (argparse
    %-format) says more for the command line. A required option has no default; '' ("as another option", "detect") is the
    default, never a choice, on the command line."""
    spec = next(s for s in specs if s.name == name)
    kw = {} if spec.type is str else {"type": spec.type}
    if spec.choices is not None:
        kw["choices"] = tuple(c for c in spec.choices if c != "")
    if required:
        kw["required"] = True
    else:
        kw["default"] = spec.default
    if help is None:   # argparse %-formats help: the generated text is escaped, ``help`` is not
        help = (spec.description + (f", {spec.unit}" if spec.unit else "")
                + ("" if required or spec.default == "" else f" (default: {spec.default})")
                ).replace("%", "%%")
    if metavar is not None:
        kw["metavar"] = metavar
    group.add_argument(flag or "--" + name.replace("_", "-"), dest=name, help=help, **kw)


def _bound(text: str) -> str:
    """argparse type of --start / --end: checked here (usage error), parsed by TimeRange."""
    import argparse

    from ..bag.timerange import parse_bound
    try:
        parse_bound(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def add_time_range_options(group, what: str = "samples") -> None:
    """``--start`` / ``--end`` (:mod:`roller_twin.bag.timerange`): seconds from the bag's start
    or ISO 8601 UTC; the one definition for every command that takes a time range."""
    group.add_argument("--start", type=_bound, metavar="TIME",
                       help=f"only {what} from TIME on: seconds from the bag's start (e.g. 60) or ISO 8601 "
                            "UTC (e.g. 2026-05-12T08:00:00Z)")
    group.add_argument("--end", type=_bound, metavar="TIME", help=f"only {what} before TIME (as --start)")


def time_range_of(args):
    """The TimeRange of the parsed --start / --end (None when neither was given)."""
    from ..bag.timerange import TimeRange
    rng = TimeRange.parse(getattr(args, "start", None), getattr(args, "end", None))
    return rng if rng.active else None
