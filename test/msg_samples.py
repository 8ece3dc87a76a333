"""Deterministic, non-default sample values for every field of the roller_twin messages.

Used by the round-trip tests (rclpy and bags) so that every field is really compared.
Values are generated from the .msg definitions (field name -> type), not hand-listed.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

MSG_DIR = Path(__file__).resolve().parents[1] / "msg_defs" / "msg"
MSG_NAMES = sorted(p.stem for p in MSG_DIR.glob("*.msg"))

_FIELD = re.compile(r"^\s*([A-Za-z0-9_/]+)(\[\])?\s+([a-z][a-z0-9_]*)\s*(#.*)?$")


def msg_text(name: str) -> str:
    return (MSG_DIR / f"{name}.msg").read_text()


def fields_of(name: str) -> list[tuple[str, str, bool]]:
    """(type, field name, is_array) of each field, constants excluded."""
    out = []
    for line in msg_text(name).splitlines():
        m = _FIELD.match(line)
        if m and "=" not in line.split("#")[0]:
            out.append((m.group(1), m.group(3), bool(m.group(2))))
    return out


def sample_values(name: str, seed: int = 1) -> dict:
    """Field -> value (Python scalars / numpy arrays); header as (sec, nanosec, frame_id)."""
    rng = np.random.default_rng(seed)
    vals = {}
    for i, (typ, field, is_array) in enumerate(fields_of(name)):
        if typ == "std_msgs/Header":
            vals[field] = (1_700_000_000 + i, 123_456_789, f"frame_{i}")
        elif is_array:
            n = 5 + i % 3
            if typ == "bool":
                vals[field] = rng.random(n) > 0.5
            else:
                vals[field] = rng.normal(size=n) * 10 ** (i % 7)
        elif typ == "float64":
            vals[field] = float(rng.normal() * 10 ** (i % 7))
        elif typ in ("uint64", "uint32"):
            vals[field] = int(rng.integers(1, 2**31)) * (3 if typ == "uint64" else 1)
        elif typ == "bool":
            vals[field] = True
        elif typ == "string":
            vals[field] = f"text {field} µ"
        else:
            raise AssertionError(f"{name}.{field}: no sample for type {typ}")
    return vals
