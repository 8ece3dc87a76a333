# Soil stiffness estimator (node `estimator`). ROS 2 parameter file; nested keys -> dotted names.
# Specs, units and bounds: roller_twin/estimation/config.py (ESTIMATOR_PARAMS); machine.* keys:
# roller_twin/model/machine.py (MACHINE_PARAMS, DD138 defaults from van Susante & Mooney 2008).
estimator:
  ros__parameters:
    window:
      mode: cycle              # 'cycle' (segmented by the eccentric angle) or 'time'
      cycles: 1                # excitation cycles per estimate
      context_cycles: 1        # preceding cycles in the harmonic fit (Omega/2 observable)
      single_cycle_agreement: 3.0  # not periodic in loss of contact: the cycle alone if it agrees
                                   # with the cycle before alone (combined sigmas; 0: off)
      duration: 0.2            # s, window length in time mode
    harmonics: 12              # harmonics of Omega in the acceleration fit
    frame_harmonics: 4         # harmonics kept in the (mount-filtered) frame acceleration
    trend_order: 2             # offset/drift/slow-motion polynomial removed before integrating
    soil_mass:
      ratio: 0.2               # prior ms/md (paper: ms = 0.2 md)
      prior_uncertainty: 0.0   # relative 1-sigma of the prior, added to ks_uncertainty (0: left out)
      identify: false          # try to identify ms in loss-of-contact cycles
      max_relative_error: 0.15 # accept identified ms when sigma(ms) < 0.15 md
    uncertainty:
      noise_factor: 0.82       # scatter of ks / its least-squares standard error (calibrated)
      noise_bias: 0.3          # slowly varying error (pools do not average it) / per-cycle noise sigma
      loss_of_contact_bias: 0.008     # relative 1-sigma systematic model error with loss of contact
      loss_of_contact_scatter: 0.012  # relative 1-sigma cycle-to-cycle model error (pools average it)
      transient_error: 0.5     # sigma of ks per inertia force of the non-periodic drum response
      transient_margin: 1.5    # residual up to 1.5x its running median counts as steady
    contact:
      threshold: 0.05          # contact when Fc > 0.05 * static weight (and > 3 sigma noise)
      min_fraction: 0.25       # minimum contact part of a cycle for the loop regression
    steady:
      frequency_tolerance: 0.02        # relative frequency spread over an interval above which it is invalid
      eccentric_moment_tolerance: 0.05 # relative m0e0 spread above which it is invalid (ramps by a controller stay below)
    subharmonic_rmv: 0.15      # integrate with the Omega/2 family above this RMV (period 2)
    jump:
      rmv_threshold: 0.15
      invalidate: true
    min_frequency: 5.0         # Hz
    min_amplitude: 2.0e-5      # m
    saturation_level: 490.3325 # m/s^2 (50 g), 0 disables
    stamp_tolerance: 0.001     # s
    fit:
      min_quality: 0.97        # minimum R^2 of the loop regression
      max_residual: 0.12       # harmonic-fit residual / drum RMS: above = not periodic
      transient_factor: 2.5    # residual > 2.5 x running median (16 intervals): transient ...
      max_transient_error: 0.05  # ... while its 1-sigma error of ks (sigma_transient) > 5 % of ks
      residual_floor: 0.03     # ... but never below this residual ratio
      max_disagreement: 0.1    # regression vs harmonic ks in full contact
    frame:
      missing: model           # 'model' (predict frame through the mounts) or 'invalid'
      use: fused               # frame term of Fc: 'fused' (mount model calibrated on the measured
                               # frame), 'measured' (its low harmonics) or 'model' (constants only)
      mount_prior_uncertainty: 0.1  # relative 1-sigma of the configured kdf (1 + i eta)
      mount_memory: 300        # intervals the mount calibration remembers (renewed every interval)
    pooling:                   # published ks/cs: pooled over the latest consistent valid intervals
      target_uncertainty: 0.005  # ... until the relative random 1-sigma of ks < 0.5 % (0 = off)
      max_cycles: 12           # ... at most this many intervals (1 = off)
      consistency_sigma: 4.0   # a new interval > 4 sigma from the pool before it ends the pool (a step)
    model_fit:
      every: 0                 # 3DOF inverse fit on every N-th interval (~50-200 ms each), 0 = off
      harmonics: 6
      identify_soil_mass: true # identify ms/md in loss-of-contact intervals
      min_loss_fraction: 0.15  # identify ms only with at least this much loss of contact
      carry_soil_mass: true    # identified ms replaces the prior afterwards
    modulus:
      poisson_ratio: 0.25
    compensation:              # a declared sensor_chain (below), compensated (estimation/compensation.py)
      min_gain: 0.2            # harmonics the declared filter attenuates below |H| = 0.2 are not divided
                               # back (noise x 5 at most): the fit stops before them; an interval that
                               # needs one (the fundamental; loss of contact: all 'harmonics') is invalid
      impact_guard: 0.002      # s, loss of contact behind a drum filter: samples after the re-contact
                               # impact left out of the loop regression (estimation/impact.py)
      impact_memory: 8         # intervals over which the re-contact impulse is pooled (1: none)
    sensor_chain:              # the DAQ as the user declares it (the simulator's sensor_chain.* makes one)
      drum:
        filter: none           # none | butterworth | bessel: analog low-pass before the ADC
        order: 2               # 1-8
        cutoff: 250.0          # Hz, -3 dB
        delay: 0.0             # s, pure delay after the filter (latency, time-stamp skew)
      frame:
        filter: none           # none | butterworth | bessel: analog low-pass before the ADC
        order: 2               # 1-8
        cutoff: 250.0          # Hz, -3 dB
        delay: 0.0             # s, pure delay after the filter (latency, time-stamp skew)
      angle:
        delay: 0.0             # s, delay of the eccentric angle / pulse channel
    machine:
      drum_mass: 2638.0
      frame_mass: 4565.0
      mount_stiffness: 3.4e+6
      mount_loss_factor: 0.16
      drum_length: 2.13
      drum_radius: 0.76
      drum_roll_inertia: 400.0
      frame_roll_inertia: 600.0
      gravity: 9.81
