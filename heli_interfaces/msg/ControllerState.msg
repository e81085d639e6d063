# What the controller computed for one measurement. Arrays are [pitch, yaw].
# header.stamp echoes the stamp of the measurement it answers.
std_msgs/Header header
string law                   # control law name, e.g. super_twisting
float64[2] reference         # [theta_d, psi_d] the controller tracks (prefiltered), rad
float64[2] reference_rate    # rad/s
float64[2] reference_accel   # rad/s^2
float64[2] measured          # angles the controller saw, rad
float64[2] rate_estimate     # differentiator output, rad/s
float64[2] error             # e = r - y, rad (paper eq 20)
float64[2] error_rate        # de/dt, rad/s
float64[2] sliding           # s = c*e + de/dt (paper eq 21), rad/s
float64[2] command_raw       # [V_p, V_y] before saturation, V
float64[2] command           # [V_p, V_y] after saturation, V
float64[2] setpoint          # what was asked for: the reference before the prefilter, rad; metrics use it
bool saturated               # true if either axis hit its voltage limit
float64 measurement_age       # s from when the measured sample was due at the sim to this answer (realtime: from /heli_sim_node/time_reference, NaN until it arrives); 0 in lockstep (use_sim_time: the sim waits for every answer)
