"""Tunable parameters of the soil stiffness estimator (specs, validation, config record).

Every tunable is declared once, as a :func:`roller_twin.params.param` field of
:class:`EstimatorConfig` (attribute = the dotted name with '_'; dotted names become nested keys
in ``config/estimator.yaml``); :data:`ESTIMATOR_PARAMS` is derived from the fields, followed by
the sensor chain's ``sensor_chain.*`` (declared once in :mod:`roller_twin.model.sensor_chain`,
shared with the simulator: what the user declares about the DAQ; the record's
``sensor_chain`` field). Machine constants are not here: they are ``machine.*`` keys handled by
:class:`roller_twin.model.machine.MachineParams`; :func:`split_params` separates both from one
flat parameter dict (the node's parameter set).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from ..model.machine import MachineParams
from ..model.sensor_chain import SENSOR_CHAIN_PARAMS, SENSOR_CHAIN_PREFIX, SensorChain
from ..params import Param, param, record_from_params, record_params, record_values, validate_record

__all__ = ["ESTIMATOR_PARAMS", "EstimatorConfig", "split_params", "MACHINE_PREFIX"]

MACHINE_PREFIX = "machine."


@dataclass(frozen=True)
class EstimatorConfig:
    """Validated estimator settings (attribute names: dots of the parameter names -> '_')."""

    window_mode: str = param(
        "cycle", "analysis interval: one estimate per 'cycle' group (segmented by the eccentric "
        "angle) or per fixed 'time' window", name="window.mode", choices=("cycle", "time"))
    window_cycles: int = param(
        1, "excitation cycles per estimate (cycle mode)", "", name="window.cycles", min=1, max=100)
    window_context_cycles: int = param(
        1, "preceding cycles added to the harmonic fit (cycle mode); >= 1 makes the Omega/2 "
        "subharmonic (RMV, CCV, jump mode) observable", "", name="window.context_cycles", min=0,
        max=20)
    window_single_cycle_agreement: float = param(
        3.0, "a window not periodic in loss of contact (the drum settling into a new limit "
        "cycle, consecutive cycles differ): the interval analysed alone is published when it "
        "and its context cycle, analysed alone, lose contact and their ks agree within this "
        "many combined random sigmas (cycle mode, context_cycles >= 1; 0: off)", "",
        name="window.single_cycle_agreement", min=0.0, max=100.0)
    window_duration: float = param(
        0.2, "window length (time mode)", "s", name="window.duration", min=0.005, max=10.0)
    harmonics: int = param(
        12, "harmonics of Omega in the drum/frame acceleration fit (capped below 0.8 * Nyquist)",
        "", min=3, max=40)
    frame_harmonics: int = param(
        4, "harmonics of Omega kept in the frame acceleration (the mounts filter higher "
        "ones; fewer terms, less noise)", "", min=1, max=40)
    trend_order: int = param(
        2, "polynomial order of the offset/drift/slow-motion trend removed before "
        "integrating (0: offset only)", "", min=0, max=4)
    soil_mass_ratio: float = param(
        0.2, "prior apparent soil mass ms / md (used where ms is not identifiable, e.g. steady "
        "contact)", "", name="soil_mass.ratio", min=0.0, max=2.0)
    soil_mass_prior_uncertainty: float = param(
        0.0, "relative 1-sigma uncertainty of the ms prior, added to ks_uncertainty as Omega^2 "
        "* dms (0: ks is the stiffness for the configured apparent soil mass, and its "
        "uncertainty leaves the prior out; see estimation.uncertainty)", "",
        name="soil_mass.prior_uncertainty", min=0.0, max=2.0)
    uncertainty_noise_factor: float = param(
        0.82, "actual scatter of the loop-regression ks / its least-squares standard error (the "
        "regressors z, z' are harmonic fits of the same noisy drum signal as Fc: errors in "
        "variables, residuals not white); calibrated on simulated steady contact "
        "(bench/bench_accuracy_map.py, see estimation.uncertainty)", "",
        name="uncertainty.noise_factor", min=0.1, max=10.0)
    uncertainty_noise_bias: float = param(
        0.3, "slowly varying error of ks (over the seconds a pool spans: sensor bias drift and "
        "the noise's low frequencies through the integration), as a fraction of the "
        "calibrated per-cycle noise sigma; does not average over pooled cycles", "",
        name="uncertainty.noise_bias", min=0.0, max=10.0)
    uncertainty_loss_of_contact_bias: float = param(
        0.008, "relative 1-sigma systematic model error of the loop-regression ks with loss of "
        "contact (the samples miss the re-contact impact, whose restoration is approximate; "
        "does not average over pooled cycles), reached at a contact-loss fraction of 0.2 "
        "(linear below, 0 in contact); calibrated on simulated passes "
        "(bench/bench_accuracy_map.py)", "", name="uncertainty.loss_of_contact_bias", min=0.0,
        max=1.0)
    uncertainty_loss_of_contact_scatter: float = param(
        0.012, "relative 1-sigma cycle-to-cycle model error of the loop-regression ks with loss "
        "of contact (averages over pooled cycles), ramped in like the bias", "",
        name="uncertainty.loss_of_contact_scatter", min=0.0, max=1.0)
    uncertainty_transient_error: float = param(
        0.5, "ks error per inertia force of the transient (non-periodic) drum response: "
        "sigma_transient = c_t (md + ms) Omega^2 sqrt(max(rho^2 - (m rho_ref)^2, 0)), rho the "
        "harmonic-fit residual / drum RMS, rho_ref its running median (0: no transient term; "
        "see estimation.uncertainty)", "", name="uncertainty.transient_error", min=0.0, max=10.0)
    uncertainty_transient_margin: float = param(
        1.5, "m of sigma_transient: residual ratios up to m times the running median count as "
        "steady (their scatter between steady intervals)", "",
        name="uncertainty.transient_margin", min=1.0, max=10.0)
    soil_mass_identify: bool = param(
        False, "try to identify ms by the loop regression in loss-of-contact cycles (off by "
        "default: the integrated displacement's small systematic errors leak into ms, see "
        "the report)", name="soil_mass.identify")
    soil_mass_max_relative_error: float = param(
        0.15, "identified ms accepted when its 1-sigma error is below this fraction of md", "",
        name="soil_mass.max_relative_error", min=0.0, max=1.0, min_exclusive=True)
    contact_threshold: float = param(
        0.05, "contact when Fc > threshold * static weight (and > 3 sigma of the force noise)", "",
        name="contact.threshold", min=0.0, max=0.5)
    contact_min_fraction: float = param(
        0.25, "minimum fraction of the interval in contact for the loop regression", "",
        name="contact.min_fraction", min=0.05, max=1.0)
    steady_frequency_tolerance: float = param(
        0.02, "relative frequency spread above which the interval is NOT_STEADY (invalid)", "",
        name="steady.frequency_tolerance", min=0.0, max=1.0, min_exclusive=True)
    steady_eccentric_moment_tolerance: float = param(
        0.05, "relative spread of the eccentric moment (block values) above which the interval "
        "is NOT_STEADY (invalid); a controller ramping m0e0 at its rate limit changes it "
        "by a few % per cycle, which the time-domain loop regression follows (Fc uses "
        "each block's m0e0)", "", name="steady.eccentric_moment_tolerance", min=0.0, max=1.0)
    jump_rmv_threshold: float = param(
        0.15, "RMV = A(Omega/2)/A(Omega) above which JUMP_MODE is set (with loss of contact in "
        "the interval; without it is a transient)", "", name="jump.rmv_threshold", min=0.0,
        max=10.0, min_exclusive=True)
    subharmonic_rmv: float = param(
        0.15, "RMV above which the integration fit includes the Omega/2 family (period-2 "
        "motion: jump mode or a decaying transient)", "", min=0.0)
    jump_invalidate: bool = param(
        True, "estimates in jump mode are flagged invalid", name="jump.invalidate")
    min_frequency: float = param(
        5.0, "lowest excitation frequency analysed; also bounds the cycle length (no wrap of "
        "the eccentric angle within 1/min_frequency -> LOW_AMPLITUDE)", "Hz", min=0.5, max=100.0)
    min_amplitude: float = param(
        2.0e-5, "drum amplitude below which the vibration is too small to analyse (LOW_AMPLITUDE)",
        "m", min=0.0)
    saturation_level: float = param(
        490.3325, "accelerometer range: |a| >= 0.999 * level is SATURATED (0 disables)", "m/s^2",
        min=0.0)
    stamp_tolerance: float = param(
        0.001, "tolerated deviation of a block stamp from first_index / sample_rate before it "
        "counts as a timestamp jump", "s", min=0.0)
    fit_min_quality: float = param(
        0.97, "minimum R^2 of the loop regression (else FIT_POOR, invalid)", "",
        name="fit.min_quality", min=0.0, max=1.0)
    fit_max_residual: float = param(
        0.12, "harmonic-fit residual RMS / drum acceleration RMS above which the response is "
        "not periodic over the window (transient, jump or chaotic motion): FIT_POOR, invalid", "",
        name="fit.max_residual", min=0.0, min_exclusive=True)
    fit_transient_factor: float = param(
        2.5, "a harmonic-fit residual this many times the running median of the last 16 "
        "intervals marks a transient (FIT_POOR, invalid)", "", name="fit.transient_factor", min=1.0)
    fit_max_transient_error: float = param(
        0.05, "a residual above transient_factor x the running median marks a transient only "
        "while the transient's 1-sigma error of ks (estimation.uncertainty, sigma_transient) "
        "exceeds this fraction of ks (0: always; the stale median after a change into loss of "
        "contact, whose steady residual is ~2x the contact one, would otherwise reject "
        "good cycles)", "", name="fit.max_transient_error", min=0.0, max=10.0)
    fit_residual_floor: float = param(
        0.03, "residual ratio below which the transient test never fires (noise-free data)", "",
        name="fit.residual_floor", min=0.0)
    fit_max_disagreement: float = param(
        0.1, "in full contact the loop regression and the corrected harmonic method must agree "
        "within this fraction (else FIT_POOR, invalid)", "", name="fit.max_disagreement", min=0.0,
        min_exclusive=True)
    frame_missing: str = param(
        "model", "frame channel missing: 'model' predicts the frame acceleration from the drum "
        "through the mounts (flag NO_FRAME, still valid), 'invalid' rejects the estimate",
        name="frame.missing", choices=("model", "invalid"))
    frame_use: str = param(
        "fused", "frame term mf z''_f of the contact force: 'fused' predicts it from the drum "
        "through the mount model whose impedance kdf (1 + i eta) is calibrated on the "
        "measured frame (see estimation.mount), 'measured' takes the measured frame's low "
        "harmonics (carries ~1.7x the drum's accelerometer noise into Fc), 'model' the "
        "configured mount constants only", name="frame.use", choices=("fused", "measured", "model"))
    frame_mount_prior_uncertainty: float = param(
        0.1, "relative 1-sigma uncertainty of the configured mount impedance (prior of the "
        "'fused' calibration; 0: trust it exactly)", "", name="frame.mount_prior_uncertainty",
        min=0.0, max=10.0)
    frame_mount_memory: int = param(
        300, "intervals over which the mount calibration forgets old data (exponential); the "
        "impedance in force is renewed before every interval", "", name="frame.mount_memory", min=1,
        max=1000000)
    pooling_target_uncertainty: float = param(
        0.005, "published ks/cs pool the per-interval regressions of the latest consistent valid "
        "intervals until the relative random 1-sigma of ks (noise and cycle-to-cycle model "
        "error) is below this (0: no pooling, "
        "one interval per estimate)", "", name="pooling.target_uncertainty", min=0.0, max=1.0)
    pooling_max_cycles: int = param(
        12, "most intervals pooled into one published ks/cs (1: no pooling)", "",
        name="pooling.max_cycles", min=1, max=100)
    pooling_consistency_sigma: float = param(
        4.0, "a new interval that differs from the pool before it by more than this many "
        "combined sigmas marks a change of the soil: the pool restarts from the new interval", "",
        name="pooling.consistency_sigma", min=0.5, max=100.0)
    model_fit_every: int = param(
        0, "run the 3DOF model inverse fit (method 3, ~50-200 ms) on every N-th analysed "
        "interval (0: off)", "", name="model_fit.every", min=0, max=1000000)
    model_fit_harmonics: int = param(
        6, "drum acceleration harmonics matched by the model fit", "", name="model_fit.harmonics",
        min=1, max=20)
    model_fit_identify_soil_mass: bool = param(
        True, "let the model fit identify ms/md in loss-of-contact intervals (then the loop "
        "regression is redone with it)", name="model_fit.identify_soil_mass")
    model_fit_min_loss_fraction: float = param(
        0.15, "contact-loss fraction from which the model fit identifies ms (grazing contact "
        "resolves it poorly)", "", name="model_fit.min_loss_fraction", min=0.0, max=1.0)
    model_fit_carry_soil_mass: bool = param(
        True, "an identified ms replaces the prior for the following intervals (until reset)",
        name="model_fit.carry_soil_mass")
    modulus_poisson_ratio: float = param(
        0.25, "Poisson ratio nu of the soil for the Lundberg modulus", "",
        name="modulus.poisson_ratio", min=0.0, max=0.49)
    compensation_min_gain: float = param(
        0.2, "declared sensor chain: a harmonic the declared filter attenuates below this gain "
        "|H| is not divided back (that would amplify its noise by 1/|H|): the harmonic fit "
        "stops before it, and an interval that needs it (the fundamental; in loss of contact "
        "every harmonic up to 'harmonics', for the re-contact impact) is invalid with the "
        "reason (see estimation.compensation)", "", name="compensation.min_gain", min=0.01,
        max=1.0)
    compensation_impact_guard: float = param(
        0.002, "declared drum filter, loss of contact: this long after the re-contact impact "
        "the rebuilt samples stay out of the loop regression (see estimation.impact)", "s",
        name="compensation.impact_guard", min=0.0, max=0.05)
    compensation_impact_memory: int = param(
        8, "declared drum filter, loss of contact: the re-contact impulse (velocity, "
        "acceleration and slope jumps) is pooled over about this many intervals (restarted by "
        "a change; 1: each interval alone; see estimation.impact)", "",
        name="compensation.impact_memory", min=1, max=1000)
    sensor_chain: SensorChain = field(default_factory=SensorChain)   # sensor_chain.* (declared there)

    def __post_init__(self):
        validate_record(self, "EstimatorConfig")
        if not isinstance(self.sensor_chain, SensorChain):
            raise TypeError(f"sensor_chain must be a SensorChain, got {type(self.sensor_chain).__name__}")

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None = None, source: str = "estimator parameters"
                    ) -> "EstimatorConfig":
        """Build from a flat dict of dotted names (unknown keys rejected, defaults filled in);
        the ``sensor_chain.*`` keys build the chain (:class:`~roller_twin.model.sensor_chain.SensorChain`)."""
        values = dict(values or {})
        chain = {k: values.pop(k) for k in list(values) if k.startswith(SENSOR_CHAIN_PREFIX)}
        return record_from_params(cls, values, source=source,
                                  sensor_chain=SensorChain.from_params(chain, source=source))

    def to_params(self) -> dict[str, Any]:
        """Flat dict of dotted parameter names."""
        return {**record_values(self), **self.sensor_chain.to_params()}


ESTIMATOR_PARAMS: tuple[Param, ...] = record_params(EstimatorConfig) + SENSOR_CHAIN_PARAMS


def split_params(values: Mapping[str, Any]) -> tuple[EstimatorConfig, MachineParams]:
    """Split one flat parameter dict into (estimator config, machine constants ``machine.*``)."""
    mine = {k: v for k, v in values.items() if not k.startswith(MACHINE_PREFIX)}
    machine = MachineParams.from_params(values, prefix=MACHINE_PREFIX)
    return EstimatorConfig.from_params(mine), machine
