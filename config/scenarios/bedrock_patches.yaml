# Scenario: DD138 at high amplitude over a compacted gravel lift with near-surface bedrock.
# 60 m at 1 m/s. Base 75 MN/m; bedrock-like patches (shallow rock under a thin lift) at 12-18 m
# and 38-46 m where ks rises to 200 MN/m with 1 m tapers; a soft, wet pocket at 27-31 m (30 MN/m).
# Random variation CoV 15 %, correlation length 2 m. 30 Hz at 2.32 kg*m: on the rock the drum
# loses contact for a large part of each cycle (the case for `strategy:=decoupling_guard`).
simulator:
  ros__parameters:
    travel_speed: 1.0          # m/s
    duration: 60.0             # s
    model: 3dof
    soil:
      ms_ratio: 0.2
      law: linear
      profile:
        type: patches
        ks: 7.5e+7             # N/m
        cs: 2.3e+5             # N*s/m
        damping_exponent: 0.5
        patch:
          starts: [12.0, 27.0, 38.0]   # m
          ends: [18.0, 31.0, 46.0]     # m
          ks: [2.0e+8, 3.0e+7, 2.0e+8]
          edge: 1.0            # m
          mode: set
        random:
          cov: 0.15
          correlation_length: 2.0
          kernel: gaussian
          seed: 11
          start: 0.0
          length: 70.0
          damping_exponent: 0.5
    actuator:
      frequency: 30.0          # Hz
      eccentric_moment: 2.32   # kg*m, DD138 high setting
      frequency_slew: 5.0      # Hz/s
      eccentric_moment_rate: 0.5   # kg*m/s
    sensors:
      noise_rms: 0.05          # m/s^2
      seed: 3
