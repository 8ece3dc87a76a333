"""Parameter specs and ROS 2 parameter files: every bad value reported, ROS number syntax."""
from __future__ import annotations

import math

import pytest

from roller_twin.params import Param, ParamError, load_param_file, validate

SPECS = (
    Param("mass", 10.0, "a mass", "kg", min=0.0, min_exclusive=True),
    Param("law", "linear", "soil law", choices=("linear", "power")),
    Param("n", 3, "count", min=1, max=10),
    Param("on", True, "switch"),
    Param("freqs", [20.0], "list", "Hz", min=1.0),
)


def test_defaults_and_coercion():
    out = validate(SPECS, {"mass": 2, "n": 4.0})
    assert out == {"mass": 2.0, "law": "linear", "n": 4, "on": True, "freqs": [20.0]}
    assert isinstance(out["mass"], float) and isinstance(out["n"], int)


def test_every_problem_is_named_with_its_bound():
    with pytest.raises(ParamError) as err:
        validate(SPECS, {"mass": -1.0, "law": "cubic", "n": 11, "on": "yes", "freqs": [0.5],
                         "masss": 3.0, "nan_case": 1})
    text = str(err.value)
    assert "mass = -1 kg: must be > 0" in text
    assert "law = 'cubic': must be one of linear, power" in text
    assert "n = 11: must be >= 1 and <= 10" in text
    assert "on = 'yes': must be true or false" in text
    assert "freqs: entry 0.5 must be >= 1" in text
    assert "unknown parameter 'masss'" in text
    assert len(err.value.problems) == 7
    with pytest.raises(ParamError, match="must be finite"):
        validate(SPECS, {"mass": math.nan})


def test_param_file_sections_and_ros_numbers(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    n: 2\n"
                 "/roller/sim:\n  ros__parameters:\n    mass: 58e6\n    freqs: [3.4e6, 25]\n"
                 "other:\n  ros__parameters:\n    mass: 1.0\n")
    out = load_param_file(f, "sim", SPECS)
    assert out["mass"] == 58e6 and out["n"] == 2 and out["freqs"] == [3.4e6, 25.0]


def test_param_file_errors_are_one_clear_message(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("sim:\n  mass: 3\n")
    with pytest.raises(ParamError, match="expected a 'ros__parameters' mapping"):
        load_param_file(f, "sim", SPECS)
    f.write_text("sim: {ros__parameters: {mass: [unclosed\n")
    with pytest.raises(ParamError, match="not valid YAML"):
        load_param_file(f, "sim", SPECS)
    with pytest.raises(ParamError, match="cannot read parameter file"):
        load_param_file(tmp_path / "missing.yaml", "sim", SPECS)
    f.write_text("other:\n  ros__parameters: {}\n")
    with pytest.raises(ParamError, match="no section for node 'sim'"):
        load_param_file(f, "sim", SPECS, required=True)


def test_record_defaults_equal_the_parameter_specs():
    """Each validated config record repeats its defaults next to the Param specs (typed,
    readable dataclasses): the library defaults (Cls()) and those a node gets without a
    parameter file (Cls.from_params({})) must be the same values."""
    from roller_twin.bag.adapters import AdapterConfig
    from roller_twin.control.config import ControllerConfig
    from roller_twin.estimation.config import EstimatorConfig
    from roller_twin.model.machine import MachineParams
    from roller_twin.model.soil import SoilParams
    for cls in (AdapterConfig, ControllerConfig, EstimatorConfig, MachineParams, SoilParams):
        assert cls() == cls.from_params({}), cls.__name__
