"""Calendar time: ISO 8601 UTC text <-> integer nanoseconds since the UNIX epoch (the one place
this conversion is written; no float seconds, which lose sub-microsecond precision at 1.7e9 s).

Accepted: ``2026-05-12``, ``2026-05-12T07:30``, ``2026-05-12T07:30:00``, ``...:00.25`` (up to
9 fraction digits), a space instead of ``T``, and a zone ``Z`` or ``+HH:MM`` / ``-HHMM`` (the
time is converted to UTC); without a zone the time is taken as UTC.
"""
from __future__ import annotations

import calendar
import re
from datetime import datetime, timezone

__all__ = ["parse_utc", "format_utc", "NS"]

NS = 1_000_000_000

_ISO = re.compile(r"(\d{4}-\d{2}-\d{2})(?:[T ](\d{2}):(\d{2})(?::(\d{2})(?:[.,](\d{1,9}))?)?)?"
                  r"\s*(Z|[+-]\d{2}:?\d{2})?", re.IGNORECASE)


def parse_utc(text: str) -> int:
    """ns since 1970-01-01T00:00:00Z of an ISO 8601 date and time; ValueError in words."""
    m = _ISO.fullmatch(str(text).strip())
    example = "e.g. 2026-05-12T07:30:00Z"
    if m is None:
        raise ValueError(f"{text!r} is not an ISO 8601 date and time ({example})")
    date, hh, mm, ss, frac, zone = m.groups()
    try:
        dt = datetime.fromisoformat(f"{date}T{hh or '00'}:{mm or '00'}:{ss or '00'}")
    except ValueError as exc:
        raise ValueError(f"{text!r} is not a valid date and time ({exc})") from None
    offset = 0
    if zone and zone.upper() != "Z":
        digits = zone[1:].replace(":", "")
        offset = (1 if zone[0] == "+" else -1) * (int(digits[:2]) * 3600 + int(digits[2:]) * 60)
    seconds = calendar.timegm(dt.timetuple()) - offset
    return seconds * NS + int((frac or "").ljust(9, "0") or 0)


def format_utc(ns: int, digits: int = 3) -> str:
    """ISO 8601 UTC text of ``ns`` since the epoch with ``digits`` (0-9) fraction digits,
    truncated (``2026-01-01T00:00:00.050Z``)."""
    sec, rest = divmod(int(ns), NS)
    text = datetime.fromtimestamp(sec, tz=timezone.utc).strftime("%Y-%m-%dT%H:%M:%S")
    if digits > 0:
        text += "." + f"{rest:09d}"[:digits]
    return text + "Z"
