"""Settling after a step of the soil, against the simulator's truth (RollerSimulator, 3DOF with
loss of contact, through the project's accelerometer model: 2 % noise, offset, drift).

Two mechanisms of the estimator are checked here (see :mod:`roller_twin.estimation.estimator`
and :mod:`roller_twin.estimation.uncertainty`):

- a window of two loss-of-contact cycles that is not periodic (the drum settling into its new
  limit cycle after a step) is replaced by the interval analysed alone when it agrees with its
  context cycle analysed alone (``window.single_cycle_agreement``);
- the transient seen in the intervals before is carried, decaying as exp(-cs t / (2 (md + ms))),
  into the uncertainty of the next ones (``TransientMemory``).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from roller_twin.estimation.estimator import EstimatorConfig, SoilStiffnessEstimator
from roller_twin.estimation.uncertainty import TransientMemory
from roller_twin.model.machine import DD138
from roller_twin.model.profile import StepProfile
from roller_twin.model.sensors import measure_like_a_roller
from roller_twin.model.simulator import RollerSimulator
from roller_twin.model.soil import SoilParams

from test_estimation_stream import as_bytes, split
from test_estimation_stream import run as run_blocks

FS = 2000.0
CS = 210e3


def step_pass(ks: list, steps: list, f: float, m0e0: float, duration: float, seed: int):
    """(measured block, true ks per sample) of a pass at 1 m/s over steps of ks at ``steps`` (m)."""
    prof = StepProfile(steps, ks, [CS] * len(ks))
    sim = RollerSimulator(DD138, SoilParams(ks=ks[0], cs=CS), frequency=f, eccentric_moment=m0e0,
                          sample_rate=FS, travel_speed=1.0, profile=prof)
    vib, truth = sim.advance(int(round(duration * FS)))
    measure_like_a_roller(vib, seed=seed)
    return vib, truth.ks


def run(vib, **params):
    est = SoilStiffnessEstimator(EstimatorConfig.from_params(params))
    return [r for r in est.process(vib) if r.sample_count > 0]


def truth_of(r, truth_ks) -> float:
    return float(np.mean(truth_ks[r.first_sample_index:r.first_sample_index + r.sample_count]))


def settling(res, i_step: int, new_ks: float) -> int:
    """Estimates after the step (entirely on the new soil) until all later ones are valid
    and within 5 % of the new ks."""
    ok = [r.valid and abs(r.ks / new_ks - 1) < 0.05 for r in res if r.first_sample_index >= i_step]
    n = len(ok)
    while n and ok[n - 1]:
        n -= 1
    return n


def assert_honest(res, truth_ks, i_step: int):
    """Every valid estimate of the 0.35 s after sample ``i_step`` lies within 3 sigma of the mean
    true ks over its interval."""
    for r in res:
        if r.valid and i_step <= r.first_sample_index < i_step + 0.35 * FS:
            tr = truth_of(r, truth_ks)
            assert abs(r.ks - tr) <= 3 * r.ks_uncertainty, (r.first_sample_index, r.ks / tr - 1,
                                                            r.ks_uncertainty / r.ks)


@pytest.mark.parametrize("seed", [0, 1])
def test_step_into_loss_of_contact_settles_within_4_cycles(seed):
    """40 -> 80 MN/m at 33 Hz, 2.32 kg*m: the drum is in its new loss-of-contact limit cycle from
    the 2nd-3rd cycle on (contact-loss fraction 0.36-0.43 in truth), but its mean height still
    settles, so two consecutive cycles differ and every two-cycle window up to the 5th is not
    periodic (invalid). Each cycle analysed alone is within a few % of the truth; published
    where it agrees with the cycle before, the step settles within 4 cycles."""
    x = 0.5114   # m: a step phase where the two-cycle windows alone need 5 cycles
    vib, truth_ks = step_pass([40e6, 80e6], [x], 33.0, 2.32, x + 0.35, seed)
    i_step = int(x * FS)
    res = run(vib)
    assert settling(res, i_step, 80e6) <= 4
    assert_honest(res, truth_ks, i_step)
    two_cycle = run(vib, **{"window.single_cycle_agreement": 0.0})
    assert settling(two_cycle, i_step, 80e6) >= 5


def test_single_cycle_stand_in_is_identical_however_the_samples_are_split():
    """The stand-in decisions are taken at cycle starts, never at block boundaries."""
    x = 0.5114
    vib, _ = step_pass([40e6, 80e6], [x], 33.0, 2.32, x + 0.25, 0)
    two_cycle = run(vib, **{"window.single_cycle_agreement": 0.0})
    assert [r.valid for r in run(vib)] != [r.valid for r in two_cycle]   # the stand-in acts

    def split_run(size):
        return as_bytes(run_blocks(split(vib, size))[0])

    assert split_run(1) == split_run(len(vib)) == split_run(37)


def test_first_cycle_on_a_new_soil_is_not_taken_alone():
    """The first cycle on softer soil (60 -> 40 MN/m at 27 Hz, loss of contact) still moves like
    on the old soil, and analysed alone it agrees with its context cycle (the old soil): a
    one-cycle window cannot see a change, so it stands in only after a window that was already
    not periodic. No valid estimate after the steps is off by more than 3 sigma."""
    # (without that condition the first cycle after the step at 2 s was published +39 % off
    # with a 1.7 % sigma)
    vib, truth_ks = step_pass([40e6, 60e6, 40e6], [1.0, 2.0], 27.0, 2.32, 2.4, 2000)
    res = run(vib)
    for i_step, new in ((int(FS), 60e6), (int(2 * FS), 40e6)):
        assert_honest(res, truth_ks, i_step)
        assert settling([r for r in res if r.first_sample_index < i_step + 0.35 * FS],
                        i_step, new) <= 4


def test_decaying_transient_in_soft_soil_is_carried_in_sigma():
    """20 -> 40 MN/m at 40 Hz, 0.98 kg*m (the spring force is ~20 % of the drum's inertia force):
    once the free vibration after the step has decayed into the noise (residual ratio 1.0-1.1x
    the steady one), the 4th and 5th cycle are still +5 % and -5 % off. The transient carried
    from the cycles before keeps their sigma honest and their pool from breaking on it, so the
    step settles within 4 cycles."""
    vib, truth_ks = step_pass([40e6, 20e6, 40e6], [1.0, 2.0], 40.0, 0.98, 2.4, 2001)
    res = run(vib)
    assert_honest(res, truth_ks, int(2 * FS))
    assert settling(res, int(2 * FS), 40e6) <= 4


def test_transient_memory_decays_as_the_free_vibration():
    """sigma_carried = sigma exp(-cs dt / (2 m)); the memory keeps the larger of the carried and
    the new sigma_transient; without a known decay rate it does not decay."""
    mem = TransientMemory()
    assert mem.carried(100, FS, CS, 3166.0) == 0.0
    mem.update(0.0, 2e6, 100)
    got = mem.carried(150, FS, CS, 3166.0)
    assert got == pytest.approx(2e6 * math.exp(-CS * (50 / FS) / (2 * 3166.0)), rel=1e-12)
    mem.update(got, 1e5, 150)
    assert mem.sigma == got and mem.end == 150
    assert mem.carried(200, FS, math.nan, 3166.0) == pytest.approx(   # last known rate
        got * math.exp(-CS * (50 / FS) / (2 * 3166.0)), rel=1e-12)
    mem.update(0.0, math.nan, 200)
    assert mem.sigma == 0.0
    fresh = TransientMemory()
    fresh.update(0.0, 1e6, 0)
    assert fresh.carried(1000, FS, -1.0, 3166.0) == 1e6   # no rate known yet: no decay
