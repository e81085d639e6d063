# Simulated IMU on the helicopter body (heli_fdi/imu.py). Section for heli_sim_node: pass this file
# to the sim (--params-file .../share/heli_fdi/config/imu.yaml) or copy the imu: block into sim.yaml.
# Body frame FRD (x along the boom to the front rotor, y right, z down); SI units.
heli_sim_node:
  ros__parameters:
    imu:
      enable: true                       # publish /heli/imu (sensor_msgs/Imu) each sample
      gyro_noise: [0.002, 0.002, 0.002]  # rad/s, white-noise std per sample (200 Hz)
      accel_noise: [0.05, 0.05, 0.05]    # m/s², white-noise std per sample
      gyro_bias: [0.0, 0.0, 0.0]         # rad/s, constant
      accel_bias: [0.0, 0.0, 0.0]        # m/s², constant
      lever_arm: [0.0, 0.0, 0.0]         # m, IMU position from the pivot (body frame)
      centripetal: false                 # add tangential/centripetal terms of the lever arm
      g: 9.81                            # m/s²
      seed: 7                            # noise generator seed
