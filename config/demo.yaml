# `make demo` / `roller-twin demo`: the closed-loop twin (simulator + estimator + controller in
# one process) in simulated time, recorded, replayed offline and reported.
# Sections per node, ROS 2 parameter-file format; the simulator's `scenario` names a file in
# config/scenarios (its values first, then the ones here, then the command line).
simulator:
  ros__parameters:
    scenario: dd138_sand_bed     # DD138 on a 100 m heterogeneous sand bed at 1 m/s
    clock: sim_time              # as fast as possible; /clock drives estimator and controller
    sample_rate: 2000.0          # Hz, sensors
    samples_per_message: 50      # 25 ms blocks (transport only: the sensors sample at 2 kHz)
    publish_truth: true
estimator:
  ros__parameters: {}
controller:
  ros__parameters:
    strategy: resonance_tracking # drive the phase lag to its set point with the frequency
    nominal:                     # also the simulator's initial excitation (no start-up ramp)
      frequency: 30.0            # Hz, start point (demo --frequency)
      eccentric_moment: 0.98     # kg*m, DD138 low setting: stays in contact near resonance
                                 # (demo --eccentric-moment 2.32 for the high setting)
    resonance_tracking:
      phase_setpoint: 100.0      # deg, resonance of the drum-soil system (paper Fig. 5)
