"""Tables with fixed columns, written as Parquet (pyarrow) and CSV (no rclpy import).

Column types are declared (``float``, ``int``, ``str``, ``bool``); a missing or non-finite
float is NaN (``nan`` in the CSV), a missing int is written as null / empty. Floats go to the CSV
as ``repr`` (they read back exactly)."""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

__all__ = ["write_table", "read_table"]

_ARROW = {"float": "float64", "int": "int64", "str": "string", "bool": "bool_"}   # pyarrow type factories


def _value(kind: str, v: Any):
    if v is None:
        return math.nan if kind == "float" else None
    if kind == "float":
        try:
            return float(v)
        except (TypeError, ValueError):
            return math.nan
    if kind == "int":
        return int(v)
    if kind == "bool":
        return bool(v)
    return str(v)


def write_table(rows: Sequence[Mapping[str, Any]], columns: Sequence[tuple[str, str]], parquet: str | Path,
                csv_path: str | Path | None = None) -> None:
    """Write ``rows`` (dicts) with exactly ``columns`` [(name, kind)] to ``parquet`` (and CSV)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = [c for c, _ in columns]
    data = {c: [_value(k, r.get(c)) for r in rows] for c, k in columns}
    schema = pa.schema([(c, getattr(pa, _ARROW[k])()) for c, k in columns])
    table = pa.Table.from_pydict(data, schema=schema)
    pq.write_table(table, str(parquet))
    if csv_path is not None:
        with open(csv_path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(names)
            for i in range(len(rows)):
                w.writerow(["" if data[c][i] is None else repr(data[c][i]) if isinstance(data[c][i], float)
                            else int(data[c][i]) if isinstance(data[c][i], bool) else data[c][i] for c in names])


def read_table(path: str | Path) -> list[dict]:
    """Rows of a Parquet file as dicts (for tests and notebooks)."""
    import pyarrow.parquet as pq
    return pq.read_table(str(path)).to_pylist()
