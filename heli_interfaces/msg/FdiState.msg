# Fault detection and isolation state, one per processed sample (docs/fdi.md; heli_fdi.fdi).
# Published on /heli/fdi_state by the controller (fdi.mode monitor or active) or heli_fdi_node.
# Arrays of two are [pitch, yaw].
std_msgs/Header header              # stamp = the stamp of the measurement this sample processed
string mode                         # the controller's fdi.mode (monitor | active); empty from heli_fdi_node

# detection
bool alarm                          # a channel is above the threshold at this sample
bool detected                       # a fault has been detected (latched)
builtin_interfaces/Time detect_time # stamp of the first alarm; zero while detected is false

# isolation
bool isolated                       # the isolation decision has been made (latched)
string location                     # none | sensor | imu | actuator | component
string model                        # additive | multiplicative | drift; empty while location is none
bool[2] axes                        # faulty axes
bool compensating                   # the estimates apply (active mode compensates with them)

# estimates of the isolated fault; zero unless location says they apply
float64[2] bias                     # rad, encoder residual tracked (the compensation's b(t)); sensor, imu
float64[2] sensor_additive          # rad, fitted additive bias b (y = x + b); sensor, imu
float64[2] sensor_multiplicative    # fitted factor b (y = (1 + b) x); sensor, imu
float64[2] sensor_drift_rate        # rad/s, fitted drift rate; sensor, imu
float64[2] loss                     # actuator loss l (multiplicative: u_f = (1 - l) u; additive: l V_max)
float64[2] damping_delta            # N*m*s/rad, B - B_nom; component

# residuals and the test, per channel in the order of `channels`
string[] channels                   # angle_pitch angle_yaw rate_pitch rate_yaw model_pitch model_yaw
float64[] residuals                 # raw residuals: rad, rad, rad/s, rad/s, N*m, N*m
float64[] statistics                # |window mean| / sigma, compared with threshold
float64 threshold                   # h of the decision rule

# what the IMU says
float64 imu_pitch                   # rad, pitch of the complementary filter
float64[2] imu_rates                # rad/s, gyro-derived [pitch rate, yaw rate]
