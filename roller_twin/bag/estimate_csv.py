"""Estimates as CSV: one row per estimate (:data:`CSV_COLUMNS`: ``stamp_ns``, ``time_s``, every
:class:`~roller_twin.streams.StiffnessEstimate` field, ``status_text``, ``frame_id``).

:class:`EstimateCsv` is the one CSV writer of estimates (``replay --csv``, the demo's
estimates.csv): the text ``csv.writer`` writes for :func:`estimate_row` of each estimate, with
the same bytes, ~4x cheaper (floats as ``repr``: they read back exactly).
"""
from __future__ import annotations

import csv
import operator
import re

from ..streams import StiffnessEstimate, status_text

__all__ = ["CSV_COLUMNS", "estimate_row", "EstimateCsv"]

CSV_COLUMNS = ["stamp_ns", "time_s"] + StiffnessEstimate.field_names() + ["status_text", "frame_id"]


def estimate_row(e: StiffnessEstimate) -> list:
    """One CSV row (CSV_COLUMNS) of an estimate."""
    sec, nsec = divmod(int(e.stamp_ns), 1_000_000_000)
    row = [e.stamp_ns, f"{sec}.{nsec:09d}"]
    for name in StiffnessEstimate.field_names():
        v = getattr(e, name)
        row.append(int(v) if isinstance(v, bool) else v)
    return row + [status_text(e.status), e.frame_id]


_row_values = operator.attrgetter("stamp_ns", *StiffnessEstimate.field_names(), "status", "frame_id")
_STATUS_TEXTS: dict = {}
_SPECIAL = re.compile(r'[,"\r\n]')


class EstimateCsv:
    """The one CSV writer of estimates (CSV_COLUMNS rows): the text ``csv.writer(file)``
    (excel dialect, QUOTE_MINIMAL, \\r\\n) writes for :func:`estimate_row` of each estimate
    (tested), ~4x cheaper. An estimate of plain values (``int`` stamp, ``float``/``int``/
    ``bool`` fields, ``str`` texts needing no quotes) is one ``%`` format (floats as ``repr``:
    they read back exactly); any other goes through ``csv.writer`` itself."""

    _SPEC = {float: "%r", int: "%d", bool: "%d", str: "%s"}
    _METHOD_AT = 1 + StiffnessEstimate.field_names().index("method")
    _REASON_AT = 1 + StiffnessEstimate.field_names().index("reason")

    def __init__(self, file):
        self.file = file
        self.writer = csv.writer(file)
        self._formats: dict[tuple, str | None] = {}
        self.writer.writerow(CSV_COLUMNS)

    def _format(self, kinds: tuple) -> str | None:
        text_at = (self._METHOD_AT, self._REASON_AT, len(kinds) - 1)
        if (kinds[0] is not int or any(k not in self._SPEC for k in kinds)
                or any(kinds[i] is not str for i in text_at) or kinds[-2] is not int):
            return None
        middle = ",".join(self._SPEC[k] for k in kinds[1:-2])
        return f"%d,%d.%09d,{middle},%s,%s\r\n"

    def write(self, estimates) -> None:
        lines = []
        formats = self._formats
        special = _SPECIAL.search
        texts = _STATUS_TEXTS
        mi, ri = self._METHOD_AT, self._REASON_AT
        for e in estimates:
            v = _row_values(e)
            kinds = tuple(map(type, v))
            fmt = formats.get(kinds, False)
            if fmt is False:
                fmt = self._format(kinds)
                if len(formats) < 256:
                    formats[kinds] = fmt
            if fmt is None or special(v[mi]) or special(v[-1]) or (v[ri] and special(v[ri])):
                if lines:
                    self.file.write("".join(lines))
                    lines = []
                self.writer.writerow(estimate_row(e))
                continue
            status = v[-2]
            text = texts.get(status)
            if text is None:
                text = status_text(status)
                if len(texts) < 4096:
                    texts[status] = text
            lines.append(fmt % ((v[0],) + divmod(v[0], 1_000_000_000) + v[1:-2] + (text, v[-1])))
        if lines:
            self.file.write("".join(lines))
