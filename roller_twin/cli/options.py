"""Command-line options made from parameter specs (:class:`~roller_twin.params.Param`): the
option's type, default and choices come from the parameter's one declaration, so a command
line never repeats them."""
from __future__ import annotations

from typing import Iterable

from ..params import Param

__all__ = ["add_param_option", "add_time_range_options", "time_range_of"]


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
