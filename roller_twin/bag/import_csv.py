"""DAQ CSV export -> RollerVibration bag (no rclpy).

Columns (named on the command line, units too): time; drum acceleration; frame acceleration
(optional); the eccentric angle *or* a once-per-revolution pulse; optionally the excitation
frequency. Conversions to the message convention (SI, positive up, gravity excluded, theta in
[0, 2 pi) with the eccentric lowest at pi/2):

- time: ``time_unit`` s/ms/us/ns; ``start_time`` (s since the epoch) is added, so relative
  DAQ times become absolute stamps.
- accelerations: ``acc_unit`` m/s^2, g (9.80665 m/s^2) or mm/s^2; ``drum_sign``/``frame_sign``
  +1 if the sensor axis points up; with ``gravity='included'`` (DC-coupled/MEMS sensors at
  rest read 1 g) g is subtracted after the sign (REP 145 convention), ``'excluded'`` (AC-coupled
  piezo sensors) leaves the values as they are.
- angle: ``angle_unit`` rad/deg; theta = wrap(angle_sign * angle + angle_offset).
- pulse: a rising edge through ``pulse_threshold`` (default: half-way between the column's
  first-chunk min and max) marks theta = ``pulse_angle`` (default pi/2: pulse when the
  eccentric is lowest); theta rises linearly by 2 pi between consecutive pulses. Edge times
  are interpolated between samples and smoothed by a line through 5 consecutive pulses
  (a square pulse is otherwise only known to +-half a sample). Samples before the first and
  after the last pulse have no angle and are dropped (reported).
- frequency: ``frequency_col`` in Hz or rpm, else from the angle: 1 / pulse period, or the
  angle's advance over one revolution around each sample.

The file is streamed in chunks (memory stays flat). Rows whose values do not parse become NaN
(the estimator flags them); time steps off the sample grid start new blocks and missing
samples advance ``first_index`` (see :func:`roller_twin.bag.adapters.split_blocks`).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .adapters import TWO_PI, block_starts, split_blocks, wrap_angle
from .csv_config import ACC_UNITS as _ACC, ANGLE_UNITS as _ANGLE, FREQ_UNITS as _FREQ, TIME_UNITS as _TIME
from .csv_config import CSV_IMPORT_PARAMS, G0, CsvImportConfig
from ..output import BAG_FILES, prepare_output
from .writer import BagWriter

__all__ = ["CSV_IMPORT_PARAMS", "CsvImportConfig", "import_csv", "ImportReport"]


@dataclass
class ImportReport:
    """What an import did. ``problems``: one line per kind of damage found in the file (bad
    cells, rows without a time); a report with problems is "damaged but processed" (exit 3)."""

    rows: int = 0
    samples: int = 0
    messages: int = 0
    dropped: int = 0
    bad_values: int = 0
    sample_rate: float = 0.0
    revolutions: int = 0
    notes: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    bad_rows: int = 0
    no_time: int = 0
    first_bad: str = ""
    delimiter: str = ","
    decimal: str = "."

    def summary(self) -> str:
        return (f"{self.rows} rows -> {self.samples} samples at {self.sample_rate:g} Hz in {self.messages} "
                f"messages" + (f"; {self.dropped - self.no_time} rows without an angle dropped (before the "
                               "first or after the last pulse)" if self.dropped > self.no_time else ""))

    def finish(self) -> None:
        """Fill :attr:`problems` from the counts."""
        if self.bad_values:
            self.problems.append(
                f"{self.bad_values} cell(s) in {self.bad_rows} row(s) unreadable or out of range (first: "
                f"{self.first_bad}); those samples are NaN (flagged by the estimator), every other sample is kept")
        if self.no_time:
            self.problems.append(f"{self.no_time} row(s) without a readable time dropped")

    @property
    def exit_code(self) -> int:
        return 3 if self.problems else 0


_NUMBER_COMMA = None


def _detect_format(path: Path, head: str, cfg: CsvImportConfig) -> tuple[str, str]:
    """(delimiter, decimal mark): the options if given, else from the header row (the
    candidate that splits it most) and the first data rows (``1,5`` numbers with ``;``)."""
    import re
    lines = [ln for ln in head.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    delim = cfg.delimiter
    if not delim:
        header = lines[0] if lines else ""
        counts = {d: header.count(d) for d in (",", ";", "\t")}
        best = max(counts, key=counts.get)
        if counts[best] == 0:
            try:
                best = csv.Sniffer().sniff(head, delimiters=",;\t ").delimiter
            except csv.Error:
                best = ","
        delim = best
    dec = cfg.decimal
    if not dec:
        comma_number = re.compile(r"^\s*[-+]?\d+,\d+(?:[eE][-+]?\d+)?\s*$")
        cells = [c for ln in lines[1:20] for c in ln.split(delim)]
        dec = "," if delim != "," and any(comma_number.match(c) for c in cells) else "."
    if dec == delim:
        raise ValueError(f"{path}: the delimiter and the decimal mark are both {delim!r}; give --delimiter")
    return delim, dec


def _rows(path: Path, cfg: CsvImportConfig, chunk: int, rep: ImportReport):
    """Yield dicts column -> float array, ``chunk`` rows at a time. A cell that does not
    parse, or overflows a float, is NaN and counted in ``rep`` (with the first one's place)."""
    try:
        f = open(path, newline="", encoding="utf-8-sig")   # a UTF-8 BOM is not part of the header
    except OSError as exc:
        raise OSError(f"cannot read {path}: {exc.strerror}") from None
    line = 0
    try:
        with f:
            head = f.read(65536)
            f.seek(0)
            delim, dec = _detect_format(path, head, cfg)
            rep.delimiter, rep.decimal = delim, dec
            reader = csv.reader(f, delimiter=delim)
            header = None
            for row in reader:
                if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#"):
                    header = [h.strip() for h in row]
                    break
            if header is None:
                raise ValueError(f"{path}: empty CSV (no header row)")
            wanted = list(dict.fromkeys(c for c in (cfg.time_col, cfg.drum_col, cfg.frame_col, cfg.angle_col,
                                                    cfg.pulse_col, cfg.frequency_col) if c))
            missing = [c for c in wanted if c not in header]
            if missing:
                shown = ", ".join(header[:12]) + (", ..." if len(header) > 12 else "")
                raise ValueError(f"{path}: no column {', '.join(map(repr, missing))} (columns: {shown}; "
                                 f"read with delimiter {delim!r})")
            idx = {c: header.index(c) for c in wanted}
            buf = {c: [] for c in wanted}
            for row in reader:
                line = reader.line_num
                if not row or row[0].lstrip().startswith("#") or not any(c.strip() for c in row):
                    continue
                row_bad = False
                for c, i in idx.items():
                    try:
                        text = row[i]
                        v = float(text.replace(",", ".") if dec == "," else text)
                    except (ValueError, IndexError):
                        v = math.nan
                    else:
                        if math.isfinite(v):
                            buf[c].append(v)
                            continue
                        v = math.nan   # 'nan', 'inf', '1e999' (overflow): no value
                    buf[c].append(v)
                    rep.bad_values += 1
                    if not row_bad:
                        rep.bad_rows += 1
                        row_bad = True
                    if not rep.first_bad:
                        cell = row[i] if i < len(row) else "(missing)"
                        rep.first_bad = f"line {line}, column {c!r}: {cell[:20]!r}"
                if len(buf[cfg.time_col]) >= chunk:
                    yield {c: np.asarray(v, dtype=float) for c, v in buf.items()}
                    buf = {c: [] for c in wanted}
            if buf[cfg.time_col]:
                yield {c: np.asarray(v, dtype=float) for c, v in buf.items()}
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} after line {line}); "
                         "convert the file to UTF-8") from None
    except csv.Error as exc:
        raise ValueError(f"{path}: line {line + 1}: {exc}") from None


def import_csv(csv_path, out_path, config: CsvImportConfig, overwrite: bool = False,
               chunk_rows: int = 50_000) -> ImportReport:
    """Convert a DAQ CSV into a rosbag2 MCAP bag of RollerVibration messages.

    The bag is written through :mod:`roller_twin.output` (never the CSV itself or a directory
    holding it; not replacing ``out_path`` without ``overwrite``; renamed into place only when
    complete). Times must increase row by row (else ValueError naming the row): unsorted or
    duplicate rows are not guessed at. A bad cell costs its sample only (NaN, counted)."""
    cfg = config
    csv_path = Path(csv_path)
    rep = ImportReport()
    out = prepare_output(out_path, inputs=[csv_path], overwrite=overwrite, kind="dir", label="-o",
                         replace_only=BAG_FILES)
    try:
        _import(csv_path, out, cfg, rep, chunk_rows)
        out.commit()
    except BaseException:
        out.discard()
        raise
    rep.finish()
    return rep


def _check_times(t: np.ndarray, prev: int | None, first_row: int, cfg: CsvImportConfig,
                 path: Path) -> None:
    """Times must increase strictly (ValueError naming the first row where they do not)."""
    full = t if prev is None else np.concatenate([[prev], t])
    d = np.diff(full)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        k = int(bad[0])
        unit = _TIME[cfg.time_unit]
        what = "repeats" if d[k] == 0 else "goes backwards"
        n_bad = int(bad.size)
        row = first_row + k + (1 if prev is not None else 2)   # 1-based data row of the offending time
        raise ValueError(f"{path}: {cfg.time_col} {what} at data row {row} "
                         f"({(full[k + 1]) / unit:.9g} {cfg.time_unit} after {full[k] / unit:.9g}); "
                         f"{n_bad} such row(s) in this part of the file: sort it by time and remove duplicate rows")


class _BlockWriter:
    """Samples -> RollerVibration messages in the output bag (``emit`` of :func:`_process`):
    every complete block is written as soon as it is known (block cuts depend on the data
    only); the last, possibly partial, block waits until more samples come or ``final``.
    The bag is created with the first block; ``fs`` is None until the rate is known."""

    def __init__(self, out, csv_path: Path, cfg: CsvImportConfig, state: dict, rep: ImportReport):
        self.out, self.csv_path, self.cfg, self.state, self.rep = out, csv_path, cfg, state, rep
        self.fs = cfg.sample_rate or None
        self.writer: BagWriter | None = None
        self.hold: list = []   # samples not yet written

    def __call__(self, t, drum, frame, theta, freq, final=False) -> None:
        """Queue samples; write every complete block."""
        cfg, state = self.cfg, self.state
        if t is not None and len(t):
            self.hold.append((t, drum, frame, theta, freq))
        if not self.hold:
            return
        hold = self.hold
        cols = [np.concatenate([h[i] for h in hold]) if hold[0][i] is not None else None for i in range(5)]
        t_all = cols[0]
        starts, _, _ = block_starts(t_all, self.fs, state["prev_t"], cfg.samples_per_message)
        release = t_all.size if final else starts[-1]
        if release == 0:
            self.hold = [tuple(cols)]
            return
        if self.writer is None:
            self.writer = BagWriter(self.out.tmp, file_name=f"{self.out.target.name}_0.mcap",
                                    custom_data={"imported_from": self.csv_path.name},
                                    metadata=_import_metadata(self.csv_path, cfg, self.fs))
        part = [None if c is None else c[:release] for c in cols]
        blocks, state["next_index"] = split_blocks(*part, self.fs, cfg.eccentric_moment, state["next_index"],
                                                   state["prev_t"], cfg.samples_per_message, cfg.frame_id)
        for b in blocks:
            self.writer.write_record(cfg.topic, b)
        self.rep.messages += len(blocks)
        self.rep.samples += release
        state["prev_t"] = int(t_all[release - 1])
        rest = [None if c is None else c[release:] for c in cols]
        self.hold = [tuple(rest)] if rest[0].size else []

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def _import_metadata(csv_path: Path, cfg: CsvImportConfig, fs: float | None):
    """The ``roller_twin`` record of an imported bag: the import's settings as the sensor chain
    (section ``import_csv``; ``sample_rate`` the one used) and the CSV file as the input."""
    from .metadata import BagMetadata, input_yaml, parameters_yaml
    from ..params import record_values
    values = {**record_values(cfg), "sample_rate": float(fs or cfg.sample_rate)}
    return BagMetadata(parameters=parameters_yaml({"import_csv": values}), made_by="roller-twin import-csv",
                       input=input_yaml(csv_path, csv_path.stat().st_size, None, None))


def _si_samples(cols: dict, cfg: CsvImportConfig, t_start: int, state: dict, rep: ImportReport,
                csv_path: Path) -> dict:
    """One chunk of CSV columns -> samples in SI units: t (int ns since the epoch, rows without a
    usable time dropped, times checked to increase), drum/frame acceleration (m/s^2, sign
    applied, gravity removed), angle (rad) or the raw pulse, frequency (rad/s) if given."""
    kt, ka = _TIME[cfg.time_unit], _ACC[cfg.acc_unit]
    g = G0 if cfg.gravity == "included" else 0.0
    kaf = _ACC[cfg.frame_acc_unit or cfg.acc_unit]
    gf = G0 if (cfg.frame_gravity or cfg.gravity) == "included" else 0.0
    row0 = rep.rows
    rep.rows += len(cols[cfg.time_col])
    with np.errstate(over="ignore", invalid="ignore"):
        t = np.round(cols[cfg.time_col] * kt)   # ns relative to start_time (exact in float64)
        finite_t = np.isfinite(t) & (np.abs(t) < 9e18 - abs(t_start))
        if not finite_t.all():
            rep.no_time += int((~finite_t).sum())
            rep.dropped += int((~finite_t).sum())
            cols = {c: v[finite_t] for c, v in cols.items()}
            t = t[finite_t]
        t = t.astype(np.int64) + t_start
        _check_times(t, state["last_time"], row0, cfg, csv_path)
        if t.size:
            state["last_time"] = int(t[-1])
        new = dict(t=t, drum=_finite(cfg.drum_sign * cols[cfg.drum_col] * ka - g, rep))
        new["frame"] = (_finite(cfg.frame_sign * cols[cfg.frame_col] * kaf - gf, rep)
                        if cfg.frame_col else None)
        if cfg.angle_col:
            new["angle"] = _finite(cols[cfg.angle_col] * _ANGLE[cfg.angle_unit], rep)
        else:
            new["pulse"] = cols[cfg.pulse_col]
        if cfg.frequency_col:
            new["freq"] = _finite(cols[cfg.frequency_col] * _FREQ[cfg.frequency_unit], rep)
    return new


def _median_rate(t: np.ndarray) -> float | None:
    """Sample rate (Hz) from the median time step, once there are at least 8 steps."""
    d = np.diff(t)
    d = d[d > 0]
    return 1e9 / float(np.median(d)) if d.size >= 8 else None


def _import(csv_path: Path, out, cfg: CsvImportConfig, rep: ImportReport, chunk_rows: int) -> None:
    t_start = int(round(cfg.start_time * 1e6)) * 1000   # ns, integer (us resolution)
    pend: dict[str, np.ndarray] | None = None     # samples waiting for lookahead
    state = dict(next_index=0, prev_t=None, unwrap=None, last_pulse=None, row0=0, last_time=None)
    emit = _BlockWriter(out, csv_path, cfg, state, rep)
    try:
        for cols in _rows(csv_path, cfg, chunk_rows, rep):
            new = _si_samples(cols, cfg, t_start, state, rep, csv_path)
            pend = new if pend is None else {k: (None if v is None else np.concatenate([pend[k], v]))
                                              for k, v in new.items()}
            if emit.fs is None:
                emit.fs = _median_rate(pend["t"])
                if emit.fs is None:
                    continue
                rep.sample_rate = emit.fs
            pend = _process(pend, cfg, emit.fs, state, emit, rep, final=False)
        if pend is not None and emit.fs is None:
            raise ValueError(f"{csv_path}: too few rows ({rep.rows}) to determine the sample rate; give "
                             "--sample-rate")
        if pend is not None:
            _process(pend, cfg, emit.fs, state, emit, rep, final=True)
        emit(None, None, None, None, None, final=True)
        if emit.writer is None:
            raise ValueError(f"{csv_path}: no usable samples"
                             + (" (no once-per-revolution pulse found)" if cfg.pulse_col else ""))
    finally:
        emit.close()
    rep.sample_rate = emit.fs or 0.0


def _finite(x: np.ndarray, rep: ImportReport) -> np.ndarray:
    """Values that overflow in the unit conversion (finite cell, e.g. 1e308 g) become NaN, counted."""
    over = np.isinf(x)
    if over.any():
        x = x.copy()
        x[over] = np.nan
        rep.bad_values += int(over.sum())
        rep.bad_rows += int(over.sum())
        if not rep.first_bad:
            rep.first_bad = "a value that overflows when converted to SI units"
    return x


def _cut(p: dict, a: int, b: int | None = None) -> dict:
    return {k: (None if v is None else v[a:b]) for k, v in p.items()}


def _process(p, cfg: CsvImportConfig, fs: float, state, emit, rep: ImportReport, final: bool):
    """Emit the samples of ``p`` whose angle and frequency are determined; return the rest."""
    if p["t"].size == 0:
        return p
    if cfg.angle_col:
        return _process_angle(p, cfg, fs, state, emit, final)
    return _process_pulse(p, cfg, fs, state, emit, rep, final)


def _process_angle(p, cfg: CsvImportConfig, fs: float, state, emit, final: bool):
    """Angle input: unwrap it; the frequency (unless a column gives it) is the angle advance
    over half a revolution each side, so the last revolution waits for what follows."""
    n = p["t"].size
    frame = p["frame"]
    ang = cfg.angle_sign * p["angle"] + cfg.angle_offset
    prev = state["unwrap"]                 # (unwrapped, raw) of the last emitted finite angle
    un, filled = _unwrap(ang, prev)
    h = max(1, _samples_per_rev(un, fs) // 2)   # half a revolution each side for the frequency
    use = n if final else n - min(n, 2 * h)
    if use <= 0:
        return p
    if cfg.frequency_col:
        freq = p["freq"][:use]
    else:
        hist = state.get("hist")
        ext = filled if hist is None else np.concatenate([hist, filled])
        off = 0 if hist is None else hist.size
        i = np.arange(use) + off
        lo, hi = np.maximum(i - h, 0), np.minimum(i + h, ext.size - 1)
        freq = np.abs(ext[hi] - ext[lo]) / (TWO_PI * (hi - lo) / fs)
        state["hist"] = ext[max(0, off + use - h):off + use]
    theta = wrap_angle(un[:use])
    theta[~np.isfinite(un[:use])] = np.nan
    emit(p["t"][:use], p["drum"][:use], None if frame is None else frame[:use], theta, freq)
    fin = np.flatnonzero(np.isfinite(un[:use]))
    if fin.size:
        state["unwrap"] = (float(un[fin[-1]]), float(ang[fin[-1]]))
    return _cut(p, use)


def _pulse_threshold(x: np.ndarray, cfg: CsvImportConfig, state) -> float | None:
    """The pulse threshold: given, or halfway between the first chunk's extremes (None while
    the pulse shows nothing to go by)."""
    if "thr" not in state:
        if not np.isfinite(x).any():
            return None
        lo, hi = np.nanmin(x), np.nanmax(x)
        if cfg.pulse_threshold:
            state["thr"] = cfg.pulse_threshold
        elif hi > lo:
            state["thr"] = 0.5 * (lo + hi)
        else:
            return None
    return state["thr"]


def _crossing(x: np.ndarray, t: np.ndarray, thr: float, e: int) -> float:
    """Time (ns) at which the pulse crosses ``thr`` between samples e-1 and e (interpolated)."""
    x0, x1 = x[e - 1], x[e]
    frac = (thr - x0) / (x1 - x0) if x1 != x0 and np.isfinite(x0) and np.isfinite(x1) else 1.0
    return float(t[e - 1]) + float(frac) * float(t[e] - t[e - 1])


def _process_pulse(p, cfg: CsvImportConfig, fs: float, state, emit, rep: ImportReport, final: bool):
    """Pulse input: theta is known between two rising edges (crossing times interpolated,
    smoothed over _SMOOTH marks each side, so the last revolutions wait for what follows)."""
    x = p["pulse"]
    thr = _pulse_threshold(x, cfg, state)
    if thr is None:
        return _drop_stale(p, fs, rep, final)
    above = x > thr
    edges = np.flatnonzero(above[1:] & ~above[:-1]) + 1
    t = p["t"]
    if state.get("edge_t") is None:          # waiting for the first pulse
        if edges.size == 0:
            return _drop_stale(p, fs, rep, final)
        e0 = int(edges[0])
        rep.dropped += e0
        state["edge_t"] = _crossing(x, t, thr, e0)
        state["hist_marks"] = []
        p, x, t = _cut(p, e0), x[e0:], t[e0:]
        edges = edges[1:] - e0
    hist = state["hist_marks"]
    raw = [state["edge_t"]] + [_crossing(x, t, thr, int(e)) for e in edges]   # raw[0]: the edge at p[0]
    n_rev = len(raw) - 1 if final else len(raw) - 1 - _SMOOTH     # need _SMOOTH marks after the end
    if n_rev <= 0:
        if final:
            rep.dropped += t.size
            return _cut(p, t.size)
        if t.size > 4 * fs:                    # no usable pulses for 4 s: excitation off; restart
            state["edge_t"] = None
            return _drop_stale(p, fs, rep, final)
        return p
    marks = _smooth_marks(np.asarray(hist + raw))[len(hist):]
    bounds = [0] + [int(e) for e in edges]
    last = bounds[n_rev]
    theta = np.empty(last)
    freq = np.empty(last)
    for k in range(n_rev):
        a, b = bounds[k], bounds[k + 1]
        period = marks[k + 1] - marks[k]
        theta[a:b] = cfg.pulse_angle + TWO_PI * (t[a:b] - marks[k]) / period
        freq[a:b] = 1e9 / period
        rep.revolutions += 1
    frame = p["frame"]   # (p may have been cut at the first pulse above)
    emit(t[:last], p["drum"][:last], None if frame is None else frame[:last], wrap_angle(theta), freq)
    state["edge_t"] = raw[n_rev]
    state["hist_marks"] = (hist + raw)[max(0, len(hist) + n_rev - _SMOOTH):len(hist) + n_rev]
    rest = _cut(p, last)
    if final:
        rep.dropped += rest["t"].size
        return _cut(rest, rest["t"].size)
    return rest


def _unwrap(ang: np.ndarray, prev: tuple[float, float] | None) -> tuple[np.ndarray, np.ndarray]:
    """(unwrapped angle with NaN where ``ang`` is NaN, the same with those filled in by linear
    interpolation): an unreadable cell costs its own sample only, the angle after it continues
    from the last finite one (2 pi steps between finite neighbours)."""
    n = ang.size
    fin = np.flatnonzero(np.isfinite(ang))
    un = np.full(n, np.nan)
    if fin.size == 0:
        return un, (np.full(n, prev[0]) if prev is not None else un.copy())
    a = ang[fin]
    if prev is None:
        inc = np.diff(a)
        start = a[0]
        steps = np.concatenate([[0.0], np.cumsum(inc - TWO_PI * np.round(inc / TWO_PI))])
    else:
        inc = np.diff(np.concatenate([[prev[1]], a]))
        start = prev[0]
        steps = np.cumsum(inc - TWO_PI * np.round(inc / TWO_PI))
    un[fin] = start + steps
    if fin.size == n:
        return un, un
    filled = np.interp(np.arange(n), fin, un[fin])
    return un, filled


_SMOOTH = 2   # pulse times are smoothed by a line through 2 * _SMOOTH + 1 consecutive pulses


def _smooth_marks(raw: np.ndarray) -> np.ndarray:
    """Pulse times (ns) smoothed by a least-squares line through the +-_SMOOTH neighbours
    (fewer at the ends): removes most of the +-half-sample quantisation of the edges while
    following speed changes over a few revolutions."""
    n = raw.size
    out = raw.astype(float).copy()
    if n < 3:
        return out
    base = raw[0]
    r = raw - base
    for i in range(n):
        lo, hi = max(0, i - _SMOOTH), min(n, i + _SMOOTH + 1)
        k = np.arange(lo, hi)
        slope, icpt = np.polyfit(k - i, r[lo:hi], 1)
        out[i] = base + icpt
    return out


def _drop_stale(p: dict, fs: float, rep: ImportReport, final: bool) -> dict:
    """Rows with no pulse yet: keep at most 2 s of them (dropping older ones), none at the end."""
    n = p["t"].size
    keep = 0 if final else min(n, int(2 * fs))
    rep.dropped += n - keep
    return _cut(p, n - keep)


def _samples_per_rev(un: np.ndarray, fs: float) -> int:
    """Samples per eccentric revolution from the unwrapped angle (bounded to 5..200 Hz)."""
    fin = np.isfinite(un)
    if fin.sum() < 2:
        return int(fs / 5)
    u = un[fin]
    rate = abs(u[-1] - u[0]) / max(fin.sum() - 1, 1) * fs / TWO_PI   # Hz
    rate = min(max(rate, 5.0), 200.0)
    return max(2, int(round(fs / rate)))
