"""Parameter specs and ROS 2 parameter files: every bad value reported, ROS number syntax."""
from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from roller_twin.params import (Param, ParamError, load_param_file, param, record_from_params,
                                record_params, record_values, validate, validate_record)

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
    """The library defaults (Cls()) and those a node gets without a parameter file
    (Cls.from_params({})) are the same values — including fields whose file unit differs
    (the controller's phase angles: degrees in the file, radians in the record)."""
    from roller_twin.bag.adapters import AdapterConfig
    from roller_twin.control.config import ControllerConfig
    from roller_twin.estimation.config import EstimatorConfig
    from roller_twin.model.machine import MachineParams
    from roller_twin.model.rocking import RockingModel
    from roller_twin.model.soil import SoilParams
    from roller_twin.bag.import_csv import CsvImportConfig
    from roller_twin.model.actuator import ActuatorConfig
    from roller_twin.model.compaction import CompactionParams
    from roller_twin.model.profile import ProfileConfig
    from roller_twin.model.site import SiteConfig
    for cls in (AdapterConfig, ControllerConfig, EstimatorConfig, MachineParams, SoilParams,
                CompactionParams, SiteConfig, ActuatorConfig):
        assert cls() == cls.from_params({}), cls.__name__
    assert CsvImportConfig(angle_col="a") == CsvImportConfig.from_params({"angle_col": "a"})
    assert ProfileConfig() == record_from_params(ProfileConfig, {})
    assert RockingModel() == RockingModel.from_params({})
    assert ControllerConfig().phase_setpoint == math.radians(100.0)


def test_records_declare_each_parameter_once():
    """Every field of these config records is its parameter's only declaration (param()): the
    exported spec tuples are derived from the fields, name for name and default for default."""
    from dataclasses import fields

    from roller_twin.bag.adapters import ADAPTER_PARAMS, AdapterConfig
    from roller_twin.control.config import CONTROLLER_PARAMS, ControllerConfig
    from roller_twin.estimation.config import ESTIMATOR_PARAMS, EstimatorConfig
    from roller_twin.model.machine import MACHINE_PARAMS, MachineParams
    from roller_twin.model.rocking import ROCKING_PARAMS, RockingModel
    from roller_twin.model.sensor_chain import SENSOR_CHAIN_PARAMS, SensorChain
    from roller_twin.model.sensors import SENSOR_PARAMS, SensorModel
    from roller_twin.model.soil import SOIL_PARAMS, SoilParams
    from roller_twin.bag.import_csv import CSV_IMPORT_PARAMS, CsvImportConfig
    from roller_twin.model.actuator import ACTUATOR_PARAMS, ActuatorConfig
    from roller_twin.model.compaction import COMPACTION_PARAMS, CompactionParams
    from roller_twin.model.profile import PROFILE_PARAMS, ProfileConfig
    from roller_twin.model.site import SITE_PARAMS, SiteConfig
    from roller_twin.params import record_params
    # the site's specs are its own fields' and then its compaction record's, as site.compaction.*
    assert SITE_PARAMS == record_params(SiteConfig) + record_params(CompactionParams, "compaction.")
    for cls, specs, not_params in ((CompactionParams, COMPACTION_PARAMS, ()),
                                   (CsvImportConfig, CSV_IMPORT_PARAMS, ()),
                                   (ActuatorConfig, ACTUATOR_PARAMS, ()),
                                   (SiteConfig, SITE_PARAMS[:len(fields(SiteConfig)) - 1], ("compaction",)),
                                   (ProfileConfig, PROFILE_PARAMS, ()),
                                   (AdapterConfig, ADAPTER_PARAMS, ()),
                                   (SensorModel, SENSOR_PARAMS, ()),
                                   (ControllerConfig, CONTROLLER_PARAMS, ()),
                                   (EstimatorConfig, ESTIMATOR_PARAMS[:-len(SENSOR_CHAIN_PARAMS)],
                                    ("sensor_chain",)),
                                   (SensorChain, SENSOR_CHAIN_PARAMS, ()),
                                   (MachineParams, MACHINE_PARAMS, ()),
                                   (RockingModel, ROCKING_PARAMS, ("machine",)),
                                   (SoilParams, SOIL_PARAMS, ())):
        assert [f.name for f in fields(cls) if "param" not in f.metadata] == list(not_params)
        assert specs == record_params(cls, "sensor_chain." if cls is SensorChain else "")
        assert len(specs) == len(fields(cls)) - len(not_params)
    # the estimator's set is its own fields', then the sensor chain's (declared once, shared)
    assert ESTIMATOR_PARAMS == record_params(EstimatorConfig) + SENSOR_CHAIN_PARAMS


@dataclass(frozen=True)
class _Rec:
    mass: float = param(10.0, "a mass", "kg", min=0.0, min_exclusive=True)
    angle: float = param(90.0, "an angle", "deg", name="geometry.angle", to_record=math.radians,
                         min=0.0, max=180.0)
    law: str = param("linear", "soil law", choices=("linear", "power"))
    freqs: list = param([20.0], "list", "Hz", min=1.0)
    note: str = "not a parameter"


def test_param_fields_give_specs_records_and_every_problem():
    specs = record_params(_Rec)
    assert [p.name for p in specs] == ["mass", "geometry.angle", "law", "freqs"]
    assert specs[1].default == 90.0 and specs[1].unit == "deg" and _Rec().angle == math.radians(90.0)
    r = record_from_params(_Rec, {"geometry.angle": 45, "freqs": [2, 3]}, note="x")
    assert r.angle == math.radians(45.0) and r.freqs == [2.0, 3.0] and r.note == "x"
    assert _Rec().freqs is not _Rec().freqs        # a list default is not shared
    with pytest.raises(ParamError) as err:
        record_from_params(_Rec, {"mass": 0.0, "geometry.angle": 200.0, "law": "cubic",
                                  "angle": 1.0}, source="test")
    assert len(err.value.problems) == 4
    text = str(err.value)
    assert "in test" in text and "mass = 0 kg: must be > 0" in text
    assert "geometry.angle = 200 deg: must be >= 0 and <= 180" in text
    assert "unknown parameter 'angle' (did you mean geometry.angle?)" in text
    pre = record_from_params(_Rec, {"sub.mass": 2.0}, prefix="sub.")
    assert pre.mass == 2.0 and [p.name for p in record_params(_Rec, "sub.")][0] == "sub.mass"
    with pytest.raises(ParamError, match="mass = -1 kg"):
        validate_record(_Rec(mass=-1.0))
    assert record_values(_Rec()) == {"mass": 10.0, "law": "linear", "freqs": [20.0]}
    with pytest.raises(ValueError, match="out of its own bounds"):
        param(-1.0, "bad default", min=0.0)


def test_controller_file_lists_every_declared_parameter_at_its_default():
    """config/controller.yaml documents the controller: each parameter declared on
    ControllerConfig appears there with its declared default (the simulator's file is checked
    the same way in test_nodes_simulator)."""
    from pathlib import Path

    from roller_twin.control.config import CONTROLLER_PARAMS
    from roller_twin.params import node_section
    path = Path(__file__).resolve().parents[1] / "config" / "controller.yaml"
    values = node_section(path, "controller", required=True)
    assert validate(CONTROLLER_PARAMS, values, allow_unknown=True) == validate(CONTROLLER_PARAMS, {})
    assert {p.name for p in CONTROLLER_PARAMS} <= set(values)


def test_simulator_file_lists_every_declared_parameter_at_its_default():
    """config/simulator.yaml documents the simulator: every parameter of its set — the records'
    actuator.*, site.*, site.compaction.* and soil.profile.* included — appears there, at its
    declared default."""
    from pathlib import Path

    from roller_twin.model.actuator import ACTUATOR_PARAMS
    from roller_twin.model.profile import PROFILE_PARAMS
    from roller_twin.model.site import SITE_PARAMS
    from roller_twin.closed_loop.scenario import SIMULATOR_PARAMS
    from roller_twin.params import node_section
    path = Path(__file__).resolve().parents[1] / "config" / "simulator.yaml"
    values = node_section(path, "simulator", required=True)
    names = {p.name for p in SIMULATOR_PARAMS}
    assert names <= set(values)
    for prefix, specs in (("actuator.", ACTUATOR_PARAMS), ("site.", SITE_PARAMS),
                          ("soil.profile.", PROFILE_PARAMS)):
        assert {prefix + p.name for p in specs} <= names
    assert validate(SIMULATOR_PARAMS, values, allow_unknown=True) == validate(SIMULATOR_PARAMS, {})


def test_import_csv_command_line_defaults_are_the_declared_ones():
    """roller-twin import-csv takes its option defaults from CSV_IMPORT_PARAMS: a command line
    with only the required options gives the record of the declared defaults."""
    from roller_twin.bag.import_csv import CSV_IMPORT_PARAMS, CsvImportConfig
    from roller_twin.cli.main import build_parser
    args = build_parser("import-csv").parse_args(
        ["import-csv", "f.csv", "-o", "out", "--acc-unit", "g", "--gravity", "included",
         "--angle-col", "theta", "--eccentric-moment", "1.5"])
    given = {"acc_unit": "g", "gravity": "included", "angle_col": "theta", "eccentric_moment": 1.5}
    for p in CSV_IMPORT_PARAMS:
        if p.name != "frame_id":                 # not on the command line
            assert getattr(args, p.name) == given.get(p.name, p.default), p.name
    assert CsvImportConfig.from_params({p.name: getattr(args, p.name) for p in CSV_IMPORT_PARAMS
                                        if hasattr(args, p.name)}) == CsvImportConfig(**given)


def test_replay_adapter_options_default_to_the_adapter_record():
    """replay's Imu/JointState options take their defaults from AdapterConfig's fields; with
    --imu-drum alone the adapter is the record's default but for the drum topic and the
    (opt-in) frame topic."""
    from roller_twin.bag.adapters import AdapterConfig
    from roller_twin.cli.main import build_parser
    from roller_twin.cli.replay import adapter_config
    for cmd in ("replay", "replay-many"):
        argv = [cmd, "in"] + (["-o", "out"] if cmd == "replay-many" else []) + ["--imu-drum", "/d"]
        args = build_parser(cmd).parse_args(argv)
        assert adapter_config(args) == AdapterConfig(drum_topic="/d", frame_topic="")
    args = build_parser("replay").parse_args(["replay", "in", "--imu-drum", "/d", "--joint", "/j",
                                              "--drum-sign", "-1", "--gravity", "9.8"])
    cfg = adapter_config(args)
    assert (cfg.joint_topic, cfg.drum_sign, cfg.gravity) == ("/j", -1, 9.8)
