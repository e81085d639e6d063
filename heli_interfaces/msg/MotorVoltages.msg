# Motor voltages of the 2-DOF helicopter, the input u = [V_m,p, V_m,y] of paper eq 15.
# header.stamp is the stamp of the measurement this command answers (lockstep relies on it).
std_msgs/Header header
float64 pitch   # V_m,p, pitch (front) motor voltage, V
float64 yaw     # V_m,y, yaw (rear) motor voltage, V
