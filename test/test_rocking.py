"""4DOF rocking model: analytic eigenfrequencies, free vibration, FRF vs time integration,
and the paper's rocking resonance near 29 Hz (Fig. 7: ks 58 MN/m, cs 180 kN*s/m)."""
import math
from dataclasses import replace

import numpy as np
import pytest

from roller_twin.model.machine import DD138
from roller_twin.model.rocking import (RockingModel, frequency_response, natural_frequencies,
                                       rocking_resonance, simulate)
from roller_twin.params import ParamError


def _two_mass_frequencies(m1, m2, k1, k2):
    """Closed form: m1 on ground spring k1, m2 on m1 through k2.
    m1 m2 w^4 - (m1 k2 + m2 (k1 + k2)) w^2 + k1 k2 = 0."""
    b = m1 * k2 + m2 * (k1 + k2)
    disc = math.sqrt(b * b - 4 * m1 * m2 * k1 * k2)
    return [math.sqrt((b - s * disc) / (2 * m1 * m2)) / (2 * math.pi) for s in (1, -1)]


@pytest.mark.parametrize("dist, spread_k, spread_m", [("parabolic", 20.0, 20.0),
                                                       ("distributed", 12.0, 12.0),
                                                       ("ends", 4.0, 12.0)])
def test_eigenfrequencies_match_closed_form(dist, spread_k, spread_m):
    m = RockingModel(soil_distribution=dist)
    md, mf, ms, L = 2638.0, 4565.0, 0.2 * 2638.0, DD138.drum_length
    vertical = _two_mass_frequencies(md + ms, mf, 58e6, 3.4e6)
    roll = _two_mass_frequencies(400.0 + ms * L ** 2 / spread_m, 600.0, 58e6 * L ** 2 / spread_k,
                                 3.4e6 * (L / 2) ** 2)
    f, _ = natural_frequencies(m)
    np.testing.assert_allclose(f, sorted(vertical + roll), rtol=1e-10)
    assert rocking_resonance(m)["natural"] == pytest.approx(roll[1], rel=1e-10)


def test_free_vibration_of_coupled_asymmetric_model_has_the_eigenfrequency():
    # undamped, soil offset couples vertical and roll: no closed form, check by integration
    mach = replace(DD138, mount_loss_factor=0.0)
    m = RockingModel(machine=mach, cs=0.0, soil_offset=0.3)
    f, shapes = natural_frequencies(m)
    assert abs(shapes[0, 3]) > 1e-6 and abs(shapes[1, 3]) > 1e-6  # modes are coupled
    mode = shapes[:, 3] / np.max(np.abs(shapes[:, 3])) * 1e-4
    sim = simulate(m, 30.0, 0.0, 0.2, sample_rate=20000.0, initial_displacement=mode)
    x = sim.q[:, 1] - m.static_displacement()[1]
    s = np.signbit(x)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    tz = sim.t[idx] - x[idx] / (x[idx + 1] - x[idx]) * (sim.t[1] - sim.t[0])
    period = 2 * np.mean(np.diff(tz))
    assert 1 / period == pytest.approx(f[3], rel=2e-4)
    # and the motion stays in that mode shape
    ratio = (sim.q[:, 0] - m.static_displacement()[0])[np.argmax(np.abs(x))] / np.max(np.abs(x))
    assert abs(ratio) == pytest.approx(abs(mode[0] / mode[1]), rel=1e-3)


def test_time_integration_matches_frequency_response():
    m = RockingModel()
    sim = simulate(m, 29.0, 0.98, 0.3, start="steady")
    Q = frequency_response(m, [29.0], 0.98).q[0]
    pred = (Q[None, :] * np.exp(2j * math.pi * 29.0 * sim.t[:, None])).imag + m.static_displacement()
    np.testing.assert_allclose(sim.q, pred, rtol=0, atol=1e-8 * np.abs(Q).max())
    # the soil carries the static weight on average: mean Fc = (md + mf) g
    n = int(round(2000 / 29.0 * 8))
    assert sim.contact_force[:n].mean() == pytest.approx(DD138.static_weight, rel=2e-3)


def test_low_frequency_limit_is_quasi_static():
    r = frequency_response(RockingModel(), [0.1], 2.32)
    w = 2 * math.pi * 0.1  # far below the 4 Hz frame bounce
    assert abs(r.q[0, 0]) == pytest.approx(2.32 * w * w / 58e6, rel=1e-3)


def test_rocking_resonance_near_29_hz_with_documented_choices():
    m = RockingModel()  # parabolic soil (rigid drum on sand), soil roll inertia, mounts at L/2,
    res = rocking_resonance(m)  # roll dashpot 0.3 x the spread cs
    # paper Fig. 7: "the right and left end peak amplitudes indicate rocking resonance occurs
    # around 29 Hz": both drum ends show a rocking peak, one either side of 29 Hz
    assert 29.0 <= res["natural"] <= 30.0
    assert 28.0 <= res["left_end_peak"] < 29.0 < res["right_end_peak"] <= 31.0
    assert 28.5 <= res["end_peaks_mean"] <= 30.0
    assert res["phase"] == pytest.approx(res["natural"], abs=0.1)
    assert res["roll_peak"] == pytest.approx(res["natural"], abs=0.5)
    # the end peaks are maxima of the end amplitude curves, checked on an independent grid
    f = np.arange(25.0, 35.0, 0.01)
    r = frequency_response(m, f, 0.98)
    for a, peak in ((np.abs(r.drum_right), res["right_end_peak"]), (np.abs(r.drum_left), res["left_end_peak"])):
        j = int(np.argmin(np.abs(f - peak)))
        assert a[j] >= np.max(a[max(j - 100, 0):j + 100]) * (1 - 1e-6)
    vertical = natural_frequencies(m)[0][2]
    assert res["natural"] > vertical + 5.0  # rocking shows above the vertical resonance
    # the other documented choices move it away from 29 Hz: a uniform (Winkler) soil ~33 Hz,
    # two springs at the drum ends far higher (model notes); the roll dashpot spread like the
    # springs (factor 1) damps the rocking peak of one end away
    assert 33.0 < rocking_resonance(RockingModel(soil_distribution="distributed"))["natural"] < 34.0
    assert rocking_resonance(RockingModel(soil_distribution="ends"))["natural"] > 45.0
    assert math.isnan(rocking_resonance(RockingModel(roll_damping_factor=1.0))["left_end_peak"])


def test_asymmetry_drives_rocking_and_its_sign_picks_the_end():
    f = np.arange(20.0, 40.0, 1.0)
    sym = frequency_response(RockingModel(eccentric_offset=0.0), f, 0.98)
    assert np.max(np.abs(sym.q[:, 1])) < 1e-15 and np.max(np.abs(sym.q[:, 3])) < 1e-15
    plus = frequency_response(RockingModel(eccentric_offset=0.1), f, 0.98)
    minus = frequency_response(RockingModel(eccentric_offset=-0.1), f, 0.98)
    np.testing.assert_allclose(np.abs(plus.drum_right), np.abs(minus.drum_left), rtol=1e-12)
    # the end on the eccentric's side moves more, except between the vertical (22 Hz) and
    # rocking (29.5 Hz) resonances, where the roll is out of phase with the vertical motion and
    # the ends swap ("an increase or decrease can occur depending on which end", paper)
    d = np.abs(plus.drum_right) - np.abs(plus.drum_left)
    band = (f >= 24.0) & (f <= 28.0)
    assert np.all(d[~band] > 0) and np.any(d[band] < 0)
    # the frame rocks too, its sides out of phase (paper Fig. 6)
    right, left = plus.point(1.0, "frame"), plus.point(-1.0, "frame")
    j = np.argmin(np.abs(f - 30.0))
    assert abs(right[j] - left[j]) > 0.5 * abs(right[j] + left[j])


def test_parameters_and_errors():
    m = RockingModel.from_params({"rocking.eccentric_offset": 0.2, "rocking.ks": 40e6,
                                  "soil.profile.ks": 1.0})
    assert m.eccentric_offset == 0.2 and m.ks == 40e6
    with pytest.raises(ParamError, match="rocking.soil_distribution"):
        RockingModel.from_params({"rocking.soil_distribution": "springs"})
    with pytest.raises(ParamError, match="ks"):
        RockingModel(ks=-1.0)
    with pytest.raises(ValueError, match="frequencies"):
        frequency_response(RockingModel(), [0.0, 10.0], 1.0)
    with pytest.raises(ValueError, match="initial_displacement"):
        simulate(RockingModel(), 30.0, 1.0, 0.1, initial_displacement=[1.0, 2.0])


def test_roll_damping_factor_sharpens_the_rocking_peak_at_the_same_mode():
    base, light = RockingModel(roll_damping_factor=1.0), RockingModel(roll_damping_factor=0.2)
    np.testing.assert_allclose(natural_frequencies(base)[0], natural_frequencies(light)[0])
    rb, rl = rocking_resonance(base), rocking_resonance(light)
    assert rl["phase"] == pytest.approx(rl["natural"], abs=0.3)
    # lighter damping: the roll amplitude peaks closer to the natural frequency, and higher
    assert abs(rl["roll_peak"] - rl["natural"]) < abs(rb["roll_peak"] - rb["natural"])
    f = np.arange(20.0, 45.0, 0.1)
    assert np.max(np.abs(frequency_response(light, f, 1.0).q[:, 1])) > \
        1.5 * np.max(np.abs(frequency_response(base, f, 1.0).q[:, 1]))
