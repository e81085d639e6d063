# Faults scheduled at start of heli_fault_injector (pass with --params-file; combine with the
# package defaults in injector.yaml, which this file overrides).
#   heli_fault_injector --ros-args --params-file schedule_example.yaml -p use_sim_time:=true
#
# Each entry is one fault, either compact:
#   "TARGET MODEL PITCH YAW START [DURATION [SEED]]"     (DURATION 0 = permanent, SEED default 0)
# or a YAML flow mapping with the keys of heli_interfaces/msg/FaultDescription:
#   "{target: ..., model: ..., magnitude: [pitch, yaw], start: s, duration: s, seed: n}"
# Times are on the injector's clock (message stamps; sim time with use_sim_time in lockstep).
# Entries are validated at start: an invalid one stops the node with the reason.
heli_fault_injector:
  ros__parameters:
    schedule:
      # the paper's additive sensor fault: 20 % bias on both encoders from t = 25 s (step 5000)
      - "sensor additive 0.2 0.2 25 0"
      # loss of effectiveness of both motors (eq 18), l = 0.3, from 30 s for 5 s
      - "actuator multiplicative 0.3 0.3 30 5"
      # damping halved (B = 0.5 B_nom) from 40 s to 45 s, set on heli_sim_node's parameters
      - "{target: component, model: multiplicative, magnitude: [0.5, 0.5], start: 40, duration: 5}"
      # seeded encoder noise, 1 mrad on pitch only, from 50 s on
      - "{target: sensor, model: noise, magnitude: [0.001, 0.0], start: 50, seed: 7}"
