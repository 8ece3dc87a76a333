"""Evib-like modulus (Lundberg law fitted to the loading branch) against independent
expectations: exact Lundberg samples from the physics core's soil law, a direct scipy
least-squares fit of the same samples, and the simulated soil's E (RollerSimulator, Lundberg
soil, through the project's accelerometer model)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import least_squares

import roller_twin.estimation.estimator as est_mod
from roller_twin.estimation import modulus as K
from roller_twin.estimation.estimator import EstimatorConfig, SoilStiffnessEstimator
from roller_twin.estimation.modulus import fit_lundberg_branch, lundberg_modulus_from_tangent
from roller_twin.model.machine import DD138
from roller_twin.model.sensors import measure_like_a_roller
from roller_twin.model.simulator import RollerSimulator
from roller_twin.model.soil import SoilParams

FS = 2000.0
CS = 210e3
L, R = DD138.drum_length, DD138.drum_radius


def lundberg_force(z, E, nu):
    """Spring force of the physics core's Lundberg soil (roller_twin.model.soil) at z (m);
    no tension (0 for z <= 0) as in the fitted contact law."""
    z = np.asarray(z, float)
    return np.where(z > 0, SoilParams(law="lundberg", E=E, nu=nu).force(z, DD138), 0.0)


def scipy_fit(F, z, nu, start):
    """Independent reference: scipy least squares of F - P_L(z + offset; E) in (ln E, offset)."""
    def resid(p):
        return (F - lundberg_force(z + 1e-3 * p[1], math.exp(p[0]), nu)) / 1e3

    sol = least_squares(resid, [math.log(start[0]), 1e3 * start[1]], method="lm", xtol=1e-14,
                        ftol=1e-14, gtol=1e-14)
    assert sol.success
    return math.exp(sol.x[0]), 1e-3 * sol.x[1]


# ----------------------------------------------------------------------------- analytic data
@pytest.mark.parametrize("E,nu,off", [(30e6, 0.25, 2.5e-3), (100e6, 0.0, 1.2e-3),
                                      (400e6, 0.45, 3e-4)])
def test_exact_lundberg_samples_give_e_and_offset(E, nu, off):
    """Samples on the law itself (the soil module's force inversion, not the kernel's):
    E and the deflection offset come back to rounding."""
    z_soil = off * (1.0 + 0.6 * np.sin(np.linspace(-1.4, 1.4, 30)))
    F = lundberg_force(z_soil, E, nu)
    fit = fit_lundberg_branch(F, z_soil - off, L, R, nu)
    assert fit.valid and fit.n == 30
    assert fit.e_modulus == pytest.approx(E, rel=1e-9)
    assert fit.offset == pytest.approx(off, rel=1e-8)
    assert fit.residual_rms < 1e-6 * F.max()
    # secant at the deepest sample: the soil module's force over the total deflection there
    assert fit.ks_secant == pytest.approx(F.max() / z_soil.max(), rel=1e-8)


@pytest.mark.parametrize("E,nu", [(30e6, 0.25), (100e6, 0.0), (400e6, 0.45)])
def test_lundberg_secant_is_the_laws_force_over_deflection(E, nu):
    """lundberg_secant(E, z) = P_L(z) / z with P_L from the soil module's own inversion of
    Eq. 10, = Eq. 10's ks at that force (lundberg_stiffness), below the law's tangent
    stiffness there (hardening); NaN for a deflection or E not > 0."""
    soil = SoilParams(law="lundberg", E=E, nu=nu)
    z0 = soil.static_deflection(DD138)
    for z in z0 * np.array([0.05, 0.5, 1.0, 2.0, 4.0]):
        P = float(lundberg_force(z, E, nu))
        sec = K.lundberg_secant(E, z, L, R, nu)
        assert sec == pytest.approx(P / z, rel=1e-10)
        assert sec == pytest.approx(K.lundberg_stiffness(E, P, L, R, nu), rel=1e-10)
        assert sec < soil.tangent_stiffness(np.array([z]), DD138)[0]
    for bad in ((E, 0.0), (E, -z0), (0.0, z0), (math.nan, z0), (E, math.nan)):
        assert math.isnan(K.lundberg_secant(*bad, L, R, nu)), bad


def test_noisy_non_lundberg_samples_match_scipy_least_squares():
    """A linear spring with force noise: the compiled fit is the least-squares optimum of the
    same objective found by scipy (and soil.py's force law)."""
    rng = np.random.default_rng(3)
    z = 1.4e-3 + 5e-4 * np.sin(np.linspace(-1.5, 1.5, 35))
    F = 58e6 * z + rng.normal(0, 800.0, z.size)
    fit = fit_lundberg_branch(F, z - 1.4e-3, L, R, 0.3)
    assert fit.valid
    E, off = scipy_fit(F, z - 1.4e-3, 0.3, (60e6, 1e-3))
    assert fit.e_modulus == pytest.approx(E, rel=1e-6)
    assert fit.offset == pytest.approx(off, rel=1e-6)


def test_branch_at_the_unloaded_edge_uses_the_offset_root_and_matches_scipy(monkeypatch):
    """A noisy branch from ~0 force: Gauss-Newton zig-zags at the unloaded edge, the
    bracketed offset root takes over and lands on scipy's optimum."""
    E = 30e6
    z0 = SoilParams(law="lundberg", E=E).static_deflection(DD138)
    zs = np.linspace(0.05 * z0, 2.1 * z0, 14)
    F = lundberg_force(zs, E, 0.25)
    F = F + np.random.default_rng(40).normal(0, 0.03 * F.max(), zs.size)
    calls = []
    root = K._branch_offset_root

    def spy(*a):
        calls.append(1)
        return root(*a)

    monkeypatch.setattr(K, "_branch_offset_root", spy)
    python_source = getattr(K.lundberg_branch_fit, "py_func", K.lundberg_branch_fit)
    e, off, _, code = python_source(F, zs - 2e-3, L, R, 0.25)
    assert calls and code == 0
    ref_e, ref_off = scipy_fit(F, zs - 2e-3, 0.25, (1.1 * e, 0.95 * off))
    assert e == pytest.approx(ref_e, rel=1e-7) and off == pytest.approx(ref_off, rel=1e-7)
    compiled = fit_lundberg_branch(F, zs - 2e-3, L, R, 0.25)
    assert compiled.e_modulus == pytest.approx(e, rel=1e-12)


def test_bad_branches_are_nan_with_a_reason():
    z = np.linspace(-4e-4, 4e-4, 20)
    F = 7e4 + 5e7 * z
    e, _, _, n, code, sec = K.branch_modulus(F, z, np.ones(20), np.zeros(20), np.arange(20) < 5,
                                             500.0, CS, DD138.gravity, L, R, 0.25, 6)
    assert (code, n) == (1, 5) and math.isnan(e) and math.isnan(sec)   # < 6 branch samples
    e, _, _, n, code, sec = K.branch_modulus(7e4 - 5e7 * z, z, np.ones(20), np.zeros(20),
                                             np.ones(20, bool), 0.0, 0.0, DD138.gravity, L, R,
                                             0.25, 6)
    assert (code, n) == (2, 20) and math.isnan(e) and math.isnan(sec)   # no positive slope
    down = fit_lundberg_branch(7e4 - 5e7 * z, z, L, R)       # force falls as the drum goes down
    assert not down.valid and math.isnan(down.e_modulus) and "slope" in down.reason
    assert math.isnan(down.ks_secant)
    assert "non-finite" in fit_lundberg_branch(np.r_[F[:-1], np.nan], z, L, R).reason
    assert not fit_lundberg_branch(-F, z, L, R).valid        # tension only
    with pytest.raises(ValueError, match="deflection"):
        fit_lundberg_branch(F, z[:-1], L, R)


# ----------------------------------------------------------------------------- simulator
def record(soil, f, m0e0, duration, seed):
    sim = RollerSimulator(DD138, soil, frequency=f, eccentric_moment=m0e0, sample_rate=FS)
    vib, truth = sim.advance(int(round(duration * FS)))
    measure_like_a_roller(vib, seed=seed)
    return vib, truth


def analysed(vib, monkeypatch, **params):
    """Per analysed interval: (its fields, first sample index, the interval arrays of the
    interval fit Fc, z, v, a (physics convention) and the contact mask)."""
    pairs = []
    analyse = est_mod.analyse_interval
    est = SoilStiffnessEstimator(EstimatorConfig.from_params(params))

    def analyse_spy(*a, **k):
        out = analyse(*a, **k)
        if out.fit is not None:
            f = out.fit
            pairs.append((out.fields, (f.contact.fc, f.motion.z, f.motion.v, f.motion.a,
                                       f.contact.contact)))
        return out

    monkeypatch.setattr(est_mod, "analyse_interval", analyse_spy)
    recs = [r for r in est.process(vib) if r.sample_count > 0]
    monkeypatch.undo()
    # the published record carries the same modulus as the analysis it came from
    assert [r.e_modulus for r in recs] == [p[0]["e_modulus"] for p in pairs[-len(recs):]]
    assert [r.ks_secant for r in recs] == [p[0]["ks_secant"] for p in pairs[-len(recs):]]
    assert all(math.isnan(r.ks_secant) == math.isnan(r.e_modulus) for r in recs)
    return [(p[0], r.first_sample_index, p[1]) for p, r in zip(pairs[-len(recs):], recs)]


@pytest.mark.parametrize("E,nu,f,m0e0,loss", [
    (100e6, 0.25, 30.0, 0.98, False), (50e6, 0.4, 25.0, 0.98, False),
    (100e6, 0.25, 27.0, 2.32, True), (200e6, 0.25, 35.0, 2.32, True)])
def test_lundberg_soil_modulus_recovered(E, nu, f, m0e0, loss, monkeypatch):
    """Simulated Lundberg soil, in contact and in partial loss of contact: e_modulus within a
    few % of the simulated E. Measured over 8 seeds x 9 cycles: contact mean error within
    0.2 %, rms <= 1.0 %, worst 2.4 %; loss of contact mean +1.0 %, rms 1.7-2.3 %, worst 6.9 %
    (35 Hz: ~15 samples per loading branch). ks_secant against the simulator's truth: the soil
    law's P / z at the true soil deflection of the deepest loading-branch sample (measured over
    7 seeds x ~10 cycles per case: per-seed mean within +-0.5 % in contact, -0.9 to +1.8 % in
    loss of contact; rms <= 0.75 % / 2.2 %, worst 1.5 % / 4.6 %), below the tangent ks
    (hardening soil: median ks_secant / ks 0.93-0.97)."""
    soil = SoilParams(ks=58e6, cs=CS, law="lundberg", E=E, nu=nu)
    vib, truth = record(soil, f, m0e0, 12 / f, seed=int(E / 1e6 + f))
    true_loss = 1.0 - truth.in_contact.mean()
    assert (0.2 < true_loss < 0.7) if loss else true_loss == 0.0
    res = analysed(vib, monkeypatch, **{"modulus.poisson_ratio": nu})
    assert len(res) >= 8 and all(d["valid"] for d, _, _ in res)
    err = np.array([d["e_modulus"] / E - 1 for d, _, _ in res])
    mean_tol, worst_tol = (0.025, 0.075) if loss else (0.01, 0.03)
    assert abs(err.mean()) < mean_tol and np.abs(err).max() < worst_tol, err
    assert np.sqrt(np.mean(err**2)) < (0.03 if loss else 0.015), err
    W = soil.static_load(DD138)
    for d, i0, (fc, z, v, a, contact) in res:
        branch = contact & (v > 0)
        n = branch.size
        # the loading branch is where the simulated drum is on the soil and moving down
        on_soil = truth.in_contact[i0:i0 + n] & (truth.drum_velocity[i0:i0 + n] < 0)
        assert np.mean(on_soil[branch]) > 0.95
        if loss:   # it starts at the re-contact impact: the sample before is a flight
            starts = np.flatnonzero(branch[1:] & ~branch[:-1]) + 1
            assert starts.size >= 1 and not truth.in_contact[i0 + starts - 1].any()
        # damping and soil inertia removed: fitting the raw Fc branch is far off
        raw = fit_lundberg_branch(fc[branch], z[branch], L, R, nu)
        assert raw.e_modulus < 0.85 * E
        # consistency check: the tangent inverse of ks at the static load (former value)
        tangent = lundberg_modulus_from_tangent(d["ks"], W, L, R, nu)
        assert abs(tangent / d["e_modulus"] - 1) < (0.12 if loss else 0.015)
    sec = np.array([secant_error(d, i0, arrays, truth, soil) for d, i0, arrays in res])
    mean_tol, worst_tol, rms_tol = (0.025, 0.06, 0.03) if loss else (0.01, 0.025, 0.01)
    assert abs(sec.mean()) < mean_tol and np.abs(sec).max() < worst_tol, sec
    assert np.sqrt(np.mean(sec**2)) < rms_tol, sec
    assert np.median([d["ks_secant"] / d["ks"] for d, _, _ in res]) < 0.985


def fit_offset(d, fc, z, v, a, contact):
    """The deflection offset (m) of the interval's branch fit (the estimator's kernel, the
    interval's soil mass and cs); its E is the published e_modulus."""
    E, off, _, _, code, _ = K.branch_modulus(fc, z, v, a, contact, d["soil_mass"], d["cs"],
                                             DD138.gravity, L, R, 0.25, 6)
    assert code == 0 and E == d["e_modulus"]
    return off


def secant_error(d, i0, arrays, truth, soil):
    """Relative error of ks_secant against the simulated soil law's P / z at the true soil
    deflection (TwinTruth soil displacement, positive up from the unloaded surface) of the
    interval's deepest loading-branch sample; on Lundberg soil also Eq. 10's ks at that P."""
    fc, z, v, a, contact = arrays
    b = np.flatnonzero(contact & (v > 0))
    k = i0 + b[np.argmax(z[b])]
    deflection = -truth.soil_displacement[k]
    P = soil.force(np.array([deflection]), DD138)[0]
    if soil.law == "lundberg":
        assert K.lundberg_stiffness(soil.E, P, L, R, soil.nu) == pytest.approx(P / deflection,
                                                                               rel=1e-9)
    return d["ks_secant"] / (P / deflection) - 1


def test_linear_soil_gives_best_matching_lundberg_e(monkeypatch):
    """Linear 58 MN/m spring, contact: e_modulus is the E of the Lundberg law that best
    matches the loading branch in force - equal to scipy's least-squares fit of the same
    samples - which is about the E whose Lundberg tangent stiffness at the branch's mean
    spring force is 58 MN/m (~88 MPa). ks_secant is that law's P / z at the deepest branch
    sample (scipy's fit through soil.py's law): the spring's secant is 58 MN/m, but the
    Lundberg law puts the deflection zero ~6 % too deep, so ks_secant is ~5.5 % lower while
    its force there is the true spring force (within ~0.3 %)."""
    soil = SoilParams(ks=58e6, cs=CS)
    vib, truth = record(soil, 30.0, 0.98, 0.3, seed=8)
    res = analysed(vib, monkeypatch)
    assert len(res) >= 6
    for d, _, (fc, z, v, a, contact) in res[:3]:
        b = contact & (v > 0)
        F = (fc + d["soil_mass"] * (DD138.gravity - a) - d["cs"] * v)[b]
        start = fit_lundberg_branch(F, z[b], L, R)          # only a start value for scipy
        E, off = scipy_fit(F, z[b], 0.25, (1.3 * start.e_modulus, 0.7 * start.offset))
        assert d["e_modulus"] == pytest.approx(E, rel=1e-6)
        analytic = lundberg_modulus_from_tangent(58e6, F.mean(), L, R, 0.25)
        assert d["e_modulus"] == pytest.approx(analytic, rel=0.03)
        deepest = z[b].max() + off
        assert d["ks_secant"] == pytest.approx(lundberg_force(deepest, E, 0.25) / deepest,
                                               rel=1e-5)
    e = np.array([d["e_modulus"] for d, _, _ in res])
    assert np.all(np.abs(e / 88e6 - 1) < 0.03), e
    sec = np.array([secant_error(d, i0, arrays, truth, soil) for d, i0, arrays in res])
    assert np.all((sec > -0.08) & (sec < -0.03)) and -0.07 < sec.mean() < -0.04, sec
    for d, i0, (fc, z, v, a, contact) in res:   # the force is right, the deflection zero is not
        b = np.flatnonzero(contact & (v > 0))
        k = b[np.argmax(z[b])]
        assert d["ks_secant"] * (z[k] + fit_offset(d, fc, z, v, a, contact)) == pytest.approx(
            -58e6 * truth.soil_displacement[i0 + k], rel=0.015)


def test_spring_force_of_the_loading_branch_and_compiled_equals_python_source():
    """Fc = P_L(z + offset) - ms g + ms z'' + cs z' (Eq. 3): the kernel removes soil weight,
    inertia and damping, keeps only contact samples moving down, and recovers E; its
    pure-Python source computes the same."""
    w, n = 2 * np.pi * 30.0, 67
    t = np.arange(n) / FS
    z, v, a = 6e-4 * np.sin(w * t), 6e-4 * w * np.cos(w * t), -6e-4 * w**2 * np.sin(w * t)
    ms = 500.0
    fc = lundberg_force(z + 1.3e-3, 100e6, 0.25) - ms * DD138.gravity + ms * a + CS * v
    contact = np.arange(n) > 3
    args = (fc, z, v, a, contact, ms, CS, DD138.gravity, L, R, 0.25, 6)
    fast = K.branch_modulus(*args)
    assert fast[0] == pytest.approx(100e6, rel=1e-9) and fast[1] == pytest.approx(1.3e-3, rel=1e-8)
    assert fast[4] == 0 and fast[3] == np.count_nonzero(contact & (v > 0))
    if not hasattr(K.branch_modulus, "py_func"):
        pytest.skip("numba not installed: the kernels already run as Python")
    noisy = (fc + np.random.default_rng(9).normal(0, 500.0, n),) + args[1:]
    fast, slow = K.branch_modulus(*noisy), K.branch_modulus.py_func(*noisy)
    assert np.isfinite(fast[0]) and np.allclose(fast, slow, rtol=1e-12, atol=0)


def test_secant_is_nan_exactly_where_the_modulus_is():
    """Through the estimator on a stream with the excitation switched off and back on (no
    analysis, a transient, steady cycles): every record without e_modulus has no ks_secant,
    every record with one has a positive ks_secant below its tangent ks (Lundberg soil)."""
    sim = RollerSimulator(DD138, SoilParams(ks=58e6, cs=CS, law="lundberg", E=100e6),
                          frequency=30.0, eccentric_moment=0.98, sample_rate=FS)
    est = SoilStiffnessEstimator(EstimatorConfig.from_params({}))
    recs = []
    for f, m0e0 in [(30.0, 0.98), (0.0, 0.98), (30.0, 0.0), (30.0, 0.98)]:
        sim.set_excitation(f, m0e0)
        recs += est.process(sim.advance(600)[0])
    e = np.array([r.e_modulus for r in recs])
    sec = np.array([r.ks_secant for r in recs])
    assert np.array_equal(np.isnan(e), np.isnan(sec))
    assert np.isnan(e).sum() >= 5 and np.isfinite(e).sum() >= 10
    good = [r for r in recs if r.valid]
    assert len(good) >= 10 and all(0 < r.ks_secant < r.ks for r in good)
