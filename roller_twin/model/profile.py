"""Soil stiffness ks and damping cs along the travel path.

A profile maps the roller position x (m, distance travelled along the path, x = integral of the
travel speed) to the soil's linear spring and dashpot constants: ``ks_cs(x) -> (ks, cs)`` in N/m
and N*s/m. ``x`` may be a scalar (floats are returned) or an array (arrays of the same shape are
returned). Profiles are immutable and deterministic: a random field is drawn once, from its seed,
when it is built, so the same profile object (or the same parameters) always gives the same soil.

Profiles
    :class:`UniformProfile`      constant ks, cs.
    :class:`StepProfile`         piecewise constant; value i+1 applies from ``positions[i]`` on
                                 (x >= positions[i], right-continuous).
    :class:`RampProfile`         piecewise linear between (positions[i], values[i]); constant beyond.
    :class:`PatchProfile`        a base profile with patches [start, end) replaced (layers, soft
                                 spots) or scaled (``mode="scale"``), optionally with linear tapers
                                 of width ``edge`` (a bedrock-like stiff lens rising towards the
                                 surface).
    :class:`RandomFieldProfile`  stationary lognormal field: mean, coefficient of variation and
                                 correlation length of log(ks) (exponential or Gaussian kernel),
                                 seeded and reproducible, always positive (like the paper's Fig. 10:
                                 +-50 % local variation over a 40 m bed).
    :class:`ModulatedProfile`    composition: a base profile multiplied by the *relative* variation
                                 of other profiles (their value divided by their reference value),
                                 e.g. a ramp trend times a random field times a stiff patch.
    :class:`ConcatenatedProfile` composition along x: different profiles on consecutive segments.

Over an area (a site's lift, :mod:`.site`): :meth:`SoilProfile.ks_cs_xy` gives the soil at
points (x, y) — x along the lift (the 1-D profiles' x), y across it. A profile varies with x
alone unless built for the area: patches may be limited across (``y_starts``/``y_ends``), and a
random field with ``width > 0`` is drawn on a 2-D grid (the same kernel separably along x and
y: exp(-|dx|/L - |dy|/L) for "exponential", exp(-(d/L)^2) for "gaussian"). 1-D use
(``ks_cs(x)``) is unchanged.

Damping when only ks is given: ``cs = cs_ref * (ks / ks_ref) ** damping_exponent``. The exponent
0 keeps cs constant; 0.5 follows radiation damping of a footing on an elastic half space
(ks ~ G r, cs ~ r^2 sqrt(G rho), so cs ~ sqrt(ks) at fixed contact size) — a documented choice.

:func:`profile_from_params` builds a profile from flat parameters (``soil.profile.*`` keys, spec
:data:`PROFILE_PARAMS`, record :class:`ProfileConfig`), :func:`sample_profile` samples the truth on a grid for plots,
:func:`travel_distance` integrates a speed record to positions.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.signal import fftconvolve, lfilter

from ..params import ParamError, param, record_from_params, record_params
from . import profile_kernel as PK
from .checks import all_finite

__all__ = [
    "SoilProfile", "UniformProfile", "StepProfile", "RampProfile", "PatchProfile",
    "RandomFieldProfile", "ModulatedProfile", "ConcatenatedProfile",
    "ProfileConfig", "PROFILE_PARAMS", "PROFILE_PREFIX", "PROFILE_TYPES", "profile_from_params",
    "sample_profile", "travel_distance",
]


def _finite_array(name: str, values, allow_empty: bool = False) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a list of numbers, got {values!r}") from None
    if arr.size == 0 and not allow_empty:
        raise ValueError(f"{name} must not be empty")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _positive(name: str, values) -> np.ndarray:
    arr = _finite_array(name, values)
    if np.any(arr <= 0.0):
        raise ValueError(f"{name} must be > 0, got {arr.tolist()}")
    return arr


def _nonneg(name: str, values) -> np.ndarray:
    arr = _finite_array(name, values)
    if np.any(arr < 0.0):
        raise ValueError(f"{name} must be >= 0, got {arr.tolist()}")
    return arr


def _increasing(name: str, positions) -> np.ndarray:
    arr = _finite_array(name, positions)
    if np.any(np.diff(arr) <= 0.0):
        raise ValueError(f"{name} must be strictly increasing, got {arr.tolist()}")
    return arr


class SoilProfile:
    """Base class: subclasses implement :meth:`_eval` on a 1-D float array of positions,
    returning new arrays (ks, cs) that nothing else holds (callers keep them)."""

    #: reference (nominal) ks, cs of the profile, used by compositions and the cs-from-ks rule
    ks_ref: float
    cs_ref: float

    def ks_cs(self, x):
        """Soil (ks in N/m, cs in N*s/m) at position(s) ``x`` in m; same shape as ``x``."""
        arr = np.asarray(x, dtype=float)
        flat = arr.ravel()
        if not all_finite(flat):
            raise ValueError("profile position x must be finite")
        ks, cs = self._eval(flat)
        if arr.ndim == 0:
            return float(ks[0]), float(cs[0])
        if arr.ndim == 1:
            return ks, cs
        return ks.reshape(arr.shape), cs.reshape(arr.shape)

    def ks_cs_path(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`ks_cs` for positions the caller made itself: a 1-D float64 array of finite
        positions (m, not checked here, e.g. the simulator's x0 + v·k/fs); new arrays."""
        return self._eval(x)

    def ks_cs_xy(self, x, y):
        """Soil (ks N/m, cs N*s/m) at points (x, y) in m (x along the path / lift, y across);
        arrays broadcast. A profile without y-dependence gives ``ks_cs(x)``."""
        ax, ay = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        if not (np.all(np.isfinite(ax)) and np.all(np.isfinite(ay))):
            raise ValueError("profile position (x, y) must be finite")
        ks, cs = self._eval_xy(ax.ravel(), ay.ravel())
        if ax.ndim == 0:
            return float(ks[0]), float(cs[0])
        return ks.reshape(ax.shape), cs.reshape(ax.shape)

    def _eval_xy(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._eval(x)

    def _modulate(self, x: np.ndarray, ks: np.ndarray, cs: np.ndarray) -> None:
        """Multiply ks, cs in place by this profile's relative variation at x (as a modulator
        of :class:`ModulatedProfile`): ks *= ks(x) / ks_ref, cs *= cs(x) / cs_ref if cs_ref > 0."""
        mk, mc = self._eval(x)
        PK.modulate(ks, cs, mk, mc, self.ks_ref, self.cs_ref)

    def ks(self, x):
        """Soil stiffness only (N/m)."""
        return self.ks_cs(x)[0]

    def cs(self, x):
        """Soil damping only (N*s/m)."""
        return self.ks_cs(x)[1]

    def _eval(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError


class _DampingRule:
    """cs from ks: cs = cs_ref * (ks / ks_ref) ** exponent (used when no explicit cs is given)."""

    def __init__(self, ks_ref: float, cs_ref: float, exponent: float):
        self.ks_ref, self.cs_ref, self.exponent = float(ks_ref), float(cs_ref), float(exponent)

    def __call__(self, ks: np.ndarray) -> np.ndarray:
        if self.exponent == 0.0:
            return np.full_like(ks, self.cs_ref)
        if self.exponent == 0.5 and ks.ndim == 1:   # the radiation-damping rule, compiled
            out = np.empty_like(ks)
            PK.sqrt_rule(ks, self.ks_ref, self.cs_ref, out)
            return out
        return self.cs_ref * (ks / self.ks_ref) ** self.exponent


class UniformProfile(SoilProfile):
    """Homogeneous soil: ks (N/m, > 0) and cs (N*s/m, >= 0) everywhere."""

    def __init__(self, ks: float, cs: float):
        self.ks_ref = float(_positive("ks", ks)[0])
        self.cs_ref = float(_nonneg("cs", cs)[0])

    def _eval(self, x):
        ks, cs = np.empty(x.shape), np.empty(x.shape)
        ks.fill(self.ks_ref)
        cs.fill(self.cs_ref)
        return ks, cs

    def __repr__(self):
        return f"UniformProfile(ks={self.ks_ref:g}, cs={self.cs_ref:g})"


class _Breakpoints(SoilProfile):
    def __init__(self, positions, ks_values, cs_values=None, damping_exponent: float = 0.0,
                 n_values_per_position: int = 0, cs_ref: float | None = None):
        self.positions = _increasing("positions", positions)
        self.ks_values = _positive("ks_values", ks_values)
        need = self.positions.size + n_values_per_position
        if self.ks_values.size != need:
            raise ValueError(f"ks_values needs {need} entries for {self.positions.size} positions, "
                             f"got {self.ks_values.size}")
        self.ks_ref = float(self.ks_values[0])
        if cs_values is None or len(cs_values) == 0:
            if cs_ref is None:
                raise ValueError("give cs_values, or cs_ref (cs at the first ks value) for the "
                                 "cs-from-ks rule")
            self.cs_ref = float(_nonneg("cs_ref", cs_ref)[0])
            self.cs_values = _DampingRule(self.ks_ref, self.cs_ref, damping_exponent)(self.ks_values)
        else:
            self.cs_values = _nonneg("cs_values", cs_values)
            if self.cs_values.size != need:
                raise ValueError(f"cs_values needs {need} entries (as ks_values), got "
                                 f"{self.cs_values.size}")
            self.cs_ref = float(self.cs_values[0])


class StepProfile(_Breakpoints):
    """Piecewise-constant soil: ``ks_values[0]`` for x < positions[0], ``ks_values[i+1]`` for
    positions[i] <= x < positions[i+1]. ``len(values) == len(positions) + 1``.
    Without ``cs_values``, cs follows ks by the damping rule (``cs_ref`` at ``ks_values[0]``)."""

    def __init__(self, positions: Sequence[float], ks_values: Sequence[float],
                 cs_values: Sequence[float] | None = None, cs_ref: float | None = None,
                 damping_exponent: float = 0.0):
        super().__init__(positions, ks_values, cs_values, damping_exponent, 1, cs_ref)

    def _eval(self, x):
        idx = np.searchsorted(self.positions, x, side="right")
        return self.ks_values[idx], self.cs_values[idx]

    def __repr__(self):
        return f"StepProfile(positions={self.positions.tolist()}, ks_values={self.ks_values.tolist()})"


class RampProfile(_Breakpoints):
    """Piecewise-linear soil through (positions[i], ks_values[i]) (and cs_values[i]); constant
    (first/last value) outside [positions[0], positions[-1]]. ``len(values) == len(positions)``."""

    def __init__(self, positions: Sequence[float], ks_values: Sequence[float],
                 cs_values: Sequence[float] | None = None, cs_ref: float | None = None,
                 damping_exponent: float = 0.0):
        super().__init__(positions, ks_values, cs_values, damping_exponent, 0, cs_ref)
        self._rule = None if cs_values is not None and len(cs_values) else \
            _DampingRule(self.ks_ref, self.cs_ref, damping_exponent)

    def _eval(self, x):
        ks = np.interp(x, self.positions, self.ks_values)
        cs = self._rule(ks) if self._rule is not None else np.interp(x, self.positions, self.cs_values)
        return ks, cs

    def __repr__(self):
        return f"RampProfile(positions={self.positions.tolist()}, ks_values={self.ks_values.tolist()})"


class PatchProfile(SoilProfile):
    """A base profile with patches on [start, end).

    ``mode="set"``: inside a patch ks (and cs) take the patch values (a layer, a soft spot, a
    stiff bedrock-like lens); ``mode="scale"``: the base is multiplied by the patch values
    (dimensionless factors, e.g. 1.5 for +50 %). ``edge`` (m, >= 0) blends linearly over
    ``edge`` metres inside each end of a patch (0: sharp step exactly at start and end).
    Without ``cs``, a "set" patch gets cs from the damping rule of the base reference values and
    a "scale" patch scales cs by factor ** damping_exponent. Overlapping patches apply in order.
    """

    def __init__(self, base: SoilProfile, starts: Sequence[float], ends: Sequence[float],
                 ks: Sequence[float], cs: Sequence[float] | None = None, edge: float = 0.0,
                 mode: str = "set", damping_exponent: float = 0.0,
                 y_starts: Sequence[float] | None = None, y_ends: Sequence[float] | None = None):
        if mode not in ("set", "scale"):
            raise ValueError(f"patch mode must be 'set' or 'scale', got {mode!r}")
        self.base, self.mode = base, mode
        self.starts = _finite_array("patch starts", starts)
        self.ends = _finite_array("patch ends", ends)
        self.patch_ks = _positive("patch ks", ks)
        n = self.starts.size
        if self.ends.size != n or self.patch_ks.size != n:
            raise ValueError(f"patch starts, ends and ks need the same length, got "
                             f"{n}, {self.ends.size}, {self.patch_ks.size}")
        if np.any(self.ends <= self.starts):
            raise ValueError("each patch needs end > start")
        self.edge = float(_nonneg("patch edge", edge)[0])
        if self.edge > 0 and np.any(2 * self.edge > self.ends - self.starts):
            raise ValueError(f"patch edge {self.edge:g} m is more than half a patch length")
        if cs is None or len(cs) == 0:
            if mode == "set":
                self.patch_cs = _DampingRule(base.ks_ref, base.cs_ref, damping_exponent)(self.patch_ks)
            else:
                self.patch_cs = self.patch_ks ** damping_exponent
        else:
            self.patch_cs = _nonneg("patch cs", cs)
            if self.patch_cs.size != n:
                raise ValueError(f"patch cs needs {n} entries, got {self.patch_cs.size}")
        self.ks_ref, self.cs_ref = base.ks_ref, base.cs_ref
        # extent across (area use only): empty = the whole width
        if y_starts is None or len(y_starts) == 0:
            self.y_starts, self.y_ends = np.full(n, -np.inf), np.full(n, np.inf)
        else:
            self.y_starts = _finite_array("patch y_starts", y_starts)
            self.y_ends = _finite_array("patch y_ends", y_ends if y_ends is not None else [])
            if self.y_starts.size != n or self.y_ends.size != n:
                raise ValueError(f"patch y_starts and y_ends need {n} entries each (one per patch), "
                                 f"got {self.y_starts.size}, {self.y_ends.size}")
            if np.any(self.y_ends <= self.y_starts):
                raise ValueError("each patch needs y_end > y_start")

    def _eval(self, x):
        return self._apply(x, self.base._eval(x), None)

    def _eval_xy(self, x, y):
        return self._apply(x, self.base._eval_xy(x, y), y)

    def _apply(self, x, base, y):
        """The patches over the base values, in order (:func:`.profile_kernel.blend_patches`:
        mode set ks = (1 − w) ks + w ks_p, mode scale ks = ks (1 − w + w ks_p), cs alike)."""
        ks, cs = base   # the base's own new arrays: blended in place
        PK.blend_patches(x, x if y is None else y, y is not None, ks, cs, self.starts, self.ends,
                         self.y_starts, self.y_ends, self.patch_ks, self.patch_cs, self.edge,
                         self.mode == "scale")
        return ks, cs

    def __repr__(self):
        return f"PatchProfile({self.base!r}, {self.starts.size} patches, mode={self.mode!r})"


class RandomFieldProfile(SoilProfile):
    """Stationary lognormal random field of ks along x, seeded and reproducible.

    ks(x) = exp(mu + sigma g(x)), g a standard Gaussian process with autocorrelation
    rho(d) = exp(-|d| / correlation_length) ("exponential") or exp(-(d / correlation_length)^2)
    ("gaussian"). mu, sigma are set so that ks has mean ``ks_mean`` and coefficient of variation
    ``cov`` (sigma^2 = ln(1 + cov^2)); ks is always positive. The correlation length is that of
    log(ks) (= g). The field is drawn on a grid of ``spacing`` m over [start, start + length]
    (exactly: AR(1) for the exponential kernel; Gaussian-smoothed white noise for the Gaussian
    kernel) and interpolated linearly; outside the grid the end values are held.
    cs = cs_mean * (ks / ks_mean) ** damping_exponent (fully correlated with ks).
    """

    def __init__(self, ks_mean: float, cs_mean: float, cov: float, correlation_length: float,
                 kernel: str = "exponential", seed: int = 0, start: float = 0.0,
                 length: float = 100.0, spacing: float | None = None, damping_exponent: float = 0.5,
                 width: float = 0.0, y_start: float = 0.0):
        self.ks_ref = float(_positive("ks_mean", ks_mean)[0])
        self.cs_ref = float(_nonneg("cs_mean", cs_mean)[0])
        self.cov = float(_nonneg("cov", cov)[0])
        self.correlation_length = float(_positive("correlation_length", correlation_length)[0])
        if kernel not in ("exponential", "gaussian"):
            raise ValueError(f"random field kernel must be 'exponential' or 'gaussian', got {kernel!r}")
        self.kernel, self.seed = kernel, int(seed)
        self.start = float(_finite_array("start", start)[0])
        self.length = float(_positive("length", length)[0])
        if spacing is None:
            spacing = min(self.correlation_length / 20.0, 0.01)
        self.spacing = float(_positive("spacing", spacing)[0])
        n = int(math.ceil(self.length / self.spacing)) + 1
        if n > 20_000_000:
            raise ValueError(f"random field grid too large ({n} points): increase spacing")
        self.grid = self.start + self.spacing * np.arange(n)
        self.sigma = math.sqrt(math.log1p(self.cov ** 2))
        self.mu = math.log(self.ks_ref) - 0.5 * self.sigma ** 2
        self.gaussian = self._draw(n, np.random.default_rng(self.seed))
        self.grid_ks = np.exp(self.mu + self.sigma * self.gaussian)
        self._rule = _DampingRule(self.ks_ref, self.cs_ref, damping_exponent)
        self.width = float(_nonneg("width", width)[0])
        self.y_start = float(_finite_array("y_start", y_start)[0])
        self.area_ks = None
        if self.width > 0:
            self._draw_area(np.random.default_rng([self.seed, 2]))

    def _draw_area(self, rng: np.random.Generator) -> None:
        """The 2-D field (area use): the 1-D kernel applied along x, then along y, to white noise;
        grid spacing correlation_length / 10 (bilinear interpolation between nodes)."""
        h = min(self.correlation_length / 10.0, 0.25)
        nx = int(math.ceil(self.length / h)) + 1
        ny = int(math.ceil(self.width / h)) + 1
        if nx * ny > 4_000_000:
            raise ValueError(f"2-D random field grid too large ({nx} x {ny}): shorten length/width")
        self.area_x = self.start + h * np.arange(nx)
        self.area_y = self.y_start + h * np.arange(ny)
        saved = self.spacing
        self.spacing = h
        try:
            g = np.stack([self._draw(nx, rng) for _ in range(ny)], axis=1)       # along x
            g = np.apply_along_axis(lambda col: self._filter(col, rng), 1, g)     # along y
        finally:
            self.spacing = saved
        self.area_ks = np.exp(self.mu + self.sigma * g)

    def _filter(self, row: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Correlate one row of independent standard Gaussians along its axis (unit variance)."""
        n = row.size
        if self.kernel == "exponential":
            a = math.exp(-self.spacing / self.correlation_length)
            out = np.empty(n)
            out[0] = row[0]
            out[1:] = lfilter([math.sqrt(1.0 - a * a)], [1.0, -a], row[1:], zi=[a * row[0]])[0]
            return out
        s = self.correlation_length / 2.0
        half = int(math.ceil(4.0 * s / self.spacing))
        d = self.spacing * np.arange(-half, half + 1)
        k = np.exp(-0.5 * (d / s) ** 2)
        k /= math.sqrt(np.sum(k * k))
        padded = np.concatenate([rng.standard_normal(half), row, rng.standard_normal(half)])
        return fftconvolve(padded, k, mode="valid")

    def _draw(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Standard Gaussian samples on the grid with the chosen autocorrelation."""
        if self.kernel == "exponential":
            a = math.exp(-self.spacing / self.correlation_length)
            e = rng.standard_normal(n)
            g = np.empty(n)
            g[0] = e[0]
            b = math.sqrt(1.0 - a * a)
            # AR(1): exact sampling of the Ornstein-Uhlenbeck process on a regular grid
            g[1:] = lfilter([b], [1.0, -a], e[1:], zi=[a * g[0]])[0]
            return g
        # white noise convolved with h(d) = exp(-d^2 / (2 s^2)) has autocorrelation
        # exp(-d^2 / (4 s^2)) = exp(-(d / L)^2) for s = L / 2
        s = self.correlation_length / 2.0
        half = int(math.ceil(4.0 * s / self.spacing))
        d = self.spacing * np.arange(-half, half + 1)
        h = np.exp(-0.5 * (d / s) ** 2)
        h /= math.sqrt(np.sum(h * h))
        e = rng.standard_normal(n + 2 * half)
        return fftconvolve(e, h, mode="valid")

    def _eval(self, x):
        ks = np.empty(x.shape)
        PK.interp_into(x, self.grid, self.grid_ks, ks)   # np.interp, compiled
        return ks, self._rule(ks)

    def _modulate(self, x, ks, cs):
        if self._rule.exponent not in (0.0, 0.5):   # numpy's power: through the field's values
            return super()._modulate(x, ks, cs)
        PK.modulate_by_field(x, ks, cs, self.grid, self.grid_ks, self.ks_ref, self.cs_ref,
                             self._rule.exponent == 0.5)

    def _eval_xy(self, x, y):
        if self.area_ks is None:
            return self._eval(x)
        from scipy.interpolate import RegularGridInterpolator

        f = RegularGridInterpolator((self.area_x, self.area_y), self.area_ks, method="linear")
        pts = np.stack([np.clip(x, self.area_x[0], self.area_x[-1]),
                        np.clip(y, self.area_y[0], self.area_y[-1])], axis=1)
        ks = f(pts)
        return ks, self._rule(ks)

    def __repr__(self):
        return (f"RandomFieldProfile(ks_mean={self.ks_ref:g}, cov={self.cov:g}, "
                f"correlation_length={self.correlation_length:g}, kernel={self.kernel!r}, "
                f"seed={self.seed})")


class ModulatedProfile(SoilProfile):
    """Composition by product: ks = base.ks * prod(m.ks / m.ks_ref), same for cs
    (cs_ref = 0 modulators leave cs alone). Reference values are those of ``base``."""

    def __init__(self, base: SoilProfile, *modulators: SoilProfile):
        self.base, self.modulators = base, modulators
        self.ks_ref, self.cs_ref = base.ks_ref, base.cs_ref

    def _eval(self, x):
        ks, cs = self.base._eval(x)   # the base's own new arrays: modulated in place
        for m in self.modulators:
            m._modulate(x, ks, cs)
        return ks, cs

    def _eval_xy(self, x, y):
        return self._combine(self.base._eval_xy(x, y), [m._eval_xy(x, y) for m in self.modulators])

    def _combine(self, base, mods):
        ks, cs = base   # the base's own new arrays: modulated in place
        for m, (mk, mc) in zip(self.modulators, mods):
            PK.modulate(ks, cs, mk, mc, m.ks_ref, m.cs_ref)
        return ks, cs

    def __repr__(self):
        return f"ModulatedProfile({self.base!r}, {', '.join(map(repr, self.modulators))})"


class ConcatenatedProfile(SoilProfile):
    """Composition along x: ``profiles[0]`` for x < boundaries[0], ``profiles[i+1]`` for
    boundaries[i] <= x < boundaries[i+1]. Each profile is evaluated at the global x."""

    def __init__(self, boundaries: Sequence[float], profiles: Sequence[SoilProfile]):
        self.boundaries = _increasing("boundaries", boundaries)
        if len(profiles) != self.boundaries.size + 1:
            raise ValueError(f"need {self.boundaries.size + 1} profiles for "
                             f"{self.boundaries.size} boundaries, got {len(profiles)}")
        self.profiles = list(profiles)
        self.ks_ref, self.cs_ref = self.profiles[0].ks_ref, self.profiles[0].cs_ref

    def _eval(self, x):
        return self._eval_xy(x, None)

    def _eval_xy(self, x, y):
        idx = np.searchsorted(self.boundaries, x, side="right")
        ks, cs = np.empty_like(x), np.empty_like(x)
        for i, p in enumerate(self.profiles):
            sel = idx == i
            if np.any(sel):
                ks[sel], cs[sel] = p._eval(x[sel]) if y is None else p._eval_xy(x[sel], y[sel])
        return ks, cs


# ---------------------------------------------------------------------------------------------
# parameters
PROFILE_PREFIX = "soil.profile."
PROFILE_TYPES = ("uniform", "steps", "ramp", "patches", "random")

@dataclass(frozen=True)
class ProfileConfig:
    """The soil profile's parameters (``soil.profile.*``), each declared once; which of them
    apply depends on ``type`` (see the descriptions). :func:`profile_from_params` builds the
    profile from it."""

    type: str = param("uniform", "soil profile along the path: uniform | steps | ramp | patches | "
                      "random (uniform ks, cs times a random field)", choices=PROFILE_TYPES)
    ks: float = param(58.0e6, "reference soil stiffness (uniform value; base of patches and "
                      "random)", "N/m", min=0.0, min_exclusive=True)
    cs: float = param(210.0e3, "reference soil damping (uniform value; base of patches and "
                      "random)", "N*s/m", min=0.0)
    damping_exponent: float = param(0.0, "where cs is not given: cs = cs_ref*(ks/ks_ref)^exponent "
                                    "(0: constant cs, 0.5: radiation-damping scaling)", "",
                                    min=0.0, max=2.0)
    positions: list = param([20.0], "steps: positions where the next value starts; ramp: "
                            "breakpoints", "m")
    ks_values: list = param([58.0e6, 87.0e6], "steps: len(positions)+1 values; ramp: "
                            "len(positions) values", "N/m", min=0.0)
    cs_values: list = param([], "like ks_values; empty: cs from the damping rule with cs at "
                            "ks_values[0] equal to cs", "N*s/m")
    patch_starts: list = param([10.0], "patches: start of each patch", "m", name="patch.starts")
    patch_ends: list = param([15.0], "patches: end of each patch", "m", name="patch.ends")
    patch_ks: list = param([116.0e6], "patches: ks inside each patch (mode set) or factor (mode "
                           "scale)", "N/m or 1", name="patch.ks", min=0.0)
    patch_cs: list = param([], "patches: cs (or factor) per patch; empty: from the damping rule",
                           "N*s/m or 1", name="patch.cs")
    patch_y_starts: list = param([], "patches over an area (site): start across the lift of each "
                                 "patch; empty: every patch spans the whole width", "m",
                                 name="patch.y_starts")
    patch_y_ends: list = param([], "patches over an area: end across the lift of each patch", "m",
                               name="patch.y_ends")
    patch_edge: float = param(0.0, "patches: width of the linear taper inside each end", "m",
                              name="patch.edge", min=0.0)
    patch_mode: str = param("set", "patches: 'set' replaces the base, 'scale' multiplies it",
                            name="patch.mode", choices=("set", "scale"))
    random_cov: float = param(0.0, "random field: coefficient of variation of ks (0: none); "
                              "applies on top of any profile type (required > 0 for type random)",
                              "", name="random.cov", min=0.0, max=3.0)
    random_correlation_length: float = param(2.0, "random field: correlation length of log(ks)",
                                             "m", name="random.correlation_length", min=0.0,
                                             min_exclusive=True)
    random_kernel: str = param("exponential", "random field: autocorrelation shape",
                               name="random.kernel", choices=("exponential", "gaussian"))
    random_seed: int = param(1, "random field: seed (same seed, same soil)", "",
                             name="random.seed", min=0)
    random_start: float = param(0.0, "random field: start of the drawn stretch (end values held "
                                "beyond)", "m", name="random.start")
    random_length: float = param(200.0, "random field: length of the drawn stretch", "m",
                                 name="random.length", min=0.0, min_exclusive=True, max=100000.0)
    random_width: float = param(0.0, "random field over an area (site): width across the lift of "
                                "the drawn field (0: a 1-D field along x)", "m",
                                name="random.width", min=0.0, max=10000.0)
    random_y_start: float = param(0.0, "random field over an area: start of the drawn width", "m",
                                  name="random.y_start")
    random_damping_exponent: float = param(0.5, "random field: cs varies as (ks/mean)^exponent",
                                           "", name="random.damping_exponent", min=0.0, max=2.0)


PROFILE_PARAMS = record_params(ProfileConfig)


def _numbers(name: str, values: Any) -> list[float]:
    try:
        out = [float(v) for v in values]
    except (TypeError, ValueError):
        raise ParamError([f"{name} = {values!r}: must be a list of numbers"]) from None
    if not all(math.isfinite(v) for v in out):
        raise ParamError([f"{name}: list entries must be finite"])
    return out


def profile_from_params(values: Mapping[str, Any], prefix: str = PROFILE_PREFIX) -> SoilProfile:
    """Build a profile from flat parameters. Only keys starting with ``prefix`` are read (other
    concerns' keys are ignored); among those, unknown keys are rejected (:class:`ParamError`).

    Example (ROS 2 parameter file)::

        simulator:
          ros__parameters:
            soil:
              profile: {type: steps, cs: 210000.0, positions: [10.0, 20.0],
                        ks_values: [30.0e6, 45.0e6, 30.0e6]}
    """
    mine = {k: v for k, v in values.items() if k.startswith(prefix)}
    p = record_from_params(ProfileConfig, mine, source="soil profile parameters", prefix=prefix)
    kind = p.type
    exp = p.damping_exponent

    def wrap(problem: ValueError) -> ParamError:
        return ParamError([f"{prefix}type = {kind!r}: {problem}"], "soil profile parameters")

    try:
        if kind in ("uniform", "random"):
            profile: SoilProfile = UniformProfile(p.ks, p.cs)
        elif kind == "steps":
            profile = StepProfile(p.positions, p.ks_values,
                                  _numbers(prefix + "cs_values", p.cs_values),
                                  cs_ref=p.cs, damping_exponent=exp)
        elif kind == "ramp":
            profile = RampProfile(p.positions, p.ks_values,
                                  _numbers(prefix + "cs_values", p.cs_values),
                                  cs_ref=p.cs, damping_exponent=exp)
        else:  # patches
            profile = PatchProfile(UniformProfile(p.ks, p.cs), p.patch_starts,
                                   p.patch_ends, p.patch_ks,
                                   _numbers(prefix + "patch.cs", p.patch_cs),
                                   edge=p.patch_edge, mode=p.patch_mode, damping_exponent=exp,
                                   y_starts=_numbers(prefix + "patch.y_starts", p.patch_y_starts),
                                   y_ends=_numbers(prefix + "patch.y_ends", p.patch_y_ends))
        if kind == "random" and p.random_cov == 0.0:
            raise ValueError(f"needs {prefix}random.cov > 0")
        if p.random_cov > 0.0:
            field = RandomFieldProfile(1.0, 1.0, p.random_cov, p.random_correlation_length,
                                       kernel=p.random_kernel, seed=p.random_seed,
                                       start=p.random_start, length=p.random_length,
                                       damping_exponent=p.random_damping_exponent,
                                       width=p.random_width, y_start=p.random_y_start)
            profile = ModulatedProfile(profile, field)
    except ParamError:
        raise
    except ValueError as exc:  # constructor checks (lengths, ordering, positivity)
        raise wrap(exc) from None
    return profile


def sample_profile(profile: SoilProfile, x_start: float, x_end: float,
                   spacing: float = 0.05) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The truth profile on a regular grid for plots and CSV: (x m, ks N/m, cs N*s/m)."""
    if not (math.isfinite(x_start) and math.isfinite(x_end)) or x_end <= x_start:
        raise ValueError(f"need finite x_start < x_end, got {x_start!r}, {x_end!r}")
    if not spacing > 0:
        raise ValueError(f"spacing must be > 0, got {spacing!r}")
    n = int(math.floor((x_end - x_start) / spacing + 1e-9)) + 1
    x = x_start + spacing * np.arange(n)
    ks, cs = profile.ks_cs(x)
    return x, ks, cs


def travel_distance(speed, dt: float, x0: float = 0.0) -> np.ndarray:
    """Positions x = x0 + integral of speed dt (trapezoidal) for samples every ``dt`` s;
    ``speed`` in m/s (signed: reverse travel decreases x). Returns an array of len(speed)."""
    v = _finite_array("speed", speed)
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt!r}")
    x = np.empty_like(v)
    x[0] = x0
    x[1:] = x0 + np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)
    return x
