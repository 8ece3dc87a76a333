"""An estimator from a ROS 2 parameter file: the ``estimator`` section's values (estimator
settings and the machine constants ``machine.*``), checked or built into a
:class:`~.estimator.SoilStiffnessEstimator` (``roller-twin replay --params``, ``replay-many``).
Checking imports no compiled kernel (a client that only hands the file to workers stays light).
"""
from __future__ import annotations

from ..params import read_param_file
from .config import ESTIMATOR_PARAMS, split_params

__all__ = ["estimator_params", "check_estimator_params", "make_estimator"]


def estimator_params(params_file: str | None, warn=lambda s: None) -> dict:
    """The flat estimator values (estimator and ``machine.*`` keys) of a parameter file's
    'estimator' section (``{}`` without a file). Keys that are not estimator or machine.*
    parameters (node settings) are left out, with a warning naming them."""
    if not params_file:
        return {}
    nodes = read_param_file(params_file)
    values: dict = {}
    found = False
    for key, params in nodes.items():
        if key in ("/**", "**") or key.split("/")[-1] == "estimator":
            values.update(params)
            found = True
    if not found:
        raise ValueError(f"{params_file}: no 'estimator' section (sections: {', '.join(nodes) or 'none'})")
    names = {p.name for p in ESTIMATOR_PARAMS}
    mine = {k: v for k, v in values.items() if k in names or k.startswith("machine.")}
    other = sorted(set(values) - set(mine))
    if other:
        warn(f"ignoring parameters that are not estimator settings: {', '.join(other)}")
    return mine


def check_estimator_params(params_file: str | None, warn=lambda s: None) -> None:
    """Validate a parameter file's estimator values as :func:`make_estimator` does (same
    errors), without building the estimator (no compiled kernels loaded: cheap in a client
    that only hands the file to workers)."""
    split_params(estimator_params(params_file, warn))


def make_estimator(params_file: str | None, warn=lambda s: None):
    """SoilStiffnessEstimator from the 'estimator' section of a parameter file (or defaults),
    see :func:`estimator_params`."""
    from .estimator import SoilStiffnessEstimator   # the compiled kernels: only when building one

    if not params_file:
        return SoilStiffnessEstimator()
    return SoilStiffnessEstimator.from_params(estimator_params(params_file, warn))
