"""Tunable parameters of the soil stiffness estimator (specs, validation, config record).

Every tunable is a :class:`roller_twin.params.Param` in :data:`ESTIMATOR_PARAMS` (dotted names
become nested keys in ``config/estimator.yaml``). Machine constants are not here: they are
``machine.*`` keys handled by :class:`roller_twin.model.machine.MachineParams`;
:func:`split_params` separates both from one flat parameter dict (the node's parameter set).
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Mapping

from ..model.machine import MachineParams
from ..params import Param, validate

__all__ = ["ESTIMATOR_PARAMS", "EstimatorConfig", "split_params", "MACHINE_PREFIX"]

MACHINE_PREFIX = "machine."

ESTIMATOR_PARAMS: tuple[Param, ...] = (
    Param("window.mode", "cycle", "analysis interval: one estimate per 'cycle' group (segmented by "
          "the eccentric angle) or per fixed 'time' window", choices=("cycle", "time")),
    Param("window.cycles", 1, "excitation cycles per estimate (cycle mode)", "", min=1, max=100),
    Param("window.context_cycles", 1, "preceding cycles added to the harmonic fit (cycle mode); "
          ">= 1 makes the Omega/2 subharmonic (RMV, CCV, jump mode) observable", "", min=0, max=20),
    Param("window.duration", 0.2, "window length (time mode)", "s", min=0.005, max=10.0),
    Param("harmonics", 12, "harmonics of Omega in the drum/frame acceleration fit (capped below "
          "0.8 * Nyquist)", "", min=3, max=40),
    Param("frame_harmonics", 4, "harmonics of Omega kept in the frame acceleration (the mounts "
          "filter higher ones; fewer terms, less noise)", "", min=1, max=40),
    Param("trend_order", 2, "polynomial order of the offset/drift/slow-motion trend removed "
          "before integrating (0: offset only)", "", min=0, max=4),
    Param("soil_mass.ratio", 0.2, "prior apparent soil mass ms / md (used where ms is not "
          "identifiable, e.g. steady contact)", "", min=0.0, max=2.0),
    Param("soil_mass.prior_uncertainty", 0.0, "relative 1-sigma uncertainty of the ms prior, "
          "added to ks_uncertainty as Omega^2 * dms (0: ks is the stiffness for the configured "
          "apparent soil mass, and its uncertainty leaves the prior out; see "
          "estimation.uncertainty)", "", min=0.0, max=2.0),
    Param("uncertainty.loss_of_contact_error", 0.015, "relative 1-sigma model error of the "
          "loop-regression ks with loss of contact (the samples miss the re-contact impact, "
          "whose restoration is approximate), reached at a contact-loss fraction of 0.2 "
          "(linear below, 0 in contact); calibrated on simulated passes "
          "(bench/bench_accuracy_map.py)", "", min=0.0, max=1.0),
    Param("soil_mass.identify", False, "try to identify ms by the loop regression in "
          "loss-of-contact cycles (off by default: the integrated displacement's small "
          "systematic errors leak into ms, see the report)"),
    Param("soil_mass.max_relative_error", 0.15, "identified ms accepted when its 1-sigma error "
          "is below this fraction of md", "", min=0.0, max=1.0, min_exclusive=True),
    Param("contact.threshold", 0.05, "contact when Fc > threshold * static weight (and > 3 "
          "sigma of the force noise)", "", min=0.0, max=0.5),
    Param("contact.min_fraction", 0.25, "minimum fraction of the interval in contact for the "
          "loop regression", "", min=0.05, max=1.0),
    Param("steady.frequency_tolerance", 0.02, "relative frequency spread above which the "
          "interval is NOT_STEADY (invalid)", "", min=0.0, max=1.0, min_exclusive=True),
    Param("steady.eccentric_moment_tolerance", 0.05, "relative spread of the eccentric moment "
          "(block values) above which the interval is NOT_STEADY (invalid); a controller ramping "
          "m0e0 at its rate limit changes it by a few % per cycle, which the time-domain loop "
          "regression follows (Fc uses each block's m0e0)", "", min=0.0, max=1.0),
    Param("jump.rmv_threshold", 0.15, "RMV = A(Omega/2)/A(Omega) above which JUMP_MODE is set "
          "(with loss of contact in the interval; without it is a transient)",
          "", min=0.0, max=10.0, min_exclusive=True),
    Param("subharmonic_rmv", 0.15, "RMV above which the integration fit includes the Omega/2 "
          "family (period-2 motion: jump mode or a decaying transient)", "", min=0.0),
    Param("jump.invalidate", True, "estimates in jump mode are flagged invalid"),
    Param("min_frequency", 5.0, "lowest excitation frequency analysed; also bounds the cycle "
          "length (no wrap of the eccentric angle within 1/min_frequency -> LOW_AMPLITUDE)",
          "Hz", min=0.5, max=100.0),
    Param("min_amplitude", 2.0e-5, "drum amplitude below which the vibration is too small to "
          "analyse (LOW_AMPLITUDE)", "m", min=0.0),
    Param("saturation_level", 490.3325, "accelerometer range: |a| >= 0.999 * level is SATURATED "
          "(0 disables)", "m/s^2", min=0.0),
    Param("stamp_tolerance", 0.001, "tolerated deviation of a block stamp from "
          "first_index / sample_rate before it counts as a timestamp jump", "s", min=0.0),
    Param("fit.min_quality", 0.97, "minimum R^2 of the loop regression (else FIT_POOR, invalid)",
          "", min=0.0, max=1.0),
    Param("fit.max_residual", 0.12, "harmonic-fit residual RMS / drum acceleration RMS above "
          "which the response is not periodic over the window (transient, jump or chaotic "
          "motion): FIT_POOR, invalid", "", min=0.0, min_exclusive=True),
    Param("fit.transient_factor", 2.5, "a harmonic-fit residual this many times the running "
          "median of the last 16 intervals marks a transient (FIT_POOR, invalid)", "",
          min=1.0),
    Param("fit.residual_floor", 0.03, "residual ratio below which the transient test never "
          "fires (noise-free data)", "", min=0.0),
    Param("fit.max_disagreement", 0.1, "in full contact the loop regression and the corrected "
          "harmonic method must agree within this fraction (else FIT_POOR, invalid)", "",
          min=0.0, min_exclusive=True),
    Param("frame.missing", "model", "frame channel missing: 'model' predicts the frame "
          "acceleration from the drum through the mounts (flag NO_FRAME, still valid), "
          "'invalid' rejects the estimate", choices=("model", "invalid")),
    Param("frame.use", "fused", "frame term mf z''_f of the contact force: 'fused' predicts it from "
          "the drum through the mount model whose impedance kdf (1 + i eta) is calibrated on the "
          "measured frame (see estimation.mount), 'measured' takes the measured frame's low "
          "harmonics (carries ~1.7x the drum's accelerometer noise into Fc), 'model' the "
          "configured mount constants only", choices=("fused", "measured", "model")),
    Param("frame.mount_prior_uncertainty", 0.1, "relative 1-sigma uncertainty of the configured "
          "mount impedance (prior of the 'fused' calibration; 0: trust it exactly)", "",
          min=0.0, max=10.0),
    Param("frame.mount_memory", 300, "intervals over which the mount calibration forgets old "
          "data (exponential); the impedance in force is renewed before every interval", "",
          min=1, max=1000000),
    Param("pooling.target_uncertainty", 0.006, "published ks/cs pool the per-interval regressions "
          "of the latest consistent valid intervals until the relative 1-sigma noise of ks is "
          "below this (0: no pooling, one interval per estimate)", "", min=0.0, max=1.0),
    Param("pooling.max_cycles", 12, "most intervals pooled into one published ks/cs "
          "(1: no pooling)", "", min=1, max=100),
    Param("pooling.consistency_sigma", 4.0, "an older interval is pooled only while its ks agrees "
          "with the newer pooled ones within this many combined sigmas (else: a change of the "
          "soil, pooling restarts from the new intervals)", "", min=0.5, max=100.0),
    Param("pooling.noise_factor", 1.0, "scale from the regression's standard error of ks to the "
          "actual scatter of the per-interval ks (simulated white accelerometer noise: 0.7-0.9 in "
          "soft soil far above resonance, where pooling acts, ~2 in stiff soil, where it does not)",
          "", min=0.1, max=10.0),
    Param("model_fit.every", 0, "run the 3DOF model inverse fit (method 3, ~50-200 ms) on every "
          "N-th analysed interval (0: off)", "", min=0, max=1000000),
    Param("model_fit.harmonics", 6, "drum acceleration harmonics matched by the model fit", "",
          min=1, max=20),
    Param("model_fit.identify_soil_mass", True, "let the model fit identify ms/md in "
          "loss-of-contact intervals (then the loop regression is redone with it)"),
    Param("model_fit.min_loss_fraction", 0.15, "contact-loss fraction from which the model fit "
          "identifies ms (grazing contact resolves it poorly)", "", min=0.0, max=1.0),
    Param("model_fit.carry_soil_mass", True, "an identified ms replaces the prior for the "
          "following intervals (until reset)"),
    Param("modulus.poisson_ratio", 0.25, "Poisson ratio nu of the soil for the Lundberg "
          "modulus", "", min=0.0, max=0.49),
)


@dataclass(frozen=True)
class EstimatorConfig:
    """Validated estimator settings (attribute names: dots of the parameter names -> '_')."""

    window_mode: str = "cycle"
    window_cycles: int = 1
    window_context_cycles: int = 1
    window_duration: float = 0.2
    harmonics: int = 12
    frame_harmonics: int = 4
    trend_order: int = 2
    soil_mass_ratio: float = 0.2
    soil_mass_prior_uncertainty: float = 0.0
    uncertainty_loss_of_contact_error: float = 0.015
    soil_mass_identify: bool = False
    soil_mass_max_relative_error: float = 0.15
    contact_threshold: float = 0.05
    contact_min_fraction: float = 0.25
    steady_frequency_tolerance: float = 0.02
    steady_eccentric_moment_tolerance: float = 0.05
    jump_rmv_threshold: float = 0.15
    subharmonic_rmv: float = 0.15
    jump_invalidate: bool = True
    min_frequency: float = 5.0
    min_amplitude: float = 2.0e-5
    saturation_level: float = 490.3325
    stamp_tolerance: float = 0.001
    fit_min_quality: float = 0.97
    fit_max_residual: float = 0.12
    fit_transient_factor: float = 2.5
    fit_residual_floor: float = 0.03
    fit_max_disagreement: float = 0.1
    frame_missing: str = "model"
    frame_use: str = "fused"
    frame_mount_prior_uncertainty: float = 0.1
    frame_mount_memory: int = 300
    pooling_target_uncertainty: float = 0.006
    pooling_max_cycles: int = 12
    pooling_consistency_sigma: float = 4.0
    pooling_noise_factor: float = 1.0
    model_fit_every: int = 0
    model_fit_harmonics: int = 6
    model_fit_identify_soil_mass: bool = True
    model_fit_min_loss_fraction: float = 0.15
    model_fit_carry_soil_mass: bool = True
    modulus_poisson_ratio: float = 0.25

    def __post_init__(self):
        validate(ESTIMATOR_PARAMS, self.to_params(), source="EstimatorConfig")

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None = None, source: str = "estimator parameters"
                    ) -> "EstimatorConfig":
        """Build from a flat dict of dotted names (unknown keys rejected, defaults filled in)."""
        full = validate(ESTIMATOR_PARAMS, dict(values or {}), source=source)
        return cls(**{name.replace(".", "_"): v for name, v in full.items()})

    def to_params(self) -> dict[str, Any]:
        """Flat dict of dotted parameter names."""
        by_attr = {p.name.replace(".", "_"): p.name for p in ESTIMATOR_PARAMS}
        return {by_attr[f.name]: getattr(self, f.name) for f in fields(self)}


def split_params(values: Mapping[str, Any]) -> tuple[EstimatorConfig, MachineParams]:
    """Split one flat parameter dict into (estimator config, machine constants ``machine.*``)."""
    mine = {k: v for k, v in values.items() if not k.startswith(MACHINE_PREFIX)}
    machine = MachineParams.from_params(values, prefix=MACHINE_PREFIX)
    return EstimatorConfig.from_params(mine), machine
