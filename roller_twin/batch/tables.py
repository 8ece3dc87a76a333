"""Tables with fixed columns, written as Parquet (pyarrow) and CSV (no rclpy import).

Column types are declared (``float``, ``int``, ``str``, ``bool``); a missing or non-finite
float is NaN (``nan`` in the CSV), a missing int is written as null / empty. Floats go to the CSV
as ``repr`` (they read back exactly)."""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

__all__ = ["write_table", "read_table", "arrow_table", "write_parquet", "merge_parquet"]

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


def _schema(columns: Sequence[tuple[str, str]]):
    import pyarrow as pa
    return pa.schema([(c, getattr(pa, _ARROW[k])()) for c, k in columns])


def arrow_table(data: Mapping[str, Sequence], columns: Sequence[tuple[str, str]]):
    """A pyarrow Table with exactly ``columns`` [(name, kind)] from column lists ``data``
    (name -> values, all of one length), the values coerced as :func:`write_table` does."""
    import pyarrow as pa
    return pa.Table.from_pydict({c: [_value(k, v) for v in data[c]] for c, k in columns}, schema=_schema(columns))


def write_parquet(data: Mapping[str, Sequence], columns: Sequence[tuple[str, str]], parquet: str | Path) -> int:
    """Write column lists ``data`` (see :func:`arrow_table`) to ``parquet``; returns the rows."""
    import pyarrow.parquet as pq
    table = arrow_table(data, columns)
    pq.write_table(table, str(parquet))
    return table.num_rows


def merge_parquet(parts: Iterable[str | Path | None], columns: Sequence[tuple[str, str]], parquet: str | Path) -> int:
    """Concatenate Parquet files of exactly ``columns`` (in the order given; None or a file
    that does not exist is skipped) into ``parquet``, one part in memory at a time (each part
    becomes row groups of the result). Returns the rows written."""
    import pyarrow.parquet as pq

    schema = _schema(columns)
    rows = 0
    with pq.ParquetWriter(str(parquet), schema) as writer:
        for part in parts:
            if part is None or not Path(part).is_file():
                continue
            table = pq.read_table(str(part), schema=schema)
            writer.write_table(table)
            rows += table.num_rows
    return rows


def write_table(rows: Sequence[Mapping[str, Any]], columns: Sequence[tuple[str, str]], parquet: str | Path,
                csv_path: str | Path | None = None) -> None:
    """Write ``rows`` (dicts) with exactly ``columns`` [(name, kind)] to ``parquet`` (and CSV)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = [c for c, _ in columns]
    data = {c: [_value(k, r.get(c)) for r in rows] for c, k in columns}
    table = pa.Table.from_pydict(data, schema=_schema(columns))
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
