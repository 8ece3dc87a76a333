"""The event-located kernel against independent integrations: SciPy solve_ivp (DOP853 with
terminal events, rtol 1e-10), brute-force contact-only sampling, and the paper's RK4."""
import math

import numpy as np
import pytest

from roller_twin.model.integrate import simulate, simulate_rk4
from roller_twin.model.reference import reference_trajectory
from roller_twin.model.simulator import RollerSimulator
from roller_twin.model.soil import SoilParams
from roller_twin.model.steady_state import periodic_orbit, steady_response


def _states(tr):
    return np.column_stack([tr.zd, tr.vd, tr.zf, tr.vf, tr.zs, tr.vs])


def test_matches_solve_ivp_through_loss_of_contact():
    soil = SoilParams(ks=72e6, cs=230e3)
    f, me = 27.0, 2.32
    o = periodic_orbit(soil=soil, frequency=f, eccentric_moment=me)
    t_end = 10 / f
    te = np.linspace(0, t_end, 3001)
    _, ref, ref_contact, ref_events, _ = reference_trajectory(
        soil=soil, frequency=f, eccentric_moment=me, y0=o.y_start, theta0=o.theta_start,
        t_end=t_end, t_eval=te)
    tr = simulate(soil=soil, frequency=f, eccentric_moment=me, initial=o.y_start,
                  theta0=o.theta_start, t_end=t_end, t_eval=te)
    assert len(ref_events) == 20 and np.array_equal(np.sort(tr.events_t), tr.events_t)
    np.testing.assert_allclose(tr.events_t, ref_events, atol=1e-10)
    assert np.array_equal(tr.contact, ref_contact)
    err = np.max(np.abs(_states(tr) - ref), axis=0)
    assert np.all(err[[0, 2, 4]] < 1e-11)     # m   (amplitudes ~1e-3 m)
    assert np.all(err[[1, 3, 5]] < 1e-9)      # m/s (amplitudes ~0.3 m/s)


def test_matches_solve_ivp_with_lundberg_soil_from_rest():
    soil = SoilParams(law="lundberg", E=100e6, nu=0.25, cs=210e3)
    f, me = 26.0, 2.32
    t_end = 0.25
    te = np.linspace(0, t_end, 1001)
    y0 = simulate(soil=soil, t_end=1e-3, eccentric_moment=0.0, t_eval=[0.0]).final_state
    _, ref, ref_contact, ref_events, _ = reference_trajectory(
        soil=soil, frequency=f, eccentric_moment=me, y0=y0, t_end=t_end, t_eval=te)
    tr = simulate(soil=soil, frequency=f, eccentric_moment=me, initial=y0, t_end=t_end, t_eval=te)
    assert len(ref_events) >= 6
    np.testing.assert_allclose(tr.events_t, ref_events, atol=1e-9)
    err = np.max(np.abs(_states(tr) - ref), axis=0)
    assert np.all(err[[0, 2, 4]] < 1e-10) and np.all(err[[1, 3, 5]] < 1e-8)


def test_short_lift_off_is_not_stepped_over():
    # on the 30.1 Hz orbit Fc just stays positive (min 0.12 kN); 0.19 % more eccentric moment
    # makes it dip below zero for ~25 µs in the first cycle
    f = 30.1
    o = periodic_orbit(frequency=f, eccentric_moment=2.32)
    me = 2.32 * 1.001904
    T = 1 / f
    grid = np.arange(0.0160, 0.0172, 1e-7)
    # independent expectation: contact-only model sampled every 0.1 µs (identical while in contact)
    contact_only = simulate(model="2dof", frequency=f, eccentric_moment=me, initial=o.y_start,
                            theta0=o.theta_start, t_end=T, t_eval=grid)
    neg = grid[contact_only.fc <= 0]
    assert 10e-6 < neg[-1] - neg[0] < 40e-6
    tr = simulate(frequency=f, eccentric_moment=me, initial=o.y_start, theta0=o.theta_start,
                  t_end=T, t_eval=[T])
    assert list(tr.events_kind) == [1, 2]
    assert tr.events_t[0] == pytest.approx(neg[0], abs=2e-7)
    # same through the stepping simulator's per-sample segments (2 kHz)
    sim = RollerSimulator(frequency=f, eccentric_moment=me, settle=False, sample_rate=2000.0)
    sim._y, sim._theta = o.y_start.copy(), o.theta_start
    _, truth = sim.advance(int(T * 2000))
    # (samples every 0.5 ms need not land inside the 25 µs flight; the state after it must
    # still agree with the continuous run, which it would not if the flight were missed)
    end = simulate(frequency=f, eccentric_moment=me, initial=o.y_start, theta0=o.theta_start,
                   t_end=(int(T * 2000)) / 2000.0, t_eval=[(int(T * 2000)) / 2000.0])
    np.testing.assert_allclose(sim.state()["physics_state"][:4], end.final_state[:4], atol=1e-9)


def test_paper_rk4_bias_is_from_contact_switching():
    om2 = lambda f: (2 * math.pi * f) ** 2  # noqa: E731

    def per_cycle_bias(soil, f, me):
        exact = steady_response(soil=soil, frequency=f, eccentric_moment=me)
        o = exact.orbit
        rk = simulate_rk4(soil=soil, frequency=f, eccentric_moment=me, initial=o.y_start,
                          theta0=o.theta_start, t_end=3.0, dt=0.5e-3)
        cyc = np.floor(rk.t * f).astype(int)
        worst = 0.0
        for c in range(10, int(3.0 * f) - 1):
            s = cyc == c
            top = rk.ad[s].max() / om2(f) * 1e3
            bot = -rk.ad[s].min() / om2(f) * 1e3
            worst = max(worst, abs(top / exact.top_mm - 1), abs(bot / exact.bottom_mm - 1))
        return worst, exact.separated_fraction

    contact, sep0 = per_cycle_bias(SoilParams(ks=72e6, cs=230e3), 21.0, 0.98)
    loss, sep1 = per_cycle_bias(SoilParams(ks=72e6, cs=230e3), 27.0, 2.32)
    assert sep0 == 0 and sep1 > 0.2
    assert contact < 1e-3              # in contact RK4 at 0.5 ms is fine (sampling only)
    assert 0.005 < loss < 0.05         # loss of contact: 1–2 % peak errors, as the paper's scheme


def test_whole_run_and_stepping_agree_and_theta_is_continuous():
    soil = SoilParams(ks=58e6, cs=210e3)

    def freq(t):
        return np.where(t < 0.1, 24.0, 24.0 + 20.0 * (t - 0.1))   # ramp from 0.1 s

    tr = simulate(soil=soil, t_end=0.5, frequency=freq, eccentric_moment=2.32, output_rate=2000.0)
    dth = np.diff(np.unwrap(tr.theta))
    f_seg = freq(tr.t[:-1])
    np.testing.assert_allclose(dth, 2 * math.pi * f_seg / 2000.0, atol=1e-12)
    fe = tr.eccentric_force
    assert np.max(np.abs(np.diff(fe))) < 2.32 * (2 * math.pi * 34) ** 2 * 2 * math.pi * 34 / 2000 * 1.01
    sim = RollerSimulator(soil=soil, frequency=24.0, eccentric_moment=2.32, settle=False)
    accs = []
    accs.append(sim.advance(200)[0].drum_acceleration)      # 0 .. 0.1 s at 24 Hz
    for _ in range(800):                                     # the ramp, commanded per sample
        sim.set_excitation(float(freq(np.array(sim.time))), 2.32)
        accs.append(sim.advance(1)[0].drum_acceleration)
    acc = -np.concatenate(accs)  # stepping records are positive up
    np.testing.assert_allclose(acc, tr.ad[:1000], atol=1e-7 * np.max(np.abs(tr.ad)))


def test_matches_solve_ivp_with_curved_drum_and_hardening_through_loss_of_contact():
    # the paper's Fig. 9 best model (Lundberg E 100 MN/m^2, nu 0.25 + k2 1.06), high eccentric;
    # the reference restates the law (Eq. 10 solved by Brent with E(z) = E (z/z0)^(k2-1))
    soil = SoilParams(law="lundberg+power", k2=1.06, E=100e6, nu=0.25, cs=180e3)
    f, me = 28.0, 2.32
    o = periodic_orbit(soil=soil, frequency=f, eccentric_moment=me)
    assert o.steady
    t_end = 4 / f
    te = np.linspace(0, t_end, 801)
    _, ref, ref_contact, ref_events, _ = reference_trajectory(
        soil=soil, frequency=f, eccentric_moment=me, y0=o.y_start, theta0=o.theta_start,
        t_end=t_end, t_eval=te, rtol=1e-12)
    assert len(ref_events) == 8                     # lift-off and impact in every cycle
    # The free soil mass rebounds through z = 0, where P ~ z^k2 / ln(1/z) is not smooth: at the
    # default rtol 1e-10 that costs ~3e-10 m; at rtol 1e-12 the two agree to ~1e-13 m.
    for rtol, tol_z, tol_v, tol_t in ((1e-12, 1e-12, 1e-10, 1e-12), (1e-10, 1e-9, 1e-6, 2e-9)):
        tr = simulate(soil=soil, frequency=f, eccentric_moment=me, initial=o.y_start,
                      theta0=o.theta_start, t_end=t_end, t_eval=te, rtol=rtol)
        np.testing.assert_allclose(tr.events_t, ref_events, atol=tol_t)
        assert np.array_equal(tr.contact, ref_contact)
        err = np.max(np.abs(_states(tr) - ref), axis=0)
        assert np.all(err[[0, 2, 4]] < tol_z) and np.all(err[[1, 3, 5]] < tol_v)


def _ramp_case():
    # high eccentric near resonance, loss of contact every cycle; the actuator's default slew
    soil = SoilParams(ks=58e6, cs=210e3)
    f0, rate, me, T = 24.0, 5.0, 2.32, 0.25
    o = periodic_orbit(soil=soil, frequency=f0, eccentric_moment=me)
    te = np.arange(int(T * 2000) + 1) / 2000.0
    return soil, f0, rate, me, T, o, te


def test_frequency_ramp_tangential_force_matches_solve_ivp():
    """Ω(t) = Ω0 + Ω̇ t inside one segment: Fe = m0e0 (Ω² sin θ − Ω̇ cos θ), against solve_ivp
    with the same ramp (mount damping held at Ω0 in both); dropping the tangential term from
    the reference (m0e0 Ω̇ = 73 N at 5 Hz/s) moves the response by microns, far outside the
    agreement, so the term is really there and has the right sign."""
    from roller_twin.model.integrate import ModelSetup, run_segments

    soil, f0, rate, me, T, o, te = _ramp_case()
    r = run_segments(ModelSetup(soil=soil), o.y_start, o.mode_start, np.array([0.0, T]),
                     2 * math.pi * f0, o.theta_start, me, soil.ks, soil.cs, te,
                     omega_rate=2 * math.pi * rate)
    kw = dict(soil=soil, frequency=f0, eccentric_moment=me, y0=o.y_start, theta0=o.theta_start,
              t_end=T, t_eval=te, frequency_rate=rate, hold_mount_damping=True)
    _, ref, ref_contact, ref_events, _ = reference_trajectory(**kw)
    assert len(ref_events) >= 10 and np.array_equal(r.mode == 1, ref_contact)
    np.testing.assert_allclose(r.event_t, ref_events, atol=1e-10)
    err = np.max(np.abs(r.y - ref), axis=0)
    assert np.all(err[[0, 2, 4]] < 1e-11) and np.all(err[[1, 3, 5]] < 1e-9)
    _, no_tangential, _, _, _ = reference_trajectory(**kw, tangential_force=False)
    assert np.max(np.abs(no_tangential[:, 0] - r.y[:, 0])) > 1e-6


def test_actuator_ramp_in_the_stepping_simulator_matches_solve_ivp():
    """RollerSimulator with the rate-limited actuator (5 Hz/s): Ω ramps linearly inside each
    0.5 ms sample with the tangential force; against the continuous ramp (mount damping
    following Ω(t)) — the per-sample hold of cdf costs only nanometres."""
    from roller_twin.model.actuator import ExcitationActuator

    soil, f0, rate, me, T, o, te = _ramp_case()
    act = ExcitationActuator(frequency=f0, eccentric_moment=me, frequency_slew=rate)
    sim = RollerSimulator(soil=soil, frequency=f0, eccentric_moment=me, actuator=act, settle=False)
    sim._y, sim._mode, sim._theta = o.y_start.copy(), o.mode_start, o.theta_start
    sim.set_excitation(40.0, me)                       # ramps at the slew over the whole run
    vib, truth = sim.advance(len(te))
    _, ref, ref_contact, _, _ = reference_trajectory(
        soil=soil, frequency=f0, eccentric_moment=me, y0=o.y_start, theta0=o.theta_start,
        t_end=T, t_eval=te, frequency_rate=rate)
    np.testing.assert_allclose(vib.excitation_frequency, f0 + rate * te, atol=1e-10)
    theta = o.theta_start + 2 * math.pi * (f0 * te + 0.5 * rate * te ** 2)
    assert np.max(np.abs(np.angle(np.exp(1j * (vib.eccentric_angle - theta))))) < 1e-11
    assert np.array_equal(truth.in_contact, ref_contact)
    for got, col in ((-truth.drum_displacement, 0), (-truth.frame_displacement, 2),
                     (-truth.soil_displacement, 4)):
        assert np.max(np.abs(got - ref[:, col])) < 1e-8
    assert np.max(np.abs(-truth.drum_velocity - ref[:, 1])) < 1e-6


def test_tight_kernel_matches_tight_solve_ivp_from_rest_through_impacts():
    """Both integrators at rtol 1e-12 from static rest (first lift-off, impacts with the
    momentum merge, 8 cycles): event times agree to 1e-11 s, states to 1e-13 m and 1e-10 m/s
    (amplitudes ~1e-3 m, ~0.3 m/s; observed ~1e-14 m and ~4e-12 m/s)."""
    soil = SoilParams(ks=72e6, cs=230e3)
    f, me, t_end = 27.0, 2.32, 8 / 27.0
    te = np.linspace(0, t_end, 1601)
    tr = simulate(soil=soil, frequency=f, eccentric_moment=me, t_end=t_end, t_eval=te, rtol=1e-12)
    _, ref, ref_contact, ref_events, _ = reference_trajectory(
        soil=soil, frequency=f, eccentric_moment=me, y0=_states(tr)[0],
        t_end=t_end, t_eval=te, rtol=1e-12)
    assert len(ref_events) >= 10 and list(tr.events_kind[:2]) == [1, 2]
    np.testing.assert_allclose(tr.events_t, ref_events, atol=1e-11)
    assert np.array_equal(tr.contact, ref_contact)
    err = np.max(np.abs(_states(tr) - ref), axis=0)
    assert np.all(err[[0, 2, 4]] < 1e-13) and np.all(err[[1, 3, 5]] < 1e-10)
