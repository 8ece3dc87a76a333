"""Soil laws against their defining formulas, and clear errors for invalid parameters."""

import numpy as np
import pytest

from roller_twin.model.integrate import ModelSetup, simulate
from roller_twin.model.machine import DD138, MachineParams
from roller_twin.model.soil import SoilParams, lundberg_stiffness
from roller_twin.model.steady_state import steady_response
from roller_twin.params import ParamError, load_param_file

W = (DD138.drum_mass + DD138.frame_mass + 0.2 * DD138.drum_mass) * DD138.gravity


def test_linear_and_power_law():
    lin = SoilParams(ks=58e6)
    z = np.linspace(-2e-3, 3e-3, 11)
    np.testing.assert_allclose(lin.force(z, DD138), 58e6 * z, rtol=1e-15)
    pw = SoilParams(ks=58e6, law="power", k2=1.06)
    z0 = W / 58e6
    assert pw.static_deflection(DD138) == pytest.approx(z0, rel=1e-15)
    assert pw.force(z0, DD138) == pytest.approx(W, rel=1e-13)          # static point kept
    assert pw.tangent_stiffness(z0, DD138) == pytest.approx(1.06 * 58e6, rel=1e-12)
    assert pw.force(2 * z0, DD138) == pytest.approx(W * 2 ** 1.06, rel=1e-13)
    assert pw.force(-z0, DD138) == pytest.approx(-W, rel=1e-13)        # odd extension
    # numerical derivative agrees with the tangent
    h = 1e-9
    fd = (pw.force(1.7 * z0 + h, DD138) - pw.force(1.7 * z0 - h, DD138)) / (2 * h)
    assert fd == pytest.approx(pw.tangent_stiffness(1.7 * z0, DD138), rel=1e-6)


@pytest.mark.parametrize("E, nu, L, R", [(100e6, 0.25, 2.13, 0.76), (30e6, 0.35, 1.5, 0.6),
                                         (400e6, 0.2, 2.13, 0.76)])
def test_lundberg_inverts_eq10(E, nu, L, R):
    machine = MachineParams(drum_length=L, drum_radius=R)
    soil = SoilParams(law="lundberg", E=E, nu=nu)
    F = np.geomspace(1.0, 1e6, 25)
    ks = np.array([lundberg_stiffness(E, f, L, R, nu) for f in F])   # paper Eq. 10, explicit in F
    z = F / ks                                       # deflection under F
    np.testing.assert_allclose(soil.force(z, machine), F, rtol=1e-12)
    # tangent stiffness by central differences
    zz = z[10]
    h = zz * 1e-6
    fd = (soil.force(zz + h, machine) - soil.force(zz - h, machine)) / (2 * h)
    assert fd == pytest.approx(soil.tangent_stiffness(zz, machine), rel=1e-6)
    # stiffer than nothing, softer at small loads (curved drum hardens)
    assert np.all(np.diff(ks) > 0)


def test_lundberg_paper_case_magnitude():
    # E = 100 MN/m^2, nu = 0.25 under the static load: ks of tens of MN/m, as in the paper
    soil = SoilParams(law="lundberg", E=100e6, nu=0.25)
    z0 = soil.static_deflection(DD138)
    assert 20e6 < W / z0 < 150e6
    assert lundberg_stiffness(100e6, W, 2.13, 0.76, 0.25) == pytest.approx(W / z0, rel=1e-12)


def test_power_law_k2_one_reproduces_linear_dynamics():
    kw = dict(t_end=0.5, frequency=27.0, eccentric_moment=2.32, output_rate=4000.0)
    lin = simulate(soil=SoilParams(ks=72e6, cs=230e3), **kw)
    pw = simulate(soil=SoilParams(ks=72e6, cs=230e3, law="power", k2=1.0), **kw)
    assert len(lin.events_t) > 10
    np.testing.assert_allclose(pw.ad, lin.ad, atol=1e-6 * np.max(np.abs(lin.ad)))
    np.testing.assert_allclose(pw.events_t, lin.events_t, atol=1e-9)


def test_hardening_soil_raises_resonance():
    f = np.arange(18.0, 34.0, 0.5)
    peak = {}
    for k2 in (1.0, 1.2):
        soil = SoilParams(law="power", k2=k2)
        tops = [steady_response(soil=soil, model="2dof", frequency=x, eccentric_moment=0.98).top_mm for x in f]
        peak[k2] = f[int(np.argmax(tops))]
    assert peak[1.2] > peak[1.0]


@pytest.mark.parametrize("kwargs, text", [
    (dict(ks=0.0), "ks = 0 N/m: must be > 0"),
    (dict(ks=-5e6), "ks = -5e+06 N/m: must be > 0"),
    (dict(ks=float("nan")), "ks"),
    (dict(cs=-1.0), "cs = -1 N*s/m: must be >= 0"),
    (dict(law="clay"), "law = 'clay': must be one of linear, power, lundberg, lundberg+power"),
    (dict(k2=0.0), "k2 = 0: must be > 0"),
    (dict(E=0.0), "E = 0 Pa: must be > 0"),
    (dict(nu=0.5), "nu = 0.5: must be"),
    (dict(ms_ratio=-0.1), "ms_ratio"),
])
def test_invalid_soil_parameters(kwargs, text):
    with pytest.raises(ParamError) as err:
        SoilParams(**kwargs)
    assert text in str(err.value)


@pytest.mark.parametrize("kwargs, text", [
    (dict(drum_mass=0.0), "drum_mass = 0 kg: must be > 0"),
    (dict(frame_mass=-1.0), "frame_mass"),
    (dict(mount_stiffness=0.0), "mount_stiffness"),
    (dict(drum_length=0.0), "drum_length = 0 m: must be > 0"),
    (dict(drum_radius=-0.1), "drum_radius"),
])
def test_invalid_machine_parameters(kwargs, text):
    with pytest.raises(ParamError) as err:
        MachineParams(**kwargs)
    assert text in str(err.value)


def test_invalid_run_inputs():
    with pytest.raises(ValueError, match="frequency"):
        steady_response(frequency=0.0, eccentric_moment=0.98)
    with pytest.raises(ValueError, match="frequency"):
        simulate(t_end=0.1, frequency=-3.0)
    with pytest.raises(ParamError, match="model"):
        ModelSetup(model="1dof")
    with pytest.raises(ParamError, match="cs > 0"):
        ModelSetup(soil=SoilParams(ms_ratio=0.0, cs=0.0), model="3dof")


def test_soil_from_parameter_file(tmp_path):
    good = tmp_path / "soil.yaml"
    good.write_text("simulator:\n  ros__parameters:\n    soil:\n      ks: 3.0e+7\n      law: power\n      k2: 1.03\n")
    from roller_twin.model.soil import SOIL_PARAMS
    from dataclasses import replace
    specs = tuple(replace(p, name="soil." + p.name) for p in SOIL_PARAMS)
    vals = load_param_file(good, "simulator", specs)
    soil = SoilParams.from_params(vals, prefix="soil.")
    assert soil.ks == 30e6 and soil.law == "power" and soil.k2 == 1.03
    bad = tmp_path / "bad.yaml"
    bad.write_text("simulator:\n  ros__parameters:\n    soil:\n      ks: -1.0\n      k2: 0.0\n      law: mud\n")
    with pytest.raises(ParamError) as err:
        load_param_file(bad, "simulator", specs)
    msg = str(err.value)
    assert "soil.ks = -1 N/m: must be > 0" in msg and "soil.k2" in msg and "soil.law" in msg


# --- curved drum combined with power-law hardening/softening (paper Fig. 9 best model) -------
@pytest.mark.parametrize("k2", [1.03, 1.06, 0.9])
def test_lundberg_power_against_eq10_with_deflection_dependent_modulus(k2):
    from roller_twin.model.reference import reference_soil_force

    machine = MachineParams(drum_length=2.13, drum_radius=0.76)
    soil = SoilParams(law="lundberg+power", k2=k2, E=100e6, nu=0.25)
    drum = SoilParams(law="lundberg", E=100e6, nu=0.25)
    z0 = soil.static_deflection(machine)
    # static point of the curved drum alone, from the explicit Eq. 10: z0 = W / ks(W)
    assert z0 == pytest.approx(W / lundberg_stiffness(100e6, W, 2.13, 0.76, 0.25), rel=1e-12)
    assert soil.force(z0, machine) == pytest.approx(W, rel=1e-13)      # static point kept
    # independent: Eq. 10 solved for F (Brent) with E(z) = E (z/z0)^(k2-1)
    P_ref = reference_soil_force(soil, machine)
    z = np.concatenate([np.geomspace(1e-3, 4.0, 30) * z0, -np.array([0.5, 1.0, 2.0]) * z0])
    np.testing.assert_allclose(soil.force(z, machine), [P_ref(x) for x in z], rtol=1e-12)
    # tangent stiffness: central differences, and the closed form at the static point
    for zz in (0.3 * z0, z0, 2.5 * z0):
        h = zz * 1e-6
        fd = (soil.force(zz + h, machine) - soil.force(zz - h, machine)) / (2 * h)
        assert fd == pytest.approx(soil.tangent_stiffness(zz, machine), rel=1e-7)
    kt0 = drum.tangent_stiffness(z0, machine) + (k2 - 1.0) * W / z0
    assert soil.tangent_stiffness(z0, machine) == pytest.approx(kt0, rel=1e-12)
    # hardening (k2 > 1) stiffens beyond the static point and softens below it
    ratio = soil.force(2 * z0, machine) / drum.force(2 * z0, machine)
    assert ratio == pytest.approx(2 ** (k2 - 1), rel=1e-12)


def test_lundberg_power_k2_one_is_the_curved_drum_and_static_state_is_at_rest():
    drum = SoilParams(law="lundberg", cs=210e3)
    same = SoilParams(law="lundberg+power", k2=1.0, cs=210e3)
    z = np.linspace(-1e-3, 4e-3, 21)
    np.testing.assert_array_equal(same.force(z, DD138), drum.force(z, DD138))
    hard = SoilParams(law="lundberg+power", k2=1.06, cs=210e3)
    y0 = ModelSetup(soil=hard).static_state()
    tr = simulate(soil=hard, t_end=0.2, eccentric_moment=0.0, t_eval=[0.2])
    np.testing.assert_allclose(tr.final_state, y0, atol=1e-15)   # no excitation: stays put
    assert tr.fc[0] == pytest.approx((DD138.drum_mass + DD138.frame_mass) * DD138.gravity, rel=1e-12)
