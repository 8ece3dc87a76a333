"""IC map pictures: ``passes.png`` (pass count per cell) and ``ks.png`` (ks of the last pass,
MN/m), in the map's local east/north frame, with a colour bar, a scale bar and a north arrow
(matplotlib, Agg backend). Each function returns PNG bytes (written by
:func:`.export.write_outputs`).

Both maps leave cells without a pass white (the legend says "not passed"); ``ks.png`` shows a
cell that was passed but has no valid ks (every estimate of its last pass invalid, e.g. in
loss of contact) in grey (:data:`NO_KS_COLOUR`, "passed, no valid ks" in the legend)."""
from __future__ import annotations

import io
import math

import numpy as np

from .map import CellMap

__all__ = ["passes_png", "ks_png", "raster", "NO_KS_COLOUR", "correlation_png"]

NO_KS_COLOUR = "#bbbbbb"


def raster(m: CellMap, values: np.ndarray):
    """(grid values [north, east] with NaN where no cell, extent (w, e, s, n) in m)."""
    c = m.config.cell
    if m.n_cells == 0:
        return np.full((1, 1), np.nan), (0.0, c, 0.0, c)
    i0, j0 = int(m.i.min()), int(m.j.min())
    grid = np.full((int(m.j.max()) - j0 + 1, int(m.i.max()) - i0 + 1), np.nan)
    grid[m.j - j0, m.i - i0] = values
    return grid, (i0 * c, (m.i.max() + 1) * c, j0 * c, (m.j.max() + 1) * c)


def _nice(length: float) -> float:
    """A 1-2-5 length close to ``length``."""
    if length <= 0:
        return 1.0
    p = 10 ** math.floor(math.log10(length))
    for f in (1, 2, 5, 10):
        if f * p >= length * 0.8:
            return f * p
    return 10 * p


def _decorate(ax, extent, title: str, m: CellMap, outline=None, no_ks: bool = False) -> None:
    from matplotlib.patches import Patch
    if outline is not None:
        pts = np.asarray(outline, float)
        ax.plot(np.append(pts[:, 0], pts[0, 0]), np.append(pts[:, 1], pts[0, 1]), color="red",
                lw=1.2, ls="--", label="lift")
    handles = [Patch(facecolor="white", edgecolor="0.5", label="not passed")]
    if no_ks:
        handles.append(Patch(facecolor=NO_KS_COLOUR, edgecolor="0.5", label="passed, no valid ks"))
    lines, _ = ax.get_legend_handles_labels()
    ax.legend(handles=lines + handles, loc="lower right", ncol=3, fontsize=8, framealpha=0.8)
    w, e, s, n = extent
    span = e - w
    bar = _nice(span / 5)
    x0 = w + 0.04 * span
    y0 = s - 0.10 * max(n - s, 1.0)
    ax.plot([x0, x0 + bar], [y0, y0], color="black", lw=3, solid_capstyle="butt", clip_on=False)
    ax.text(x0 + bar / 2, y0 - 0.03 * max(n - s, 1.0), f"{bar:g} m", ha="center", va="top",
            fontsize=8, clip_on=False)
    ax.annotate("N", xy=(0.97, 0.95), xytext=(0.97, 0.78), xycoords="axes fraction",
                ha="center", va="center", fontsize=9, fontweight="bold",
                arrowprops=dict(arrowstyle="-|>", color="black", lw=1.2))
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal")
    ax.set_xlim(w - 0.02 * span, e + 0.02 * span)
    ax.set_ylim(s - 0.2 * max(n - s, 1.0), n + 0.05 * max(n - s, 1.0))
    ax.set_title(f"{title}\norigin lat {m.frame.lat0:.6f}, lon {m.frame.lon0:.6f}; "
                 f"{m.config.cell:g} m cells, {m.area:.0f} m² mapped", fontsize=9)


def _figure(extent):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    w, e, s, n = extent
    aspect = (n - s) * 1.3 / max(e - w, 1e-9)
    width = 10.0
    height = min(max(2.6 + width * 0.8 * aspect, 3.8), 12.0)
    fig, ax = plt.subplots(figsize=(width, height), dpi=100)
    return plt, fig, ax


def _cax(ax):
    """A colour-bar axis as tall as the map."""
    from mpl_toolkits.axes_grid1 import make_axes_locatable
    return make_axes_locatable(ax).append_axes("right", size="2.5%", pad=0.15)


def _png(plt, fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def passes_png(m: CellMap, title: str = "Pass count per cell", outline=None) -> bytes:
    """``outline``: optional polygon (east, north) drawn over the map (the lift)."""
    grid, extent = raster(m, m.passes.astype(float))
    plt, fig, ax = _figure(extent)
    from matplotlib.colors import BoundaryNorm, ListedColormap
    top = max(int(np.nanmax(grid)) if np.isfinite(grid).any() else 1, 1)
    base = plt.get_cmap("viridis", top)
    cmap = ListedColormap(base(np.linspace(0, 1, top)))
    norm = BoundaryNorm(np.arange(0.5, top + 1.5), top)
    im = ax.imshow(grid, origin="lower", extent=extent, cmap=cmap, norm=norm, interpolation="nearest")
    cb = fig.colorbar(im, cax=_cax(ax), ticks=np.arange(1, top + 1))
    cb.set_label("passes")
    _decorate(ax, extent, title, m, outline)
    return _png(plt, fig)


def ks_png(m: CellMap, title: str = "Soil stiffness ks, last pass", target_ks: float | None = None,
           outline=None) -> bytes:
    grid, extent = raster(m, m.ks / 1e6)
    plt, fig, ax = _figure(extent)
    finite = grid[np.isfinite(grid)]
    vmin, vmax = (np.percentile(finite, [1, 99]) if finite.size else (0.0, 1.0))
    if vmax <= vmin:
        vmin, vmax = vmin * 0.9, vmax * 1.1 + 1e-9
    from matplotlib.colors import ListedColormap
    passed, _ = raster(m, np.ones(m.n_cells))
    no_ks = np.isfinite(passed) & ~np.isfinite(grid)
    ax.imshow(np.ma.masked_where(~no_ks, no_ks.astype(float)), origin="lower", extent=extent,
              cmap=ListedColormap([NO_KS_COLOUR]), interpolation="nearest")
    im = ax.imshow(np.ma.masked_invalid(grid), origin="lower", extent=extent, cmap="viridis",
                   vmin=vmin, vmax=vmax, interpolation="nearest")
    cb = fig.colorbar(im, cax=_cax(ax), extend="both")
    cb.set_label("ks (MN/m)")
    if target_ks is not None and vmin <= target_ks / 1e6 <= vmax:
        cb.ax.axhline(target_ks / 1e6, color="red", lw=2)
        cb.set_label(f"ks (MN/m); red: target {target_ks / 1e6:.4g}")
    _decorate(ax, extent, title, m, outline, no_ks=True)
    return _png(plt, fig)


def correlation_png(reg, x, y, value_label: str) -> bytes:
    """Scatter of the matched spots (spot value, cell ks), the fitted line, its 95 % prediction
    band and the target (:mod:`.correlate`); outliers circled red."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    x, y = np.asarray(x, float), np.asarray(y, float)
    lo, hi = reg.x_range
    if math.isfinite(reg.target):
        lo, hi = min(lo, reg.target), max(hi, reg.target)
    pad = 0.05 * (hi - lo)
    xs = np.linspace(lo - pad, hi + pad, 200)
    line, band_lo, band_hi = reg.prediction_interval(xs)
    fig, ax = plt.subplots(figsize=(7.5, 5.0), dpi=100)
    ax.fill_between(xs, band_lo / 1e6, band_hi / 1e6, color="tab:blue", alpha=0.15,
                    label="95 % prediction interval")
    ax.plot(xs, line / 1e6, color="tab:blue",
            label=f"ks = {reg.intercept / 1e6:.4g} + {reg.slope / 1e6:.4g} x  (R² {reg.r2:.3f}, n {reg.n})")
    ax.plot(x, y / 1e6, "o", color="black", ms=5, label="spots (matched cell ks)")
    if reg.outliers.any():
        ax.plot(x[reg.outliers], y[reg.outliers] / 1e6, "o", mfc="none", mec="red", ms=12, mew=1.5,
                label="outlier (|studentised residual| > 3)")
    if math.isfinite(reg.target):
        ax.axvline(reg.target, color="red", ls="--", lw=1)
        ax.errorbar([reg.target], [reg.target_ks / 1e6],
                    yerr=[[(reg.target_ks - reg.target_ks_low) / 1e6], [(reg.target_ks_high - reg.target_ks) / 1e6]],
                    fmt="s", color="red", capsize=5,
                    label=f"target: {reg.target:g} -> ks {reg.target_ks / 1e6:.4g} MN/m")
    ax.set_xlabel(value_label)
    ax.set_ylabel("cell ks (MN/m)")
    ax.set_title("IC map vs spot tests: linear regression (AASHTO PP 81)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return _png(plt, fig)
