"""The simulator's compiled per-block passes against the numpy expressions and the general
integrator call they replace: bit for bit (the same IEEE operations in the same order).

- block_inputs (Ω, Ω̇, Δθ, θ, x) == the array expressions of the equations in its docstring;
- block_rows (REP 103 channels, θ wrapped) == negations and wrap_angle;
- profile kernels == np.interp, the patch blend and modulation expressions, cs_ref·(ks/ks_ref)**0.5;
- run_block == run_segments with every interval its own segment or merged segments, with and
  without loss of contact; outputs at a segment start equal f(t, y) there (the integrator's
  right-hand side evaluated on the output state);
- ramp_pair == n actuator update() steps; wrap_angle of a float == its array form;
"""
import math

import numpy as np
import pytest

from roller_twin.model import kernel as K
from roller_twin.model import profile_kernel as PK
from roller_twin.model.actuator import ExcitationActuator
from roller_twin.model.block_inputs import block_inputs
from roller_twin.model.block_outputs import (ANGLE, DRUM_UP, DRUM_V, DRUM_Z, FC_TRUTH, FC_VIB, FRAME_UP, FRAME_Z,
                                             SOIL_MASS, SOIL_Z, SPEED, block_rows)
from roller_twin.model.block_run import run_block
from roller_twin.model.segment_starts import segment_starts
from roller_twin.model.segments import ModelSetup, run_segments, wrap_angle
from roller_twin.model.soil import SoilParams

TWO_PI = 2.0 * math.pi
RNG = np.random.default_rng(20261217)


def same(a, b):
    return np.array_equal(np.asarray(a), np.asarray(b)) and np.asarray(a).dtype == np.asarray(b).dtype


@pytest.mark.parametrize("n", [0, 1, 7, 50, 333])
def test_block_inputs_equal_the_array_expressions(n):
    f = RNG.uniform(0.0, 45.0, n)
    f_mean = f + RNG.uniform(-0.01, 0.01, n)
    me = RNG.uniform(0.5, 2.5, n)
    dt, th0, x0, v = 1 / 2000.0, 5.123456789, 12.3456, -0.987
    inp = block_inputs(f, f_mean, me, dt, th0, x0, v)
    om = TWO_PI * f
    steps = TWO_PI * f_mean * dt
    th = np.zeros(n)
    if n:
        np.cumsum(steps[:-1], out=th[1:])
    th += th0
    assert same(inp.om, om) and same(inp.dom, 2.0 * (TWO_PI * f_mean - om) / dt)
    assert same(inp.step, steps) and same(inp.theta, th) and same(inp.x, x0 + v * dt * np.arange(n))
    total = np.cumsum(np.concatenate(([0.0], steps)))[-1]   # the running sum, in sample order
    assert inp.step_sum == total and inp.me_sum == np.cumsum(np.concatenate(([0.0], me)))[-1]


def test_block_rows_are_the_rep103_channels():
    n = 400
    y, acc, fc = RNG.normal(size=(n, 6)), RNG.normal(size=(n, 3)), RNG.uniform(0, 1e5, n)
    th = np.concatenate([RNG.uniform(0, 1e4, n - 100), TWO_PI * np.arange(50),
                         np.nextafter(TWO_PI * np.arange(1, 51), 0.0)])
    rows = block_rows(y, acc, fc, th, 678.9, 1.25)
    assert same(rows[DRUM_UP], -acc[:, 0]) and same(rows[FRAME_UP], -acc[:, 1])
    assert same(rows[ANGLE], wrap_angle(th)) and np.all((rows[ANGLE] >= 0) & (rows[ANGLE] < TWO_PI))
    assert same(rows[DRUM_Z], -y[:, 0]) and same(rows[SOIL_Z], -y[:, 4]) and same(rows[FRAME_Z], -y[:, 2])
    assert same(rows[DRUM_V], -y[:, 1]) and same(rows[FC_VIB], fc) and same(rows[FC_TRUTH], fc)
    assert same(rows[SOIL_MASS], np.full(n, 678.9)) and same(rows[SPEED], np.full(n, 1.25))


def test_wrap_angle_of_a_float_is_its_array_form():
    values = np.concatenate([RNG.uniform(-1e4, 1e4, 3000), TWO_PI * np.arange(-20, 20),
                             np.nextafter(TWO_PI * np.arange(-20, 20), 0.0), [0.0, -0.0, 1e-300]])
    arr = wrap_angle(values)
    for v, a in zip(values, arr):
        w = wrap_angle(float(v))
        assert type(w) is float and w == a and math.copysign(1, w) == math.copysign(1, a)


@pytest.mark.parametrize("m", [1, 2, 40])
def test_interp_into_is_np_interp(m):
    xp = np.cumsum(RNG.uniform(0.001, 1.0, m)) - 3.0
    fp = RNG.lognormal(17.0, 0.5, m)
    x = np.concatenate([RNG.uniform(xp[0] - 1, xp[-1] + 1, 500), xp, np.nextafter(xp, np.inf)])
    out = np.empty_like(x)
    PK.interp_into(x, xp, fp, out)
    assert same(out, np.interp(x, xp, fp))


def test_sqrt_rule_and_modulate_are_the_array_expressions():
    ks, cs = RNG.lognormal(17, 0.3, 500), RNG.lognormal(12, 0.3, 500)
    mk, mc = RNG.lognormal(0, 0.3, 500), RNG.lognormal(0, 0.2, 500)
    out = np.empty_like(ks)
    PK.sqrt_rule(ks, 6e7, 2.1e5, out)
    assert same(out, 2.1e5 * (ks / 6e7) ** 0.5)
    k1, c1 = ks.copy(), cs.copy()
    PK.modulate(k1, c1, mk, mc, 1.0000003, 0.99999)
    assert same(k1, ks * (mk / 1.0000003)) and same(c1, cs * (mc / 0.99999))
    k2, c2 = ks.copy(), cs.copy()
    PK.modulate(k2, c2, mk, mc, 1.1, 0.0)   # cs_ref 0: cs left alone
    assert same(k2, ks * (mk / 1.1)) and same(c2, cs)


def _blend_numpy(x, y, ks, cs, starts, ends, ys, ye, pks, pcs, edge, mode):
    """The patch blend as array expressions (the former PatchProfile._apply)."""
    def weight(v, a, b):
        if edge == 0.0:
            return ((v >= a) & (v < b)).astype(float)
        return np.clip(np.minimum((v - a) / edge, (b - v) / edge), 0.0, 1.0)
    for k, (a, b, pk, pc) in enumerate(zip(starts, ends, pks, pcs)):
        w = weight(x, a, b)
        if y is not None and np.isfinite(ys[k]):
            w = np.minimum(w, weight(y, ys[k], ye[k]))
        if mode == "set":
            ks, cs = (1 - w) * ks + w * pk, (1 - w) * cs + w * pc
        else:
            ks, cs = ks * (1 - w + w * pk), cs * (1 - w + w * pc)
    return ks, cs


@pytest.mark.parametrize("edge", [0.0, 0.7])
@pytest.mark.parametrize("mode", ["set", "scale"])
@pytest.mark.parametrize("across", [False, True])
def test_blend_patches_is_the_array_expression(edge, mode, across):
    starts = np.array([2.0, 5.0, 11.0])
    ends = np.array([6.0, 9.5, 16.0])          # the first two overlap: applied in order
    pks = np.array([1.5, 0.6, 2.0]) * (1.0 if mode == "scale" else 6e7)
    pcs = np.array([1.2, 0.8, 1.4]) * (1.0 if mode == "scale" else 2e5)
    ys, ye = np.array([-np.inf, -1.0, 0.5]), np.array([np.inf, 1.0, 2.5])
    x = np.concatenate([RNG.uniform(-1, 18, 400), starts, ends, starts + edge, ends - edge])
    y = RNG.uniform(-3, 3, x.size) if across else None
    ks, cs = RNG.lognormal(17, 0.3, x.size), RNG.lognormal(12, 0.3, x.size)
    expect = _blend_numpy(x, y, ks, cs, starts, ends, ys, ye, pks, pcs, edge, mode)
    k, c = ks.copy(), cs.copy()
    PK.blend_patches(x, x if y is None else y, across, k, c, starts, ends, ys, ye, pks, pcs, edge, mode == "scale")
    assert same(k, expect[0]) and same(c, expect[1])


def test_soil_valid():
    ks, cs = np.full(5, 6e7), np.full(5, 2e5)
    assert PK.soil_valid(ks, cs) and PK.soil_valid(ks, np.zeros(5))
    for bad_ks, bad_cs in ((0.0, 1.0), (np.nan, 1.0), (np.inf, 1.0), (1.0, -1.0), (1.0, np.nan), (1.0, np.inf)):
        k, c = ks.copy(), cs.copy()
        k[3], c[3] = bad_ks, bad_cs
        assert not PK.soil_valid(k, c)


def _block_case(n, varying, me):
    """Per-interval inputs of a ramping, travelling block (varying) or a constant one."""
    dt = 1 / 2000.0
    f = np.linspace(30.0, 30.4, n) if varying else np.full(n, 30.0)
    inp = block_inputs(f, f + (0.0002 if varying else 0.0), np.full(n, me), dt, 0.3, 0.0, 1.0)
    ks = 1.1e8 * (1 + 0.1 * np.sin(inp.x)) if varying else np.full(n, 1.1e8)
    return dt, inp, np.full(n, me), ks, np.full(n, 2.1e5)


@pytest.mark.parametrize("model, law", [("3dof", "linear"), ("2dof", "linear"), ("3dof", "lundberg")])
@pytest.mark.parametrize("varying", [True, False])
def test_run_block_is_run_segments(model, law, varying):
    setup = ModelSetup(soil=SoilParams(law=law, ks=1.1e8), model=model)
    n, rtol = 400, 1e-10
    dt, inp, me, ks, cs = _block_case(n, varying, me=2.32)   # loses contact on the stiff soil
    y0, gap_a, gap_b = setup.static_state(1.1e8), np.zeros(1), np.zeros(1)
    res = run_block(setup, y0, 1, dt, inp.om, inp.dom, inp.theta, me, ks, cs, rtol=rtol, atol=setup.atol(rtol),
                    gap_state=gap_a, event_capacity=1000)
    starts = segment_starts(inp.om, inp.dom, me, ks, cs)
    assert (len(starts) == n) == varying
    tloc = np.arange(n + 1) * dt
    ref = run_segments(setup, y0, 1, np.concatenate([tloc[starts], [tloc[n]]]),
                       *(a[starts] for a in (inp.om, inp.theta, me, ks, cs)), tloc[:n], rtol=rtol,
                       gap_state=gap_b, omega_rate=inp.dom[starts], event_capacity=1000)
    for name in ("y", "acc", "fc", "mode", "y_end", "event_t", "event_kind"):
        assert same(getattr(res, name), getattr(ref, name)), name
    assert (res.mode_end, res.n_steps, res.n_rejected, res.h_last) == (ref.mode_end, ref.n_steps,
                                                                      ref.n_rejected, ref.h_last)
    assert same(gap_a, gap_b) and same(y0, setup.static_state(1.1e8))   # the start state is not changed
    if model == "3dof":
        assert 1 in res.event_kind and 0 < res.mode.sum() < n


def test_outputs_at_segment_starts_are_the_right_hand_side_there():
    setup = ModelSetup(soil=SoilParams(ks=1.1e8))
    n = 200
    dt, inp, me, ks, cs = _block_case(n, True, me=2.32)
    la, lc = setup.soil_coefficients(ks)
    res = run_block(setup, setup.static_state(1.1e8), 1, dt, inp.om, inp.dom, inp.theta, me, ks, cs, rtol=1e-10,
                    atol=setup.atol(1e-10), gap_state=np.zeros(1))
    dy = np.empty(6)
    for k in range(n):   # every sample starts a segment: f(t_k, y_k) with the inputs of interval k
        seg = K.segment_inputs(k * dt, k, inp.om, inp.dom, inp.theta, me, ks, cs, la, lc, setup.p)
        fc = K.rhs(int(res.mode[k]), seg, setup.p, k * dt, res.y[k].copy(), dy)
        assert fc == res.fc[k] and (dy[1], dy[3], dy[5]) == tuple(res.acc[k])


def test_ramp_pair_is_update_steps():
    a = ExcitationActuator(frequency=30.0, eccentric_moment=0.98, frequency_slew=5.0, eccentric_moment_rate=0.5)
    b = ExcitationActuator(frequency=30.0, eccentric_moment=0.98, frequency_slew=5.0, eccentric_moment_rate=0.5)
    for act in (a, b):
        act.set_target(30.013, 0.9803)   # both reached inside the block
    f0, fm, m0, mm = a.ramp(60, 1 / 2000.0)
    rows = []
    for _ in range(60):
        start = (b.frequency, b.eccentric_moment)
        b.update(1 / 2000.0)
        rows.append((*start, b.last_mean_frequency, b.last_mean_eccentric_moment))
    expect = np.array(rows)
    assert same(f0, expect[:, 0]) and same(m0, expect[:, 1]) and same(fm, expect[:, 2]) and same(mm, expect[:, 3])
    assert (a.frequency, a.eccentric_moment) == (b.frequency, b.eccentric_moment) == (30.013, 0.9803)


@pytest.mark.parametrize("exponent", [0.0, 0.5, 0.3])
@pytest.mark.parametrize("cs_mean", [1.0, 0.0])
def test_random_field_modulation_is_the_product_of_the_values(exponent, cs_mean):
    from roller_twin.model.profile import ModulatedProfile, PatchProfile, RandomFieldProfile, UniformProfile
    base = PatchProfile(UniformProfile(6e7, 2.1e5), [3.0], [7.0], [1.1e8], edge=1.0)
    field = RandomFieldProfile(1.0, cs_mean, 0.2, 3.0, seed=7, length=20.0, damping_exponent=exponent)
    x = np.concatenate([RNG.uniform(-2.0, 25.0, 300), field.grid[:50]])
    ks, cs = ModulatedProfile(base, field).ks_cs(x)
    bk, bc = base.ks_cs(x)
    mk = np.interp(x, field.grid, field.grid_ks)
    mc = np.full_like(mk, cs_mean) if exponent == 0.0 else cs_mean * (mk / 1.0) ** exponent
    assert same(ks, bk * (mk / 1.0))
    assert same(cs, bc * (mc / cs_mean) if cs_mean > 0 else bc)


def test_ks_cs_path_is_ks_cs():
    from roller_twin.model.profile import (ConcatenatedProfile, ModulatedProfile, PatchProfile, RampProfile,
                                           RandomFieldProfile, StepProfile, UniformProfile)
    x = RNG.uniform(-1.0, 12.0, 200)
    field = RandomFieldProfile(1.0, 1.0, 0.3, 1.0, seed=2, length=15.0)
    for prof in (UniformProfile(6e7, 2e5), StepProfile([3.0], [6e7, 9e7], cs_ref=2e5),
                 ModulatedProfile(PatchProfile(RampProfile([0, 10], [5e7, 8e7], cs_ref=2e5), [2], [4], [1e8]), field),
                 ConcatenatedProfile([5.0], [UniformProfile(6e7, 2e5), field])):
        a, b = prof.ks_cs(x), prof.ks_cs_path(x.copy())
        assert same(a[0], b[0]) and same(a[1], b[1])
