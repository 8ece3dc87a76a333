"""The interval analysis: one window of clean samples in, one typed result out."""
from __future__ import annotations

import math
from typing import NamedTuple

from ..model.machine import MachineParams
from .analysis import analyse_interval as _analyse, warm_up
from .buffer import Window
from .config import EstimatorConfig

__all__ = ["IntervalPrior", "Diagnostics", "IntervalResult", "analyse_interval", "warm_up"]


class IntervalPrior(NamedTuple):
    """What an interval's analysis takes from the stream before it."""

    soil_mass: float | None = None          # kg, ms identified earlier (None: the prior ratio)
    residual_reference: float | None = None  # running median harmonic-fit residual ratio
    mount_impedance: complex | None = None   # N/m, Kc in force (None: configured constants)
    run_model_fit: bool = False


class Diagnostics(NamedTuple):
    """What the stream keeps from an interval besides its published fields."""

    residual_ratio: float = math.nan
    ks_noise_std: float = math.nan
    mount_calibrates: bool = False
    mount_impedance: complex = complex(math.nan, math.nan)
    mount_impedance_std: float = math.nan
    identified_soil_mass: float | None = None


class IntervalResult(NamedTuple):
    fields: dict
    diagnostics: Diagnostics


_NO_CALIBRATION = None


def analyse_interval(window: Window, context: int, sample_rate: float, cfg: EstimatorConfig,
                     machine: MachineParams, prior: IntervalPrior) -> IntervalResult:
    from ..streams import STATUS
    frame = window.frame if window.frame_ok.all() else None
    res = _analyse(window.drum, frame, window.theta, window.freq, window.m0e0, sample_rate,
                   context, cfg, machine, saturated=window.sat[context:],
                   run_model_fit=prior.run_model_fit, soil_mass=prior.soil_mass,
                   residual_reference=prior.residual_reference,
                   mount_impedance=prior.mount_impedance)
    no_cal = (STATUS["NOT_STEADY"] | STATUS["JUMP_MODE"] | STATUS["SATURATED"]
              | STATUS["FIT_POOR"])
    mk = res.pop("_mount_k", None)
    mk_std = res.pop("_mount_k_std", math.nan)
    d = Diagnostics(residual_ratio=res.pop("_residual", math.nan),
                    ks_noise_std=res.pop("_ks_noise_std", math.nan),
                    mount_calibrates=mk is not None and not res["status"] & no_cal,
                    mount_impedance=mk if mk is not None else complex(math.nan, math.nan),
                    mount_impedance_std=mk_std,
                    identified_soil_mass=res.pop("_identified_soil_mass", None))
    return IntervalResult(res, d)
