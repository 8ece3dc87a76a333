"""Transient after a step in ks (paper Figs. 11-12): exact linear reference and the paper's ranges."""
import math

import numpy as np
import pytest
from scipy.linalg import expm

from roller_twin.model.machine import DD138
from roller_twin.model.soil import SoilParams
from roller_twin.model.transient import PAPER_FIG12, step_response, transient_study


def _exact_deviation(f, m0e0, ks0, ks1, cs, theta, tau):
    """Independent reference: 2DOF state space, x(tau) - x_ss,new(tau) = expm(A tau) d with d the
    mismatch of the two steady states (gravity included) at the step; returns its z''d."""
    md, mf, ms = DD138.drum_mass, DD138.frame_mass, 0.2 * DD138.drum_mass
    kdf, g, w = DD138.mount_stiffness, DD138.gravity, 2 * math.pi * f
    cdf = kdf * DD138.mount_loss_factor / w
    M = np.diag([md + ms, mf])

    def parts(ks):
        K = np.array([[ks + kdf, -kdf], [-kdf, kdf]])
        C = np.array([[cs + cdf, -cdf], [-cdf, cdf]])
        A = np.block([[np.zeros((2, 2)), np.eye(2)],
                      [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
        Z = np.linalg.solve(K + 1j * w * C - w * w * M, [m0e0 * w * w, 0.0])
        zs = np.linalg.solve(K, g * np.array([md + ms, mf]))
        x = np.concatenate([(Z * np.exp(1j * theta)).imag + zs,
                            (1j * w * Z * np.exp(1j * theta)).imag])
        return A, x
    _, x_old = parts(ks0)
    A1, x_new = parts(ks1)
    d = x_old - x_new
    return np.array([(A1 @ expm(A1 * t) @ d)[2] for t in tau])


@pytest.mark.parametrize("step, theta", [(0.5, 0.0), (-0.5, 2.0)])
def test_step_response_matches_exact_linear_solution(step, theta):
    r = step_response(frequency=30.0, eccentric_moment=0.98, ks=30e6, cs=210e3, step=step,
                      theta_step=theta, cycles_after=12, samples_per_cycle=100)
    sel = np.nonzero(r.after)[0][::25]
    ref = _exact_deviation(30.0, 0.98, 30e6, 30e6 * (1 + step), 210e3, theta, r.t[sel])
    np.testing.assert_allclose(r.deviation[sel], ref, rtol=0, atol=1e-6 * r.amplitude_new)
    # before the step the drum is on the old steady state
    before = ~r.after
    old = np.max(np.abs(r.acc[before])) / r.amplitude_old
    assert old == pytest.approx(1.0, abs=2e-3)


def test_fig12_ranges_like_the_paper():
    # paper: 2DOF, ks 30 MN/m, cs 210 kN*s/m, steps up to +-50 % at 8 phases of a cycle:
    # transients 20-150 % of the steady-state amplitude, settling in 1-7 cycles. The paper does
    # not give frequency or eccentric moment; 30 Hz (its travel-distance example), both settings.
    lo_pct, hi_pct, lo_cyc, hi_cyc = [], [], [], []
    for m0e0 in (0.98, 2.32):
        s = transient_study(frequency=30.0, eccentric_moment=m0e0, ks=PAPER_FIG12["ks"],
                            cs=PAPER_FIG12["cs"], cycles_after=20, samples_per_cycle=100)
        assert len(s.cases) == 4 * 8 and s.all_settled and s.contact_kept
        a, b = s.range("transient_pct")
        c, d = s.range("settling_cycles")
        lo_pct.append(a), hi_pct.append(b), lo_cyc.append(c), hi_cyc.append(d)
        # larger steps give larger transients at every phase
        for big, small in ((-0.5, -0.25), (0.5, 0.25)):
            assert np.all(s.column("transient_pct", big) > s.column("transient_pct", small))
    assert 10.0 <= min(lo_pct) <= 30.0 and 90.0 <= max(hi_pct) <= 160.0
    assert 1.0 <= min(lo_cyc) <= 2.5 and 6.0 <= max(hi_cyc) <= 10.0


def test_transient_depends_on_the_phase_of_the_step():
    s = transient_study(steps=(0.5,), n_phases=8, cycles_after=10, samples_per_cycle=100)
    lo, hi = s.range("transient_pct")
    assert hi - lo > 10.0
    assert s.range("peak_pct")[0] > 100.0  # the total response overshoots the new steady state


def test_bad_inputs():
    with pytest.raises(ValueError, match="step"):
        step_response(step=-1.0)
    with pytest.raises(ValueError, match="frequency"):
        step_response(frequency=float("nan"))
    with pytest.raises(ValueError, match="linear"):
        step_response(soil=SoilParams(law="power", k2=1.03))
    with pytest.raises(ValueError, match="step of 0"):
        transient_study(steps=(0.0,))
