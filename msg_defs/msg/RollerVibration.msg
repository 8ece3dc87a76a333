# One block of synchronously sampled roller channels (one or more samples).
# Vertical axis positive up (REP 103). SI units.
std_msgs/Header header          # stamp: time of the first sample in the block
uint64 first_index              # index of the first sample since the stream began; a jump shows lost samples
float64 sample_rate             # Hz; sample k of the block is at header.stamp + k / sample_rate
float64 eccentric_moment        # m0e0 in kg*m in force during this block
float64[] drum_acceleration     # m/s^2, drum axle, vertical, positive up, gravity excluded
float64[] frame_acceleration    # m/s^2, frame above the drum, vertical, positive up, gravity excluded
float64[] eccentric_angle       # rad in [0, 2*pi); the eccentric mass is lowest (force straight down) at pi/2
float64[] excitation_frequency  # Hz
float64[] contact_force         # N, drum on soil, compression positive; empty when not measured (real rollers)
