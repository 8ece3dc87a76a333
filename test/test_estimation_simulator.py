"""Estimator accuracy on data from the project's physics core (RollerSimulator, 3DOF with loss of
contact) through the project's accelerometer model (2 % noise of the drum acceleration RMS,
0.5 m/s^2 offset, bias drift). Truth: the simulator's soil parameters."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from roller_twin.estimation.estimator import EstimatorConfig, SoilStiffnessEstimator
from roller_twin.model.machine import DD138
from roller_twin.model.profile import StepProfile
from roller_twin.model.sensors import measure_like_a_roller
from roller_twin.model.simulator import RollerSimulator
from roller_twin.model.soil import SoilParams
from roller_twin.streams import STATUS, VibrationBlock

from test_estimation_stream import as_bytes, split
from test_estimation_stream import run as run_blocks

FS = 2000.0
CS = 210e3


def record(soil, f, m0e0, duration, profile=None, speed=0.0, noise=0.02, offset=0.5,
           drift=0.01, seed=0, frame=True):
    """Simulate, then measure through SensorModel with noise relative to the drum RMS."""
    sim = RollerSimulator(DD138, soil, frequency=f, eccentric_moment=m0e0, travel_speed=speed,
                          profile=profile, sample_rate=FS)
    vib, truth = sim.advance(int(round(duration * FS)))
    measure_like_a_roller(vib, noise=noise, offset=offset, drift=drift, seed=seed)
    if not frame:
        vib.frame_acceleration = np.zeros(0)
    return vib, truth


def estimates(vib, **params):
    est = SoilStiffnessEstimator(EstimatorConfig.from_params(params))
    return [r for r in est.process(vib) if r.sample_count > 0]


@pytest.mark.parametrize("ks,f", [(20e6, 20.0), (60e6, 30.0), (100e6, 40.0), (40e6, 25.0),
                                  (100e6, 20.0)])
def test_steady_contact_within_3_percent(ks, f):
    vib, truth = record(SoilParams(ks=ks, cs=CS), f, 0.98, 12 / f, seed=int(ks / 1e6 + f))
    assert truth.in_contact.all()
    res = estimates(vib)
    assert len(res) >= 6 and all(r.valid for r in res), [r.reason for r in res]
    ks_err = np.array([r.ks / ks - 1 for r in res])
    cs_err = np.array([r.cs / CS - 1 for r in res])
    assert np.abs(ks_err).max() < 0.03, ks_err
    assert np.abs(cs_err).max() < 0.10, cs_err
    assert all(r.method == "regression" and r.contact_loss_fraction == 0.0 for r in res)
    # one sigma is honest: errors are well inside 3 sigma
    assert all(abs(r.ks - ks) < 3 * r.ks_uncertainty for r in res)


@pytest.mark.parametrize("ks,f", [(58e6, 27.0), (100e6, 30.0), (60e6, 25.0), (70e6, 35.0)])
def test_partial_loss_of_contact_within_5_percent(ks, f):
    vib, truth = record(SoilParams(ks=ks, cs=CS), f, 2.32, 0.4, seed=int(ks / 1e6 + f))
    true_loss = 1.0 - truth.in_contact.mean()
    assert 0.2 < true_loss < 0.7
    res = estimates(vib)
    assert len(res) >= 6 and all(r.valid for r in res), [r.reason for r in res]
    ks_err = np.array([r.ks / ks - 1 for r in res])
    assert np.abs(ks_err).max() < 0.05, ks_err
    assert all(r.status & STATUS["CONTACT_LOSS"] for r in res)
    loss = np.array([r.contact_loss_fraction for r in res])
    assert np.all(np.abs(loss - true_loss) < 0.08), (loss, true_loss)
    # the harmonic method assumes permanent contact: it is not the published one here
    assert all(r.method == "regression" for r in res)


@pytest.mark.parametrize("ks0,ks1,m0e0,f", [(40e6, 60e6, 0.98, 25.0), (40e6, 20e6, 0.98, 25.0),
                                            (60e6, 30e6, 2.32, 30.0), (60e6, 90e6, 2.32, 30.0),
                                            (40e6, 20e6, 0.98, 40.0)])   # soft, pooled
def test_step_of_50_percent_tracked_within_10_cycles(ks0, ks1, m0e0, f):
    x_step = 0.1   # m, at 1 m/s: the step reaches the drum at t = 0.1 s
    prof = StepProfile([x_step], [ks0, ks1], [CS, CS])
    vib, truth = record(SoilParams(ks=ks0, cs=CS), f, m0e0, 0.1 + 25 / f, profile=prof,
                        speed=1.0, seed=7)
    res = estimates(vib)
    i_step = int(x_step * FS)
    before = [r for r in res if r.first_sample_index + r.sample_count <= i_step]
    after = [r for r in res if r.first_sample_index >= i_step]
    assert all(abs(r.ks / ks0 - 1) < 0.05 for r in before[1:])
    settled = after[9:]          # from the 10th cycle after the step on
    assert len(settled) >= 10
    err = np.array([r.ks / ks1 - 1 for r in settled])
    assert all(r.valid for r in settled) and np.abs(err).max() < 0.05, err


JUMP_BAND = 0.15   # a valid estimate inside a jump-mode stretch: within 15 % of the soil's ks


def assert_flagged_or_in_band(res, ks):
    """Every estimate is either invalid with its reason, or valid and within JUMP_BAND of ks."""
    for r in res:
        if r.valid:
            assert abs(r.ks / ks - 1) < JUMP_BAND, (r.ks, r.reason)
        else:
            assert r.reason and r.status, r


def test_jump_mode_is_flagged_invalid():
    """Period-2 bouncing (200 MN/m, 35 Hz, 4 kg*m) and a chaotic/multi-period response
    (100 MN/m, 25 Hz, 2.32 kg*m). Both regimes amplify the last bits of the arithmetic (the
    BLAS kernel and SIMD paths of the CPU): where the cycles are cut and which single cycle
    happens to look periodic differs between machines. What is robust, and asserted: most of the
    stretch is flagged invalid with a reason, and an estimate that passes every check is
    within JUMP_BAND of the soil's ks (seen: up to 10.4 % low under other BLAS kernels)."""
    vib, truth = record(SoilParams(ks=200e6, cs=CS), 35.0, 4.0, 0.35, seed=3)
    assert truth.in_contact.mean() < 0.8        # the drum leaves the soil every cycle
    res = estimates(vib)
    assert len(res) >= 6 and sum(r.valid for r in res) <= len(res) // 3
    assert_flagged_or_in_band(res, 200e6)
    vib, truth = record(SoilParams(ks=100e6, cs=CS), 25.0, 2.32, 0.4, seed=3)
    res = estimates(vib)
    assert len(res) >= 6 and sum(r.valid for r in res) <= len(res) // 3
    assert_flagged_or_in_band(res, 100e6)
    assert all(r.valid or r.status & (STATUS["JUMP_MODE"] | STATUS["FIT_POOR"]) for r in res)


@pytest.mark.parametrize("law,kw", [("power", dict(k2=1.06)), ("lundberg", dict(E=100e6)),
                                    ("lundberg", dict(E=50e6))])
def test_nonlinear_soil_gives_tangent_stiffness_and_lundberg_modulus(law, kw):
    """For a nonlinear spring the published ks is the dynamic (tangent) stiffness about the
    static load, above the simulator's secant truth W/z0; for a Lundberg soil the modulus
    inverse recovers the soil's E."""
    from roller_twin.model.integrate import ModelSetup
    soil = SoilParams(ks=58e6, cs=CS, law=law, **kw)
    vib, truth = record(soil, 30.0, 0.98, 0.35, seed=5)
    res = estimates(vib)
    assert len(res) >= 6 and all(r.valid for r in res)
    setup = ModelSetup(DD138, soil, "3dof")
    tangent = float(soil.tangent_stiffness(setup.static_state()[0], DD138, soil.ks))
    secant = float(truth.ks[0])
    assert tangent > 1.02 * secant
    ks = np.array([r.ks for r in res])
    assert np.abs(ks / tangent - 1).max() < 0.03
    if law == "lundberg":
        e = np.array([r.e_modulus for r in res])
        assert np.abs(e / kw["E"] - 1).max() < 0.05, e


def test_missing_frame_channel_in_loss_of_contact():
    vib, _ = record(SoilParams(ks=58e6, cs=CS), 27.0, 2.32, 0.3, frame=False, seed=11)
    res = estimates(vib)
    assert len(res) >= 5
    assert all(r.valid and r.status & STATUS["NO_FRAME"] for r in res)
    assert all(abs(r.ks / 58e6 - 1) < 0.05 for r in res)


def test_block_split_identity_on_loss_of_contact_data():
    vib, _ = record(SoilParams(ks=58e6, cs=CS), 27.0, 2.32, 0.25, seed=2)

    def run(size):
        return as_bytes(run_blocks(split(vib, size))[0])

    assert run(1) == run(1000) == run(33)


def test_loss_of_contact_at_40_hz_error_statistics():
    """80 MN/m at 40 Hz, high m0e0: fewer samples per contact phase, so the per-cycle noise is
    larger (measured over 6 seeds: rms 2.2 %, worst 5.8 % of 54 cycles). Check rms and bias."""
    err = []
    for seed in range(3):
        vib, truth = record(SoilParams(ks=80e6, cs=CS), 40.0, 2.32, 12 / 40.0, seed=100 + seed)
        err += [r.ks / 80e6 - 1 for r in estimates(vib) if r.valid]
    err = np.array(err)
    assert err.size >= 24
    assert abs(err.mean()) < 0.015 and np.sqrt(np.mean(err**2)) < 0.03, err


def test_model_fit_identifies_soil_mass_in_loss_of_contact():
    """True ms = 0.1 md, prior 0.2 md: the prior biases ks by Omega^2 * 0.1 md (~+20 % here);
    the 3DOF model fit (method 3) identifies ms from the loss-of-contact cycles, and the
    regression redone with it is back near the truth. One 2-cycle window identifies ms to
    ~+-30 % (measured over seeds), i.e. ks to ~+-5 %: asserted over four noise seeds."""
    ks = 70e6
    errors, ms_errors = [], []
    for seed in range(1, 5):
        vib, _ = record(SoilParams(ks=ks, cs=CS, ms_ratio=0.1), 35.0, 2.32, 10 / 35.0, seed=seed)
        biased = estimates(vib)
        assert all(r.ks / ks - 1 > 0.1 and not r.soil_mass_identified for r in biased)
        res = estimates(vib, **{"model_fit.every": 3})
        fitted = [r for r in res if np.isfinite(r.ks_model_fit)]
        assert len(fitted) >= 2
        assert all(abs(r.ks_model_fit / ks - 1) < 0.08 for r in fitted)
        assert all(r.valid and r.soil_mass_identified
                   and r.status & STATUS["SOIL_MASS_IDENTIFIED"] for r in res)
        ms_errors += [r.soil_mass / (0.1 * DD138.drum_mass) - 1 for r in res]
        errors += [r.ks / ks - 1 for r in res]
    errors, ms_errors = np.abs(errors), np.abs(ms_errors)
    assert ms_errors.max() < 0.35, ms_errors
    assert errors.max() < 0.09 and np.median(errors) < 0.04, errors


def test_model_fit_in_steady_contact_matches_truth_with_the_prior():
    vib, _ = record(SoilParams(ks=60e6, cs=CS), 30.0, 0.98, 6 / 30.0, seed=2)
    res = estimates(vib, **{"model_fit.every": 2})
    fitted = [r for r in res if np.isfinite(r.ks_model_fit)]
    assert len(fitted) >= 2
    for r in fitted:
        assert abs(r.ks_model_fit / 60e6 - 1) < 0.02 and abs(r.cs_model_fit / CS - 1) < 0.05
        assert not r.soil_mass_identified        # not identifiable in steady contact


@pytest.mark.parametrize("f", [25.0, 33.0, 40.0])
def test_rocking_drum_centre_signal_gives_vertical_ks(f):
    """4DOF rocking (eccentric 0.3 m off centre, rocking mode ~30 Hz), steady state from the
    model's frequency response: the mean of the two drum-end accelerometers (= the axle centre)
    sees only the vertical mode, and the estimator recovers ks; one end sensor alone mixes in
    the roll and gives an apparent ks (its size depends on the rocking model's choices; with
    the defaults of 17:40 UTC, truth 58 MN/m: 43..139 MN/m at one end, 22..226 at the other,
    20-40 Hz)."""
    import math
    from roller_twin.model.rocking import RockingModel, frequency_response
    model = RockingModel(ks=58e6, cs=180e3, eccentric_offset=0.3)
    resp = frequency_response(model, [f], 0.98)
    w = 2 * math.pi * f
    n = int(0.3 * FS)
    th = w * np.arange(n) / FS

    def block(y):
        # q(t) = Im(Q e^{i w t}) positive down -> acceleration positive up = w^2 Im(Q e^{i w t})
        up = lambda body: w * w * np.imag(resp.point(y, body)[0] * np.exp(1j * th))
        return VibrationBlock(stamp_ns=0, first_index=0, sample_rate=FS, eccentric_moment=0.98,
                              drum_acceleration=up("drum"), frame_acceleration=up("frame"),
                              eccentric_angle=np.mod(th, 2 * math.pi),
                              excitation_frequency=np.full(n, f))

    right, left = block(+model.arm), block(-model.arm)
    centre = dataclasses.replace(
        right, drum_acceleration=0.5 * (right.drum_acceleration + left.drum_acceleration),
        frame_acceleration=0.5 * (right.frame_acceleration + left.frame_acceleration))
    res = estimates(centre)
    assert res and all(r.valid and abs(r.ks / 58e6 - 1) < 0.01 for r in res)


@pytest.mark.parametrize("ks,f", [(20e6, 30.0), (20e6, 40.0), (35e6, 40.0), (50e6, 40.0)])
def test_soft_soil_far_above_resonance_pooled_within_3_percent(ks, f):
    """Where the soil spring force is a small part of the drum inertia force, one cycle holds
    too little information for +-3 % with 2 % accelerometer noise. The fused frame term and
    the pooling of consistent cycles bring the published ks within 3 % from the 10th cycle of
    a run on (a run's start is a step from nothing: same settling as the step criterion)."""
    vib, truth = record(SoilParams(ks=ks, cs=CS), f, 0.98, 40 / f, seed=int(ks / 1e6 + 3 * f))
    assert truth.in_contact.all()
    res = estimates(vib)
    assert len(res) >= 35 and all(r.valid for r in res), [r.reason for r in res]
    settled = res[9:]
    err = np.array([r.ks / ks - 1 for r in settled])
    assert np.abs(err).max() < 0.03, err
    assert np.abs([r.cs / CS - 1 for r in settled]).max() < 0.10
    assert all(r.method == "regression" for r in res)
    assert np.median([r.pooled_cycles for r in settled]) >= 2
    # the per-cycle regressions stay in ks_regression; the pooled ks scatters less
    raw = np.array([r.ks_regression / ks - 1 for r in settled])
    assert err.std() < 0.75 * raw.std()
    # the same data with the measured frame term and no pooling (the first design) is worse
    old = estimates(vib, **{"frame.use": "measured", "pooling.max_cycles": 1})[9:]
    assert np.std([r.ks / ks - 1 for r in old]) > 1.8 * err.std()


def test_no_pooling_where_one_cycle_is_precise():
    """Stiff soil near resonance: one cycle is precise enough, nothing is pooled (no lag)."""
    vib, _ = record(SoilParams(ks=80e6, cs=CS), 30.0, 0.98, 12 / 30.0, seed=4)
    res = estimates(vib)
    assert all(r.valid and r.pooled_cycles == 1 and r.ks == r.ks_regression for r in res)


def test_mount_calibration_removes_a_wrong_mount_stiffness():
    """The estimator is configured with kdf 50 % too high. With the mount model alone ('model')
    the frame term is wrong by ~-0.5 kdf z_d, i.e. ks by ~-8 % at 20 MN/m; the 'fused' calibration
    on the measured frame finds the true Kc = kdf (1 + i eta) and removes the bias."""
    vib, _ = record(SoilParams(ks=20e6, cs=CS), 25.0, 0.98, 100 / 25.0, seed=9)
    wrong = {"machine.mount_stiffness": 1.5 * DD138.mount_stiffness}
    est = SoilStiffnessEstimator.from_params(dict(wrong))
    res = [r for r in est.process(vib) if r.sample_count > 0]
    true_k = complex(DD138.mount_stiffness, DD138.mount_stiffness * DD138.mount_loss_factor)
    k = est._mount.impedance
    assert abs(k.real / true_k.real - 1) < 0.05 and abs(k.imag / true_k.imag - 1) < 0.5, k
    assert est._mount.updates >= 95
    late = np.array([r.ks / 20e6 - 1 for r in res[50:]])
    assert all(r.valid for r in res[50:]) and np.abs(late).max() < 0.03, late
    model = SoilStiffnessEstimator.from_params(dict(wrong, **{"frame.use": "model"}))
    biased = np.array([r.ks / 20e6 - 1 for r in model.process(vib) if r.sample_count > 0][50:])
    assert biased.mean() < -0.05, biased.mean()   # Fc error -0.5 kdf z_d: ks low
