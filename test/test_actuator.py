"""Excitation actuator: bounds, rate limits, time to reach the target, phase integral."""
import math

import numpy as np
import pytest

from roller_twin.model.actuator import ExcitationActuator
from roller_twin.params import ParamError


def test_targets_are_clamped_and_nan_rejected():
    a = ExcitationActuator(frequency_bounds=(10.0, 40.0), eccentric_moment_bounds=(0.5, 2.32),
                           frequency=20.0, eccentric_moment=1.0)
    assert a.set_target(55.0, 0.1) == (40.0, 0.5) and a.clamped
    assert a.set_target(25.0, 1.0) == (25.0, 1.0) and not a.clamped
    for bad in (math.nan, math.inf, "x"):
        with pytest.raises(ValueError):
            a.set_target(bad, 1.0)
        with pytest.raises(ValueError):
            a.set_target(25.0, bad)
    assert (a.target_frequency, a.target_eccentric_moment) == (25.0, 1.0)  # unchanged


def test_rate_limits_and_bounds_never_exceeded_under_random_commands():
    rng = np.random.default_rng(2)
    a = ExcitationActuator(frequency_bounds=(15.0, 40.0), eccentric_moment_bounds=(0.0, 2.32),
                           frequency_slew=4.0, eccentric_moment_rate=0.3,
                           frequency=20.0, eccentric_moment=0.98)
    f_prev, m_prev = a.frequency, a.eccentric_moment
    for _ in range(3000):
        if rng.random() < 0.05:
            a.set_target(rng.uniform(-10, 80), rng.uniform(-1, 5))
        dt = rng.uniform(0.0, 0.05)
        f, m = a.update(dt)
        assert abs(f - f_prev) <= 4.0 * dt + 1e-12
        assert abs(m - m_prev) <= 0.3 * dt + 1e-12
        assert 15.0 <= f <= 40.0 and 0.0 <= m <= 2.32
        f_prev, m_prev = f, m


def test_reaches_target_in_expected_time_without_overshoot():
    a = ExcitationActuator(frequency_slew=5.0, eccentric_moment_rate=0.5, frequency=20.0,
                           eccentric_moment=0.98)
    a.set_target(30.0, 2.32)
    assert a.time_to_target() == pytest.approx(2.68)  # (2.32 - 0.98) / 0.5 > 10 / 5
    dt, t = 1e-3, 0.0
    fs = []
    while not a.at_target:
        f, m = a.update(dt)
        t += dt
        fs.append(f)
        assert f <= 30.0 and m <= 2.32
    assert t == pytest.approx(2.68, abs=dt)
    # frequency arrives after 2 s
    assert np.argmax(np.asarray(fs) == 30.0) * dt == pytest.approx(2.0 - dt, abs=1.5 * dt)


def test_mean_frequency_is_exact_integral():
    a = ExcitationActuator(frequency_slew=10.0, frequency=20.0)
    a.set_target(21.0, a.eccentric_moment)
    # one 0.3 s step: 0.1 s ramp 20 -> 21 (mean 20.5), then 0.2 s at 21
    a.update(0.3)
    assert a.frequency == 21.0
    assert a.last_mean_frequency * 0.3 == pytest.approx(0.1 * 20.5 + 0.2 * 21.0)


def test_zero_rate_is_instantaneous_and_zero_dt_holds():
    a = ExcitationActuator(frequency_slew=0.0, eccentric_moment_rate=0.0, frequency=20.0)
    a.set_target(35.0, 2.0)
    assert a.update(0.0) == (35.0, 2.0)
    b = ExcitationActuator(frequency=20.0)
    b.set_target(35.0, 2.0)
    assert b.update(0.0) == (20.0, 0.98)
    with pytest.raises(ValueError, match="dt"):
        b.update(-1.0)


def test_from_params_and_bad_configuration():
    a = ExcitationActuator.from_params({"actuator.frequency_max": 40.0, "actuator.frequency": 25.0,
                                        "sensors.noise_rms": 0.1})
    assert a.frequency_bounds == (0.0, 40.0) and a.frequency == 25.0
    with pytest.raises(ParamError, match="actuator.frequency_slew"):
        ExcitationActuator.from_params({"actuator.frequency_slew": -1.0})
    with pytest.raises(ParamError, match="min must be <= max"):
        ExcitationActuator(frequency_bounds=(40.0, 10.0), frequency=20.0)
    with pytest.raises(ParamError, match="outside bounds"):
        ExcitationActuator(frequency_bounds=(10.0, 20.0), frequency=30.0)


def test_constructor_defaults_are_the_declared_parameters_and_every_problem_is_named():
    """ExcitationActuator() is the actuator of ActuatorConfig() (the one declaration of the
    actuator.* parameters) and of a parameter set without actuator.* keys; bad values are all
    named in one error, by their parameter names."""
    from roller_twin.model.actuator import ACTUATOR_PARAMS, ActuatorConfig
    defaults = {p.name: p.default for p in ACTUATOR_PARAMS}
    a, b = ExcitationActuator(), ExcitationActuator.from_params({})
    c = ExcitationActuator.from_config(ActuatorConfig())
    for act in (a, b, c):
        assert act.frequency_bounds == (defaults["frequency_min"], defaults["frequency_max"])
        assert act.eccentric_moment_bounds == (defaults["eccentric_moment_min"],
                                               defaults["eccentric_moment_max"])
        assert (act.frequency_slew, act.eccentric_moment_rate) == (defaults["frequency_slew"],
                                                                   defaults["eccentric_moment_rate"])
        assert (act.frequency, act.eccentric_moment) == (defaults["frequency"], defaults["eccentric_moment"])
        assert act.config == ActuatorConfig()
    with pytest.raises(ParamError) as err:
        ExcitationActuator(frequency_slew=-1.0, eccentric_moment_rate="fast", frequency=250.0)
    assert len(err.value.problems) == 3 and "in ExcitationActuator" in str(err.value)
    assert "frequency_slew = -1 Hz/s: must be >= 0" in str(err.value)
    with pytest.raises(ParamError) as err:
        ExcitationActuator.from_params({"actuator.frequency_max": 300.0, "actuator.frequency_min": -1.0})
    assert {p.split(" =")[0] for p in err.value.problems} == {"actuator.frequency_max",
                                                              "actuator.frequency_min"}
