# Excitation controller (roller_twin.control, node `controller`). ROS 2 parameter file.
# Units: Hz, kg*m, per second, s; phase angles in degrees.
controller:
  ros__parameters:
    strategy: fixed                 # fixed | resonance_tracking | decoupling_guard
    command_rate: 20.0              # Hz, command timer (also publishes on every estimate)
    nominal:
      frequency: 30.0               # Hz, fixed-strategy command and start point
      eccentric_moment: 0.98        # kg*m (DD138 low 0.98, high 2.32)
    envelope:                       # every command stays inside, whatever the input
      frequency_min: 20.0
      frequency_max: 40.0
      eccentric_moment_min: 0.0
      eccentric_moment_max: 2.32
      frequency_rate: 2.0           # Hz/s
      eccentric_moment_rate: 0.5    # kg*m/s
    resonance_tracking:
      phase_setpoint: 100.0         # deg, ~resonance of the drum-soil system
      kp: 2.0                       # Hz/rad
      ki: 8.0                       # Hz/(rad*s)
      deadband: 1.0                 # deg
      max_estimate_interval: 0.2    # s
    decoupling_guard:
      action: eccentric_moment      # eccentric_moment | frequency
      contact_loss_max: 0.1         # fraction of a cycle
      rmv_max: 0.2
      recover_ratio: 0.5
      filter_time: 0.3              # s, exponential average of the per-cycle measures
      recover_delay: 1.0            # s below recover_ratio before raising again
      recover_rate_ratio: 0.2
    safety:
      enabled: true
      stale_timeout: 0.5            # s
      startup_timeout: 5.0          # s, wait for the first estimate (nodes start in any order)
      hold_time: 2.0                # s
      recover_count: 3
      frequency: 30.0               # Hz, safe default
      eccentric_moment: 0.98        # kg*m, safe default
