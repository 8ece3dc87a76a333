# Excitation set point for the vibratory drum. SI units.
std_msgs/Header header
float64 frequency               # Hz, excitation (eccentric rotation) frequency
float64 eccentric_moment        # kg*m, m0e0
