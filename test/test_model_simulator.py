"""Stepping simulator contract: records, REP 103 signs, settle, θ continuity, block invariance."""
import math

import numpy as np
import pytest

from roller_twin.model.actuator import ExcitationActuator
from roller_twin.model.machine import DD138
from roller_twin.model.profile import StepProfile
from roller_twin.model.simulator import RollerSimulator
from roller_twin.model.soil import SoilParams
from roller_twin.params import ParamError

MD, MF, G = DD138.drum_mass, DD138.frame_mass, DD138.gravity


def test_static_state_rep103_and_stamps():
    soil = SoilParams(ks=58e6, cs=210e3)
    sim = RollerSimulator(soil=soil, frequency=30.0, eccentric_moment=0.0, settle=False,
                          start_time_ns=1_000_000_007, sample_rate=2000.0)
    vib, truth = sim.advance(10)
    vib2, truth2 = sim.advance(5)
    ms = 0.2 * MD
    z0 = (MD + MF + ms) * G / 58e6
    # positive up: the loaded drum sits below its unloaded position
    np.testing.assert_allclose(truth.drum_displacement, -z0, rtol=1e-12)
    np.testing.assert_allclose(truth.frame_displacement, -(z0 + MF * G / DD138.mount_stiffness), rtol=1e-12)
    np.testing.assert_allclose(vib.drum_acceleration, 0.0, atol=1e-9)
    np.testing.assert_allclose(vib.contact_force, (MD + MF) * G, rtol=1e-12)
    assert vib.first_index == 0 and vib2.first_index == 10 and truth2.first_index == 10
    assert vib.stamp_ns == 1_000_000_007 and vib2.stamp_ns == 1_000_000_007 + 10 * 500_000
    assert len(vib) == 10 and len(truth) == 10 and truth.in_contact.all()
    assert sim.sample_index == 15 and sim.time == pytest.approx(15 / 2000.0)


def test_settled_start_is_periodic_and_accelerations_are_true():
    f, fs = 25.0, 2000.0  # 80 samples per period
    sim = RollerSimulator(soil=SoilParams(ks=58e6, cs=210e3), frequency=f, eccentric_moment=2.32,
                          sample_rate=fs)
    vib, truth = sim.advance(2000)
    # periodic from the first sample on: every period repeats the first one
    a = vib.drum_acceleration.reshape(25, 80)
    assert np.max(np.abs(a - a[0])) < 1e-6 * np.max(np.abs(a[0]))
    assert 0 < np.mean(~truth.in_contact) < 0.6  # loses contact in each cycle
    th = vib.eccentric_angle
    assert np.all((th >= 0) & (th < 2 * math.pi))
    assert th[0] == pytest.approx(0.0, abs=1e-12)
    # contact force identity (model_notes): Fc = Fe + (md+mf) g − md z̈d − mf z̈f (z down)
    fe = 2.32 * (2 * math.pi * f) ** 2 * np.sin(th)
    fc = fe + (MD + MF) * G + MD * vib.drum_acceleration + MF * vib.frame_acceleration
    np.testing.assert_allclose(vib.contact_force, np.maximum(fc, 0.0), atol=1e-6 * 1e5)
    # accelerations are d(velocity)/dt: central differences agree inside contact phases
    v = truth.drum_velocity
    acc_fd = (v[2:] - v[:-2]) * fs / 2
    ok = truth.in_contact[:-2] & truth.in_contact[1:-1] & truth.in_contact[2:]
    err = np.abs(acc_fd - vib.drum_acceleration[1:-1])[ok]
    assert np.max(err) < 3e-3 * np.max(np.abs(vib.drum_acceleration))


def test_block_size_does_not_change_the_samples():
    kw = dict(soil=SoilParams(ks=72e6, cs=230e3), frequency=27.0, eccentric_moment=2.32)
    one = RollerSimulator(**kw)
    v1, t1 = one.advance(1000)
    many = RollerSimulator(**kw)
    parts = [many.advance(n) for n in (1, 99, 300, 17, 583)]
    acc = np.concatenate([p[0].drum_acceleration for p in parts])
    zs = np.concatenate([p[1].soil_displacement for p in parts])
    np.testing.assert_allclose(acc, v1.drum_acceleration, atol=1e-7 * 60)
    np.testing.assert_allclose(zs, t1.soil_displacement, atol=1e-9 * 1e-3)


def test_theta_continuous_through_frequency_change():
    act = ExcitationActuator(frequency=25.0, eccentric_moment=0.98, frequency_slew=20.0)
    sim = RollerSimulator(frequency=25.0, eccentric_moment=0.98, actuator=act)
    a, _ = sim.advance(40)
    sim.set_excitation(35.0, 0.98)
    b, _ = sim.advance(1500)
    th = np.unwrap(np.concatenate([a.eccentric_angle, b.eccentric_angle]))
    f = np.concatenate([a.excitation_frequency, b.excitation_frequency])
    assert f[0] == 25.0 and f[-1] == 35.0 and np.all(np.diff(f) >= 0)
    # θ advances by the exact integral of the (linearly ramped) frequency: no phase jump
    np.testing.assert_allclose(np.diff(th), 2 * math.pi * 0.5 * (f[:-1] + f[1:]) / 2000.0, atol=1e-12)
    # without an actuator the new frequency applies at the next sample, θ still continuous
    sim2 = RollerSimulator(frequency=30.0)
    c, _ = sim2.advance(7)
    sim2.set_excitation(20.0, 0.5)
    d, _ = sim2.advance(3)
    th2 = np.unwrap(np.concatenate([c.eccentric_angle, d.eccentric_angle]))
    np.testing.assert_allclose(np.diff(th2), 2 * math.pi * np.array([30] * 7 + [20] * 2) / 2000.0, atol=1e-12)
    assert d.eccentric_moment == 0.5


def test_profile_changes_soil_along_the_path():
    prof = StepProfile([0.5], [58e6, 29e6], [210e3, 150e3])
    sim = RollerSimulator(frequency=30.0, travel_speed=1.0, profile=prof, model="2dof")
    _, tr = sim.advance(2000)
    assert tr.ks[0] == 58e6 and tr.ks[-1] == 29e6 and tr.cs[-1] == 150e3
    np.testing.assert_allclose(tr.travel_distance[[0, 1000]], [0.0, 0.5])
    # softer soil: the drum sinks further
    assert np.mean(tr.drum_displacement[-400:]) < np.mean(tr.drum_displacement[:400])


@pytest.mark.parametrize("kwargs, word", [
    (dict(sample_rate=0.0), "sample_rate"),
    (dict(frequency=-1.0), "frequency"),
    (dict(frequency=float("nan")), "frequency"),
    (dict(eccentric_moment=-0.1), "eccentric_moment"),
    (dict(model="5dof"), "model"),
    (dict(start_time_ns=1.5), "start_time_ns"),
])
def test_bad_constructor_arguments(kwargs, word):
    with pytest.raises(ParamError, match=word):
        RollerSimulator(settle=False, **kwargs)


def test_bad_commands():
    sim = RollerSimulator(settle=False)
    with pytest.raises(ValueError, match="frequency"):
        sim.set_excitation(float("inf"), 0.98)
    with pytest.raises(ValueError, match="n_samples"):
        sim.advance(-1)
    v, t = sim.advance(0)
    assert len(v) == 0 and len(t) == 0


def test_rk4_scheme_is_selectable_and_close_in_contact():
    kw = dict(soil=SoilParams(ks=72e6, cs=230e3), frequency=21.0, eccentric_moment=0.98)
    exact = RollerSimulator(**kw).advance(400)[0].drum_acceleration
    rk4 = RollerSimulator(scheme="rk4", **kw).advance(400)[0].drum_acceleration
    # contact kept: RK4 at 0.5 ms is accurate (error ~ (Ω dt)^4)
    np.testing.assert_allclose(rk4, exact, atol=1e-4 * np.max(np.abs(exact)))
    with pytest.raises(ParamError, match="scheme"):
        RollerSimulator(scheme="euler", settle=False)


def test_whole_run_can_start_steady_and_matches_the_stepping_simulator():
    from roller_twin.model.integrate import simulate
    soil = SoilParams(ks=72e6, cs=230e3)
    tr = simulate(soil=soil, t_end=0.5, frequency=27.0, eccentric_moment=2.32, initial="steady")
    sim = RollerSimulator(soil=soil, frequency=27.0, eccentric_moment=2.32)
    vib, _ = sim.advance(1000)
    np.testing.assert_allclose(-vib.drum_acceleration, tr.ad[:1000], atol=1e-7 * np.max(np.abs(tr.ad)))
    with pytest.raises(ValueError, match="initial"):
        simulate(t_end=0.1, initial="warm")
