# One fault, as requested from heli_fault_injector (SPEC section 4).
string TARGET_SENSOR=sensor
string TARGET_ACTUATOR=actuator
string TARGET_COMPONENT=component
string TARGET_IMU=imu
string MODEL_ADDITIVE=additive
string MODEL_MULTIPLICATIVE=multiplicative
string MODEL_DRIFT=drift
string MODEL_NOISE=noise
string MODEL_FROZEN=frozen
string MODEL_DROPOUT=dropout
string MODEL_STUCK=stuck

string target          # sensor | actuator | component | imu (gyro rates)
string model           # additive | multiplicative | drift | noise | frozen | dropout | stuck
float64[] magnitude    # per axis [pitch, yaw]; meaning depends on the model (see heli_fault_injector docs)
float64 start          # s on the injector's clock (sim time with use_sim_time); in the past = now
float64 duration       # s; 0 = permanent
uint32 seed            # random seed of the noise and dropout models
