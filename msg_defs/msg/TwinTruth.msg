# What only the simulator knows, per block, sample-aligned with the RollerVibration block
# of the same first_index. Vertical axis positive up (REP 103); displacements are measured
# from each body's position before any force (gravity included) acts. SI units.
std_msgs/Header header          # stamp: time of the first sample in the block
uint64 first_index              # same sample index as the matching RollerVibration block
float64 sample_rate             # Hz
string model                    # "3dof", "2dof" or "4dof"
float64[] ks                    # N/m, soil stiffness in force (secant value for nonlinear soil laws)
float64[] cs                    # N*s/m, soil damping in force
float64[] soil_mass             # kg, apparent soil mass
float64[] drum_displacement     # m, positive up
float64[] soil_displacement     # m, positive up (equals drum_displacement while in contact)
float64[] frame_displacement    # m, positive up
float64[] drum_velocity         # m/s, positive up
float64[] contact_force         # N, true drum-soil force, compression positive (0 when separated)
bool[] in_contact               # drum touches the soil
float64[] drum_roll             # rad, drum roll about the travel axis (4DOF only, else empty)
float64[] frame_roll            # rad, frame roll about the travel axis (4DOF only, else empty)
float64[] travel_distance       # m, position x along the travel path
float64[] travel_speed          # m/s
# site (scenarios with a lift): the drum centre in the lift's local frame — x along the lift
# from its start corner (the scenario's WGS84 origin) in the direction of its azimuth, y across
# to the left. Empty in scenarios without a site.
float64[] site_x                # m
float64[] site_y                # m
