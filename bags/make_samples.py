#!/usr/bin/env python3
"""Regenerate the sample bags in bags/ with the twin's simulator (deterministic).

    python bags/make_samples.py            # writes bags/<name>/ (replaces existing ones)

Samples (all 2 kHz, DD138 machine, 3DOF model, REP 103 messages, rosbag2 MCAP):

- ``twin_steady``     10 s at 30 Hz, m0e0 0.98 kg*m on ks = 58 MN/m, cs = 210 kN*s/m (the
                       paper's Fig. 5 soil): /roller/vibration (100 samples per message),
                       /twin/truth, and /roller/soil_stiffness from the estimator.
- ``twin_pass``       10 s rolling at 1 m/s over a soft-to-stiff step (30 -> 70 MN/m at x = 5 m)
                       with sensor noise: /roller/vibration, /twin/truth, /roller/soil_stiffness.
- ``twin_per_sample`` 3 s at 27 Hz with one sample per RollerVibration message (live format).
- ``measured_imu``    3 s as a measured roller would record it: sensor_msgs/Imu on /drum/imu
                       (z up) and /frame/imu (x axis *down*), REP 145 gravity included, and the
                       eccentric on /eccentric/joint_states (joint "eccentric", 1 kHz). Replay with
                       ``roller-twin replay bags/measured_imu --imu-drum /drum/imu --imu-frame
                       /frame/imu --frame-axis x --frame-sign -1 --joint-name eccentric``.
- ``daq_export.csv``  2 s DAQ export (time in ms, drum in g with gravity, eccentric angle in deg,
                       once-per-revolution tacho pulse) for ``roller-twin import-csv``.
"""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from roller_twin.bag.typestore import IMU, JOINT_STATE, typestore  # noqa: E402
from roller_twin.bag.writer import SENSOR_DATA, BagWriter  # noqa: E402
from roller_twin.estimation.estimator import SoilStiffnessEstimator  # noqa: E402
from roller_twin.model.profile import StepProfile  # noqa: E402
from roller_twin.model.sensors import SensorModel  # noqa: E402
from roller_twin.model.simulator import RollerSimulator  # noqa: E402
from roller_twin.model.soil import SoilParams  # noqa: E402

FS = 2000.0
T0 = 1_767_225_600 * 10**9        # 2026-01-01T00:00:00Z
G = 9.81


def fresh(name: str) -> Path:
    path = HERE / name
    if path.exists():
        shutil.rmtree(path)
    return path


def twin_run(name: str, sim: RollerSimulator, seconds: float, spm: int, estimate: bool = True,
             truth: bool = True) -> Path:
    """Record a simulator run like `twin --record` does: vibration, truth, estimates."""
    path = fresh(name)
    est = SoilStiffnessEstimator() if estimate else None
    n_total = int(round(seconds * FS))
    with BagWriter(path, custom_data={"made_by": "bags/make_samples.py"}, flush_period=1e9) as w:
        w.add_topic("/roller/vibration", "roller_twin_msgs/msg/RollerVibration")
        if truth:
            w.add_topic("/twin/truth", "roller_twin_msgs/msg/TwinTruth")
        if est is not None:
            w.add_topic("/roller/soil_stiffness", "roller_twin_msgs/msg/SoilStiffness")
        done = 0
        while done < n_total:
            n = min(spm, n_total - done)
            vib, tru = sim.advance(n)
            end = vib.stamp_ns + round(n * 1e9 / FS)   # published when the last sample is known
            w.write_record("/roller/vibration", vib, stamp_ns=end)
            if truth:
                w.write_record("/twin/truth", tru, stamp_ns=end)
            if est is not None:
                for e in est.process(vib):
                    w.write_record("/roller/soil_stiffness", e, stamp_ns=end)
            done += n
    return path


def measured_imu(name: str, seconds: float = 3.0) -> Path:
    path = fresh(name)
    sim = RollerSimulator(soil=SoilParams(ks=45e6, cs=200e3), frequency=29.0, eccentric_moment=0.98,
                          start_time_ns=T0)
    vib, _ = sim.advance(int(seconds * FS))
    ts = typestore()
    T = ts.types
    V, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    rng = np.random.default_rng(7)

    def header(stamp, frame):
        sec, nsec = divmod(int(stamp), 10**9)
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                                        frame_id=frame)

    def imu(stamp, acc, frame):
        return T[IMU](header=header(stamp, frame), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0),
                      orientation_covariance=np.full(9, -1.0) * np.eye(3).ravel(),
                      angular_velocity=V(x=0.0, y=0.0, z=0.0), angular_velocity_covariance=np.zeros(9),
                      linear_acceleration=V(x=acc[0], y=acc[1], z=acc[2]),
                      linear_acceleration_covariance=np.eye(3).ravel() * 0.05 ** 2)

    unwrapped = np.unwrap(vib.eccentric_angle)
    with BagWriter(path, custom_data={"made_by": "bags/make_samples.py"}, flush_period=1e9) as w:
        w.add_topic("/drum/imu", IMU, qos=SENSOR_DATA)
        w.add_topic("/frame/imu", IMU, qos=SENSOR_DATA)
        w.add_topic("/eccentric/joint_states", JOINT_STATE)
        for k in range(len(vib)):
            stamp = vib.stamp_ns + round(k * 1e9 / FS)
            noise = rng.normal(0, 0.05, 4)
            up_d = vib.drum_acceleration[k] + G + noise[0]
            up_f = vib.frame_acceleration[k] + G + noise[1]
            w.write("/drum/imu", stamp, bytes(ts.serialize_cdr(imu(stamp, (noise[2], noise[3], up_d), "drum_imu"), IMU)))
            w.write("/frame/imu", stamp, bytes(ts.serialize_cdr(imu(stamp, (-up_f, 0.0, 0.0), "frame_imu"), IMU)))
            if k % 2 == 0:
                js = T[JOINT_STATE](header=header(stamp, "base_link"), name=["eccentric"],
                                    position=np.array([unwrapped[k]]),
                                    velocity=np.array([2 * np.pi * vib.excitation_frequency[k]]),
                                    effort=np.zeros(0))
                w.write("/eccentric/joint_states", stamp, bytes(ts.serialize_cdr(js, JOINT_STATE)))
    return path


def daq_csv(name: str, seconds: float = 2.0) -> Path:
    sim = RollerSimulator(soil=SoilParams(ks=58e6, cs=210e3), frequency=30.0, eccentric_moment=0.98)
    vib, _ = sim.advance(int(seconds * FS))
    path = HERE / name
    g0 = 9.80665
    with open(path, "w") as f:
        f.write("# synthetic DAQ export made by bags/make_samples.py (twin, ks 58 MN/m, 30 Hz)\n")
        f.write("time_ms,drum_g,frame_g,eccentric_deg,tacho_V\n")
        for k in range(len(vib)):
            theta = vib.eccentric_angle[k]
            tacho = 5.0 if (theta - np.pi / 2) % (2 * np.pi) < 0.5 else 0.0
            f.write(f"{k * 1e3 / FS:.3f},{(vib.drum_acceleration[k] + g0) / g0:.7f},"
                    f"{(vib.frame_acceleration[k] + g0) / g0:.7f},{np.degrees(theta):.4f},{tacho:.1f}\n")
    return path


def main() -> int:
    made = []
    made.append(twin_run("twin_steady", RollerSimulator(soil=SoilParams(ks=58e6, cs=210e3), frequency=30.0,
                                                        eccentric_moment=0.98, start_time_ns=T0), 10.0, 100))
    profile = StepProfile([5.0], [30e6, 70e6], [210e3, 210e3])
    made.append(twin_run("twin_pass", RollerSimulator(soil=SoilParams(ks=30e6, cs=210e3), frequency=30.0,
                                                      eccentric_moment=0.98, travel_speed=1.0, profile=profile,
                                                      sensors=SensorModel(), start_time_ns=T0), 10.0, 100))
    made.append(twin_run("twin_per_sample", RollerSimulator(soil=SoilParams(ks=58e6, cs=210e3), frequency=27.0,
                                                            eccentric_moment=0.98, start_time_ns=T0),
                         3.0, 1, estimate=False, truth=False))
    made.append(measured_imu("measured_imu"))
    made.append(daq_csv("daq_export.csv"))
    total = 0
    for p in made:
        size = sum(f.stat().st_size for f in p.rglob("*") if f.is_file()) if p.is_dir() else p.stat().st_size
        total += size
        print(f"{p.relative_to(HERE.parent)}: {size / 1e6:.2f} MB")
    print(f"total {total / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
