"""Safety supervisor: stale or unusable estimates -> hold the last command, then ramp to the
safe default at the envelope rates; recovery after consecutive usable estimates."""
import math

import pytest

from roller_twin.control import ExcitationController
from roller_twin.streams import STATUS, StiffnessEstimate

BASE = {"strategy": "resonance_tracking", "safety.stale_timeout": 0.5, "safety.hold_time": 1.0,
        "safety.recover_count": 3, "safety.frequency": 25.0, "safety.eccentric_moment": 0.5,
        "nominal.eccentric_moment": 2.0, "envelope.frequency_rate": 2.0,
        "envelope.eccentric_moment_rate": 0.5}


def est(t, phase_deg=140.0, **kw):
    return StiffnessEstimate(stamp_ns=int(round(t * 1e9)), phase_lag=math.radians(phase_deg), valid=True, **kw)


def drive(ctl, t0, t1, dt=1 / 30, estimates=True, **kw):
    """Estimates every dt (or only ticks) from t0 to t1; returns [(t, cmd, mode)]."""
    out, t = [], t0
    while t < t1 - 1e-9:
        t += dt
        cmd = ctl.update(t, est(t, **kw) if estimates else None)
        out.append((t, cmd, ctl.mode))
    return out


def test_stale_estimates_hold_then_ramp_to_safe_default():
    ctl = ExcitationController(BASE)
    run = drive(ctl, 0.0, 2.0)  # phase 140 deg > 100 deg set point: frequency moving down
    assert all(m == "normal" for _, _, m in run)
    f_last = run[-1][1].frequency
    assert f_last < 30.0 - 3.0  # it was moving at the rate limit
    # estimator dies at t = 2.0: ticks at 20 Hz only
    ticks = drive(ctl, 2.0, 8.0, dt=0.05, estimates=False)
    for t, cmd, mode in ticks:
        if min(abs(t - 2.5), abs(t - 3.5)) < 1e-6:
            continue  # exactly on a boundary (float sums of 1/30 and 0.05)
        if t <= 2.5:
            assert mode == "normal"  # not yet stale
        elif t < 3.5:
            # normal ticks may finish the slew toward the last target: at most 0.5 s at 2 Hz/s
            assert mode == "hold" and abs(cmd.frequency - f_last) <= 2.0 * 0.5 + 1e-9
        else:
            assert mode == "fallback"
    held = [c for t, c, m in ticks if m == "hold"]
    assert len(held) >= 19 and len({(c.frequency, c.eccentric_moment) for c in held}) == 1  # held exactly
    # ramp: frequency up to 25 at <= 2 Hz/s, m0e0 down 2.0 -> 0.5 at 0.5 kg*m/s = 3 s
    fb = [(t, c) for t, c, m in ticks if m == "fallback"]
    t_fb = fb[0][0]
    reached = [t for t, c in fb if c.eccentric_moment == pytest.approx(0.5) and c.frequency == pytest.approx(25.0)]
    assert reached and reached[0] - t_fb == pytest.approx(3.0, abs=0.1)
    assert "no usable estimate" in ctl.reason


def test_invalid_estimates_hold_immediately_and_recover_after_count():
    ctl = ExcitationController(BASE)
    drive(ctl, 0.0, 1.0)
    f_before = ctl.command.frequency
    t = 1.0
    for k in range(10):  # jump-mode estimates: phase not meaningful for resonance tracking
        t += 1 / 30
        ctl.update(t, est(t, status=STATUS["JUMP_MODE"]))
        assert ctl.mode == "hold" and "jump mode" in ctl.reason
    assert ctl.command.frequency == pytest.approx(f_before, abs=2.0 / 30 + 1e-12)
    modes = []
    for k in range(4):
        t += 1 / 30
        ctl.update(t, est(t))
        modes.append(ctl.mode)
    assert modes == ["hold", "hold", "normal", "normal"]  # recover_count = 3
    t += 1 / 30
    ctl.update(t, est(t, phase_deg=math.nan))
    assert ctl.mode == "hold" and "phase lag" in ctl.reason


def test_estimates_that_arrive_too_old_are_not_trusted():
    ctl = ExcitationController(BASE)
    t = 0.0
    for k in range(60):
        t += 1 / 30
        ctl.update(t, est(t - 0.8))  # stamped 0.8 s in the past (> stale_timeout)
    assert ctl.mode == "fallback" and "old" in ctl.reason


def test_guard_accepts_invalid_ks_but_not_missing_contact_measures():
    cfg = {**BASE, "strategy": "decoupling_guard"}
    ctl = ExcitationController(cfg)
    t = 0.0
    for k in range(30):  # ks invalid in jump mode, but contact loss is measured: guard acts
        t += 1 / 30
        ctl.update(t, StiffnessEstimate(stamp_ns=int(t * 1e9), valid=False, status=STATUS["JUMP_MODE"],
                                        contact_loss_fraction=0.4, rmv=0.6))
        assert ctl.mode == "normal"
    # full-rate lowering from the first update (which anchors the time)
    assert ctl.command.eccentric_moment == pytest.approx(2.0 - 0.5 * (t - 1 / 30), abs=1e-9)
    t += 1 / 30
    ctl.update(t, StiffnessEstimate(stamp_ns=int(t * 1e9)))
    assert ctl.mode == "hold" and "contact-loss" in ctl.reason


def test_clock_going_backwards_holds():
    ctl = ExcitationController(BASE)
    drive(ctl, 0.0, 1.0)
    cmd = ctl.command
    out = ctl.update(0.2, est(0.2))
    assert ctl.mode == "hold" and out.frequency == cmd.frequency and out.eccentric_moment == cmd.eccentric_moment


def test_safety_disabled_never_falls_back():
    ctl = ExcitationController({**BASE, "strategy": "fixed", "safety.enabled": False})
    for t, cmd, mode in drive(ctl, 0.0, 10.0, dt=0.05, estimates=False):
        assert mode == "normal" and cmd.frequency == 30.0 and cmd.eccentric_moment == 2.0


def test_reconfigure_is_bumpless_and_keeps_the_envelope():
    ctl = ExcitationController(BASE)
    drive(ctl, 0.0, 2.0)
    before = ctl.command
    ctl.reconfigure({**BASE, "strategy": "fixed", "nominal.frequency": 35.0})
    t = 2.0 + 1 / 30
    cmd = ctl.update(t, est(t))
    assert abs(cmd.frequency - before.frequency) <= 2.0 / 30 + 1e-9 and cmd.frequency > before.frequency
    ctl.reconfigure({**BASE, "envelope.frequency_max": 24.0, "safety.frequency": 22.0,
                     "nominal.frequency": 22.0})
    assert ctl.command.frequency <= 24.0


def test_before_the_first_estimate_the_startup_timeout_applies():
    ctl = ExcitationController({**BASE, "safety.startup_timeout": 3.0})
    modes = {round(t, 2): m for t, _, m in drive(ctl, 0.0, 5.0, dt=0.05, estimates=False)}
    assert modes[2.95] == "normal" and modes[3.5] == "hold" and modes[4.5] == "fallback"
    assert "since start" in ctl.reason
    ctl = ExcitationController({**BASE, "safety.startup_timeout": 3.0})
    drive(ctl, 0.0, 0.5)  # estimates came: from now on the stale timeout (0.5 s) applies
    modes = [m for t, _, m in drive(ctl, 0.5, 1.5, dt=0.05, estimates=False)]
    assert modes[-1] == "hold"
