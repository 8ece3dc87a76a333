"""Controller parameters and the envelope property: whatever the input, commands stay inside
the configured bounds and never change faster than the rate limits."""
import math
import types

import numpy as np
import pytest

from roller_twin.control import CONTROLLER_PARAMS, ControllerConfig, Envelope, ExcitationController
from roller_twin.params import ParamError, load_param_file, validate
from roller_twin.streams import STATUS, StiffnessEstimate

ENV = {"envelope.frequency_min": 22.0, "envelope.frequency_max": 36.0,
       "envelope.eccentric_moment_min": 0.5, "envelope.eccentric_moment_max": 2.0,
       "envelope.frequency_rate": 1.5, "envelope.eccentric_moment_rate": 0.3,
       "nominal.frequency": 30.0, "nominal.eccentric_moment": 1.5,
       "safety.frequency": 25.0, "safety.eccentric_moment": 0.6,
       "safety.stale_timeout": 0.3, "safety.hold_time": 0.5, "safety.recover_count": 2}

WILD = [math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0, -5.0, 1e-300, 3.0, 0.5]


def _wild_estimate(rng, now):
    """A StiffnessEstimate (or junk) with random, often absurd, contents."""
    kind = rng.integers(6)
    if kind == 0:
        return None
    if kind == 1:
        return types.SimpleNamespace(phase_lag="abc", stamp_ns=None, status="x")  # junk object
    pick = lambda: WILD[rng.integers(len(WILD))] if rng.random() < 0.5 else float(rng.normal(1.5, 1.0))
    stamp = now * 1e9 + rng.normal(0, 2e8) if rng.random() < 0.9 else WILD[rng.integers(len(WILD))]
    try:
        stamp = int(stamp)
    except (ValueError, OverflowError):
        stamp = 0
    return StiffnessEstimate(stamp_ns=stamp, phase_lag=pick(), contact_loss_fraction=pick(), rmv=pick(),
                             valid=bool(rng.integers(2)), status=int(rng.integers(0, 1024)),
                             ks=pick(), frequency=pick())


@pytest.mark.parametrize("strategy", ["fixed", "resonance_tracking", "decoupling_guard"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_inputs_never_leave_the_envelope_or_exceed_rates(strategy, seed):
    rng = np.random.default_rng(seed)
    ctl = ExcitationController({**ENV, "strategy": strategy, "resonance_tracking.ki": 500.0,
                                "resonance_tracking.kp": 50.0})
    now, last_now = 0.0, None
    prev = None
    modes = set()
    for _ in range(4000):
        r = rng.random()
        if r < 0.01:
            now_in = WILD[rng.integers(3)]      # NaN / inf time
        elif r < 0.02:
            now_in = now - rng.uniform(0, 5)    # clock jumps back
        else:
            now_in = now + rng.exponential(0.03)
        if math.isfinite(now_in):
            now = now_in
        cmd = ctl.update(now_in, _wild_estimate(rng, now))
        modes.add(ctl.mode)
        assert 22.0 <= cmd.frequency <= 36.0 and 0.5 <= cmd.eccentric_moment <= 2.0
        if prev is not None and math.isfinite(now_in):
            dt = max(0.0, now_in - last_now)
            assert abs(cmd.frequency - prev.frequency) <= 1.5 * dt + 1e-9
            assert abs(cmd.eccentric_moment - prev.eccentric_moment) <= 0.3 * dt + 1e-9
        if math.isfinite(now_in):
            last_now = now_in
        else:
            assert cmd == prev  # no time, no change
        prev = cmd
    assert {"normal", "hold", "fallback"} & modes  # exercised the supervisor


def test_envelope_step_holds_on_nonfinite_target_and_dt():
    env = Envelope(20, 40, 0, 2.32, 2.0, 0.5)
    assert env.step((30.0, 1.0), (math.nan, math.inf), 1.0) == (30.0, 1.0)
    assert env.step((30.0, 1.0), (40.0, 2.32), math.nan) == (30.0, 1.0)
    assert env.step((30.0, 1.0), (40.0, 2.32), -1.0) == (30.0, 1.0)
    assert env.step((30.0, 1.0), (1e300, -1e300), 0.5) == (31.0, 0.75)
    assert env.step((39.5, 0.1), (1e300, -1e300), 10.0) == (40.0, 0.0)
    assert env.step((30.0, 1.0), (40.0, 2.0), 1.0, rate_scale=(0.5, math.nan)) == (31.0, 1.0)


def test_defaults_validate_and_match_the_config_file():
    cfg = ControllerConfig.from_params({})
    assert cfg == ControllerConfig()  # dataclass defaults equal the Param defaults
    assert cfg.phase_setpoint == pytest.approx(math.radians(100.0))
    import pathlib
    path = pathlib.Path(__file__).resolve().parents[1] / "config" / "controller.yaml"
    values = load_param_file(path, "controller", CONTROLLER_PARAMS, required=True)
    ControllerConfig.from_params(values)


@pytest.mark.parametrize("values, words", [
    ({"strategy": "pid"}, ["strategy", "one of"]),
    ({"envelope.frequency_rate": 0.0}, ["envelope.frequency_rate", "> 0"]),
    ({"envelope.frequency_min": 41.0}, ["envelope.frequency_min", "below"]),
    ({"nominal.frequency": 45.0}, ["nominal.frequency", "envelope"]),
    ({"safety.eccentric_moment": 3.0}, ["safety.eccentric_moment", "envelope"]),
    ({"resonance_tracking.phase_setpoint": 200.0}, ["phase_setpoint", "<= 179"]),
    ({"decoupling_guard.contact_loss_max": math.nan}, ["contact_loss_max", "finite"]),
    ({"safety.hold": 1.0}, ["unknown parameter 'safety.hold'"]),
])
def test_bad_parameters_get_a_clear_message(values, words):
    with pytest.raises(ParamError) as err:
        ControllerConfig.from_params(values)
    for w in words:
        assert w in str(err.value)


def test_every_param_has_description_and_config_field():
    validate(CONTROLLER_PARAMS, {})
    for p in CONTROLLER_PARAMS:
        assert p.description and p.name.count(".") <= 1
    assert "GAP" in STATUS
