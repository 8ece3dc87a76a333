"""roller_twin: ROS 2 digital twin of a vibratory roller compactor.

Layout (one folder per concern; everything except ``nodes`` is pure numpy/scipy):

- ``model``      — roller/soil physics after van Susante & Mooney (2008): 3DOF/2DOF/4DOF,
                   soil laws, soil profiles along the path, sensors, integration, steady state.
- ``estimation`` — soil stiffness (ks, cs), ICMVs, contact loss, from drum/frame vibration.
- ``control``    — excitation frequency/amplitude controllers with actuator limits and safety.
- ``bag``        — rosbag2 MCAP recording, reading, replay, adapters for measured data.
- ``nodes``      — thin rclpy shells (simulator, estimator, controller, twin, recorder, play).
- ``cli``        — the ``roller-twin`` command line.
- ``streams``    — plain records mirroring the ROS messages; ``params`` — parameter specs.

Inside the core: SI units, z positive *down* (the paper's convention). At the message
boundary (streams / messages): REP 103, z positive *up*.
"""
__version__ = "0.1.0"
