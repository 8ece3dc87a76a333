# Scenario: a spatially random bed like the paper's Fig. 10: ks varies locally by about +-50 %
# around 58 MN/m over a 40 m test bed (lognormal field, CoV 25 %, correlation length 1.5 m,
# Gaussian kernel), cs following ks^0.5. 1 m/s, 30 Hz, 0.98 kg*m.
simulator:
  ros__parameters:
    travel_speed: 1.0          # m/s
    duration: 40.0             # s
    model: 3dof
    soil:
      ms_ratio: 0.2
      law: linear
      profile:
        type: uniform
        ks: 5.8e+7             # N/m
        cs: 2.1e+5             # N*s/m
        random:
          cov: 0.25
          correlation_length: 1.5
          kernel: gaussian
          seed: 10
          start: 0.0
          length: 45.0
          damping_exponent: 0.5
    actuator:
      frequency: 30.0          # Hz
      eccentric_moment: 0.98   # kg*m
    sensors:
      noise_rms: 0.05          # m/s^2
      seed: 2
