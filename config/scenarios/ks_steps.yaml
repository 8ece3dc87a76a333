# Scenario: the paper's transient study along the path (Fig. 12 setting): the soil stiffness steps
# by -50 % and +50 % as the roller crosses lift boundaries. 40 m at 0.5 m/s on a 2DOF-like low
# amplitude (0.98 kg*m, drum stays in contact): 30 MN/m, then 45 MN/m from 10 m, 22.5 MN/m from
# 20 m, 33.75 MN/m from 30 m. Watch the estimate follow each step within a few cycles.
simulator:
  ros__parameters:
    travel_speed: 0.5          # m/s
    duration: 80.0             # s
    model: 3dof
    soil:
      ms_ratio: 0.2
      law: linear
      profile:
        type: steps
        ks: 3.0e+7             # N/m, reference for the damping rule
        cs: 2.1e+5             # N*s/m
        damping_exponent: 0.0  # cs constant, as in the paper's Fig. 12
        positions: [10.0, 20.0, 30.0]          # m
        ks_values: [3.0e+7, 4.5e+7, 2.25e+7, 3.375e+7]
    actuator:
      frequency: 30.0          # Hz
      eccentric_moment: 0.98   # kg*m
    sensors:
      noise_rms: 0.05          # m/s^2
      seed: 5
