# Site scenario: the compaction job on a 30 m x 6 m lift of loose granular fill (DD138).
# Lift: start corner at 47.3769 N, 8.5417 E (400 m above the ellipsoid), x axis towards the
# east (azimuth 90 deg); 3 lanes of the 2.13 m drum with 0.15 m overlap; forward and reverse on
# each lane, 4 passes per lane, passes from 1.5 m before to 1.5 m beyond the lift, lane changes
# in the run-out; 1 m/s. Soil as built: 40 MN/m times a 2-D lognormal field (CoV 20 %,
# correlation length 3 m), a soft wet patch (25 MN/m, x 18-21 m, y 0.5-2.5 m) and a stiffer
# old haul road (60 MN/m, x 6-9 m across the whole width). Compaction (roller_twin.model.compaction):
# every cell stiffens towards 1.8 x its initial ks, 86 % of the gain after 3 standard passes.
# GNSS: RTK fix of the drum centre at 10 Hz, 2 cm noise. Runs for the plan's duration.
# The job is dated: simulated time starts on 2026-06-15 at 06:30 UTC (08:30 local time), so the
# bag, the map and its Veta export carry that date (override: -p clock_start:=... or a params file).
# Use: roller-twin site site_lift -o OUT --target-ks 60e6
simulator:
  ros__parameters:
    clock_start: "2026-06-15T06:30:00Z"   # ISO 8601 UTC of simulated time 0
    travel_speed: 1.0          # m/s along the pass plan
    duration: 0.0              # s: 0 = the whole plan
    model: 3dof
    soil:
      ms_ratio: 0.2
      law: linear
      profile:
        type: patches
        ks: 4.0e+7             # N/m
        cs: 1.8e+5             # N*s/m
        damping_exponent: 0.5
        patch:
          starts: [18.0, 6.0]  # m along the lift
          ends: [21.0, 9.0]
          y_starts: [0.5, -10.0]   # m across
          y_ends: [2.5, 20.0]
          ks: [2.5e+7, 6.0e+7]
          edge: 0.5            # m
          mode: set
        random:
          cov: 0.2
          correlation_length: 3.0
          kernel: exponential
          seed: 17
          start: -10.0
          length: 50.0
          y_start: -5.0
          width: 16.0
          damping_exponent: 0.5
    actuator:
      frequency: 30.0          # Hz
      eccentric_moment: 0.98   # kg*m, DD138 low setting
      frequency_slew: 5.0      # Hz/s
      eccentric_moment_rate: 0.5   # kg*m/s
    sensors:
      noise_rms: 0.05          # m/s^2
      seed: 3
    site:
      enabled: true
      length: 30.0             # m
      width: 6.0               # m
      origin:
        latitude: 47.3769      # deg
        longitude: 8.5417      # deg
        altitude: 400.0        # m
      azimuth: 90.0            # deg clockwise from north
      lanes:
        overlap: 0.15          # m
      plan:
        pattern: forward_reverse
        passes_per_lane: 4
        run_out: 1.5           # m
        lane_change_length: 3.0
      cell: 0.25               # m, compaction state grid
      target_ks: 5.0e+7        # N/m: the job's acceptance target on 90 % of the lift
      gnss:
        rate: 10.0             # Hz
        noise: 0.02            # m
        vertical_noise: 0.04   # m
        status: GBAS_FIX
        seed: 7
      compaction:
        plateau_ratio: 1.8
        effort_scale: 1.5
        reference_force: 4.0e+4
        reference_frequency: 30.0
        reference_speed: 1.0
        load_exponent: 1.0
        loosening: 0.0
        damping_exponent: 0.5
