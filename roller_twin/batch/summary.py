"""``summary.md`` and ``summary.png`` of a study: the metrics grouped by each varied parameter
(no rclpy import). A grid parameter groups by its values; a sampled one in four equal bins
over its range."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["write_summary", "groups"]

_BINS = 4


def _fmt(x: float, spec: str = ".2f") -> str:
    from ..report.metrics import pct
    return pct(x, spec)


def _ok(rows):
    return [r for r in rows if r["status"] == "ok"]


def groups(spec, rows: list[dict], key: str) -> list[tuple[str, list[dict]]]:
    """(label, rows) per value of a grid key, per bin of a sampled key."""
    if key in spec.grid:
        out = []
        for v in dict.fromkeys(r[key] for r in rows):
            out.append((str(v), [r for r in rows if r[key] == v]))
        return out
    lo, hi = spec.uniform[key]
    edges = np.linspace(lo, hi, _BINS + 1) if hi > lo else np.array([lo, hi])
    out = []
    for i in range(len(edges) - 1):
        last = i == len(edges) - 2
        sel = [r for r in rows if edges[i] <= r[key] < edges[i + 1] or (last and r[key] == edges[i + 1])]
        out.append((f"{edges[i]:.4g} – {edges[i + 1]:.4g}", sel))
    return out


def _mean(rows, col):
    v = np.array([r[col] for r in rows], dtype=float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if len(v) else math.nan


def _extreme(rows, col, fn):
    v = np.array([r[col] for r in rows], dtype=float)
    v = v[np.isfinite(v)]
    return float(fn(v)) if len(v) else math.nan


def _table(spec, rows, key) -> list[str]:
    lines = [f"| {key} | runs | failed | ks MAPE % (mean) | ks worst % (max) | ks bias % (mean) | valid % (mean) | "
             "cycles with contact loss % (mean) | frequency Hz (min – max) | m0e0 kg·m (min – max) |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---|---|"]
    for label, sel in groups(spec, rows, key):
        ok = _ok(sel)
        lines.append(
            f"| {label} | {len(sel)} | {len(sel) - len(ok)} | {_fmt(_mean(ok, 'ks_mape_pct'))} | "
            f"{_fmt(_extreme(ok, 'ks_worst_pct', np.max))} | {_fmt(_mean(ok, 'ks_bias_pct'), '+.2f')} | "
            f"{_fmt(100 * _mean(ok, 'valid_fraction'), '.1f')} | {_fmt(_mean(ok, 'contact_loss_cycles_pct'), '.1f')} | "
            f"{_fmt(_extreme(ok, 'frequency_min_hz', np.min))} – {_fmt(_extreme(ok, 'frequency_max_hz', np.max))} | "
            f"{_fmt(_extreme(ok, 'eccentric_moment_min', np.min), '.3f')} – "
            f"{_fmt(_extreme(ok, 'eccentric_moment_max', np.max), '.3f')} |")
    return lines


def _plot(path: Path, spec, rows) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = spec.varied
    metrics = (("ks_mape_pct", "ks MAPE %"), ("contact_loss_cycles_pct", "cycles with contact loss %"))
    fig, axes = plt.subplots(len(keys), len(metrics), figsize=(11, 3.2 * len(keys)), squeeze=False)
    ok = _ok(rows)
    for i, key in enumerate(keys):
        for j, (col, label) in enumerate(metrics):
            ax = axes[i][j]
            if key in spec.grid:
                labels = [g for g, _ in groups(spec, rows, key)]
                for x, (g, sel) in enumerate(groups(spec, ok, key)):
                    y = np.array([r[col] for r in sel], dtype=float)
                    ax.plot(np.full(len(y), x) + np.linspace(-0.15, 0.15, len(y)) if len(y) > 1 else [x] * len(y),
                            y, "o", color="tab:blue", alpha=0.6, ms=4)
                    if np.isfinite(y).any():
                        ax.plot([x - 0.3, x + 0.3], [np.nanmean(y)] * 2, "-", color="tab:red", lw=2)
                ax.set_xticks(range(len(labels)), labels, rotation=20 if len(labels) > 3 else 0, fontsize=8)
            else:
                ax.plot([r[key] for r in ok], [r[col] for r in ok], "o", color="tab:blue", alpha=0.6, ms=4)
            # percentages >= 0: the axis from 0 (not zoomed onto the spread), at least 0 - 1 %
            # (a column of zeros otherwise sits mid-axis on -0.04 ... 0.04 %), said in words
            values = np.array([r[col] for r in ok], dtype=float)
            values = values[np.isfinite(values)]
            top = float(values.max()) if values.size else 0.0
            upper = min(max(1.15 * top, 1.0), 100.0 if col == "contact_loss_cycles_pct" else np.inf)
            ax.set_ylim(-0.03 * upper, upper)   # a little below 0: points at 0 are whole
            if values.size and top == 0.0:
                ax.text(0.5, 0.5, "0 in every run", transform=ax.transAxes, ha="center", fontsize=9, color="0.4")
            ax.set_xlabel(key, fontsize=8)
            ax.set_ylabel(label, fontsize=8)
            ax.grid(alpha=0.3)
    fig.suptitle(f"study {spec.path.name}: {len(rows)} runs ({len(rows) - len(ok)} failed); "
                 "points = runs, bars = means", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_summary(out_dir: Path, spec, rows: list[dict]) -> tuple[Path, Path]:
    """Write ``summary.md`` and ``summary.png`` into ``out_dir``."""
    ok = _ok(rows)
    sim = sum(r.get("sim_s") or 0.0 for r in ok)
    wall = sum(r.get("wall_s") or 0.0 for r in ok if math.isfinite(r.get("wall_s") or math.nan))
    lines = [f"# Study `{spec.path.name}`", "",
             f"{len(rows)} runs ({len(rows) - len(ok)} failed); scenario `{spec.scenario or 'from the parameter file'}`"
             f", parameters `{spec.params or 'config/demo.yaml'}`"
             + (f", {spec.duration:g} s per run" if spec.duration else "") + ".",
             f"Simulated {sim:.1f} s in {wall:.1f} s of task time"
             + (f" ({sim / wall:.1f}x real time per worker)." if wall > 0 else "."), "",
             "ks errors are of the published ks against the twin's truth over each analysed interval "
             "(valid estimates); contact loss: share of analysed cycles with any loss of contact; "
             "frequency: applied; m0e0: commanded.", ""]
    for key in spec.varied:
        lines += [f"## By `{key}`", ""] + _table(spec, rows, key) + [""]
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        lines += ["## Failed runs", "", "| run | reason |", "|---:|---|"]
        lines += [f"| {r['run']} | {r['reason'].replace('|', '/')} |" for r in bad] + [""]
    bare = [r for r in ok if r["reason"]]
    if bare:
        lines += ["## Runs without ks metrics", "", "| run | reason |", "|---:|---|"]
        lines += [f"| {r['run']} | {r['reason'].replace('|', '/')} |" for r in bare] + [""]
    lines += ["Files: `runs.parquet` / `runs.csv` (one row per run), `summary.png`.", ""]
    md = out_dir / "summary.md"
    md.write_text("\n".join(lines))
    png = out_dir / "summary.png"
    _plot(png, spec, rows)
    return md, png
