# heli_smc_controller defaults (ROS 2 params file). SI units, angles in rad; arrays are [pitch, yaw].
# How the gains were chosen, and the paper's Remarks 1-3 checked with numbers: docs/gains.md.
heli_smc_controller:
  ros__parameters:
    # reaching_law | paper_super_twisting | super_twisting | boundary_layer | pid (SPEC 5, 9)
    law: super_twisting
    # Fault-tolerant mode (heli_fdi, docs/fdi.md): off = the passive laws only (the paper's results);
    # monitor = FDI runs on /heli/imu + the measurements, state on /heli/fdi_state, control unchanged;
    # active = monitor + compensation of the isolated fault. FDI tuning: heli_fdi/config/fdi.yaml.
    fdi:
      mode: disabled       # disabled | monitor | active ("off" would read as a YAML boolean)
      imu_wait: 0.5        # s of wall time a measurement waits for the IMU sample of its stamp
                           # (lockstep under load; no wait before the first IMU message)

    control:
      period: 0.005        # s, nominal measurement period (200 Hz); unit of stale.periods
    stale:
      # measurements missing for this many periods (0.5 s, the sim's command_timeout) -> motors
      # off (0 V), controller reset; a shorter gap (a busy machine) leaves the law as it is
      periods: 100

    # Without use_sim_time (realtime): SCHED_FIFO priority of the node's threads (1-99, below
    # threaded IRQs at 50), so the 200 Hz loop keeps its period on a busy machine; 0 = normal
    # scheduling. Needs root, CAP_SYS_NICE or an rtprio limit; without it the node warns.
    realtime:
      priority: 30
      # DDS housekeeping and discovery threads (normal scheduling) at this nice value: they
      # hold locks the loop's threads wait for (-20..0; 0 = leave them; benchmarks/results.md 0.3c)
      housekeeping_nice: -15

    surface:
      c: [4.0, 3.0]        # 1/s, sliding surface s = c*e + de/dt (eq 21)
    reaching_law:
      xi: [10.0, 5.0]      # rad/s^2, s_dot = -xi*sgn(s) (eq 26)
    paper_super_twisting:
      xi: [10.0, 5.0]      # s_dot = -1.1*xi*sgn(s) - sqrt(xi)*sqrt|s|*sgn(s) (eq 30, as printed)
    super_twisting:
      k1: [6.5, 4.5]       # (rad/s)^0.5/s, s_dot = -k1*sqrt|s|*sgn(s) + z  (1.5*sqrt(L))
      k2: [20.0, 10.0]     # rad/s^3, z_dot = -k2*sgn(s)  (1.1*L, L = [18, 9] bounds |d(delta)/dt|)
      z_max: [40.0, 25.0]  # rad/s^2, anti-windup bound of |z| (> the largest lumped perturbation)
    boundary_layer:
      xi: [10.0, 5.0]      # rad/s^2, s_dot = -xi*sat(s/phi)
      phi: [0.2, 0.2]      # rad/s, boundary-layer width
    pid:
      kp: [60.0, 40.0]     # V/rad
      ki: [20.0, 15.0]     # V/(rad s)
      kd: [12.0, 15.0]     # V s/rad
      i_max: [10.0, 8.0]   # V, bound of the integral term
      gravity_ff: true     # add the voltages that hold the measured pitch at rest

    differentiator:
      type: filtered_difference  # filtered_difference | levant (docs/gains.md: why this default)
      order: 2             # Levant differentiator order (1 or 2)
      lipschitz: [60.0, 60.0]  # L: bound of the highest derivative (rad/s^3 for order 2)
      substeps: 1          # Euler steps per sample
      cutoff: [40.0, 40.0] # rad/s, low-pass of filtered_difference

    reference:
      profile: step        # step | square | sine | ramp | topic (/heli/reference)
      initial: [0.0, 0.0]  # rad, before start_time
      offset: [0.0, 0.0]   # rad
      amplitude: [1.0, 2.0]  # rad; the paper's step [1, 2] rad from the origin
      start_time: 0.0      # s (measurement stamp time)
      period: 20.0         # s, square and sine
      slope: [0.0, 0.0]    # rad/s, ramp
      prefilter_omega: [3.0, 2.0]  # rad/s, omega^2/(s+omega)^2 on the jumps; 0 = plain step

    # Nominal model of the equivalent control (eqs 27-29): same names as heli_sim_node/config/sim.yaml.
    model:
      k_pp: 0.204      # N·m/V
      k_yy: 0.072      # N·m/V (the manufacturer's; Table 1's 0.0072 is a misprint, SPEC 7.1)
      k_py: 0.0068     # N·m/V
      k_yp: 0.0219     # N·m/V
      b_p: 0.800       # N·m·s/rad
      b_y: 0.318       # N·m·s/rad
      m_heli: 1.3872   # kg
      l_cm: 0.186      # m
      j_eq_p: 0.0384   # kg·m²
      j_eq_y: 0.0432   # kg·m²
      g: 9.81          # m/s²
      v_max_p: 24.0    # V, output saturation
      v_max_y: 15.0    # V, output saturation
