"""The registry of stiffness methods: one place that lists them, in the order they run.

A method is a function ``(fit, ctx, results) -> MethodResult | None``: ``fit`` the interval
fit (:class:`.interval_fit.IntervalFit`), ``ctx`` the :class:`.records.MethodContext`,
``results`` the results of the methods before it (by name); None: not applicable here. Its
``ks``/``cs`` are published as ``ks_<name>``/``cs_<name>`` in SoilStiffness. A method that
identifies the soil mass (``identified_soil_mass``) makes the methods before it run again
with that ms (kept where they still give a ks), and the methods after it use it.
"""
from __future__ import annotations

import math
from typing import Callable, NamedTuple

from .harmonic import harmonic_method
from .model_fit import model_fit_method
from .records import MethodContext, MethodResult
from .regression import regression_method

__all__ = ["Method", "METHODS", "run_methods"]


class Method(NamedTuple):
    name: str
    compute: Callable[..., MethodResult | None]


METHODS: tuple[Method, ...] = (
    Method("regression", regression_method),   # method 1, published
    Method("model_fit", model_fit_method),     # method 3, optional (model_fit.every)
    Method("harmonic", harmonic_method),       # method 2, check / fallback in full contact
)


def run_methods(fit, ctx: MethodContext) -> tuple[dict, MethodContext]:
    """Results of every applicable method by name, and the context they ended with."""
    results: dict[str, MethodResult] = {}
    for k, method in enumerate(METHODS):
        res = method.compute(fit, ctx, results)
        if res is None:
            continue
        results[method.name] = res
        if math.isfinite(res.identified_soil_mass):
            again = ctx._replace(ms_prior=res.identified_soil_mass, ms_carried=True,
                                 identify_ms=False)
            redone = {m.name: m.compute(fit, again, results) for m in METHODS[:k]}
            if all(r is not None and math.isfinite(r.ks) for r in redone.values()):
                results.update(redone)
                ctx = again
    return results, ctx
