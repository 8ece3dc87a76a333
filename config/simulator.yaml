# Simulator node (roller_twin.nodes.simulator). ROS 2 parameter file; nested keys -> dotted names.
# Every parameter with its default; specs, units and bounds: roller_twin/nodes/scenario.py
# (SIMULATOR_PARAMS, built from the model's MACHINE/SOIL/PROFILE/SENSOR/ACTUATOR specs).
# A scenario (config/scenarios/*.yaml) is a smaller file of the same form.
simulator:
  ros__parameters:
    scenario: ""  # scenario file (ROS 2 parameter file, section 'simulator' or '/**') whose values become this node's defaults; '' for none
    clock: real_time  # 'real_time': paced by the wall clock, stamps on the system clock; 'sim_time': as fast as possible (see sim_time.*), publishes /clock (one of real_time, sim_time)
    clock_start: ""  # sim_time: the calendar time of simulated time 0 (ISO 8601 UTC, e.g. 2026-05-12T07:30:00Z): every stamp, /clock and GNSS fix carries real dates; '' = 1970-01-01T00:00:00Z (simulated time from 0); real_time uses the system clock instead
    sample_rate: 2000.0  # sensor sample rate [Hz] (>= 100 and <= 100000)
    samples_per_message: 1  # samples per RollerVibration / TwinTruth message (1: one message per sample) (>= 1 and <= 1e+06)
    model: 3dof  # roller-soil model: '3dof' (loss of contact) or '2dof' (contact only) (one of 3dof, 2dof)
    settle: true  # start on the periodic steady state of the initial excitation (else from rest: the frame needs tens of seconds to settle)
    travel_speed: 0.0  # roller travel speed along the path (selects ks, cs from the profile) [m/s] (>= -10 and <= 10)
    duration: 0.0  # stop after this much simulated time (0: run until shut down) [s] (>= 0 and <= 1e+07)
    rtol: 1.0e-10  # integrator relative tolerance (>= 1e-14 and <= 0.001)
    publish_truth: true  # publish /twin/truth (what only the simulator knows)
    chunk_duration: 0.01  # physics step between command updates (real time: how far ahead samples are computed; sim time: /clock period) [s] (>= 0.0005 and <= 1)
    output_depth: 2000  # QoS history depth of the vibration/truth publishers (messages) (>= 1 and <= 1e+06)
    sensor_reliability: reliable  # QoS reliability of the sensor stream (vibration, truth): reliable, or best_effort (REP 2003 sensor data) (one of reliable, best_effort)
    diagnostics_period: 1.0  # period of /diagnostics messages (wall clock) [s] (>= 0.05 and <= 3600)
    sim_time:
      max_lead: 0.05  # sim_time pacing: run at most this far beyond the end of the next expected estimate (last SoilStiffness stamp + its duration); 0 disables pacing [s] (>= 0 and <= 100)
      startup_lead: 0.5  # sim_time pacing: how far to run before the first estimate [s] (>= 0 and <= 100)
      lead_timeout: 1.0  # sim_time pacing: wall time to wait for an estimate before running free (until estimates resume) [s] (>= 0.01 and <= 600)
      real_time_factor: 0.0  # sim_time: cap on simulated / wall time (0: as fast as possible) (>= 0 and <= 10000)
    machine:
      drum_mass: 2638.0  # drum mass md, eccentric included [kg] (> 0)
      frame_mass: 4565.0  # frame mass mf carried by this drum [kg] (> 0)
      mount_stiffness: 3400000.0  # drum-frame rubber mount stiffness kdf [N/m] (> 0)
      mount_loss_factor: 0.16  # mount loss factor eta (cdf = kdf*eta/Omega) (>= 0 and <= 2)
      drum_length: 2.13  # drum length L [m] (> 0 and <= 5)
      drum_radius: 0.76  # drum radius R [m] (> 0 and <= 2)
      drum_roll_inertia: 400.0  # drum roll inertia Ixx_d about the travel axis [kg*m^2] (> 0)
      frame_roll_inertia: 600.0  # frame roll inertia Ixx_f about the travel axis [kg*m^2] (> 0)
      gravity: 9.81  # gravitational acceleration [m/s^2] (> 0 and <= 20)
    soil:
      ms_ratio: 0.2  # apparent soil mass as a fraction of the drum mass (ms = ms_ratio*md) (>= 0 and <= 5)
      law: linear  # soil spring law (one of linear, power, lundberg, lundberg+power)
      k2: 1.0  # power-law exponent (law=power, lundberg+power): secant stiffness scaled by (z/z0)^(k2-1) (> 0 and <= 5)
      E: 100000000.0  # soil Young's modulus (law=lundberg, lundberg+power) [Pa] (> 0)
      nu: 0.25  # soil Poisson's ratio (law=lundberg, lundberg+power) (>= 0 and < 0.5)
      profile:
        type: uniform  # soil profile along the path: uniform | steps | ramp | patches | random (uniform ks, cs times a random field) (one of uniform, steps, ramp, patches, random)
        ks: 58000000.0  # reference soil stiffness (uniform value; base of patches and random) [N/m] (> 0)
        cs: 210000.0  # reference soil damping (uniform value; base of patches and random) [N*s/m] (>= 0)
        damping_exponent: 0.0  # where cs is not given: cs = cs_ref*(ks/ks_ref)^exponent (0: constant cs, 0.5: radiation-damping scaling) (>= 0 and <= 2)
        positions: [20.0]  # steps: positions where the next value starts; ramp: breakpoints [m]
        ks_values: [58000000.0, 87000000.0]  # steps: len(positions)+1 values; ramp: len(positions) values [N/m] (>= 0)
        cs_values: []  # like ks_values; empty: cs from the damping rule with cs at ks_values[0] equal to cs [N*s/m]
        patch:
          starts: [10.0]  # patches: start of each patch [m]
          ends: [15.0]  # patches: end of each patch [m]
          ks: [116000000.0]  # patches: ks inside each patch (mode set) or factor (mode scale) [N/m or 1] (>= 0)
          cs: []  # patches: cs (or factor) per patch; empty: from the damping rule [N*s/m or 1]
          y_starts: []  # patches over an area (site): start across the lift of each patch; empty: every patch spans the whole width [m]
          y_ends: []  # patches over an area: end across the lift of each patch [m]
          edge: 0.0  # patches: width of the linear taper inside each end [m] (>= 0)
          mode: set  # patches: 'set' replaces the base, 'scale' multiplies it (one of set, scale)
        random:
          cov: 0.0  # random field: coefficient of variation of ks (0: none); applies on top of any profile type (required > 0 for type random) (>= 0 and <= 3)
          correlation_length: 2.0  # random field: correlation length of log(ks) [m] (> 0)
          kernel: exponential  # random field: autocorrelation shape (one of exponential, gaussian)
          seed: 1  # random field: seed (same seed, same soil) (>= 0)
          start: 0.0  # random field: start of the drawn stretch (end values held beyond) [m]
          length: 200.0  # random field: length of the drawn stretch [m] (> 0 and <= 100000)
          width: 0.0  # random field over an area (site): width across the lift of the drawn field (0: a 1-D field along x) [m] (>= 0 and <= 10000)
          y_start: 0.0  # random field over an area: start of the drawn width [m]
          damping_exponent: 0.5  # random field: cs varies as (ks/mean)^exponent (>= 0 and <= 2)
    sensors:
      noise_rms: 0.05  # white noise RMS over the full bandwidth (absolute) [m/s^2] (>= 0)
      offset: 0.0  # constant bias (drum and frame) [m/s^2] (>= -1000 and <= 1000)
      drift: 0.0  # bias random walk intensity (bias step = drift*sqrt(dt)*N(0,1)) [m/s^2/sqrt(s)] (>= 0)
      range: 490.3325  # full scale: readings clip at +-range (0: unlimited) [m/s^2] (>= 0)
      quantisation: 0.0  # resolution (LSB); readings round to multiples (0: ideal) [m/s^2] (>= 0)
      seed: 0  # seed of the noise generator (>= 0)
    sensor_chain:  # the DAQ between the true motion and the samples (roller_twin/model/sensor_chain.py)
      drum:
        filter: none  # drum accelerometer: analog low-pass before the ADC (none, or the prototype of scipy.signal.butter / bessel(norm='mag'), analog) (one of none, butterworth, bessel)
        order: 2  # drum accelerometer: order of the low-pass (>= 1 and <= 8)
        cutoff: 250.0  # drum accelerometer: -3 dB frequency of the low-pass [Hz] (> 0 and <= 1e+06)
        delay: 0.0  # drum channel: pure delay after the filter (latency, time-stamp skew) [s] (>= 0 and <= 0.1)
      frame:
        filter: none  # frame accelerometer: analog low-pass before the ADC (none, or the prototype of scipy.signal.butter / bessel(norm='mag'), analog) (one of none, butterworth, bessel)
        order: 2  # frame accelerometer: order of the low-pass (>= 1 and <= 8)
        cutoff: 250.0  # frame accelerometer: -3 dB frequency of the low-pass [Hz] (> 0 and <= 1e+06)
        delay: 0.0  # frame channel: pure delay after the filter (latency, time-stamp skew) [s] (>= 0 and <= 0.1)
      angle:
        delay: 0.0  # angle channel: pure delay of the eccentric angle / pulse (latency, time-stamp skew) [s] (>= 0 and <= 0.1)
    actuator:
      frequency_min: 0.0  # lowest excitation frequency the drive allows (0: vibration off) [Hz] (>= 0 and <= 200)
      frequency_max: 45.0  # highest excitation frequency the drive allows [Hz] (>= 0 and <= 200)
      eccentric_moment_min: 0.0  # smallest eccentric moment m0e0 [kg*m] (>= 0 and <= 100)
      eccentric_moment_max: 2.32  # largest eccentric moment m0e0 (DD138 high setting) [kg*m] (>= 0 and <= 100)
      frequency_slew: 5.0  # largest rate of change of the frequency (0: instantaneous) [Hz/s] (>= 0)
      eccentric_moment_rate: 0.5  # largest rate of change of m0e0 (0: instantaneous) [kg*m/s] (>= 0)
      frequency: 30.0  # initial (and initial target) frequency [Hz] (>= 0 and <= 200)
      eccentric_moment: 0.98  # initial (and initial target) m0e0 (DD138 low setting) [kg*m] (>= 0 and <= 100)
    site:
      enabled: false  # scenario has a site: a lift driven lane by lane (then travel_speed is the speed along the pass plan and duration 0 means the plan's duration)
      length: 30.0  # lift length (along x, the azimuth) [m] (>= 1 and <= 5000)
      width: 6.0  # lift width (across, y to the left) [m] (>= 0.1 and <= 500)
      origin:
        latitude: 47.3769  # WGS84 latitude of the lift's start corner (x = y = 0) [deg] (>= -89 and <= 89)
        longitude: 8.5417  # WGS84 longitude of the start corner [deg] (>= -180 and <= 180)
        altitude: 400.0  # height of the lift above the WGS84 ellipsoid [m] (>= -500 and <= 9000)
      azimuth: 90.0  # direction of the lift's x axis, clockwise from north (90: east) [deg] (>= 0 and <= 360)
      lanes:
        overlap: 0.15  # overlap of neighbouring lanes [m] (>= 0 and <= 2)
      plan:
        pattern: forward_reverse  # forward_reverse: forward and reverse on each lane, then the next; turn_around: always forward, one pass per lane per coverage (one of forward_reverse, turn_around)
        passes_per_lane: 4  # passes of every lane (>= 1 and <= 100)
        run_out: 1.5  # passes start and end this far beyond the lift ends [m] (>= 0 and <= 50)
        lane_change_length: 3.0  # forward_reverse: S-curve length of a lane change in the run-out [m] (>= 0.5 and <= 50)
      cell: 0.25  # site grid (compaction state) cell size [m] (>= 0.05 and <= 2)
      target_ks: 50000000.0  # acceptance target of the job: ks on 90 % of the lift (roller-twin site --target-ks overrides) [N/m] (> 0)
      gnss:
        rate: 10.0  # GNSS fixes per second [Hz] (>= 0.1 and <= 100)
        noise: 0.02  # horizontal position noise, 1 sigma per axis (RTK: ~0.01-0.03) [m] (>= 0 and <= 100)
        vertical_noise: 0.04  # vertical position noise, 1 sigma [m] (>= 0 and <= 100)
        status: GBAS_FIX  # NavSatStatus reported (GBAS_FIX: RTK fixed) (one of FIX, SBAS_FIX, GBAS_FIX)
        seed: 7  # seed of the position noise (>= 0)
      compaction:
        enabled: true  # cells stiffen with every pass (false: the soil field stays as built)
        plateau_ratio: 1.8  # ks after many passes / initial ks (eq. 1: r) (>= 1 and <= 20)
        effort_scale: 1.5  # reference passes per e-folding of the remaining gain (eq. 1: E_c) (> 0 and <= 1000)
        reference_force: 40000.0  # contact-force amplitude of a reference pass (eq. 2: F_ref) [N] (> 0)
        reference_frequency: 30.0  # frequency of a reference pass (eq. 2: f_ref) [Hz] (> 0)
        reference_speed: 1.0  # travel speed of a reference pass (eq. 2: v_ref) [m/s] (> 0)
        load_exponent: 1.0  # effort grows as (F_a / F_ref)^alpha (eq. 2: alpha) (>= 0 and <= 5)
        loosening: 0.0  # surface loosening in jump mode: effort times (1 - beta * contact-loss share) (eq. 2: beta; 0 off) (>= 0 and <= 100)
        damping_exponent: 0.5  # cs = cs0 * (ks / ks0)^d as the cell stiffens (>= 0 and <= 2)
