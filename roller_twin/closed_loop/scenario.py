"""Simulator parameters and scenarios (no rclpy import: usable from a notebook or a benchmark).

A *scenario* is a ROS 2 parameter file for the ``simulator`` node (section ``simulator`` or
``/**``): soil profile (``soil.profile.*``), soil law (``soil.*``), travel speed, initial
excitation (``actuator.frequency`` / ``actuator.eccentric_moment``), actuator limits, sensors,
machine constants, duration. It can be passed as ``--ros-args --params-file FILE`` or named by
the ``scenario`` parameter (its values then become the defaults that ``-p`` overrides).
``config/scenarios/*.yaml`` ships examples.

:data:`SIMULATOR_PARAMS` is the node's full parameter set; :func:`build_simulator` turns
validated values into a :class:`~roller_twin.model.simulator.RollerSimulator`.
The soil profile's reference ``soil.profile.ks`` / ``cs`` is also the soil law's reference
(``SoilParams.ks``, against which a Lundberg soil's modulus is scaled along the path).
"""
from __future__ import annotations

from dataclasses import fields, replace
from pathlib import Path
from typing import Any, Mapping

from ..model.actuator import ACTUATOR_PARAMS, ACTUATOR_PREFIX, ExcitationActuator
from ..model.machine import MACHINE_PARAMS, MachineParams
from ..model.profile import PROFILE_PARAMS, PROFILE_PREFIX, profile_from_params
from ..model.sensor_chain import SENSOR_CHAIN_PARAMS, SensorChain
from ..model.sensors import SENSOR_PARAMS, SENSOR_PREFIX, SensorModel
from ..model.simulator import RollerSimulator
from ..model.site import SITE_PARAMS, SITE_PREFIX, site_from_params
from ..model.soil import SOIL_PARAMS, SoilParams
from ..params import Param, node_section, validate

__all__ = ["SIMULATOR_PARAMS", "SCENARIO_PARAM", "CLOCKS", "load_scenario", "build_simulator",
           "scenario_dir", "config_dir", "chunk_samples", "run_duration", "message_slices", "clock_ns",
           "sim_start_ns"]

CLOCKS = ("real_time", "sim_time")

SCENARIO_PARAM = Param("scenario", "", "scenario file (ROS 2 parameter file, section 'simulator' or "
                       "'/**') whose values become this node's defaults; '' for none")



# QoS reliability of the sensor stream (vibration, truth): reliable by default (every sample
# reaches the estimator, as the bags need); best_effort is the REP 2003 sensor-data profile for
# lossy links (a lost message then shows as a first_index gap). Publisher and subscriber must
# agree: a reliable subscriber does not match a best-effort publisher (reported in the log).
SENSOR_RELIABILITY = Param("sensor_reliability", "reliable", "QoS reliability of the sensor stream "
                           "(vibration, truth): reliable, or best_effort (REP 2003 sensor data)",
                           choices=("reliable", "best_effort"))

#: the /diagnostics period of every node (the simulator's is on the wall clock)
DIAGNOSTICS_PERIOD = Param("diagnostics_period", 1.0, "period of /diagnostics messages", "s",
                           min=0.05, max=3600.0)

def _utc_problem(text: str) -> str | None:
    """'' or an ISO 8601 UTC time (roller_twin.utc), else what is wrong."""
    if text == "":
        return None
    from ..utc import parse_utc
    try:
        parse_utc(text)
    except ValueError:
        return "must be an ISO 8601 UTC date and time (e.g. 2026-05-12T07:30:00Z) or ''"
    return None


def _prefixed(prefix: str, specs, skip=()) -> tuple[Param, ...]:
    return tuple(replace(p, name=prefix + p.name) for p in specs if p.name not in skip)


_OWN = (
    Param("clock", "real_time", "'real_time': paced by the wall clock, stamps on the system clock; "
          "'sim_time': as fast as possible (see sim_time.*), publishes /clock", choices=CLOCKS),
    Param("clock_start", "", "sim_time: the calendar time of simulated time 0 (ISO 8601 UTC, e.g. "
          "2026-05-12T07:30:00Z): every stamp, /clock and GNSS fix carries real dates; '' = "
          "1970-01-01T00:00:00Z (simulated time from 0); real_time uses the system clock instead",
          validator=_utc_problem),
    Param("sample_rate", 2000.0, "sensor sample rate", "Hz", min=100.0, max=100000.0),
    Param("samples_per_message", 1, "samples per RollerVibration / TwinTruth message (1: one "
          "message per sample)", "", min=1, max=1000000),
    Param("model", "3dof", "roller-soil model: '3dof' (loss of contact) or '2dof' (contact only)",
          choices=("3dof", "2dof")),
    Param("settle", True, "start on the periodic steady state of the initial excitation (else from "
          "rest: the frame needs tens of seconds to settle)"),
    Param("travel_speed", 0.0, "roller travel speed along the path (selects ks, cs from the "
          "profile)", "m/s", min=-10.0, max=10.0),
    Param("duration", 0.0, "stop after this much simulated time (0: run until shut down)", "s",
          min=0.0, max=1.0e7),
    Param("rtol", 1e-10, "integrator relative tolerance", "", min=1e-14, max=1e-3),
    Param("publish_truth", True, "publish /twin/truth (what only the simulator knows)"),
    Param("chunk_duration", 0.01, "physics step between command updates (real time: how far "
          "ahead samples are computed; sim time: /clock period)", "s", min=0.0005, max=1.0),
    Param("output_depth", 2000, "QoS history depth of the vibration/truth publishers (messages)",
          "", min=1, max=1000000),
    SENSOR_RELIABILITY,
    replace(DIAGNOSTICS_PERIOD, description=DIAGNOSTICS_PERIOD.description + " (wall clock)"),
    Param("sim_time.max_lead", 0.05, "sim_time pacing: run at most this far beyond the end of the "
          "next expected estimate (last SoilStiffness stamp + its duration); 0 disables pacing",
          "s", min=0.0, max=100.0),
    Param("sim_time.startup_lead", 0.5, "sim_time pacing: how far to run before the first estimate",
          "s", min=0.0, max=100.0),
    Param("sim_time.lead_timeout", 1.0, "sim_time pacing: wall time to wait for an estimate before "
          "running free (until estimates resume)", "s", min=0.01, max=600.0),
    Param("sim_time.real_time_factor", 0.0, "sim_time: cap on simulated / wall time (0: as fast as "
          "possible)", "", min=0.0, max=10000.0),
)

SIMULATOR_PARAMS: tuple[Param, ...] = (
    _OWN
    + _prefixed("machine.", MACHINE_PARAMS)
    + _prefixed("soil.", SOIL_PARAMS, skip=("ks", "cs"))
    + _prefixed(PROFILE_PREFIX, PROFILE_PARAMS)
    + _prefixed(SENSOR_PREFIX, SENSOR_PARAMS, skip=("sample_rate",))
    + SENSOR_CHAIN_PARAMS
    + _prefixed(ACTUATOR_PREFIX, ACTUATOR_PARAMS)
    + _prefixed(SITE_PREFIX, SITE_PARAMS)
)


def config_dir() -> Path:
    """The package's ``config/``: the source tree's when running from it (venv, editable),
    else the installed ``share/roller_twin/config`` found through the ament index (a colcon
    workspace or a system install), else ``<sys.prefix>/share/roller_twin/config``."""
    here = Path(__file__).resolve().parents[2] / "config"
    if (here / "scenarios").is_dir():
        return here
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            return Path(get_package_share_directory("roller_twin")) / "config"
        except (PackageNotFoundError, LookupError, OSError):
            pass
    except ImportError:
        pass
    import sys
    return Path(sys.prefix) / "share" / "roller_twin" / "config"


def scenario_dir() -> Path:
    """The scenarios shipped with the package (``config/scenarios``, see :func:`config_dir`)."""
    return config_dir() / "scenarios"


def load_scenario(path: str | Path, node_name: str = "simulator") -> dict[str, Any]:
    """Validated parameter values of a scenario file (sections ``/**`` then ``node_name``).

    A bare name (``dd138_sand_bed``) is looked up in :func:`scenario_dir`. Raises ParamError."""
    p = Path(path)
    if not p.suffix and not p.exists():
        p = scenario_dir() / (str(path) + ".yaml")
    merged = node_section(p, node_name, required=True)
    merged.pop("scenario", None)
    merged.pop("use_sim_time", None)
    validate(SIMULATOR_PARAMS, merged, source=str(p))
    return merged


def chunk_samples(values: Mapping[str, Any]) -> int:
    """Samples per physics step: a whole number of messages, about ``chunk_duration`` long."""
    spm = int(values["samples_per_message"])
    per = max(1, round(values["chunk_duration"] * values["sample_rate"] / spm))
    return spm * per


def sim_start_ns(values: Mapping[str, Any]) -> int:
    """ns since the epoch of simulated time 0: the ``clock_start`` of validated simulator values
    (0 for '')."""
    text = values.get("clock_start", "")
    if not text:
        return 0
    from ..utc import parse_utc
    return parse_utc(text)


def clock_ns(start_time_ns: int, sample_index: int, sample_rate: float) -> int:
    """Simulated time (ns) of sample ``sample_index``: what the simulator publishes on /clock
    after computing the samples before it (sim_time mode)."""
    return start_time_ns + int(round(sample_index * 1e9 / sample_rate))


def message_slices(vib, truth, spm: int) -> list:
    """Split a chunk's records into messages of ``spm`` samples: ``[(vibration, truth or None,
    index of the last sample in the chunk)]`` (views; stamps on the stream's sample grid)."""
    n = len(vib)
    if n <= spm:   # one message: the chunk's records themselves
        return [(vib, truth, n - 1)]
    import numpy as np
    from fractions import Fraction
    step_ns = Fraction(10 ** 9) / Fraction(vib.sample_rate)
    base = vib.stamp_ns - round(vib.first_index * step_ns)  # the stream's t0 (as the simulator's)
    out = []
    for a in range(0, n, spm):
        b = min(a + spm, n)
        sl = slice(a, b)
        stamp = base + round((vib.first_index + a) * step_ns)
        v = replace(vib, stamp_ns=stamp, first_index=vib.first_index + a,
                    **{f.name: getattr(vib, f.name)[sl] for f in fields(vib)
                       if isinstance(getattr(vib, f.name), np.ndarray) and len(getattr(vib, f.name)) == n})
        t = None
        if truth is not None:
            t = replace(truth, stamp_ns=stamp, first_index=truth.first_index + a,
                        **{f.name: getattr(truth, f.name)[sl] for f in fields(truth)
                           if isinstance(getattr(truth, f.name), np.ndarray)
                           and len(getattr(truth, f.name)) == n})
        out.append((v, t, b - 1))
    return out


def build_simulator(values: Mapping[str, Any], start_time_ns: int = 0) -> RollerSimulator:
    """A RollerSimulator from validated :data:`SIMULATOR_PARAMS` values (raises ParamError)."""
    v = validate(SIMULATOR_PARAMS, dict(values), source="simulator parameters")
    machine = MachineParams.from_params(v, prefix="machine.")
    profile = profile_from_params(v)
    soil_keys = {k: val for k, val in v.items() if k.startswith("soil.") and not k.startswith(PROFILE_PREFIX)}
    soil = SoilParams.from_params({**soil_keys, "soil.ks": profile.ks_ref, "soil.cs": profile.cs_ref},
                                  prefix="soil.")
    sensors = SensorModel.from_params({**{k: val for k, val in v.items() if k.startswith(SENSOR_PREFIX)},
                                       SENSOR_PREFIX + "sample_rate": v["sample_rate"]})
    actuator = ExcitationActuator.from_params(v)
    site = site_from_params(v, profile, machine.drum_length, v["travel_speed"], machine.static_weight)
    return RollerSimulator(machine, soil, model=v["model"], sample_rate=v["sample_rate"],
                           frequency=actuator.frequency, eccentric_moment=actuator.eccentric_moment,
                           travel_speed=v["travel_speed"], profile=profile, sensors=sensors,
                           actuator=actuator, start_time_ns=int(start_time_ns), settle=v["settle"],
                           rtol=v["rtol"], site=site, chain=SensorChain.from_params(v))


def run_duration(values: Mapping[str, Any], sim: RollerSimulator) -> float:
    """Simulated time to run (s): ``duration``, or with a site and duration 0 the pass plan's."""
    if values["duration"] > 0 or sim.site is None:
        return float(values["duration"])
    return sim.site.duration
