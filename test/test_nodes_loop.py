"""Closed loop (simulator -> estimator -> controller -> simulator) over ROS 2 in simulated time,
in one process (the `twin` arrangement: one executor), on heterogeneous beds.

Stated performance (checked here):
- resonance tracking reaches its phase set point (100 deg, +-3 deg on 0.5 s medians) within
  8 s of the start and of every ks step (rate limit 2 Hz/s over <= 9 Hz, plus settling) and
  holds it to the end of each 10 m stretch; the frequency it settles at matches the analytic
  2DOF-in-contact frequency for that phase with the true ks, cs (within 0.3 Hz);
- the decoupling guard keeps the true contact loss (from /twin/truth) at or below its 10 %
  threshold (1 s windows, 2 % allowance) where the fixed strategy loses contact 15-50 % of
  each cycle;
- every command stays inside the envelope and within the rate limits.
"""
import math

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("roller_twin_msgs.msg")

from scipy.optimize import brentq  # noqa: E402

from roller_twin.nodes.probe import TopicProbe, isolated_domain  # noqa: E402
from roller_twin.nodes.twin import Twin  # noqa: E402

FS, SPM = 2000.0, 20
MD, MF, KDF, ETA = 2638.0, 4565.0, 3.4e6, 0.16


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=isolated_domain())
    yield ctx
    if ctx.ok():
        rclpy.shutdown(context=ctx)


def run_twin(context, sim, ctl):
    sim = {"clock": "sim_time", "samples_per_message": SPM, "sample_rate": FS, "travel_speed": 1.0,
           "soil.profile.type": "steps", "soil.profile.damping_exponent": 0.5, "soil.profile.cs": 2.1e5, **sim}
    twin = Twin(context, simulator=sim, controller=ctl)
    probe = TopicProbe(context, topics=("estimate", "command", "truth"))
    twin.executor.add_node(probe)
    twin.run()
    n_truth = int(round(sim["duration"] * FS / SPM))
    probe.wait_for(lambda: len(probe.records["truth"]) >= n_truth, 10.0,
                   spin=lambda: twin.executor.spin_once(timeout_sec=0.01))
    out = {k: probe.get(k) for k in ("estimate", "command", "truth")}
    assert len(out["truth"]) == n_truth
    twin.destroy()
    probe.destroy_node()
    return out


def check_envelope(commands, f_rate=2.0, m_rate=0.5, f_lim=(20.0, 40.0), m_lim=(0.0, 2.32)):
    t = np.array([c.stamp_ns for c in commands]) * 1e-9
    f = np.array([c.frequency for c in commands])
    m = np.array([c.eccentric_moment for c in commands])
    assert len(t) > 100 and np.all(np.diff(t) >= 0)
    assert f.min() >= f_lim[0] and f.max() <= f_lim[1] and m.min() >= m_lim[0] and m.max() <= m_lim[1]
    dt = np.diff(t)
    assert np.all(np.abs(np.diff(f)) <= f_rate * dt + 1e-9)
    assert np.all(np.abs(np.diff(m)) <= m_rate * dt + 1e-9)


def analytic_frequency(phase, ks, cs):
    """Frequency (Hz) at which the linear 2DOF in contact lags ``phase`` rad (independent model)."""
    ms = 0.2 * MD

    def lag(f):
        w = 2 * np.pi * f
        kd = KDF * (1 + 1j * ETA)
        a = -w ** 2 * (MD + ms) + 1j * w * cs + ks + kd
        d = -w ** 2 * MF + kd
        return float(-np.angle(d / (a * d - kd * kd))) % (2 * np.pi) - phase

    return brentq(lag, 8.0, 60.0)


def truth_series(truth):
    ks = np.concatenate([b.ks for b in truth])
    cs = np.concatenate([b.cs for b in truth])
    contact = np.concatenate([b.in_contact for b in truth])
    t = np.arange(len(ks)) / FS
    return t, ks, cs, contact


def test_resonance_tracking_reaches_and_holds_its_phase_set_point_through_ks_steps(context):
    out = run_twin(context, {"duration": 30.0, "soil.profile.positions": [10.0, 20.0],
                             "soil.profile.ks_values": [6.0e7, 1.0e8, 4.5e7], "actuator.eccentric_moment": 0.98},
                   {"strategy": "resonance_tracking", "nominal.eccentric_moment": 0.98})
    est = [e for e in out["estimate"] if math.isfinite(e.phase_lag)]
    te = np.array([e.stamp_ns for e in est]) * 1e-9
    ph = np.degrees([e.phase_lag for e in est])
    fe = np.array([e.frequency for e in est])
    t, ks, cs, _ = truth_series(out["truth"])
    for start in (0.0, 10.0, 20.0):
        end = start + 10.0
        # medians over 0.5 s windows: the first window from which all stay within 3 deg
        edges = np.arange(start, end - 1e-9, 0.5)
        med = np.array([np.median(ph[(te >= a) & (te < a + 0.5)]) for a in edges])
        off = np.abs(med - 100.0) > 3.0
        settle = edges[np.flatnonzero(off)[-1] + 1] - start if off.any() else 0.0
        assert settle <= 8.0, (start, settle, med)
        # holds: every estimate of the last 2 s of the stretch within 3 deg
        tail = (te >= end - 2.0) & (te < end - 0.05)
        assert np.all(np.abs(ph[tail] - 100.0) < 3.0)
        # and settles where the independent linear model puts the 100 deg lag
        sel = (t > end - 2.0) & (t < end - 0.05)
        f_model = analytic_frequency(math.radians(100.0), np.median(ks[sel]), np.median(cs[sel]))
        assert np.median(fe[tail]) == pytest.approx(f_model, abs=0.3)
    check_envelope(out["command"])


def _contact_loss_windows(out, t0, t1):
    t, _, _, contact = truth_series(out["truth"])
    edges = np.arange(t0, t1 - 1e-9, 1.0)
    return np.array([1.0 - contact[(t >= a) & (t < a + 1.0)].mean() for a in edges])


def test_decoupling_guard_keeps_contact_loss_under_threshold_where_fixed_does_not(context):
    sim = {"duration": 18.0, "soil.profile.positions": [8.0], "soil.profile.ks_values": [6.0e7, 1.1e8],
           "actuator.eccentric_moment": 2.32}
    fixed = run_twin(context, sim, {"strategy": "fixed", "nominal.eccentric_moment": 2.32})
    guard = run_twin(context, sim, {"strategy": "decoupling_guard", "nominal.eccentric_moment": 2.32,
                                    "decoupling_guard.contact_loss_max": 0.1})
    for a, b in ((1.0, 8.0), (9.0, 18.0)):
        assert np.all(_contact_loss_windows(fixed, a, b) > 0.15)
    # the guard: after 3 s to react at the start and at the step, within the threshold
    for a, b in ((3.0, 8.0), (11.0, 18.0)):
        clf = _contact_loss_windows(guard, a, b)
        assert np.all(clf <= 0.1 + 0.02) and clf.mean() <= 0.1, clf
    # ... without giving up more amplitude than needed (stays near the contact-loss boundary)
    m = np.array([c.eccentric_moment for c in guard["command"]])
    t = np.array([c.stamp_ns for c in guard["command"]]) * 1e-9
    assert 1.6 < np.median(m[(t > 4) & (t < 8)]) < 2.32 and 0.6 < np.median(m[t > 12]) < 1.6
    check_envelope(fixed["command"])
    check_envelope(guard["command"])
