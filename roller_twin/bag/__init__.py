"""rosbag2 MCAP recording, reading and offline replay (pure rosbags/mcap/numpy, no rclpy).

- :mod:`.typestore` — rosbags type store with roller_twin_msgs (from msg_defs/msg) + Jazzy types
- :mod:`.convert`   — streams records <-> CDR / rosbags messages (vectorised RollerVibration)
- :mod:`.writer`    — :class:`~.writer.BagWriter`: rosbag2 v9 directory, MCAP with full ros2msg
  schemas, zstd chunks, crash-safe flushing
- :mod:`.reader`    — :class:`~.reader.BagReader`: rosbag2 dir or bare .mcap, streaming, reads
  unfinished/cut/corrupt files as far as possible and reports the damage
- :mod:`.replay`    — :func:`~.replay.replay`: bag -> SoilStiffnessEstimator -> bag/CSV
- :mod:`.adapters`  — sensor_msgs/Imu + JointState -> VibrationBlock (REP 145)
- :mod:`.import_csv` — DAQ CSV export -> RollerVibration bag
- :mod:`.recover`   — rebuild a bag left unfinished
- :mod:`.metadata`  — the ``roller_twin`` MCAP metadata record: version, parameters in effect,
  estimator parameters and input of replay outputs
- :mod:`.timerange` — ``--start`` / ``--end``: seconds from the bag's start or ISO 8601 UTC
- :mod:`.info`      — what a bag holds, in words (``roller-twin info``)

The ROS side (live recording and playing) is in :mod:`roller_twin.nodes.recorder` and
:mod:`roller_twin.nodes.play`.
"""
