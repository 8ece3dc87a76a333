# Scenario: Ingersoll Rand DD138 (paper's machine) on a 100 m heterogeneous sand bed at 1 m/s.
# Base ks 60 MN/m (sand, the paper's range), a stiff lens at 30-45 m (110 MN/m) and a soft spot
# at 65-75 m (35 MN/m), with 2 m tapers, times a lognormal random field (CoV 20 %, correlation
# length 3 m; cs follows ks^0.5). Initial excitation 30 Hz at the high eccentric moment 2.32 kg*m
# (loses contact on the stiffer stretches: the case for the decoupling guard).
# Use: ros2 run roller_twin twin --ros-args -p scenario:=dd138_sand_bed  (or --params-file FILE)
simulator:
  ros__parameters:
    travel_speed: 1.0          # m/s
    duration: 100.0            # s: the whole bed
    model: 3dof
    soil:
      ms_ratio: 0.2
      law: linear
      profile:
        type: patches
        ks: 6.0e+7             # N/m
        cs: 2.1e+5            # N*s/m
        damping_exponent: 0.5
        patch:
          starts: [30.0, 65.0] # m
          ends: [45.0, 75.0]   # m
          ks: [1.1e+8, 3.5e+7]
          edge: 2.0            # m
          mode: set
        random:
          cov: 0.2
          correlation_length: 3.0
          kernel: exponential
          seed: 7
          start: 0.0
          length: 110.0
          damping_exponent: 0.5
    actuator:
      frequency: 30.0          # Hz, initial excitation
      eccentric_moment: 2.32   # kg*m, initial excitation (DD138 high setting)
      frequency_min: 0.0
      frequency_max: 45.0
      frequency_slew: 5.0      # Hz/s
      eccentric_moment_rate: 0.5   # kg*m/s
    sensors:
      noise_rms: 0.05          # m/s^2
      seed: 1
