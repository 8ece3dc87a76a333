"""The estimator with a declared sensor chain (roller_twin.estimation.compensation, .impact) on
data the simulator made through that chain (roller_twin.model.daq): with the chain declared,
ks comes back to the ideal sensors' accuracy (same physics, same noise), in contact and in loss
of contact; the contact-loss fraction and cs with it; the phase lag and CMV are the true
motion's (its harmonics computed here from the whole-run integrator, re-contact impulse
included);
harmonics the chain attenuates too much are reasons, not bias; and the estimates do not
depend on how the samples are split into blocks."""
from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from roller_twin.estimation.estimator import EstimatorConfig, SoilStiffnessEstimator
from roller_twin.model.integrate import simulate
from roller_twin.model.sensor_chain import SensorChain
from roller_twin.model.sensors import measure_like_a_roller
from roller_twin.model.simulator import RollerSimulator
from roller_twin.model.soil import SoilParams

from test_estimation_stream import as_bytes, split
from test_estimation_stream import run as run_blocks

FS = 2000.0
KS = 58e6
CASES = {"contact": (26.0, 0.98), "loss": (25.0, 2.32)}


def chain(kind="none", order=2, cutoff=250.0, delay=0.0, angle=0.0):
    return SensorChain(drum_filter=kind, drum_order=order, drum_cutoff=cutoff, drum_delay=delay,
                       frame_filter=kind, frame_order=order, frame_cutoff=cutoff, frame_delay=delay,
                       angle_delay=angle)


def record(case, daq, duration=1.0, seed=0):
    """The twin's pass through the DAQ ``daq``, measured like a roller (2 % noise of the drum RMS,
    0.5 m/s^2 offset, bias drift)."""
    f, me = CASES[case]
    sim = RollerSimulator(soil=SoilParams(ks=KS, cs=210e3), frequency=f, eccentric_moment=me, chain=daq)
    vib, truth = sim.advance(int(round(duration * FS)))
    return measure_like_a_roller(vib, seed=seed), truth


def estimates(vib, declared):
    params = {"sensor_chain." + k.replace("_", ".", 1): v for k, v in vars(declared).items()}
    est = SoilStiffnessEstimator(EstimatorConfig.from_params(params))
    return [r for r in est.process(vib) + est.flush() if r.sample_count > 0]


def summary(res):
    valid = [r for r in res if r.valid]
    err = np.array([r.ks / KS - 1.0 for r in valid])
    mean = (lambda name: float(np.mean([getattr(r, name) for r in valid]))) if valid else (lambda name: math.nan)
    return dict(valid=len(valid), mape=100 * float(np.mean(np.abs(err))) if valid else math.inf,
                phase=mean("phase_lag"), loss=mean("contact_loss_fraction"), cs=mean("cs"), cmv=mean("cmv"))


def true_motion(case):
    """(phase lag rad, CMV) of the true drum acceleration on the settled orbit: its smooth
    part (whole-run integrator, 100 kHz) plus the re-contact impulse dv delta (harmonics
    2 dv / T); phase lag of the drum's lowest point behind the eccentric's (the estimator's
    phase_lag), CMV = 300 A(2) / A(1)."""
    f, me = CASES[case]
    n = 4000
    tr = simulate(soil=SoilParams(ks=KS, cs=210e3), t_end=1.0 / f, frequency=f, eccentric_moment=me,
                  initial="steady", theta0=0.0, t_eval=np.arange(n) / (n * f))
    A = 2.0 * np.fft.rfft(-tr.ad)[:3] / n          # a_up = Re(sum A_k e^{i k theta})
    for t_e in tr.events_t[tr.events_kind == 2]:
        i = np.searchsorted(tr.t, t_e)
        dv_up = -(tr.vd[i] - tr.vd[i - 1])
        A += dv_up * 2.0 * f * np.exp(-1j * np.arange(3) * 2.0 * math.pi * f * t_e)
    lag = cmath.phase(-1j) - cmath.phase(A[1])        # Fe1 = -i m0e0 W^2, z_d1 = A_1 / W^2
    return (lag + 0.5 * math.pi) % (2.0 * math.pi) - 0.5 * math.pi, 300.0 * abs(A[2]) / abs(A[1])


DAQS = {"butterworth 2 @ 250 Hz, 0.5 ms late (issue 23)": chain("butterworth", 2, 250.0, 5e-4),
        "bessel 4 @ 150 Hz, 2 ms late": chain("bessel", 4, 150.0, 2e-3),
        "butterworth 4 @ 400 Hz, 1 ms late, angle 0.5 ms late": chain("butterworth", 4, 400.0, 1e-3, 5e-4)}


@pytest.fixture(scope="module")
def ideal():
    return {case: summary(estimates(record(case, SensorChain())[0], SensorChain())) for case in CASES}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("name", list(DAQS))
def test_the_declared_chain_gives_back_the_ideal_accuracy(ideal, case, name):
    daq = DAQS[name]
    vib, truth = record(case, daq)
    assert (truth.in_contact.all()) == (case == "contact")
    ref, undeclared, declared = ideal[case], summary(estimates(vib, SensorChain())), summary(estimates(vib, daq))
    assert declared["valid"] >= ref["valid"] - 1
    assert declared["mape"] <= ref["mape"] + 0.5, (declared, ref)
    lag, cmv = true_motion(case)
    assert abs(declared["phase"] - lag) < 0.005            # rad (0.3 deg): the controller's set point
    assert abs(declared["loss"] - ref["loss"]) < 0.03
    assert abs(declared["cs"] / ref["cs"] - 1.0) < 0.03
    # undeclared, the same data are off (ks or phase) or invalid
    assert (undeclared["valid"] < ref["valid"] // 2 or undeclared["mape"] > ref["mape"] + 1.0
            or abs(undeclared["phase"] - ref["phase"]) > 0.05), undeclared
    if case == "loss":   # CMV of the true motion, the re-contact impulse included
        assert abs(declared["cmv"] / cmv - 1.0) < 0.08
    else:                # a linear soil in contact has no 2nd harmonic: CMV is the noise's, as ideal
        assert abs(declared["cmv"] - ref["cmv"]) < 0.1


def test_attenuated_harmonics_are_reasons_not_bias():
    """Butterworth 4 @ 150 Hz: harmonic 9 (225 Hz) of 25 Hz is below |H| 0.2, so loss of contact
    (the impact needs all 12 harmonics) is invalid with the reason; contact (fewer harmonics,
    the fundamental passes) stays valid and accurate. A filter that hides the fundamental:
    invalid."""
    daq = chain("butterworth", 4, 150.0)
    res = estimates(record("loss", daq)[0], daq)
    assert res and not any(r.valid for r in res[:-1])
    assert "harmonic 9 (225 Hz)" in res[0].reason and "compensation.min_gain 0.2" in res[0].reason
    contact = summary(estimates(record("contact", daq)[0], daq))
    assert contact["valid"] >= 20 and contact["mape"] < 1.0
    low = chain("bessel", 8, 10.0)
    res = estimates(record("contact", low, duration=0.3)[0], low)
    assert res and not any(r.valid for r in res)
    assert "attenuates the fundamental (26 Hz)" in res[0].reason


def test_declared_estimates_do_not_depend_on_the_block_split():
    daq = chain("bessel", 2, 200.0, 1e-3, 2e-4)
    vib, _ = record("loss", daq, duration=0.5)
    params = {"sensor_chain." + k.replace("_", ".", 1): v for k, v in vars(daq).items()}
    one, _ = run_blocks([vib], **params)
    assert sum(r.valid for r in one) >= 8
    for size in (1, 37):
        many, _ = run_blocks(split(vib, size), **params)
        assert as_bytes(many) == as_bytes(one)


def _loop_mape(sim_chain: dict, est_chain: dict) -> tuple[float, int]:
    """The closed loop (roller_twin.loop: simulator, estimator, controller as the twin wires
    them) over 4 s of the sand bed, both nodes' ``sensor_chain.*`` given as a parameter file
    gives them: MAPE (%) of the valid published ks against the true ks over each interval."""
    from roller_twin.loop import Collector, LoopConfig, run_loop
    cfg = LoopConfig.from_files(None, "dd138_sand_bed", duration=4.0,
                                overrides={"simulator": sim_chain, "estimator": est_chain})
    rec = Collector()
    run_loop(cfg, on_message=[rec])
    ks = np.concatenate([t.ks for t in rec.truth])
    start = rec.truth[0].first_index
    err = [r.ks / ks[r.first_sample_index - start:r.first_sample_index - start + r.sample_count].mean() - 1.0
           for r in rec.estimates if r.valid and r.first_sample_index >= start + 400]
    return 100.0 * float(np.mean(np.abs(err))), len(err)


def test_both_nodes_read_the_chain_from_their_parameters():
    """The simulator's sensor_chain.* makes the DAQ, the estimator's declares it: the twin's
    closed loop through Butterworth 2 @ 250 Hz and 0.5 ms is as accurate declared as with
    ideal sensors, and not undeclared."""
    daq = {f"sensor_chain.{ch}.{k}": v for ch in ("drum", "frame")
           for k, v in (("filter", "butterworth"), ("order", 2), ("cutoff", 250.0), ("delay", 5e-4))}
    ideal, n_ideal = _loop_mape({}, {})
    declared, n = _loop_mape(daq, daq)
    undeclared, _ = _loop_mape(daq, {})
    assert n >= n_ideal - 2 and declared <= ideal + 0.5, (declared, ideal)
    assert undeclared > ideal + 3.0
