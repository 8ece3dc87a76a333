"""The per-position arithmetic of the soil profiles (compiled; see :mod:`.profile`).

Each function does for a whole array of positions what :mod:`.profile` describes, with the
same IEEE operations in the same order as the numpy array expressions it replaces (so the soil
is bit-identical to them), in one pass and without temporaries:

- :func:`interp_into`: linear interpolation through (xp_j, fp_j) as ``np.interp`` (end values
  held outside [xp_0, xp_-1])::

      f(x) = fp_j + s_j (x − xp_j),   s_j = (fp_{j+1} − fp_j) / (xp_{j+1} − xp_j),   xp_j ≤ x < xp_{j+1}

  (f = fp_j exactly at a node; if the formula gives NaN it is evaluated from the right node).
- :func:`sqrt_rule`: the damping rule cs = cs_ref · (ks / ks_ref)^0.5 (numpy evaluates
  ``a ** 0.5`` as ``sqrt(a)``).
- :func:`blend_patches`: patches p = 0, 1, … in order, each with the membership
  w ∈ [0, 1] of :func:`patch_weight` (times the one across, ``y``, if the patch is limited there)::

      mode set:    ks ← (1 − w) ks + w ks_p,      cs ← (1 − w) cs + w cs_p
      mode scale:  ks ← ks (1 − w + w ks_p),      cs ← cs (1 − w + w cs_p)

  (w = 0 leaves ks, cs as they are: the patch is skipped there).
- :func:`modulate`: ks ← ks · (mk / mk_ref), and cs ← cs · (mc / mc_ref) if mc_ref > 0;
  :func:`modulate_by_field` the same with mk, mc of a random field computed on the way.
- :func:`soil_valid`: every ks finite and > 0, every cs finite and ≥ 0.
"""
from __future__ import annotations

import math

from ._jit import njit

__all__ = ["interp_into", "sqrt_rule", "patch_weight", "blend_patches", "modulate", "modulate_by_field",
           "soil_valid"]


@njit
def _node_below(xp, x):
    """The j with xp[j] <= x < xp[j+1] (xp ascending, xp[0] <= x < xp[-1]), by bisection."""
    lo, hi = 0, xp.shape[0] - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@njit
def _interp_one(xp, fp, xi):
    """f(xi) of :func:`interp_into`."""
    last = xp.shape[0] - 1
    if xi < xp[0]:
        return fp[0]
    if xi >= xp[last]:
        return fp[last]
    j = _node_below(xp, xi)
    if xp[j] == xi:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    v = slope * (xi - xp[j]) + fp[j]
    if math.isnan(v):
        v = slope * (xi - xp[j + 1]) + fp[j + 1]
        if math.isnan(v) and fp[j] == fp[j + 1]:
            v = fp[j]
    return v


@njit
def interp_into(x, xp, fp, out):
    """out[i] = f(x[i]) (see the module docstring); xp ascending, len(xp) = len(fp) >= 1."""
    for i in range(x.shape[0]):
        out[i] = _interp_one(xp, fp, x[i])


@njit
def modulate_by_field(x, ks, cs, xp, fp, ks_ref, cs_ref, sqrt_damping):
    """:func:`modulate` by an interpolated field without the intermediate arrays: with
    mk = f(x) (:func:`interp_into` through xp, fp) and mc = cs_ref·sqrt(mk/ks_ref)
    (``sqrt_damping``, :func:`sqrt_rule`) or cs_ref, ks *= mk / ks_ref and cs *= mc / cs_ref
    when cs_ref > 0 (in place)."""
    for i in range(x.shape[0]):
        mk = _interp_one(xp, fp, x[i])
        ks[i] = ks[i] * (mk / ks_ref)
        if cs_ref > 0.0:
            mc = cs_ref * math.sqrt(mk / ks_ref) if sqrt_damping else cs_ref
            cs[i] = cs[i] * (mc / cs_ref)


@njit
def sqrt_rule(ks, ks_ref, cs_ref, out):
    """out[i] = cs_ref * sqrt(ks[i] / ks_ref)."""
    for i in range(ks.shape[0]):
        out[i] = cs_ref * math.sqrt(ks[i] / ks_ref)


@njit
def patch_weight(x, a, b, edge):
    """Membership of x in the patch [a, b): 1 inside, 0 outside (edge 0), else a linear
    taper of width edge (m) inside each end: min(max(min((x−a)/edge, (b−x)/edge), 0), 1)."""
    if edge == 0.0:
        return 1.0 if (x >= a and x < b) else 0.0
    w = min((x - a) / edge, (b - x) / edge)
    return min(max(w, 0.0), 1.0)


@njit
def blend_patches(x, y, use_y, ks, cs, starts, ends, y_starts, y_ends, pks, pcs, edge, scale):
    """Apply the patches to ks, cs in place (see the module docstring); ``use_y``: positions
    across ``y`` are given and patches with finite y_starts are limited to [y_start, y_end)."""
    for i in range(x.shape[0]):
        k_i, c_i = ks[i], cs[i]
        for p in range(starts.shape[0]):
            w = patch_weight(x[i], starts[p], ends[p], edge)
            if use_y and math.isfinite(y_starts[p]):
                w = min(w, patch_weight(y[i], y_starts[p], y_ends[p], edge))
            if w == 0.0:
                continue
            if scale:
                k_i = k_i * (1.0 - w + w * pks[p])
                c_i = c_i * (1.0 - w + w * pcs[p])
            else:
                k_i = (1.0 - w) * k_i + w * pks[p]
                c_i = (1.0 - w) * c_i + w * pcs[p]
        ks[i], cs[i] = k_i, c_i


@njit
def modulate(ks, cs, mk, mc, mk_ref, mc_ref):
    """ks *= mk / mk_ref; cs *= mc / mc_ref when mc_ref > 0 (in place)."""
    for i in range(ks.shape[0]):
        ks[i] = ks[i] * (mk[i] / mk_ref)
        if mc_ref > 0.0:
            cs[i] = cs[i] * (mc[i] / mc_ref)


@njit
def soil_valid(ks, cs):
    """True when every ks is finite and > 0 and every cs finite and >= 0."""
    for i in range(ks.shape[0]):
        if not (math.isfinite(ks[i]) and ks[i] > 0.0 and math.isfinite(cs[i]) and cs[i] >= 0.0):
            return False
    return True
